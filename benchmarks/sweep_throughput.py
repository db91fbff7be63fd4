"""Sweep throughput: runs/s in this process, on the embedded LocalCluster and on an external cluster.

    python benchmarks/sweep_throughput.py            # 400 runs × 3 repeats (about 2 minutes)
    python benchmarks/sweep_throughput.py --quick    # the smoke size run.py --quick uses

The same sweep (the paper scenario at T0 = 0.02 s, 1500 steps a run, five gains × draws of the
start) runs, in one process and round-robin within each repeat:

- ``serial``: ``run_one`` for every spec, in this process;
- ``local``: ``execute`` on an embedded ``LocalCluster`` of 2 worker processes;
- ``external``: ``execute`` on a ``dask scheduler`` and 2 ``dask worker`` subprocesses on
  127.0.0.1 (started here, ended by PID);

each cluster with the planned batches (``auto``) and with one run per task (``batch1``, how
sweeps ran before the runs were grouped). The overhead is the worker time not spent in runs, the
runs being timed inside the tasks (on the workers, under the same load). End to end,
``overhead_per_task_ms = (workers × wall − Σ run wall times) / tasks`` and ``overhead_fraction``
is that over the runs' time; ``overhead_fraction_vs_serial`` uses the serial wall time of the same repeat
instead. ``task_overhead_*`` counts only each worker's span from its first task's start to its
last task's end (Dask's task stream), without the start, the calibration and the wait for the
last worker; the goal is < 5 % (issue 11). Each figure is the median over the repeats; the load
average is recorded before and after, since the machine is shared. Every cluster row is compared
with the serial row of the same run (``max_deviation``, floats, relative to max(1, |value|)).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import signal
import socket
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

REPOSITORY = Path(__file__).resolve().parent.parent
if str(REPOSITORY) not in sys.path:
    sys.path.insert(0, str(REPOSITORY))  # benchmark the working tree, not an installed dualmm

from dualmm.sweep import SweepGrid, run_one  # noqa: E402

SIZES = {
    "full": {"runs": 400, "duration": None, "repeat": 3},  # 30 s at T0 = 0.02 s: 1500 steps a run
    "quick": {"runs": 40, "duration": 6.0, "repeat": 1},
}
WORKERS = 2
OVERHEAD_GOAL = 0.05
"""Dask's overhead per task over the work of the task (issue 11)."""

_GAINS = (0.5, 0.6, 0.7, 0.8, 0.9)
_NOT_COMPARED = ("wall_time", "worker")


