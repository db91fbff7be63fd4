"""The MuJoCo plant: the model equals Pinocchio's kinematics, holds still, and measures grasp stress."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.loading import load_robot  # noqa: E402

from dualmm.control.controller import NumericalMethodsController  # noqa: E402
from dualmm.errors import InvalidParameterError, MissingDependencyError, SimulationError  # noqa: E402
from dualmm.plants import MujocoPlant, Plant  # noqa: E402
from dualmm.plants.mujoco_model import GRAVITY, build_mujoco_model  # noqa: E402
from dualmm.robots.examples import load_example_robot  # noqa: E402
from dualmm.tasks.formation import Formation  # noqa: E402

PERIOD = 0.05  # the paper's T0 [s]
ROBOTS = {
    "youbot": load_robot,
    "youbot5": lambda: load_robot(YOUBOT5_URDF),
    "pr2": lambda: load_example_robot("pr2"),
}


@pytest.fixture(scope="module", params=["youbot", "youbot5"])
def youbot(request):
    return ROBOTS[request.param]()


def hold(robot, plant, periods, v=None):
    """Reset the plant at home and step it ``periods`` times with the command v (default 0)."""
    q = robot.home.copy()
    plant.reset(robot, q, PERIOD)
    for _ in range(periods):
        q, _ = plant.step(q, np.zeros(robot.nv) if v is None else v, PERIOD)
    return q


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_mujoco_forward_kinematics_equals_pinocchio_tool_placements(name):
    robot = ROBOTS[name]()
    built = build_mujoco_model(robot, robot.home)
    data = mujoco.MjData(built.model)
    rng = np.random.default_rng(16)
    for _ in range(50):
        q = robot.random_configuration(rng)
        built.set_configuration(data, q)
        mujoco.mj_kinematics(built.model, data)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        for site, frame in zip(built.tool_sites, robot.tool_frame_ids):
            placement = robot.data.oMf[frame]
            np.testing.assert_allclose(data.site_xpos[site], placement.translation, rtol=0, atol=1e-9)
            np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), placement.rotation, atol=1e-9)
        np.testing.assert_allclose(built.configuration(data), q, atol=1e-12)


@pytest.mark.parametrize("name", ["youbot5", "pr2"])
def test_platform_velocity_is_converted_between_the_platform_and_world_frames(name):
    """MuJoCo's world [ẋ, ẏ] of dualmm's [u_l, u_m]: the tool velocities equal Pinocchio's J v."""
    robot = ROBOTS[name]()
    built = build_mujoco_model(robot, robot.home)
    data = mujoco.MjData(built.model)
    rng = np.random.default_rng(7)
    velocity = np.empty(6)
    for _ in range(10):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        psi = math.atan2(q[3], q[2])
        qvel = v.copy()
        qvel[0], qvel[1] = (
            math.cos(psi) * v[0] - math.sin(psi) * v[1],
            math.sin(psi) * v[0] + math.cos(psi) * v[1],
        )
        built.set_configuration(data, q)
        data.qvel[built.dof_adr] = qvel
        mujoco.mj_forward(built.model, data)
        np.testing.assert_allclose(built.velocity(data), v, atol=1e-12)
        for site, J in zip(built.tool_sites, robot.tool_jacobians(q)):
            mujoco.mj_objectVelocity(built.model, data, mujoco.mjtObj.mjOBJ_SITE, site, velocity, 0)
            np.testing.assert_allclose(velocity[3:], J @ v, atol=1e-9)  # [angular; linear], world


@pytest.mark.parametrize("grasp", ["weld", "connect"])
def test_holding_still_drifts_under_1_mm_in_5_s_and_the_grasps_carry_the_weight(youbot, grasp):
    plant = MujocoPlant(grasp=grasp, object_mass=0.5)
    q = hold(youbot, plant, periods=100)  # 5 s at v = 0
    p_start, p_end = (np.array(youbot.tool_positions(x)) for x in (youbot.home, q))
    assert np.max(np.linalg.norm(p_end - p_start, axis=1)) < 1e-3
    records = plant.records()
    assert records["internal_force"].shape == (101, 3) and records["grasp_wrench"].shape == (101, 2, 6)
    drift = np.linalg.norm(records["object_position"] - records["object_position"][0], axis=1)
    assert drift.max() < 1e-3
    lift = records["grasp_wrench"][-1, :, :3].sum(axis=0)
    np.testing.assert_allclose(lift, [0, 0, 0.5 * GRAVITY], rtol=0, atol=0.01 * 0.5 * GRAVITY)
    assert np.linalg.norm(records["internal_force"][-1]) < 0.01 * 0.5 * GRAVITY


