"""Several tasks as one: their rows concatenated, each task's angle rows wrapped where they land, and
optionally a priority level per task (the grasp as a hard constraint, the tracking in its null space)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from .task import Task

__all__ = ["TaskStack"]


class TaskStack(Task):
    """h = [h_1; h_2; …] and J = [J_1; J_2; …] (dim = Σ dim_i), solved together or by priority.

    Task i's angle rows are offset by the rows before it; its labels are kept, prefixed with
    ``"<i>."`` where two tasks share a label.

    Priorities (TSID's priority levels, PlaCo's "hard" and "soft" tasks): ``priorities[i]`` is
    task i's level, 0 the highest, or one level per row of task i (e.g. the formation's d with the
    grasp rows: ``[(1, 1, 1, 0, 1, 1), 0]``). The solvers meet level 0 as equalities J_0 v = b_0 (within the
    bounds, for qp), then optimise level 1 in what that leaves (the null space of J_0), and so on
    (:mod:`dualmm.solvers.priorities`); tasks of one level are solved together, as one. Without
    priorities (or with one level) every row is solved together: the flat least squares of
    Eq. (11). The rows keep the tasks' order whatever their levels; :attr:`levels` lists each
    level's rows.

    Args:
        tasks: the tasks, at least one.
        priorities: per task a level (int ≥ 0) or a level per row, or None for one level.
            Levels need not be consecutive (0 and 5 are two levels).

    Attributes:
        tasks, priorities: as given (priorities a tuple, or None).
        levels: the rows of each level, highest first (read-only int64 arrays), None for one level.

    Raises:
        InvalidParameterError: no task, an element that is not a :class:`Task`, or priorities
            that are not a level (int ≥ 0) or a level per row for each task.
    """

    def __init__(
        self, tasks: Sequence[Task], priorities: Sequence[int | Sequence[int]] | None = None
    ) -> None:
        tasks = tuple(tasks)
        if not tasks or not all(isinstance(task, Task) for task in tasks):
            raise InvalidParameterError(f"TaskStack needs a non-empty sequence of Task; got {tasks!r}")
        labels = [label for task in tasks for label in task.labels]
        if len(set(labels)) != len(labels):
            labels = [f"{i}.{label}" for i, task in enumerate(tasks) for label in task.labels]
        offsets = np.cumsum([0] + [task.dim for task in tasks])
        angle_rows = [int(offset) + row for task, offset in zip(tasks, offsets) for row in task.angle_rows]
        super().__init__(labels, [unit for task in tasks for unit in task.units], angle_rows)
        self.tasks = tasks
        self.priorities = None if priorities is None else _checked_priorities(priorities, tasks)
        self.levels = None if self.priorities is None else _levels(self.priorities, tasks)

    def compute(
        self, configuration: Configuration
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(h (dim,), J (dim, nv)): every task's value and Jacobian, stacked in order.

        Raises:
            SingularTaskError: a task is singular at this configuration.
        """
        parts = [task.compute(configuration) for task in self.tasks]
        return np.concatenate([h for h, _ in parts]), np.vstack([J for _, J in parts])

    def __repr__(self) -> str:
        priorities = "" if self.priorities is None else f", priorities={list(self.priorities)}"
        return f"TaskStack({list(self.tasks)!r}{priorities})"


def _checked_priorities(priorities: Sequence[Any], tasks: tuple[Task, ...]) -> tuple[Any, ...]:
    """Each entry an int ≥ 0 (the task's level) or a sequence of them, one per row of the task."""

    def level(p: Any) -> bool:
        return isinstance(p, (int, np.integer)) and not isinstance(p, bool) and bool(p >= 0)

    values = tuple(priorities)
    fits = len(values) == len(tasks) and all(
        level(p) or (isinstance(p, Sequence) and len(p) == task.dim and all(map(level, p)))
        for p, task in zip(values, tasks)
    )
    if not fits:
        raise InvalidParameterError(
            "priorities must give each task a level (an int >= 0, 0 the highest) or one level per row "
            f"of the task, {len(tasks)} entries in all; got {priorities!r}"
        )
    return tuple(int(p) if level(p) else tuple(int(x) for x in p) for p in values)


def _levels(priorities: tuple[Any, ...], tasks: tuple[Task, ...]) -> tuple[npt.NDArray[np.int64], ...] | None:
    """The rows of each level, highest first; None when every row has the same level."""
    per_row = np.concatenate(
        [np.full(task.dim, p) if isinstance(p, int) else np.array(p) for p, task in zip(priorities, tasks)]
    )
    order = np.unique(per_row)
    if order.size == 1:
        return None
    levels = []
    for value in order:
        rows = np.flatnonzero(per_row == value).astype(np.int64)
        rows.setflags(write=False)
        levels.append(rows)
    return tuple(levels)
