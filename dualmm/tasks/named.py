"""The tasks the command line names: ``--task formation | formation+twist | object-pose``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..core.checks import choice
from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from .formation_task import AngleConvention, FormationTask
from .object_pose_task import ObjectPoseTask
from .object_twist_task import ObjectTwistTask
from .stack import TaskStack
from .task import Task

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["NAMED_TASKS", "TASK_PRIORITIES", "named_task"]

NAMED_TASKS = {
    "formation": "the paper's h = [x, y, z, d, theta, phi] (6 rows)",
    "formation+twist": "the formation and the grasps' twist about the segment (7 rows; 4-DOF youBot)",
    "object-pose": "the formation and the object's roll, relative rotation and relative translation "
    "across the segment (12 rows: the full pose of both grasps; needs 12 DOF, e.g. youbot5)",
}
"""The named tasks with what each holds."""

TASK_PRIORITIES = {
    "grasp": "the grasp rows (twist; roll, relative rotation and translation) at level 0, met as "
    "equalities, the formation at level 1 in their null space (the default)",
    "formation": "the formation at level 0, the grasp rows at level 1 in its null space",
    "flat": "every row in one least-squares problem, the grasp traded against the tracking",
}
"""The priority orders of the object tasks (``--task-priorities``), with what each does."""

_LEVELS = {"grasp": [1, 0], "formation": [0, 1], "flat": None}  # [formation's level, the grasp's]

_OBJECT_POSE_ROWS = 12


def named_task(
    name: str,
    robot: Robot,
    start: Configuration,
    angles: AngleConvention = "spherical",
    priorities: str = "grasp",
) -> Task:
    """The task ``name`` of :data:`NAMED_TASKS`, its grasp references taken at ``start``; the
    object tasks as a :class:`TaskStack` with the priority order ``priorities`` of
    :data:`TASK_PRIORITIES` (default: the grasp at level 0, a hard constraint).

    Raises:
        InvalidParameterError: an unknown name or priority order, or ``object-pose`` on a robot with
            fewer than 12 velocity DOF (its Jacobian would be rank-deficient everywhere).
    """
    formation = FormationTask(robot, angles)
    name = choice("task", name, NAMED_TASKS)
    levels = _LEVELS[choice("task priorities", priorities, TASK_PRIORITIES)]
    if name == "formation":
        return formation
    if name == "formation+twist":
        return TaskStack([formation, ObjectTwistTask(robot)], levels)
    if robot.nv < _OBJECT_POSE_ROWS:
        raise InvalidParameterError(
            f"the object-pose task has {_OBJECT_POSE_ROWS} rows but {robot.name} has {robot.nv} "
            "velocity DOF; use formation+twist (e.g. on the 4-DOF youBot) or a robot with a wrist "
            "roll (youbot5)"
        )
    return TaskStack([formation, ObjectPoseTask.at(start)], levels)