def test_grasp_wrenches_and_servo_torques_are_in_static_equilibrium_after_a_squeeze(youbot):
    """τ = g(q) + Σ J_iᵀ w_i: the measured wrenches have the sign, frame and lever arm of the torques."""
    plant = MujocoPlant(grasp="weld")
    squeeze_then_hold(youbot, plant, 0.002)
    q = plant.mujoco_model.configuration(plant.data)
    records = plant.records()
    wrenches, torque = records["grasp_wrench"][-1], records["actuator_torque"][-1]
    pin.computeJointJacobians(youbot.model, youbot.data, q)
    pin.framesForwardKinematics(youbot.model, youbot.data, q)
    expected = pin.computeGeneralizedGravity(youbot.model, youbot.data, q)
    for frame, wrench in zip(youbot.tool_frame_ids, wrenches):
        expected = (
            expected
            + pin.getFrameJacobian(youbot.model, youbot.data, frame, pin.LOCAL_WORLD_ALIGNED).T @ wrench
        )
    assert np.linalg.norm(wrenches[:, 3:]) > 1e-4  # the weld moments are part of the balance
    np.testing.assert_allclose(torque, expected, rtol=0, atol=1e-5)


def squeeze_then_hold(robot, plant, change):
    """Command d → d − change over one period with the controller (Eq. (10)), then v = 0 for 1 s."""
    formation = Formation(robot)
    controller = NumericalMethodsController(PERIOD, 0.9)
    q = robot.home.copy()
    plant.reset(robot, q, PERIOD)
    h, J = formation.task(q)
    hd_next = h.copy()
    hd_next[3] -= change
    q, _ = plant.step(q, controller.command(h, J, h, hd_next), PERIOD)
    for _ in range(20):
        q, _ = plant.step(q, np.zeros(robot.nv), PERIOD)
    return plant.records()


@pytest.mark.parametrize("grasp", ["weld", "connect"])
def test_a_pure_squeeze_compresses_the_object_in_proportion_to_the_commanded_change(youbot, grasp):
    changes = (0.0005, 0.001, 0.002)
    squeezes = np.array(
        [squeeze_then_hold(youbot, MujocoPlant(grasp=grasp), c)["internal_squeeze"][-1] for c in changes]
    )
    assert squeezes[0] > 0.3  # [N] compression (about 1.2–1.5 kN/m of servo stiffness)
    np.testing.assert_allclose(squeezes / squeezes[0], [1, 2, 4], rtol=0.01)
    stretch = squeeze_then_hold(youbot, MujocoPlant(grasp=grasp), -0.001)["internal_squeeze"][-1]
    assert stretch == pytest.approx(-squeezes[1], rel=0.02)  # tension: negative


def test_step_follows_a_velocity_command_and_reports_it_applied(youbot):
    """A constant platform command in free space (no object weight) is applied within 2 %."""
    plant = MujocoPlant(object_mass=1e-3)
    v = np.zeros(youbot.nv)
    v[:3] = 0.1, -0.05, 0.2  # [m/s, m/s, rad/s], platform frame
    q = youbot.home.copy()
    plant.reset(youbot, q, PERIOD)
    for _ in range(20):
        q, v_applied = plant.step(q, v, PERIOD)
    np.testing.assert_allclose(v_applied, v, rtol=0, atol=0.002)


def test_misuse_is_refused(youbot):
    plant = MujocoPlant()
    assert isinstance(plant, Plant)
    with pytest.raises(SimulationError, match="before reset"):
        plant.step(youbot.home, np.zeros(youbot.nv), PERIOD)
    with pytest.raises(InvalidParameterError, match="whole number"):
        plant.reset(youbot, youbot.home, 0.0505)
    plant.reset(youbot, youbot.home, PERIOD)
    moved = youbot.configuration(x=0.01)
    with pytest.raises(SimulationError, match="owns the state"):
        plant.step(moved, np.zeros(youbot.nv), PERIOD)
    with pytest.raises(InvalidParameterError, match="grasp"):
        MujocoPlant(grasp="glue")
    with pytest.raises(InvalidParameterError, match="the options are: timestep, grasp"):
        MujocoPlant(mass=0.5)


def test_without_mujoco_dualmm_imports_and_the_plant_says_how_to_install_it():
    script = (
        "import sys; sys.modules['mujoco'] = None\n"  # what an environment without the package sees
        "import dualmm, dualmm.plants\n"
        "try:\n"
        "    from dualmm.plants import MujocoPlant\n"
        "except dualmm.errors.MissingDependencyError as exc:\n"
        "    print(exc)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert "pip install 'dualmm[mujoco]'" in result.stdout
    assert issubclass(MissingDependencyError, ImportError)
