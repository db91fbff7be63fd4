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

__all__ = ["NAMED_TASKS", "named_task"]

NAMED_TASKS = {
    "formation": "the paper's h = [x, y, z, d, theta, phi] (6 rows)",
    "formation+twist": "the formation and the grasps' twist about the segment (7 rows; 4-DOF youBot)",
    "object-pose": "the formation and the object's roll, relative rotation and relative translation "
    "across the segment (12 rows: the full pose of both grasps; needs 12 DOF, e.g. youbot5)",
}
"""The named tasks with what each holds."""

_OBJECT_POSE_ROWS = 12


def named_task(name: str, robot: Robot, start: Configuration, angles: AngleConvention = "spherical") -> Task:
    """The task ``name`` of :data:`NAMED_TASKS`, its grasp references taken at ``start``.

    Raises:
        InvalidParameterError: an unknown name, or ``object-pose`` on a robot with fewer than 12
            velocity DOF (its Jacobian would be rank-deficient everywhere).
    """
    formation = FormationTask(robot, angles)
    name = choice("task", name, NAMED_TASKS)
    if name == "formation":
        return formation
    if name == "formation+twist":
        return TaskStack([formation, ObjectTwistTask(robot)])
    if robot.nv < _OBJECT_POSE_ROWS:
        raise InvalidParameterError(
            f"the object-pose task has {_OBJECT_POSE_ROWS} rows but {robot.name} has {robot.nv} "
            "velocity DOF; use formation+twist (e.g. on the 4-DOF youBot) or a robot with a wrist "
            "roll (youbot5)"
        )
    return TaskStack([formation, ObjectPoseTask.at(start)])
