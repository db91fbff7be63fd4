"""Tasks: vector functions h(q) of the configuration with their Jacobians, one class a file.

- :class:`Task` (``task.py``): the interface, ``dim``, ``angle_rows``, ``labels``, ``units`` and
  ``compute(configuration) -> (h, J)``.
- :class:`FormationTask` (``formation_task.py``): the paper's h = [c, d, θ, φ].
- :class:`TaskStack` (``stack.py``): several tasks solved as one, or by priority levels.
- :class:`ObjectTwistTask` (``object_twist_task.py``): the grasps' twist about the segment.
- :class:`RelativeOrientationTask` (``relative_orientation_task.py``): log(R_refᵀ R1ᵀ R2).
- :class:`ObjectPoseTask` (``object_pose_task.py``): the object's pose beyond the formation.

Tool frames: x points out of the gripper on every bundled robot (DESIGN.md §3b).
"""

from __future__ import annotations

from .formation_task import (
    ANGLE_CONVENTIONS,
    FORMATION_ANGLE_ROWS,
    FORMATION_LABELS,
    FORMATION_UNITS,
    AngleConvention,
    FormationTask,
    check_angles,
)
from .named import NAMED_TASKS, TASK_PRIORITIES, named_task
from .object_pose_task import OBJECT_POSE_LABELS, ObjectPoseTask
from .object_twist_task import ObjectTwistTask
from .relative_orientation_task import RelativeOrientationTask
from .stack import TaskStack
from .task import Task

__all__ = [
    "ANGLE_CONVENTIONS",
    "FORMATION_ANGLE_ROWS",
    "FORMATION_LABELS",
    "FORMATION_UNITS",
    "NAMED_TASKS",
    "OBJECT_POSE_LABELS",
    "TASK_PRIORITIES",
    "AngleConvention",
    "FormationTask",
    "ObjectPoseTask",
    "ObjectTwistTask",
    "RelativeOrientationTask",
    "Task",
    "TaskStack",
    "check_angles",
    "named_task",
]
