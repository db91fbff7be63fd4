"""Tasks: vector functions h(q) of the configuration with their Jacobians, one class a file.

- :class:`Task` (``task.py``): the interface, ``dim``, ``angle_rows``, ``labels``, ``units`` and
  ``compute(configuration) -> (h, J)``.
- :class:`FormationTask` (``formation_task.py``): the paper's h = [c, d, θ, φ].
- :class:`TaskStack` (``stack.py``): several tasks solved as one.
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
from .stack import TaskStack
from .task import Task

__all__ = [
    "ANGLE_CONVENTIONS",
    "FORMATION_ANGLE_ROWS",
    "FORMATION_LABELS",
    "FORMATION_UNITS",
    "AngleConvention",
    "FormationTask",
    "Task",
    "TaskStack",
    "check_angles",
]
