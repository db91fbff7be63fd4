"""A batch in blocks of runs, in this process or on a Dask cluster, and the series of its worst runs.

:func:`simulate_blocks` cuts the N runs of a :class:`~dualmm.batch.variations.Variations` into
consecutive blocks, runs each block as one :func:`~dualmm.batch.engine.simulate_batch` call — here,
one after the other, or each as one task on a Dask cluster (``client``) — and copies each block's
rows into one table in run order as the block finishes (:class:`Table`: each column allocated once,
so the peak memory is the table plus one block's)::

    runs 0 … N − 1  →  blocks [0, b), [b, 2b), …   each: simulate_batch(robot, controller,
                                                         trajectory, variations[block], …)
                    →  one table, row r = run r      (the ``run`` column the global index)

A run's row does not depend on the block it ran in: a run reads only its own row of the variations
(its noise drawn from its own seed, its own offset, gains, delay) and a run without a perturbation
its block composes reads zeros (``engine``'s module docstring), so the table is the one of a single
``simulate_batch`` call over all N runs to the bit (``tests/test_batch_blocks.py``), whatever the
blocks, the workers or the order the tasks finish in. A run that diverges or stops inside a block
only ends its own row.

**The worst k** (``keep="worst:k"``, or ``"worst-max:k"``): the series of the k runs with the largest
final error max_i |e_i(K − 1)| (or, ``-max``, max_k max_i |e_i(k)|; a run that stopped early counts
as the worst) without keeping every run's series: a first pass computes only the table (O(N)
memory), then the k runs are run again in one local ``simulate_batch`` call that keeps their series
(O(k · K)). The runs are deterministic, so the second pass repeats the first one's runs to the bit.

On Dask the robot, the controller and the trajectory are sent once to every worker
(``client.scatter(..., broadcast=True)``); a trajectory that does not pickle (the library's,
closures over their parameters) is given as a zero-argument picklable callable that builds it,
e.g. ``functools.partial(load_trajectory, "paper", h0)``. Before the timed part every worker runs
one small block of each composition the batch uses, one worker after the other, so that numba
compiles (or loads from its cache) once per worker process and never in two processes at once;
the first call of a generated loop also holds its file lock (:func:`dualmm.loop.generated.first_call`).
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control.controller import NumericalMethodsController
from ..errors import ClusterError, InvalidParameterError
from ..model.robot import Robot
from ..trajectories import Trajectory
from .engine import simulate_batch
from .result import BatchResult
from .variations import Variations

__all__ = [
    "BLOCK_STEPS",
    "TASKS_PER_WORKER",
    "Table",
    "parse_keep",
    "simulate_blocks",
    "take",
    "worst_runs",
]

BLOCK_STEPS = 1 << 20
"""Simulated steps of a planned block (≈ 0.5–1 s of work at 1–2 × 10⁶ steps/s)."""

TASKS_PER_WORKER = 4
"""At least this many blocks per Dask worker when the batch has enough runs (the load balances)."""

_WORST = re.compile(r"^worst(-max)?:(\d+)$")

TrajectoryArgument = Trajectory | Callable[[], Trajectory]


def take(variations: Variations, runs: npt.ArrayLike) -> Variations:
    """The rows ``runs`` of every column of ``variations`` (whatever its columns), a new table."""
    index = np.asarray(runs)
    return dataclasses.replace(
        variations,
        **{
            field.name: np.array(getattr(variations, field.name)[index])
            for field in dataclasses.fields(variations)
        },
    )


def parse_keep(keep: Sequence[int] | str, runs: int) -> tuple[list[int], int, str]:
    """``keep`` as (run indices, k worst, "final" or "max"): indices, or ``"worst:k"`` / ``"worst-max:k"``.

    Raises:
        InvalidParameterError: another string, k < 1, indices out of [0, runs) or repeated.
    """
    if isinstance(keep, str):
        match = _WORST.match(keep.strip())
        if match is None or int(match.group(2)) < 1:
            raise InvalidParameterError(
                f"keep must be run indices, 'worst:K' or 'worst-max:K' with K ≥ 1; got {keep!r}"
            )
        return [], min(int(match.group(2)), runs), "max" if match.group(1) else "final"
    indices = [int(index) for index in keep]
    if any(not 0 <= index < runs for index in indices) or len(set(indices)) != len(indices):
        raise InvalidParameterError(f"keep must be distinct run indices in [0, {runs}); got {keep!r}")
    return indices, 0, "final"


def worst_runs(columns: dict[str, npt.NDArray[Any]], k: int, by: str = "final") -> npt.NDArray[np.int64]:
    """The k rows with the largest max_i ``final_error_<i>`` (``by="max"``: ``max_error_<i>``), worst
    first, ties to the lower row; a row that stopped (``status`` not "completed") or whose error is
    not finite ranks above every completed one."""
    prefix = "final_error_" if by == "final" else "max_error_"
    errors = np.array([columns[name] for name in columns if name.startswith(prefix)])
    score = np.max(errors, axis=0)
    score = np.where(np.isfinite(score) & (columns["status"] == "completed"), score, np.inf)
    order = np.lexsort((np.arange(score.shape[0]), -score))  # by −score, then by row
    return order[:k].astype(np.int64)


class Table:
    """The table of N runs, filled block by block as blocks finish (in any order): each column is
    allocated once, at the first block, and the block's rows copied in, so the peak is the table plus
    one block (a text column whose later block is wider is widened, once)."""

    def __init__(self, runs: int) -> None:
        self.runs = runs
        self.columns: dict[str, npt.NDArray[Any]] = {}
        self.series: dict[int, dict[str, npt.NDArray[np.float64]]] = {}
        self.steps = 0

    def add(self, start: int, block: BatchResult) -> None:
        """Block ``block``'s rows as rows ``start`` … of the table; its kept series by global index."""
        rows = slice(start, start + len(block))
        for name, column in block.columns.items():
            target = self.columns.get(name)
            if target is None:
                target = self.columns[name] = np.empty((self.runs, *column.shape[1:]), dtype=column.dtype)
            elif target.dtype != column.dtype and np.result_type(target, column) != target.dtype:
                target = self.columns[name] = target.astype(np.result_type(target, column))
            target[rows] = column
        self.series.update({start + r: kept for r, kept in block.series.items()})
        self.steps += block.steps

    def result(self, wall_time: float, threads: int) -> BatchResult:
        """The :class:`BatchResult`, the ``run`` column the global index."""
        self.columns["run"] = np.arange(self.runs)
        return BatchResult(self.columns, self.series, self.steps, wall_time, threads=threads)


