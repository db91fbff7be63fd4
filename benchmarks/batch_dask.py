"""The batched engine on Dask (``dualmm.simulate_blocks(..., client=...)``, issue 25): the speed-up from 1
to 2 local workers and the Dask overhead against the same runs in one local ``simulate_batch`` call.

The paper scenario (30 s at T0 = 0.05 s, 601 steps a run), the actuated plant, min_norm, N runs with
seeded start offsets, the table only. Three ways, interleaved, ``repeat`` times each (medians):

- ``local``: one ``simulate_batch`` call on one thread (its ``wall_time``: the engine's time);
- ``dask_1``, ``dask_2``: a LocalCluster (127.0.0.1) of 1 or 2 worker processes, one thread each,
  the runs in blocks of at least 4 tasks a worker (``simulate_blocks``' plan); the time from the first
  task submitted to the last result (``BatchResult.wall_time``) and the whole call's, and the
  workers' compute time of the tasks (Dask's task stream), which splits the overhead in two: the
  blocks computing slower on a worker than here (``dask_1_task_time_over_local``) and Dask's own
  scheduling and transfers (``dask_1_wall_over_task_time``).

Both clusters are up for the whole measurement and every worker has run one block (compiled or loaded
the loop) before the first timing. Goals: ``dask_1 / dask_2`` ≥ 1.8 (2 cores) and
``dask_1 / local − 1`` < 2 %, on a quiet machine: the load average is reported beside them.

    python benchmarks/batch_dask.py            # N = 8000 (≈ 5 × 10⁶ steps, a few s a way)
    python benchmarks/batch_dask.py --quick    # N = 400
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

import numpy as np

from dualmm.batch import Variations, simulate_batch, simulate_blocks
from dualmm.control.controller import NumericalMethodsController
from dualmm.model.robot import Robot
from dualmm.robots.loading import load_robot
from dualmm.tasks.formation import Formation
from dualmm.trajectories import load_trajectory

SPEEDUP_GOAL = 1.8
OVERHEAD_GOAL = 0.02


def run(robot: Robot, runs: int = 8000, repeat: int = 3) -> dict[str, Any]:
    """The medians of the three ways and the ratios, with the load average at the start and end."""
    import functools

    from distributed import get_task_stream

    from dualmm.sweep.execute import dask_client

    h0 = Formation(robot).coordinates(robot.home)
    recipe = functools.partial(load_trajectory, "paper", h0)
    trajectory = recipe()
    controller = NumericalMethodsController(0.05, 0.6)
    rng = np.random.default_rng(0)
    offset = np.zeros((runs, robot.nv))
    offset[:, 3:] = 0.02 * rng.standard_normal((runs, robot.nv - 3))
    variations = Variations.of(runs, dim=6, nv=robot.nv, gains=0.6, period=0.05, offset=offset)
    simulate_batch(
        robot, controller, trajectory, Variations.of(2, dim=6, nv=robot.nv, gains=0.6, period=0.05)
    )
    load_start = os.getloadavg()[0]
    times: dict[str, list[float]] = {
        "local": [],
        "dask_1": [],
        "dask_2": [],
        "dask_1_call": [],
        "dask_2_call": [],
        "dask_1_tasks": [],
        "dask_2_tasks": [],
    }
    tables: dict[str, Any] = {}
    with dask_client(None, 1) as one, dask_client(None, 2) as two:
        clients = {"dask_1": one, "dask_2": two}
        warm = Variations.of(8, dim=6, nv=robot.nv, gains=0.6, period=0.05, offset=offset[:8])
        for client in clients.values():  # every worker compiles or loads the loop: not timed
            simulate_blocks(robot, controller, recipe, warm, client=client, threads=1)
        for _ in range(repeat):
            local = simulate_batch(robot, controller, trajectory, variations, threads=1)
            times["local"].append(local.wall_time)
            tables["local"] = local
            for name, client in clients.items():
                started = time.perf_counter()
                with get_task_stream(client=client) as stream:
                    result = simulate_blocks(robot, controller, recipe, variations, client=client, threads=1)
                times[f"{name}_call"].append(time.perf_counter() - started)
                times[f"{name}_tasks"].append(_task_seconds(stream.data))
                times[name].append(result.wall_time)
                tables[name] = result
    same = all(
        np.array_equal(tables["local"].columns[c], tables[n].columns[c], equal_nan=True)
        for n in clients
        for c in tables["local"].columns
        if tables["local"].columns[c].dtype.kind == "f"
    )
    median = {name: statistics.median(values) for name, values in times.items()}
    steps = tables["local"].steps
    return {
        "runs": runs,
        "steps": steps,
        "repeat": repeat,
        "load_average_1min": {"start": load_start, "end": os.getloadavg()[0]},
        "cpus": os.cpu_count(),
        "seconds": times,
        "median_seconds": median,
        "steps_per_second": {name: steps / median[name] for name in ("local", "dask_1", "dask_2")},
        "speedup_1_to_2_workers": median["dask_1"] / median["dask_2"],
        "dask_overhead": median["dask_1"] / median["local"] - 1.0,
        "dask_overhead_whole_call": median["dask_1_call"] / median["local"] - 1.0,
        "dask_1_task_time_over_local": median["dask_1_tasks"] / median["local"] - 1.0,
        "dask_1_wall_over_task_time": median["dask_1"] / median["dask_1_tasks"] - 1.0,
        "tasks_per_worker_at_least": 4,
        "same_table": same,
        "goals": {"speedup": SPEEDUP_GOAL, "overhead": OVERHEAD_GOAL},
    }


def _task_seconds(stream: list[dict[str, Any]]) -> float:
    """The seconds the workers spent computing the tasks of a task stream (its "compute" spans;
    the blocks, each ``simulate_batch`` on a worker)."""
    return sum(
        span["stop"] - span["start"]
        for task in stream
        for span in task["startstops"]
        if span["action"] == "compute"
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="N = 400")
    parser.add_argument("--runs", type=int, default=None, help="N (default 8000)")
    parser.add_argument("--repeat", type=int, default=3)
    arguments = parser.parse_args()
    runs = arguments.runs or (400 if arguments.quick else 8000)
    figures = run(load_robot(visuals=False), runs, arguments.repeat)
    print(json.dumps(figures, indent=2))
    print(
        f"{figures['steps']} steps: local {figures['median_seconds']['local']:.3f} s, "
        f"Dask 1 worker {figures['median_seconds']['dask_1']:.3f} s, "
        f"2 workers {figures['median_seconds']['dask_2']:.3f} s; "
        f"speed-up {figures['speedup_1_to_2_workers']:.2f}× (goal ≥ {SPEEDUP_GOAL}), Dask overhead "
        f"{100 * figures['dask_overhead']:.1f} % (goal < {100 * OVERHEAD_GOAL:g} %; whole call "
        f"{100 * figures['dask_overhead_whole_call']:.1f} %); load {figures['load_average_1min']}"
    )


if __name__ == "__main__":
    main()
