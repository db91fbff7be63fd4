"""The tools' relative pose T1⁻¹T2 recorded inside the loop: the compiled kernel against Pinocchio's
SE3ToXYZQUAT, and every loop's record against :func:`dualmm.results.grasp.relative_pose_series` of its q."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.relative_pose import relative_pose, rotation_quaternion
from dualmm.loop import compose
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant
from dualmm.results.grasp import TOOL_RELATIVE_POSE, relative_pose_series
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.examples import load_example_robot
from dualmm.robots.loading import load_robot
from dualmm.solvers import MinNormSolver
from dualmm.tasks import FormationTask, TaskStack
from dualmm.tasks.formation import Formation
from dualmm.trajectories import line, paper


def _rotations(rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """Random rotations, half of them within 1e-16..1e-1 rad of a half turn (tr R ≤ 0: the branch
    that picks the largest diagonal entry, about every axis), and the exact half turns."""
    rotations = [np.diag(d) for d in ([1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0])]
    for k in range(count - len(rotations)):
        if k % 2:
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            angle = np.pi - rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-16.0, -1.0)
            rotations.append(pin.exp3(angle * axis))
        else:
            rotations.append(pin.exp3(rng.normal(scale=2.0, size=3)))
    return rotations


def test_quaternion_is_pinocchios_xyzquat_with_its_sign_on_random_and_near_half_turn_rotations():
    rotations = _rotations(np.random.default_rng(11), 1000)
    traces = np.array([np.trace(R) for R in rotations])
    largest = np.array([np.argmax(np.diag(R)) for R in rotations])
    assert np.sum(traces <= 0.0) > 450 and set(largest[traces <= 0.0]) == {0, 1, 2}  # every branch
    for R in rotations:
        expected = pin.SE3ToXYZQUAT(pin.SE3(R, np.zeros(3)))[3:]
        np.testing.assert_allclose(rotation_quaternion(rotation=R), expected, rtol=0, atol=1e-15)


def test_relative_pose_is_pinocchios_act_inv_in_xyzquat():
    rng = np.random.default_rng(12)
    for k in range(1000):
        A, B = pin.SE3.Random(), pin.SE3.Random()
        if k % 4 == 0:  # tool 2 nearly a half turn from tool 1
            B.rotation = A.rotation @ _rotations(rng, 4)[-1]
        pose = relative_pose(
            p_tool1=A.translation, R_tool1=A.rotation, p_tool2=B.translation, R_tool2=B.rotation
        )
        np.testing.assert_allclose(pose, pin.SE3ToXYZQUAT(A.actInv(B)), rtol=0, atol=1e-15)


@pytest.fixture(scope="module")
def robots():
    return {"youbot": load_robot(), "youbot5": load_robot(YOUBOT5_URDF), "pr2": load_example_robot("pr2")}


@pytest.mark.parametrize("name", ["youbot", "youbot5", "pr2"])
@pytest.mark.parametrize("loop", ["compiled", "seams"])
def test_the_recorded_relative_pose_is_that_of_the_recorded_configurations(robots, name, loop):
    """One row per recorded state (the final one included), on the compiled paper loop (min_norm,
    ideal plant) and on the loop of seams (the same run on Pinocchio's kinematics), equal to
    Pinocchio's forward kinematics of the recorded q."""
    robot = robots[name]
    controller = NumericalMethodsController(0.05, 0.9)
    assert compose.composable(FormationTask(robot), controller, IdealPlant()) is not None
    result = simulate(
        robot,
        controller,
        paper(Formation(robot).coordinates(robot.home)),
        plant=IdealPlant(),
        kinematics="auto" if loop == "compiled" else "pinocchio",
    )
    assert result.parameters["kinematics"] == ("compiled" if loop == "compiled" else "pinocchio")
    assert result.status == "completed" and len(result.t) == 601
    pose = result.extras[TOOL_RELATIVE_POSE]
    assert pose.shape == (len(result.t), 7)
    np.testing.assert_allclose(pose, relative_pose_series(robot, result.q), rtol=0, atol=1e-14)


def test_a_stopped_run_records_the_relative_pose_of_every_state_it_kept(robot):
    """Stopped on a singular J (σ_min below the threshold late in the run): the compiled loop and
    the loop of seams record the same rows, the state where the run halted included."""
    h0 = Formation(robot).coordinates(robot.home)
    controller = NumericalMethodsController(0.05, 0.9, solver=MinNormSolver(singular_threshold=0.371))
    upward = line(h0, (0.0, 0.0, 0.3), speed=0.1)
    runs = [
        simulate(robot, controller, upward, duration=2.0, task=task, plant=IdealPlant())
        for task in (FormationTask(robot), TaskStack([FormationTask(robot)]))
    ]
    for result in runs:
        assert result.status == "stopped" and len(result.t) > 10
        pose = result.extras[TOOL_RELATIVE_POSE]
        np.testing.assert_allclose(pose, relative_pose_series(robot, result.q), rtol=0, atol=1e-14)
    assert len(runs[0].t) == len(runs[1].t)
    np.testing.assert_allclose(
        runs[0].extras[TOOL_RELATIVE_POSE], runs[1].extras[TOOL_RELATIVE_POSE], rtol=0, atol=1e-12
    )  # the composed loop's kinematics and Pinocchio's differ at round-off
