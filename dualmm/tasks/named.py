"""The tasks the command line names: ``--task formation | formation+twist | object-pose``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.checks import choice
from ..errors import InvalidParameterError, SingularGraspError
from ..kinematics.configuration import Configuration
from .formation_task import AngleConvention, FormationTask
from .object_pose_task import ObjectPoseTask
from .object_twist_task import ObjectTwistTask
from .stack import TaskStack
from .task import Task

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["NAMED_TASKS", "SINGULAR_START", "TASK_PRIORITIES", "named_task"]

NAMED_TASKS = {
    "formation": "the paper's h = [x, y, z, d, theta, phi] (6 rows)",
    "formation+twist": "the formation and the grasps' twist about the segment (7 rows; 4-DOF youBot)",
    "object-pose": "the formation and the object's roll, relative rotation and relative translation "
    "across the segment (12 rows: the full pose of both grasps; needs 12 DOF, e.g. youbot5)",
}
"""The named tasks with what each holds."""

TASK_PRIORITIES = {
    "grasp": "the grasp rows (twist; roll, relative rotation and translation) and the formation's d "
    "at level 0, met as equalities, the rest of the formation at level 1 in their null space (the "
    "default)",
    "formation": "the formation at level 0, the grasp rows at level 1 in its null space",
    "flat": "every row in one least-squares problem, the grasp traded against the tracking",
}
"""The priority orders of the object tasks (``--task-priorities``), with what each does."""

_LEVELS: dict[str, list[Any] | None] = {  # [the formation's levels (x, y, z, d, θ, φ), the grasp's]
    "grasp": [(1, 1, 1, 0, 1, 1), 0],  # d is the grasp's too: the object's length
    "formation": [0, 1],
    "flat": None,
}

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
        SingularGraspError: ``object-pose`` from a start on its singular set
            (:func:`_check_regular_start`).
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
    task = TaskStack([formation, ObjectPoseTask.at(start)], levels)
    _check_regular_start(task, start)
    return task


SINGULAR_START = 1e-6
"""σ_min below which a start is on the object-pose task's singular set (the solvers' default
threshold, :data:`dualmm.solvers.DEFAULT_SINGULAR_THRESHOLD`)."""


def _check_regular_start(task: TaskStack, start: Configuration) -> None:
    """Refuse a start on the object-pose task's singular set: where the formation cannot move in
    the null space of the grasp rows (σ_min of J_formation restricted to null(J_grasp)), e.g. the
    5-DOF youBot with its arms' shoulder-yaw planes parallel (its home,
    :data:`dualmm.robots.bundled.YOUBOT5_HOME`): the tools then move along the segment only by
    turning their shoulder yaw, which turns their relative yaw too, so d and the relative rotation
    cannot be held apart.

    Raises:
        SingularGraspError: the start is on that set (the message names it and the way out).
    """
    _, J = task.compute(start)
    d = 3  # the formation's d: the grasp's length, with the grasp rows
    grasp, formation = J[[d, *range(6, J.shape[0])]], J[[0, 1, 2, 4, 5]]
    _, sigma, Vt = np.linalg.svd(grasp)
    rank = int(np.count_nonzero(sigma > SINGULAR_START))
    sigma_grasp = float(sigma[-1])
    null = Vt[rank:].T
    sigma_formation = float(np.linalg.svd(formation @ null, compute_uv=False)[-1]) if null.size else 0.0
    if min(sigma_grasp, sigma_formation) < SINGULAR_START:
        raise SingularGraspError(
            "the start is on the object-pose task's singular set: the formation cannot move while the "
            f"grasp rows are held (smallest singular value {min(sigma_grasp, sigma_formation):.3g} "
            f"< {SINGULAR_START:g}), e.g. the arms' shoulder-yaw planes parallel, so that d and the "
            "tools' relative yaw move together (the 5-DOF youBot's home); start elsewhere, e.g. "
            "dualmm.robots.home.task_home(robot, 'object-pose') (the command line's default) or "
            "--q0 with the shoulder yaws turned"
        )
