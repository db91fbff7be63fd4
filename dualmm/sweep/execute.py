"""Running the tasks of a sweep on Dask: an embedded local cluster, or the user's own.

Without a scheduler address a :class:`distributed.LocalCluster` is started for the sweep and
closed after it: worker processes (one per core by default), one thread each, every server
bound to 127.0.0.1 on free ports, no dashboard. With ``tcp://HOST:PORT`` the sweep runs on that cluster,
whose workers must be able to import dualmm.

Each run is one task with a unique key, carrying only its :class:`~dualmm.sweep.grid.RunSpec`.
Results come back through the futures (never through files or side effects), one per run
index: if a worker dies, the scheduler reruns its tasks elsewhere and the table still holds
every run exactly once. Ctrl-C cancels the pending futures and closes the cluster.
"""

from __future__ import annotations

import logging
import os
import sys
import time
import uuid
from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from ..errors import ClusterError
from .grid import RunSpec
from .task import run_one

__all__ = ["SweepOutcome", "dask_client", "execute"]

CONNECT_TIMEOUT = 10.0
"""Seconds to reach an external scheduler [s]."""

WORKERS_TIMEOUT = 60.0
"""Seconds to wait for the requested number of workers of an external cluster [s]."""

LOCALHOST = "127.0.0.1"

LOCAL_WORKER_SETUP = "dualmm.sweep.local_worker"
"""Preload of the local cluster's workers: they leave Ctrl-C to the client and load the robot."""


