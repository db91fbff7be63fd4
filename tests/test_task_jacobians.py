"""Every task's Jacobian against central differences on the configuration manifold (the pink
pattern): every :class:`~dualmm.tasks.Task` subclass that ``dualmm.tasks`` exports, discovered
from ``dualmm.tasks.__all__`` so that a task added later is checked without editing this file,
plus the tests' example tasks and the analysis's literal-centroid task, on random configurations
of every bundled robot.

A task class is built by its entry in :data:`TASK_FACTORIES` (class name → the instances to check,
from the robot and a start configuration), else as ``cls(robot)``; a class that needs other
constructor arguments gets an entry there (the test says so when one is missing).
"""

from __future__ import annotations

import inspect
import zlib
from collections.abc import Callable

import numpy as np
import pytest
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.loading import load_robot
from example_tasks import HeadingTask, ToolPositionTask

import dualmm.tasks
from dualmm.analysis import LiteralCentroidTask, finite_difference_jacobian
from dualmm.errors import SingularTaskError
from dualmm.kinematics.configuration import Configuration
from dualmm.model.robot import Robot
from dualmm.robots.examples import load_example_robot
from dualmm.tasks import FormationTask, Task, TaskStack

TOLERANCE = 1e-6
"""Largest |J − J_fd| entry accepted (ε = 1e-6: truncation ~1e-12·h''', round-off ~1e-10)."""

CONFIGURATIONS = 50
"""Regular random configurations checked per task and robot."""

Factory = Callable[[Robot, Configuration], list[Task]]

TASK_FACTORIES: dict[str, Factory] = {
    "FormationTask": lambda robot, start: [FormationTask(robot, "spherical"), FormationTask(robot, "paper")],
    "TaskStack": lambda robot, start: [
        TaskStack([FormationTask(robot), HeadingTask(robot.nv)]),
        TaskStack([ToolPositionTask(0), ToolPositionTask(1)]),
        TaskStack([FormationTask(robot), dualmm.tasks.ObjectPoseTask.at(start)]),
    ],
    # the grasp tasks: both tool axes; references taken at the start configuration
    "ObjectTwistTask": lambda robot, start: [
        dualmm.tasks.ObjectTwistTask(robot),
        dualmm.tasks.ObjectTwistTask(robot, axis="y"),
    ],
    "RelativeOrientationTask": lambda robot, start: [
        dualmm.tasks.RelativeOrientationTask(robot),
        dualmm.tasks.RelativeOrientationTask.at(start),
    ],
    "ObjectPoseTask": lambda robot, start: [dualmm.tasks.ObjectPoseTask.at(start)],
}
"""How to build the exported task classes that ``cls(robot)`` does not build, or builds only one
variant of."""

EXTRA_TASKS: dict[str, Factory] = {
    "ToolPositionTask": lambda robot, start: [ToolPositionTask(0), ToolPositionTask(1)],
    "HeadingTask": lambda robot, start: [HeadingTask(robot.nv)],
    "LiteralCentroidTask": lambda robot, start: [LiteralCentroidTask(robot)],
}
"""Tasks outside ``dualmm.tasks``: the tests' examples of user tasks, and the analysis's reading of
Eq. (3) (rank 4, but differentiable)."""


def exported_task_classes() -> list[type[Task]]:
    """The concrete Task subclasses among ``dualmm.tasks.__all__``."""
    objects = (getattr(dualmm.tasks, name) for name in dualmm.tasks.__all__)
    return [
        obj
        for obj in objects
        if inspect.isclass(obj) and issubclass(obj, Task) and not inspect.isabstract(obj)
    ]


def build(name: str, cls: type, robot: Robot, start: Configuration) -> list[Task]:
    if name in TASK_FACTORIES:
        return TASK_FACTORIES[name](robot, start)
    try:
        return [cls(robot)]
    except TypeError as exc:
        pytest.fail(f"{name}({robot.name!r}) cannot be built ({exc}): add it to TASK_FACTORIES")


ROBOTS: dict[str, Callable[[], Robot]] = {
    "youbot": load_robot,
    "youbot5": lambda: load_robot(YOUBOT5_URDF),
    "pr2": lambda: load_example_robot("pr2"),
}
"""Every bundled robot: the 4-DOF youBot, the 5-DOF youBot (``--robot youbot5``), the PR2."""

_robots: dict[str, Robot] = {}


def bundled_robot(name: str) -> Robot:
    if name not in _robots:
        _robots[name] = ROBOTS[name]()
    return _robots[name]


TASKS = {cls.__name__: cls for cls in exported_task_classes()} | {name: None for name in EXTRA_TASKS}


def test_discovery_finds_the_exported_tasks():
    names = {cls.__name__ for cls in exported_task_classes()}
    assert {"FormationTask", "TaskStack"} <= names
    assert "Task" not in names  # the abstract base is not a task to check


@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
@pytest.mark.parametrize("task_name", sorted(TASKS))
def test_task_jacobian_matches_central_differences_on_the_manifold(task_name, robot_name):
    robot = bundled_robot(robot_name)
    start = Configuration(robot, robot.home)
    cls = TASKS[task_name]
    tasks = EXTRA_TASKS[task_name](robot, start) if cls is None else build(task_name, cls, robot, start)
    rng = np.random.default_rng(zlib.crc32(f"{task_name} {robot_name}".encode()))  # fixed per case
    for task in tasks:
        checked = tries = 0
        while checked < CONFIGURATIONS:
            tries += 1
            assert tries < 10 * CONFIGURATIONS, f"{task!r}: singular at most random configurations"
            configuration = Configuration(robot, robot.random_configuration(rng))
            try:
                h, J = task.compute(configuration)
                J_fd = finite_difference_jacobian(task, configuration)
            except SingularTaskError:
                continue  # on (or within ε of) the task's singular set
            assert h.shape == (task.dim,) and J.shape == (task.dim, robot.nv), repr(task)
            np.testing.assert_allclose(J, J_fd, rtol=0, atol=TOLERANCE, err_msg=f"{task!r} on {robot_name}")
            checked += 1