def simulate_blocks(
    robot: Robot,
    controller: NumericalMethodsController,
    trajectory: TrajectoryArgument,
    variations: Variations,
    *,
    keep: Sequence[int] | str = (),
    block_runs: int | None = None,
    client: Any = None,
    progress: bool | None = None,
    **options: Any,
) -> BatchResult:
    """:func:`~dualmm.batch.engine.simulate_batch` over ``variations`` in blocks of ``block_runs``
    runs (None: about :data:`BLOCK_STEPS` steps a block, and on a cluster at least
    :data:`TASKS_PER_WORKER` blocks a worker), here or on ``client``'s Dask cluster (a
    ``distributed.Client``); the table in run order, equal to one ``simulate_batch`` call's.

    Args:
        trajectory: a :class:`Trajectory`, or a picklable zero-argument callable that builds it (on
            a cluster the trajectory travels to the workers: a library trajectory does not pickle).
        keep: run indices whose series the result keeps, or ``"worst:k"`` / ``"worst-max:k"``: the
            k worst runs' series, by their final / maximum error, run a second time (module
            docstring).
        progress: a progress bar of runs on stderr, updated per block (None: on a terminal only).
        options: ``simulate_batch``'s keyword arguments (duration, q0, plant, angles, integrator,
            threads — on a cluster, each worker's).

    Returns:
        The :class:`BatchResult`; ``wall_time`` is the sum of the blocks' engine times here, the
        time from the first task submitted to the last result on a cluster (the workers' first
        compilation before it, left out); ``threads`` the threads of one block × the workers.

    Raises:
        InvalidParameterError: as ``simulate_batch``; a bad ``keep`` or ``block_runs``; on a
            cluster, a trajectory that does not pickle.
        ClusterError: the cluster has no worker.
    """
    if not isinstance(variations, Variations):
        raise InvalidParameterError(
            f"simulate_blocks takes a Variations table; got {type(variations).__name__}"
        )
    n = variations.runs
    indices, worst, by = parse_keep(keep, n)
    local_trajectory = trajectory if isinstance(trajectory, Trajectory) else trajectory()
    if not isinstance(local_trajectory, Trajectory):
        raise InvalidParameterError(f"trajectory must be a Trajectory or build one; got {local_trajectory!r}")
    workers = [] if client is None else _workers(client)
    size = _block_runs(n, variations, local_trajectory, options, len(workers), block_runs)
    starts = list(range(0, n, size))
    kept = [[i - start for i in indices if start <= i < start + size] for start in starts]
    bar = _bar(n, progress)
    table = Table(n)
    try:
        if client is None:
            wall_time, threads = 0.0, 1
            for start, block_keep in zip(starts, kept, strict=True):
                block = take(variations, np.arange(start, min(start + size, n)))
                done = simulate_batch(robot, controller, local_trajectory, block, keep=block_keep, **options)
                table.add(start, done)
                wall_time, threads = wall_time + done.wall_time, done.threads
                bar.update(block.runs)
        else:
            wall_time, threads = _on_cluster(
                client, workers, (robot, controller, trajectory), variations, starts, size, kept, options,
                bar, table,
            )  # fmt: skip
    finally:
        bar.close()
    result = table.result(wall_time, threads)
    if worst:
        runs = np.sort(worst_runs(result.columns, worst, by))
        again = simulate_batch(
            robot, controller, local_trajectory, take(variations, runs), keep=range(len(runs)), **options
        )
        result.series.update({int(run): again.series[i] for i, run in enumerate(runs.tolist())})
    return result