@dataclass
class SweepOutcome:
    """What :func:`execute` brings back.

    Attributes:
        rows: one row per run, sorted by run index.
        wall_time: seconds from the first task submitted to the last result [s].
        cluster: ``"local"`` or the scheduler's address.
        scheduler: the address of the scheduler that ran the sweep.
        workers: worker addresses known to the scheduler when the sweep started.
        task_failures: indices of the runs whose task itself failed (a bug, or a run that
            killed workers too often); their rows have status ``"error"``.
        interrupted: Ctrl-C stopped the sweep: ``rows`` holds the runs finished before it, the
            rest were cancelled.
    """

    rows: list[dict[str, Any]]
    wall_time: float
    cluster: str
    scheduler: str = ""
    workers: list[str] = field(default_factory=list)
    task_failures: list[int] = field(default_factory=list)
    interrupted: bool = False

    @property
    def rows_per_worker(self) -> dict[str, int]:
        """How many rows each worker address produced."""
        return dict(sorted(Counter(row["worker"] for row in self.rows).items()))


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A :class:`distributed.Client` on a new local cluster, or on the cluster at ``scheduler``.

    Args:
        scheduler: ``tcp://HOST:PORT`` of a running scheduler, or None for a local cluster.
        workers: local cluster: its number of worker processes (default: one per core);
            external cluster: wait until it has at least this many workers.

    The local cluster's workers are spawned processes: a script that calls this must guard its
    entry point with ``if __name__ == "__main__":`` (``dualmm`` and ``python -m dualmm`` do).

    Raises:
        ClusterError: the scheduler cannot be reached, or the workers do not come, or a worker
            cannot import dualmm.
    """
    from distributed import Client, LocalCluster

    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host=LOCALHOST,
            scheduler_port=0,
            dashboard_address=None,  # no dashboard; the scheduler's health/metrics server on a free port:
            scheduler_kwargs={"dashboard_address": f"{LOCALHOST}:0"},
            silence_logs=logging.ERROR,
            preload=[LOCAL_WORKER_SETUP],
        )
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise ClusterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
    with client:
        if workers:
            try:
                client.wait_for_workers(workers, timeout=WORKERS_TIMEOUT)
            except TimeoutError as exc:
                have = len(client.scheduler_info(n_workers=-1)["workers"])
                raise ClusterError(
                    f"the cluster at {scheduler} has {have} worker(s) after {WORKERS_TIMEOUT:g} s; "
                    f"--workers asked for {workers}"
                ) from exc
        yield client


def execute(
    client: Any, specs: Sequence[RunSpec], progress: bool | None = None, cluster: str = "local"
) -> SweepOutcome:
    """Run every spec as one task on ``client``'s cluster and gather one row per run index.

    Args:
        client: a :class:`distributed.Client`.
        specs: the runs (:meth:`SweepGrid.runs`); their indices must be distinct.
        progress: show a tqdm bar on stderr; default when stderr is a terminal.
        cluster: how to name the cluster in the outcome (``"local"`` or the address).

    Returns:
        The rows sorted by run index, the wall time, the workers and the failed tasks. On Ctrl-C
        the pending tasks are cancelled and the rows finished so far come back, ``interrupted``.

    Raises:
        ClusterError: the cluster has no worker, or a worker cannot import dualmm.
    """
    from distributed import as_completed
    from tqdm import tqdm

    workers = _check_workers(client)
    by_index = {spec.index: spec for spec in specs}
    token = uuid.uuid4().hex[:12]
    keys = [f"dualmm-run-{token}-{spec.index}" for spec in specs]
    start = time.perf_counter()
    pending = dict(zip(keys, client.map(run_one, list(specs), key=keys, pure=False)))
    index_of = {key: spec.index for key, spec in zip(keys, specs)}
    rows: dict[int, dict[str, Any]] = {}
    failures: list[int] = []
    disable = None if progress is None else not progress  # None: tqdm shows it on a terminal only
    try:
        with tqdm(total=len(pending), unit="run", desc="sweep", file=sys.stderr, disable=disable) as bar:
            for future, result in as_completed(list(pending.values()), with_results=True, raise_errors=False):
                index = index_of[future.key]
                if not isinstance(result, dict):  # the task raised, or was cancelled from elsewhere
                    failures.append(index)
                    exception = future.exception() if future.status == "error" else result
                    result = _failed_row(by_index[index], exception)
                rows.setdefault(index, result)  # a run index is kept once, whatever happens
                del pending[future.key]  # release the result held by the worker
                bar.update()
        interrupted = False
    except KeyboardInterrupt:  # keep what was computed; cancel the rest
        client.cancel(list(pending.values()), force=True)
        interrupted = True
    wall_time = time.perf_counter() - start
    missing = sorted(set(by_index) - set(rows))
    if missing and not interrupted:  # as_completed yields every future once; this guards the invariant
        raise ClusterError(f"the cluster returned no result for run(s) {missing}")
    return SweepOutcome(
        rows=[rows[index] for index in sorted(rows)],
        wall_time=wall_time,
        cluster=cluster,
        scheduler=str(client.scheduler.address),
        workers=workers,
        task_failures=sorted(failures),
        interrupted=interrupted,
    )


def _check_workers(client: Any) -> list[str]:
    """The worker addresses, after checking that every worker imports this dualmm."""
    try:
        versions = client.run(_dualmm_location)
    except Exception as exc:  # a worker that cannot unpickle a dualmm function raises anything
        raise ClusterError(
            f"a worker of {client.scheduler.address} cannot run dualmm ({type(exc).__name__}: {exc}); "
            "install dualmm on every worker"
        ) from exc
    if not versions:
        raise ClusterError(f"the cluster at {client.scheduler.address} has no worker")
    return sorted(versions)


def _dualmm_location() -> str:
    """Runs on each worker: the path of the dualmm it imports (for the error message)."""
    import dualmm

    return str(dualmm.__file__)


def _failed_row(spec: RunSpec, exception: Any) -> dict[str, Any]:
    """The row of a run whose task failed on the cluster."""
    row = spec.as_dict()
    row.update(
        status="error",
        reason=f"task failed on the cluster: {type(exception).__name__}: {exception}",
        steps=0,
        converged=False,
        convergence_time=float("nan"),
        wall_time=float("nan"),
        worker="",
    )
    return row
