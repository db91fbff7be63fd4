"""Desired values of a stacked task from a trajectory of some of its rows, the rest held ("keep the grasp").

A formation trajectory hd(t) = [x, y, z, d, θ, φ](t) says nothing of the rows a stack adds (the
object's twist, the relative orientation, the object's pose): :func:`with_held_rows` gives those
rows their value at the start configuration, constant, so a rigidly grasped object keeps its
grasp while the formation moves. Which rows the trajectory gives:

- the labels in ``trajectory.parameters["columns"]`` when it has them (a CSV file read with
  extra columns, :func:`task_trajectory`), each matched to the stack's row of that label;
- otherwise its ``dim`` leading rows, when they are whole leading tasks of a
  :class:`~dualmm.tasks.TaskStack` (e.g. the formation of ``TaskStack([FormationTask, ...])``).

:func:`dualmm.loop.simulation.simulate` calls it whenever the trajectory has fewer rows than the task.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from ..tasks import FORMATION_LABELS, FormationTask, Task, TaskStack
from ..trajectories import LIBRARY, Trajectory, from_csv, load_trajectory

__all__ = ["HeldRowsTrajectory", "leading_formation", "task_trajectory", "with_held_rows"]


class HeldRowsTrajectory(Trajectory):
    """hd(t) (dim,): rows ``rows`` from ``trajectory``, every other row constant at ``start``.

    Args:
        trajectory: gives rows ``rows`` of the task, in that order.
        rows: the task rows it gives (distinct, in [0, dim)).
        start: (dim,) the task's value to hold on the other rows (its entries in ``rows`` unused).
        angle_rows: the task's angle rows.

    Raises:
        InvalidParameterError: rows of another count than the trajectory's dim, or out of range.
    """

    def __init__(
        self, trajectory: Trajectory, rows: Sequence[int], start: npt.ArrayLike, angle_rows: Sequence[int]
    ) -> None:
        start = np.array(start, dtype=np.float64)
        rows = tuple(int(row) for row in rows)
        if (
            len(rows) != trajectory.dim
            or len(set(rows)) != len(rows)
            or not all(0 <= row < start.shape[0] for row in rows)
        ):
            raise InvalidParameterError(
                f"{trajectory.dim} distinct rows in [0, {start.shape[0]}) are needed for the trajectory "
                f"{trajectory.name!r}; got {rows}"
            )
        self.dim, self.angle_rows = start.shape[0], tuple(int(row) for row in angle_rows)
        self.trajectory, self.rows, self.start = trajectory, rows, start
        self.held_rows = tuple(row for row in range(self.dim) if row not in rows)
        self.name = trajectory.name
        self.duration = trajectory.duration
        self.parameters = {
            **trajectory.parameters,
            "held_rows": list(self.held_rows),
            "held_values": start[list(self.held_rows)].tolist(),
        }

    def _evaluate(self, times: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        samples = np.repeat(self.start[None, :], times.shape[0], axis=0)
        samples[:, list(self.rows)] = self.trajectory.sample(times)
        return samples


def with_held_rows(trajectory: Trajectory, task: Task, configuration: Configuration) -> Trajectory:
    """``trajectory`` extended to every row of ``task``, the rows it lacks held at their value at
    ``configuration`` (the start); ``trajectory`` itself when it already has the task's rows.

    Raises:
        InvalidParameterError: the trajectory's rows cannot be matched to the task's (see the
            module docstring).
        SingularTaskError: the task is singular at ``configuration``.
    """
    if trajectory.dim == task.dim and "columns" not in trajectory.parameters:
        return trajectory
    rows = _given_rows(trajectory, task)
    start, _ = task.compute(configuration)
    return HeldRowsTrajectory(trajectory, rows, start, task.angle_rows)


def task_trajectory(spec: str | Path, task: Task, configuration: Configuration) -> Trajectory:
    """The desired values of ``task`` from a library trajectory name or a CSV file, rows held.

    A library trajectory (:data:`dualmm.trajectories.LIBRARY`) starts from the formation at
    ``configuration``; a CSV file has the formation's columns ``t,x,y,z,d,theta,phi`` and may have
    a column for any other row of the task, named by its label (e.g. ``twist``, ``rho_x``): the
    rows without a column are held at their start value.

    Raises:
        InvalidParameterError: an unknown library name; a task whose rows a formation trajectory
            cannot lead.
        TrajectoryFileError: a CSV file that cannot be read.
    """
    formation = leading_formation(task)
    angles = "spherical" if formation is None else formation.angles
    h0, _ = FormationTask(configuration.robot, angles).compute(configuration)
    text = str(spec)
    if text in LIBRARY or not (text.lower().endswith(".csv") or Path(text).is_file()):
        trajectory = load_trajectory(text, h0)
    else:
        extra = [label for label in task.labels if label not in FORMATION_LABELS]
        angle_labels = {task.labels[row] for row in task.angle_rows}
        trajectory = from_csv(
            text, extra_columns=extra, extra_angle_columns=[label for label in extra if label in angle_labels]
        )
    return with_held_rows(trajectory, task, configuration)


def leading_formation(task: Task) -> FormationTask | None:
    """The formation task that leads ``task`` (the task itself, or a stack's first), else None."""
    if isinstance(task, FormationTask):
        return task
    if isinstance(task, TaskStack) and isinstance(task.tasks[0], FormationTask):
        return task.tasks[0]
    return None


def _given_rows(trajectory: Trajectory, task: Task) -> list[int]:
    """The task rows a trajectory gives, by its column labels or as whole leading tasks of a stack."""
    columns = trajectory.parameters.get("columns")
    if columns is not None:
        unknown = [label for label in columns if label not in task.labels]
        if unknown:
            raise InvalidParameterError(
                f"the trajectory {trajectory.name!r} has columns {unknown} that the task {task!r} does not "
                f"have; its rows are {', '.join(task.labels)}"
            )
        return [task.labels.index(label) for label in columns]
    if isinstance(task, TaskStack):
        leading = np.cumsum([part.dim for part in task.tasks])
        if trajectory.dim in leading[:-1]:
            return list(range(trajectory.dim))
    raise InvalidParameterError(
        f"the trajectory {trajectory.name!r} has {trajectory.dim} rows but the task {task!r} has "
        f"{task.dim}: hd(t) must be a trajectory of the task's value, or of whole leading tasks of a "
        "TaskStack (the other rows are then held at their start value)"
    )
