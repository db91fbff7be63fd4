"""Tasks: every task class against central differences on the manifold (the pink pattern), the
formation task against the per-call API and the analytic model, and the stack of tasks."""

from __future__ import annotations

import numpy as np
import pytest
from example_tasks import HeadingTask, ToolPositionTask

from dualmm.analytic import AnalyticModel
from dualmm.configuration import Configuration
from dualmm.errors import InvalidArrayError, InvalidParameterError, SingularTaskError
from dualmm.example_robots import load_example_robot
from dualmm.finite_differences import finite_difference_jacobian
from dualmm.formation import Formation
from dualmm.robot import YOUBOT5_URDF, load_robot
from dualmm.tasks import (
    FormationTask,
    ObjectPoseTask,
    ObjectTwistTask,
    RelativeOrientationTask,
    Task,
    TaskStack,
)


def every_task(robot):
    start = Configuration(robot, robot.home)
    return {
        "formation spherical": FormationTask(robot, "spherical"),
        "formation paper": FormationTask(robot, "paper"),
        "tool position": ToolPositionTask(),
        "heading": HeadingTask(robot.nv),
        "stack": TaskStack([FormationTask(robot), HeadingTask(robot.nv)]),
        "object twist": ObjectTwistTask(robot),
        "object twist (y axis)": ObjectTwistTask(robot, axis="y"),
        "relative orientation": RelativeOrientationTask(robot),
        "relative orientation (at home)": RelativeOrientationTask.at(start),
        "object pose": ObjectPoseTask.at(start),
        "formation + object pose": TaskStack([FormationTask(robot), ObjectPoseTask.at(start)]),
    }


JACOBIAN_CONFIGURATIONS = 200  # regular random configurations per task and robot


@pytest.mark.parametrize("robot_name", ["youbot", "youbot5", "pr2"])
def test_every_task_jacobian_matches_central_differences(robot, robot_name):
    """Every task class, 200 random configurations of every bundled robot, central differences on
    the manifold (pinocchio.integrate) to 1e-6; configurations on a task's singular set are refused
    by the task and skipped."""
    robot = {"youbot": lambda: robot, "youbot5": lambda: load_robot(YOUBOT5_URDF)}.get(
        robot_name, lambda: load_example_robot(robot_name)
    )()
    rng = np.random.default_rng(0)
    for name, task in every_task(robot).items():
        checked = 0
        while checked < JACOBIAN_CONFIGURATIONS:
            configuration = Configuration(robot, robot.random_configuration(rng))
            try:
                h, J = task.compute(configuration)
                J_fd = finite_difference_jacobian(task, configuration)
            except SingularTaskError:
                continue  # a random q may sit near a task's singular set
            assert h.shape == (task.dim,) and J.shape == (task.dim, robot.nv), name
            np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-6, err_msg=f"{robot_name}: {name}")
            checked += 1


def test_formation_task_is_the_per_call_formation_and_the_analytic_model(robot):
    rng = np.random.default_rng(1)
    analytic = AnalyticModel.from_urdf()
    for angles in ("spherical", "paper"):
        task, formation = FormationTask(robot, angles), Formation(robot, angles)
        for _ in range(20):
            q = robot.random_configuration(rng)
            try:
                h, J = task.compute(Configuration(robot, q))
            except SingularTaskError:
                continue
            h_call, J_call = formation.task(q)
            np.testing.assert_array_equal(h, h_call)
            np.testing.assert_array_equal(J, J_call)
            h_analytic, J_analytic = analytic.task(q, angles)
            np.testing.assert_allclose(h, h_analytic, atol=1e-12)
            np.testing.assert_allclose(J, J_analytic, atol=1e-12)


def test_formation_task_declares_its_rows(robot):
    task = FormationTask(robot)
    assert task.dim == 6 and task.angle_rows == (4, 5)
    assert task.labels == ("x", "y", "z", "d", "theta", "phi")
    assert task.units == ("m", "m", "m", "m", "rad", "rad")
    with pytest.raises(InvalidParameterError, match="angles"):
        FormationTask(robot, "euler")


def test_task_stack_concatenates_rows_and_offsets_angle_rows(robot):
    formation, heading, tool = FormationTask(robot), HeadingTask(robot.nv), ToolPositionTask()
    stack = TaskStack([tool, formation, heading])
    assert stack.dim == 10 and stack.angle_rows == (7, 8, 9)
    assert stack.labels == ("px", "py", "pz", "x", "y", "z", "d", "theta", "phi", "psi")
    assert stack.units[-1] == "rad"
    configuration = Configuration(robot, robot.random_configuration(np.random.default_rng(2)))
    h, J = stack.compute(configuration)
    parts = [task.compute(configuration) for task in (tool, formation, heading)]
    np.testing.assert_array_equal(h, np.concatenate([p[0] for p in parts]))
    np.testing.assert_array_equal(J, np.vstack([p[1] for p in parts]))
    a, b = np.zeros(10), np.zeros(10)
    a[[0, 8, 9]] = 3.0
    b[[0, 8, 9]] = -3.0
    np.testing.assert_allclose(stack.difference(a, b)[[0, 8, 9]], [6.0, 6.0 - 2 * np.pi, 6.0 - 2 * np.pi])
    twice = TaskStack([tool, tool])
    assert twice.labels == ("0.px", "0.py", "0.pz", "1.px", "1.py", "1.pz")


def test_bad_tasks_are_refused(robot):
    with pytest.raises(InvalidParameterError, match="TaskStack"):
        TaskStack([])
    with pytest.raises(InvalidParameterError, match="TaskStack"):
        TaskStack([FormationTask(robot), "x"])  # type: ignore[list-item]

    class Broken(ToolPositionTask):
        def __init__(self, units, angle_rows):
            Task.__init__(self, ("a", "b"), units, angle_rows)

    with pytest.raises(InvalidParameterError, match="one label and one unit"):
        Broken(("m",), ())
    with pytest.raises(InvalidParameterError, match="angle_rows"):
        Broken(("m", "rad"), (2,))
    with pytest.raises(InvalidArrayError, match=r"\(\.\.\., 3\)"):
        ToolPositionTask().difference(np.zeros(4), np.zeros(4))
