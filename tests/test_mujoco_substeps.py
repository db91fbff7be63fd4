"""The MuJoCo plant's substeps in one mj_step(nstep) call give what a Python loop over them gives.

The reference is the loop the plant ran before issue 24, written out here: every MuJoCo step, the
platform command turned by the current heading into the x, y servos' targets from Python, then
one ``mj_step``. The plant instead turns it in its compiled control callback.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from dualmm.errors import SimulationError  # noqa: E402
from dualmm.plants import MujocoPlant, _mujoco_servo  # noqa: E402
from dualmm.robots.bundled import YOUBOT5_URDF  # noqa: E402
from dualmm.robots.loading import load_robot  # noqa: E402

PERIOD = 0.05


def _python_substeps(plant, v_command, substeps):
    """The pre-issue-24 loop on ``plant``'s model and data (its callback switched off)."""
    mj, data = plant.mujoco_model, plant.data
    targets = np.array(v_command, dtype=np.float64)
    for _ in range(substeps):
        psi = data.qpos[mj.qpos_adr[2]]
        c, s = math.cos(psi), math.sin(psi)
        targets[0] = c * v_command[0] - s * v_command[1]
        targets[1] = s * v_command[0] + c * v_command[1]
        data.ctrl[mj.velocity_actuators] = targets
        data.ctrl[mj.position_actuators] = targets
        mujoco.mj_step(mj.model, data)
    mujoco.mj_forward(mj.model, data)


@pytest.mark.parametrize("grasp", ["weld", "connect"])
@pytest.mark.parametrize("name", ["youbot", "youbot5"])
def test_one_nstep_call_equals_the_python_substep_loop_to_1e9(name, grasp):
    robot = load_robot() if name == "youbot" else load_robot(YOUBOT5_URDF)
    fast, reference = MujocoPlant(grasp=grasp), MujocoPlant(grasp=grasp)
    for plant in (fast, reference):
        plant.reset(robot, robot.home, PERIOD)
    rng = np.random.default_rng(24)
    q = robot.home.copy()
    substeps = round(PERIOD / fast.options.timestep)
    for _ in range(40):  # 2 s, the platform turning at 0.1 to 0.5 rad/s
        v = np.concatenate(
            (rng.uniform(-0.2, 0.2, 2), rng.uniform(0.1, 0.5, 1), rng.uniform(-0.3, 0.3, robot.nv - 3))
        )
        q, _ = fast.step(q, v, PERIOD)
        _python_substeps(reference, v, substeps)
        for field in ("qpos", "qvel", "act", "qfrc_actuator", "ctrl"):
            np.testing.assert_allclose(
                getattr(fast.data, field), getattr(reference.data, field), rtol=0, atol=1e-9, err_msg=field
            )
    psi = fast.data.qpos[fast.mujoco_model.qpos_adr[2]]
    assert abs(psi) > 0.05  # the heading did turn: the callback's rotation was exercised


def test_the_callback_leaves_a_model_without_its_marker_alone():
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><size nuserdata='9'/><worldbody><body><joint name='j' type='slide'/>"
        "<geom size='0.1'/></body></worldbody><actuator><motor joint='j'/></actuator></mujoco>"
    )
    data = mujoco.MjData(model)
    _mujoco_servo.install()
    data.userdata[:] = [0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # no marker
    data.ctrl[0] = 0.25
    mujoco.mj_step(model, data, nstep=5)
    assert data.ctrl[0] == 0.25
    data.userdata[0] = _mujoco_servo.MARKER  # marked and active; ψ read at qpos[0]
    psi = data.qpos[0]
    mujoco.mj_step(model, data)
    assert data.ctrl[0] == math.sin(psi) + math.cos(psi)  # the last write: the y target


def test_a_foreign_control_callback_is_refused_with_its_remedy():
    robot = load_robot()
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(lambda model, data: None)
    try:
        with pytest.raises(SimulationError, match=r"set_mjcb_control\(None\)"):
            MujocoPlant().reset(robot, robot.home, PERIOD)
    finally:
        mujoco.set_mjcb_control(previous)