def run(quick: bool) -> dict[str, Any]:
    """Every contender, ``repeat`` times round-robin; medians, the load average and the deviations."""
    from distributed import get_task_stream

    import dualmm.sweep.execute as sweep_execute
    from dualmm.sweep.task import worker_robot

    if importlib.util.find_spec("distributed") is None:
        return {"skipped": "dask.distributed is not installed: pip install 'dualmm[sweep]'"}
    size = SIZES["quick" if quick else "full"]
    grid = SweepGrid(
        gains=_GAINS,
        periods=(0.02,),
        samples=max(1, size["runs"] // len(_GAINS)),
        q0_noise=0.02,
        duration=size["duration"],
    )
    specs = grid.runs()
    load_before = os.getloadavg()
    worker_robot()
    [run_one(spec) for spec in specs[:2]]  # warm: robot, compiled kernels
    samples: dict[str, list[dict[str, float]]] = {}
    deviation = 0.0
    with ExitStack() as stack:
        clients = {
            "local": stack.enter_context(sweep_execute.dask_client(None, WORKERS)),
            "external": stack.enter_context(
                sweep_execute.dask_client(stack.enter_context(external_cluster(WORKERS)), WORKERS)
            ),
        }
        for client in clients.values():  # warm the workers
            sweep_execute.execute(client, specs[: 4 * WORKERS], progress=False)
        for _ in range(size["repeat"]):
            start = time.perf_counter()
            serial_rows = [run_one(spec) for spec in specs]
            serial = time.perf_counter() - start
            samples.setdefault("serial", []).append({"wall": serial, "runs_per_second": len(specs) / serial})
            for cluster, client in clients.items():
                for batching, batch_size in (("auto", None), ("batch1", 1)):
                    with get_task_stream(client) as stream:
                        outcome = sweep_execute.execute(client, specs, progress=False, batch_size=batch_size)
                    deviation = max(deviation, _max_deviation(outcome.rows, serial_rows))
                    figures = _figures(outcome, serial, stream.data)
                    samples.setdefault(f"{cluster}_{batching}", []).append(figures)
    medians = {name: _median(runs) for name, runs in samples.items()}
    serial_rate = medians["serial"]["runs_per_second"]
    for figures in medians.values():
        figures["speedup_over_serial"] = figures["runs_per_second"] / serial_rate
    return {
        "runs": len(specs),
        "steps_per_run": serial_rows[0]["steps"],
        "workers": WORKERS,
        "repeat": size["repeat"],
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "cpu_count": os.cpu_count(),
        "max_deviation": deviation,
        "median": medians,
        "samples": samples,
    }


def goals(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The overhead goal on both clusters, as report.goals rows (none when the section was skipped)."""
    rows: list[dict[str, Any]] = []
    if "skipped" in result:
        return rows
    for cluster in ("local", "external"):
        value = result["median"][f"{cluster}_auto"]["task_overhead_fraction"]
        rows.append(
            {
                "name": f"sweep: Dask overhead per task / its work ({cluster} cluster, planned batches)",
                "value": value,
                "goal": f"≤ {OVERHEAD_GOAL:g}",
                "met": value <= OVERHEAD_GOAL,
            }
        )
    return rows


def table_rows(result: dict[str, Any]) -> list[str]:
    """The Markdown rows of report.table."""
    if "skipped" in result:
        return [f"| sweep | skipped | {result['skipped']} |"]
    load = "/".join(f"{x:.1f}" for x in result["load_average_before"])
    section = f"sweep ({result['runs']} runs × {result['steps_per_run']} steps, load {load})"
    lines = []
    for name, figures in result["median"].items():
        text = f"{figures['runs_per_second']:.1f} runs/s (×{figures['speedup_over_serial']:.2f} serial)"
        if "tasks" in figures:
            text += (
                f", {figures['tasks']:.0f} tasks of {figures['work_per_task_ms']:.0f} ms, overhead "
                f"{figures['task_overhead_ms']:.1f} ms/task = "
                f"{100 * figures['task_overhead_fraction']:.1f} % of the work; "
                f"end to end {100 * figures['overhead_fraction']:.1f} % "
                f"({100 * figures['overhead_fraction_vs_serial']:.1f} % vs serial)"
            )
        lines.append(f"| {section} | {name} | {text} |")
    return lines


@contextmanager
def external_cluster(workers: int) -> Iterator[str]:
    """A ``dask scheduler`` and ``workers`` ``dask worker`` subprocesses on 127.0.0.1; their address.

    The workers import this working tree's dualmm (PYTHONPATH); every process is ended by its PID.
    """
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPOSITORY), os.environ.get("PYTHONPATH")]))
    )
    dask = [sys.executable, "-m", "dask"]
    host = ["--host", "127.0.0.1", "--no-dashboard"]
    commands = [[*dask, "scheduler", *host, "--port", str(port)]]
    commands += [[*dask, "worker", address, "--nthreads", "1", "--no-nanny", *host]] * workers
    processes: list[subprocess.Popen[bytes]] = []
    try:
        for command in commands:
            processes.append(
                subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
            )
        yield address
    finally:
        for process in reversed(processes):  # workers first, then the scheduler
            if process.poll() is None:
                os.kill(process.pid, signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.kill(process.pid, signal.SIGKILL)
                process.wait()


def _figures(outcome: Any, serial: float, stream: list[dict[str, Any]]) -> dict[str, float]:
    """Runs/s and the overhead of one cluster execution.

    ``stream`` is Dask's task stream of the execution: for each worker, the span from its first
    batch's start to its last batch's end, less the runs' time inside, is the overhead of its
    tasks (transfers, scheduling, the gaps between tasks), without the start, the calibration
    and the wait for the last worker, which the end-to-end figures include.
    """
    tasks = outcome.batching["tasks"]
    work = math.fsum(row["wall_time"] for row in outcome.rows)  # timed inside the tasks
    busy = WORKERS * outcome.wall_time
    spans: dict[str, list[float]] = {}
    for task in stream:
        if str(task["key"]).startswith("dualmm-batch-"):
            for startstop in task["startstops"]:
                if startstop["action"] == "compute":
                    span = spans.setdefault(task["worker"], [math.inf, -math.inf])
                    span[0] = min(span[0], startstop["start"])
                    span[1] = max(span[1], startstop["stop"])
    spanned = math.fsum(stop - start for start, stop in spans.values())
    return {
        "wall": outcome.wall_time,
        "runs_per_second": len(outcome.rows) / outcome.wall_time,
        "tasks": tasks,
        "work_per_task_ms": 1e3 * work / tasks,
        "task_overhead_ms": 1e3 * (spanned - work) / tasks,
        "task_overhead_fraction": (spanned - work) / work,
        "overhead_per_task_ms": 1e3 * (busy - work) / tasks,
        "overhead_fraction": (busy - work) / work,
        "overhead_fraction_vs_serial": (busy - serial) / serial,
    }


def _median(runs: list[dict[str, float]]) -> dict[str, float]:
    return {key: statistics.median(run[key] for run in runs) for key in runs[0]}


def _max_deviation(rows: list[dict[str, Any]], reference: list[dict[str, Any]]) -> float:
    """The largest difference of a float column between rows of the same runs, over max(1, |value|)."""
    if [row["index"] for row in rows] != [row["index"] for row in reference]:
        return math.inf
    worst = 0.0
    for row, expected in zip(rows, reference):
        for name, value in expected.items():
            if name in _NOT_COMPARED:
                continue
            if isinstance(value, float):
                other = row[name]
                if math.isnan(value) and math.isnan(other):
                    continue
                worst = max(worst, abs(other - value) / max(1.0, abs(value)))
            elif row[name] != value:
                return math.inf
    return worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the smoke size")
    parser.add_argument("--json", type=Path, help="also write the result to this JSON file")
    args = parser.parse_args(argv)
    result = run(args.quick)
    print("\n".join(["| section | figure | value |", "|---|---|---|", *table_rows(result)]))
    for goal in goals(result):
        print(f"{goal['name']}: {goal['value']:.3g} ({goal['goal']}: {'met' if goal['met'] else 'NOT met'})")
    print(f"max deviation from serial rows: {result['max_deviation']:.1e}")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
