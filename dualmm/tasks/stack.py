"""Several tasks as one: their rows concatenated, each task's angle rows wrapped where they land."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from .task import Task

__all__ = ["TaskStack"]


class TaskStack(Task):
    """h = [h_1; h_2; …] and J = [J_1; J_2; …]: the tasks solved together as one (dim = Σ dim_i).

    Task i's angle rows are offset by the rows before it; its labels are kept, prefixed with
    ``"<i>."`` where two tasks share a label.

    Args:
        tasks: the tasks, at least one.

    Raises:
        InvalidParameterError: no task, or an element that is not a :class:`Task`.
    """

    def __init__(self, tasks: Sequence[Task]) -> None:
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
        return f"TaskStack({list(self.tasks)!r})"