def _block_runs(
    n: int,
    variations: Variations,
    trajectory: Trajectory,
    options: dict[str, Any],
    workers: int,
    given: int | None,
) -> int:
    """The runs of a block: ``given``, or planned from the longest run's steps."""
    if given is not None:
        if isinstance(given, bool) or not isinstance(given, (int, np.integer)) or given < 1:
            raise InvalidParameterError(f"block_runs must be an integer ≥ 1; got {given!r}")
        return int(given)
    duration = options.get("duration") or trajectory.duration
    steps = max(1, round(float(duration) / float(np.min(variations.period))) + 1)
    size = max(1, BLOCK_STEPS // steps)
    if workers:
        size = min(size, math.ceil(n / (TASKS_PER_WORKER * workers)))
    return max(1, min(size, n))


def _bar(total: int, progress: bool | None) -> Any:
    """tqdm over runs on stderr, redrawn at every block (blocks are few: no rate limit); None: shown
    on a terminal only (tqdm's ``disable=None``)."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="run",
        desc="batch",
        file=sys.stderr,
        mininterval=0.0,
        miniters=1,
        disable=None if progress is None else not progress,
    )


def _workers(client: Any) -> list[str]:
    workers = sorted(client.scheduler_info(n_workers=-1)["workers"])
    if not workers:
        raise ClusterError(f"the Dask cluster at {client.scheduler.address} has no worker")
    return workers


def _probes(variations: Variations, starts: list[int], size: int) -> list[npt.NDArray[np.int64]]:
    """For each perturbation set some block composes (the union over its runs of noise, delay,
    stuck joint present: one generated module each), a few runs of the first such block whose union
    is the same: one run per perturbation of the set."""
    kinds = (
        np.any(variations.noise > 0.0, axis=1) * 1
        + (variations.delay_steps > 0) * 2
        + (variations.stuck_index >= 0) * 4
    )
    probes: dict[int, npt.NDArray[np.int64]] = {}
    for start in starts:
        block = kinds[start : start + size]
        union = int(np.bitwise_or.reduce(block))
        if union not in probes:
            runs = {0} | {int(np.flatnonzero(block & bit)[0]) for bit in (1, 2, 4) if union & bit}
            probes[union] = start + np.array(sorted(runs), dtype=np.int64)
    return list(probes.values())


def _on_cluster(
    client: Any,
    workers: list[str],
    problem: tuple[Robot, NumericalMethodsController, TrajectoryArgument],
    variations: Variations,
    starts: list[int],
    size: int,
    kept: list[list[int]],
    options: dict[str, Any],
    bar: Any,
    table: Table,
) -> tuple[float, int]:
    """The blocks as tasks on ``client``'s cluster, into ``table`` as they finish; the time from the
    first task submitted to the last result and the threads (a block's × the workers)."""
    import pickle

    from distributed import as_completed

    try:
        pickle.dumps(problem[2])
    except Exception as exc:  # a closure, a lambda: say what to pass instead
        raise InvalidParameterError(
            "on a Dask cluster the trajectory must pickle, or be a picklable callable that builds it "
            f"(functools.partial(load_trajectory, name, h0)); got {problem[2]!r} ({exc})"
        ) from None
    shared = client.scatter(problem, broadcast=True, hash=False)
    probes = [take(variations, runs) for runs in _probes(variations, starts, size)]
    for worker in workers:  # one after the other: numba compiles in one process at a time
        for probe in probes:
            client.submit(_block, shared, probe, [], options, workers=[worker], allow_other_workers=False,
                          pure=False).result()  # fmt: skip
    token = uuid.uuid4().hex[:12]
    n = variations.runs
    blocks_in = [take(variations, np.arange(start, min(start + size, n))) for start in starts]
    keys = [f"dualmm-blocks-{token}-{start}" for start in starts]
    started = time.perf_counter()
    futures = client.map(
        _block, [shared] * len(starts), blocks_in, kept, [options] * len(starts), key=keys, pure=False
    )
    first_run = dict(zip(keys, starts, strict=True))
    pending = dict(zip(keys, futures, strict=True))
    del futures
    threads = 1
    for future, result in as_completed(list(pending.values()), loop=client.loop, with_results=True):
        del pending[future.key]  # the worker releases the block's result
        table.add(first_run[future.key], result)
        threads = result.threads * len(workers)
        bar.update(len(result))
    return time.perf_counter() - started, threads


def _block(
    problem: tuple[Robot, NumericalMethodsController, TrajectoryArgument],
    variations: Variations,
    keep: list[int],
    options: dict[str, Any],
) -> BatchResult:
    """The Dask task: one block through ``simulate_batch``."""
    robot, controller, trajectory = problem
    built = trajectory if isinstance(trajectory, Trajectory) else trajectory()
    return simulate_batch(robot, controller, built, variations, keep=keep, **options)
