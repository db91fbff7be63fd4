"""Grouping the runs of a sweep into Dask tasks: each task runs a batch of consecutive runs.

One Dask task costs a few milliseconds of scheduling, transfer and bookkeeping whatever it
computes, which is most of a short run's cost; a task of ``budget`` seconds of work makes that
overhead a small fraction. The batches are planned from an estimate of each run's cost,

    seconds(run) ≈ fixed + per_step · steps,    steps = round(duration / T0),

with ``fixed`` and ``per_step`` timed by :func:`calibrate` on a worker (one run of the grid cut to
20 and to 200 steps). The runs, in index order, are cut into contiguous batches
(:func:`plan_batches`) of about ``TARGET_TASK_SECONDS`` of work, long enough that the overhead is a
few per cent, shrinking to ``SMALLEST_TASK_SECONDS`` towards the end so that the workers finish
together, and at least ``TASKS_PER_WORKER`` per worker (the load balances, progress moves, and
Ctrl-C loses at most one batch per worker). A sweep of at most ``TASKS_PER_WORKER`` runs per
worker runs one run per task, without calibration. A fixed ``batch_size`` replaces the plan. The
estimate only decides the grouping: the rows do not depend on it.

A batch returns its rows through its future, as one :class:`BatchResult`; a worker lost during
a batch makes Dask run the whole batch again elsewhere, and its rows still arrive once. A run that
raises (a bug, not a :class:`~dualmm.errors.DualmmError`, which is already a row) is an error
row with the exception, and the other runs of its batch go on.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import DualmmError, InvalidParameterError
from .grid import RunSpec
from .task import run_one, run_trajectory, worker_robot

__all__ = [
    "SMALLEST_TASK_SECONDS",
    "TARGET_TASK_SECONDS",
    "TASKS_PER_WORKER",
    "BatchResult",
    "Calibration",
    "calibrate",
    "failed_row",
    "fixed_batches",
    "plan_batches",
    "run_batch",
]

TARGET_TASK_SECONDS = 0.5
"""Estimated work of one task [s] when the sweep is long enough (Dask's overhead ≈ 10 ms a task)."""

SMALLEST_TASK_SECONDS = 0.1
"""Estimated work of the last, smallest tasks [s] (they even out the workers' finishing times)."""

TASKS_PER_WORKER = 4
"""At least this many tasks per worker when the sweep has enough runs (load balance, Ctrl-C)."""

_CALIBRATION_STEPS = (20, 200)
_CALIBRATION_REPEAT = 2


@dataclass(frozen=True)
class Calibration:
    """The cost model of one run, ``fixed + per_step · steps`` [s], timed on a worker.

    Attributes:
        fixed: seconds of a run outside its steps (set-up, summary) [s], ≥ 0.
        per_step: seconds per control period [s], > 0.
        durations: natural duration [s] of each trajectory of the sweep (NaN: it cannot be
            loaded, and the run will be a fast error row).
    """

    fixed: float
    per_step: float
    durations: dict[str, float]

    def steps(self, spec: RunSpec) -> int:
        """The control periods ``spec`` simulates, as :func:`~dualmm.loop.simulation.simulate` rounds them."""
        duration = self.durations.get(spec.trajectory, math.nan) if spec.duration is None else spec.duration
        return 0 if math.isnan(duration) else round(duration / spec.period)

    def seconds(self, spec: RunSpec) -> float:
        """The estimated wall time of ``spec`` [s]."""
        return self.fixed + self.per_step * self.steps(spec)


@dataclass(frozen=True)
class BatchResult:
    """What one batch task returns.

    Attributes:
        rows: one row per run of the batch, in the batch's order.
        failed: indices of the runs that raised (their rows have status ``"error"``).
        seconds: wall time of the batch inside the task [s].
    """

    rows: list[dict[str, Any]]
    failed: list[int]
    seconds: float


def calibrate(specs: Sequence[RunSpec]) -> Calibration:
    """Time the cost model on this process (a worker): ``specs[0]`` cut to 20 and 200 steps.

    Each length runs once untimed (robot, compiled kernels) then twice, and the fastest is
    kept; ``per_step`` is the slope between the two lengths, ``fixed`` the rest. The natural
    durations are read for every trajectory of ``specs``.
    """
    robot = worker_robot()
    durations: dict[str, float] = {}
    for spec in specs:
        if spec.trajectory not in durations:
            try:
                durations[spec.trajectory] = run_trajectory(robot, spec).duration
            except DualmmError:  # the run will be an error row that costs nothing
                durations[spec.trajectory] = math.nan
    first = specs[0]
    fastest = []
    for steps in _CALIBRATION_STEPS:
        probe = dataclasses.replace(first, duration=steps * first.period)
        run_one(probe)
        timings = []
        for _ in range(_CALIBRATION_REPEAT):
            start = time.perf_counter()
            run_one(probe)
            timings.append(time.perf_counter() - start)
        fastest.append(min(timings))
    (short, long), (t_short, t_long) = _CALIBRATION_STEPS, fastest
    per_step = max((t_long - t_short) / (long - short), 1e-9)
    return Calibration(fixed=max(t_short - per_step * short, 0.0), per_step=per_step, durations=durations)


def plan_batches(
    specs: Sequence[RunSpec],
    seconds: Sequence[float],
    workers: int,
    target: float = TARGET_TASK_SECONDS,
    smallest: float = SMALLEST_TASK_SECONDS,
    tasks_per_worker: int = TASKS_PER_WORKER,
) -> list[tuple[RunSpec, ...]]:
    """Cut ``specs`` (in their order) into contiguous batches, large first and smaller towards the end.

    Each batch takes the next run while it is empty or its estimated cost plus half the run's stays
    within its goal

        goal = min(target, total / (tasks_per_worker · workers), max(smallest, remaining / (2 · workers)))

    (``remaining``: the cost of the runs not yet in a batch): ``target`` seconds while much work
    remains, then shrinking (guided self-scheduling: Dask runs the tasks of one submission roughly
    in order, so the workers finish together), and at least about ``tasks_per_worker`` batches per
    worker. Without a cost estimate (all zero) the runs are split in ``tasks_per_worker · workers``
    batches of equal size.

    Args:
        specs: the runs.
        seconds: (len(specs),) estimated cost of each run [s], ≥ 0.
        workers: workers of the cluster, ≥ 1.
        target: the goal of a batch while much work remains [s], > 0.
        smallest: the smallest goal towards the end [s], > 0.
        tasks_per_worker: the fewest batches per worker, when there are enough runs.

    Returns:
        The batches; concatenated, they are ``specs``, each run once.
    """
    total = math.fsum(seconds)
    if total <= 0.0:
        count = min(len(specs), tasks_per_worker * workers)
        groups = [position * count // len(specs) for position in range(len(specs))]
        return [tuple(spec for spec, g in zip(specs, groups) if g == group) for group in range(count)]
    cap = min(target, total / (tasks_per_worker * workers))
    batches: list[list[RunSpec]] = []
    held = goal = 0.0
    remaining = total
    for spec, cost in zip(specs, seconds):
        if not batches or held + cost / 2 > goal:
            goal = min(cap, max(smallest, remaining / (2 * workers)))
            batches.append([])
            held = 0.0
        batches[-1].append(spec)
        held += cost
        remaining -= cost
    return [tuple(batch) for batch in batches]


def fixed_batches(specs: Sequence[RunSpec], batch_size: int) -> list[tuple[RunSpec, ...]]:
    """``specs`` in consecutive batches of ``batch_size`` runs (the last may be shorter).

    Raises:
        InvalidParameterError: ``batch_size`` is not an integer ≥ 1.
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise InvalidParameterError(f"--batch-size must be an integer ≥ 1; got {batch_size!r}")
    return [tuple(specs[i : i + batch_size]) for i in range(0, len(specs), batch_size)]


def run_batch(specs: Sequence[RunSpec]) -> BatchResult:
    """The Dask task: :func:`~dualmm.sweep.task.run_one` for each spec, in order."""
    start = time.perf_counter()
    rows = []
    failed = []
    for spec in specs:
        try:
            rows.append(run_one(spec))
        except Exception as exc:  # a bug in one run: its row says so, the batch goes on
            rows.append(failed_row(spec, exc))
            failed.append(spec.index)
    return BatchResult(rows=rows, failed=failed, seconds=time.perf_counter() - start)


def failed_row(spec: RunSpec, exception: Any) -> dict[str, Any]:
    """The row of a run that raised, or whose task failed on the cluster (a lost or cancelled task)."""
    row = spec.as_dict()
    row.update(
        status="error",
        reason=f"task failed on the cluster: {type(exception).__name__}: {exception}",
        steps=0,
        converged=False,
        convergence_time=math.nan,
        wall_time=math.nan,
        worker="",
    )
    return row
