"""Running the tasks of a sweep on Dask: an embedded local cluster, or the user's own.

Without a scheduler address a :class:`distributed.LocalCluster` is started for the sweep and
closed after it: worker processes (one per core by default), one thread each, every server
bound to 127.0.0.1 on free ports, no dashboard. With ``tcp://HOST:PORT`` the sweep runs on that cluster,
whose workers must be able to import dualmm.

Each task runs a batch of consecutive runs (:mod:`~dualmm.sweep.batches`: about 0.5 s of work,
smaller towards the end, at least four tasks per worker; or ``batch_size`` runs), has a unique
key and carries only its :class:`~dualmm.sweep.grid.RunSpec` s. Results come back through the
futures (never through files or side effects), each run index kept once: if a worker dies, the
scheduler reruns its batches elsewhere and the table still holds every run exactly once. Ctrl-C
cancels the pending futures and closes the cluster; the finished batches are kept.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import os
import sys
import time
import uuid
from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ClusterError
from .batches import (
    TASKS_PER_WORKER,
    BatchResult,
    calibrate,
    failed_row,
    fixed_batches,
    plan_batches,
    run_batch,
)
from .grid import RunSpec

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
        batching: how the runs were grouped: ``tasks``, ``batch_size`` (None: planned),
            ``runs_per_task`` (min, max), ``estimated_task_seconds`` (max) and the
            ``calibration`` (``fixed``, ``per_step`` [s]; None with a fixed batch size).
    """

    rows: list[dict[str, Any]]
    wall_time: float
    cluster: str
    scheduler: str = ""
    workers: list[str] = field(default_factory=list)
    task_failures: list[int] = field(default_factory=list)
    interrupted: bool = False
    batching: dict[str, Any] = field(default_factory=dict)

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
            # the embedded cluster's own logs are not the user's: a failed task comes back through its
            # future (an error row), and at shutdown (Ctrl-C: the cluster closed under the workers)
            # a worker's heartbeat logs an ERROR and a traceback on the sweep's stderr
            silence_logs=logging.CRITICAL,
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
    client: Any,
    specs: Sequence[RunSpec],
    progress: bool | None = None,
    cluster: str = "local",
    batch_size: int | None = None,
    progress_file: str | Path | None = None,
) -> SweepOutcome:
    """Run the specs in batches on ``client``'s cluster and gather one row per run index.

    Args:
        client: a :class:`distributed.Client`.
        specs: the runs (:meth:`SweepGrid.runs`); their indices must be distinct.
        progress: show a tqdm bar of runs on stderr; default when stderr is a terminal.
        cluster: how to name the cluster in the outcome (``"local"`` or the address).
        batch_size: runs per task; None plans the batches from a calibration run on a worker
            (:func:`~dualmm.sweep.batches.plan_batches`).
        progress_file: a file that gets one JSON line ``{"done", "total", "failed", "elapsed"}``
            (runs, runs, runs, seconds) each time a task finishes (for a sweep without a terminal).

    Returns:
        The rows sorted by run index, the wall time (calibration included), the workers, the
        failed runs and the batching. On Ctrl-C the pending tasks are cancelled and the rows of the
        finished batches come back, ``interrupted``.

    Raises:
        ClusterError: the cluster has no worker, or a worker cannot import dualmm.
        InvalidParameterError: ``batch_size`` is not an integer ≥ 1.
    """
    from distributed import as_completed
    from tqdm import tqdm

    workers = _check_workers(client)
    token = uuid.uuid4().hex[:12]
    start = time.perf_counter()
    batches, batching = _batches(client, specs, len(workers), batch_size, token)
    keys = [f"dualmm-batch-{token}-{batch[0].index}" for batch in batches]
    pending = dict(zip(keys, client.map(run_batch, batches, key=keys, pure=False)))
    batch_of = dict(zip(keys, batches))
    rows: dict[int, dict[str, Any]] = {}
    failures: list[int] = []
    disable = None if progress is None else not progress  # None: tqdm shows it on a terminal only
    log = None if progress_file is None else Path(progress_file).open("w", encoding="utf-8")
    try:
        with tqdm(total=len(specs), unit="run", desc="sweep", file=sys.stderr, disable=disable) as bar:
            finished = as_completed(  # on this client's loop, not the default client's
                list(pending.values()), loop=client.loop, with_results=True, raise_errors=False
            )
            for future, result in finished:
                batch = batch_of[future.key]
                if isinstance(result, BatchResult):
                    batch_rows, failed = result.rows, result.failed
                else:  # the task raised (lost workers too often), or was cancelled from elsewhere
                    exception = future.exception() if future.status == "error" else result
                    batch_rows, failed = (
                        [failed_row(spec, exception) for spec in batch],
                        [s.index for s in batch],
                    )
                for row in batch_rows:
                    rows.setdefault(row["index"], row)  # a run index is kept once, whatever happens
                failures.extend(failed)
                del pending[future.key]  # release the result held by the worker
                bar.update(len(batch))
                if log is not None:
                    done = {"done": len(rows), "total": len(specs), "failed": len(failures)}
                    log.write(json.dumps({**done, "elapsed": time.perf_counter() - start}) + "\n")
                    log.flush()
        interrupted = False
    except KeyboardInterrupt:  # keep what was computed; cancel the rest
        client.cancel(list(pending.values()), force=True)
        interrupted = True
    finally:
        if log is not None:
            log.close()
    wall_time = time.perf_counter() - start
    missing = sorted({spec.index for spec in specs} - set(rows))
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
        batching=batching,
    )


def _batches(
    client: Any, specs: Sequence[RunSpec], workers: int, batch_size: int | None, token: str
) -> tuple[list[tuple[RunSpec, ...]], dict[str, Any]]:
    """The batches of ``specs`` and the description of how they were made (``SweepOutcome.batching``)."""
    calibration = None
    if batch_size is not None:
        batches = fixed_batches(specs, batch_size)
    elif len(specs) <= TASKS_PER_WORKER * workers:  # one run per task: nothing to plan
        batches = fixed_batches(specs, 1)
    else:
        probes: dict[str, RunSpec] = {}
        for spec in specs:  # the first run, and one run per trajectory for its natural duration
            probes.setdefault(spec.trajectory, spec)
        future = client.submit(calibrate, list(probes.values()), key=f"dualmm-calibrate-{token}", pure=False)
        try:
            calibration = future.result()
        except Exception as exc:  # a bug in the first run (any type, re-raised from the worker)
            logging.getLogger(__name__).warning("calibration failed (%s): one run per task", exc)
            batches = fixed_batches(specs, 1)
        else:
            batches = plan_batches(specs, [calibration.seconds(spec) for spec in specs], workers)
    sizes = [len(batch) for batch in batches] or [0]
    return batches, {
        "tasks": len(batches),
        "batch_size": batch_size,
        "runs_per_task": [min(sizes), max(sizes)],
        "estimated_task_seconds": None
        if calibration is None
        else max(sum(calibration.seconds(spec) for spec in batch) for batch in batches),
        "calibration": None
        if calibration is None
        else {"fixed": calibration.fixed, "per_step": calibration.per_step},
    }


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
    spec = importlib.util.find_spec("dualmm")
    return str(None if spec is None else spec.origin)
