"""The batched engine (``dualmm.simulate_batch``, issue 25): simulated steps per second in total.

The paper scenario (30 s at T0 = 0.05 s, 601 steps a run), the actuated plant, min_norm, the per-run
table only (no series kept), against the number of runs N (1, 10, 100, 10⁴) and the number of
threads (1, 2), after one warm-up batch that compiles or loads the generated module. Goal: ≥ 2 × 10⁶
steps/s in total on this 2-core machine. Wall time of the engine (``BatchResult.wall_time``): the
machine's load matters; say it beside the figures. ``steps_per_cpu_second`` (the process's CPU
time, every thread's) is robust to the load: × the cores is what an idle machine would do.

    python benchmarks/batch_throughput.py            # N up to 10⁴
    python benchmarks/batch_throughput.py --quick    # N up to 100
    python benchmarks/batch_throughput.py --mismatch # with a model mismatch against without, side by side

``--mismatch``: N = 1000 runs, every core, each run's model error drawn (joint origins, encoders,
wheel radius, slip, tools: the true robot's kinematics per run, the encoders, the slipping plant)
against the same batch without; three alternating repeats, the best of each, and their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numba

from dualmm.batch import Variations, simulate_batch
from dualmm.control.controller import NumericalMethodsController
from dualmm.model.model_error import ModelErrorSpread
from dualmm.model.robot import Robot
from dualmm.robots.loading import load_robot
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper

GOAL = 2e6
"""Issue 25: ≥ 2 × 10⁶ simulated steps per second in total (actuated, min_norm, table only)."""


def run(robot: Robot, sizes: tuple[int, ...] = (1, 10, 100, 10_000)) -> dict[str, Any]:
    """steps/s for each N and thread count, with the load average at the start."""
    trajectory = paper(Formation(robot).coordinates(robot.home))
    controller = NumericalMethodsController(0.05, 0.6)

    def batch(n: int, threads: int) -> Any:
        variations = Variations.of(n, dim=6, nv=robot.nv, gains=0.6, period=0.05)
        return simulate_batch(robot, controller, trajectory, variations, threads=threads)

    batch(2, 1)  # compile or load
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    figures: dict[str, Any] = {"load_average_1min": load, "goal_steps_per_second": GOAL, "runs": {}}
    for n in sizes:
        for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            cpu = time.process_time()
            result = batch(n, threads)
            cpu = time.process_time() - cpu
            figures["runs"][f"{n}x{threads}"] = {
                "cpu_s": cpu,
                "steps_per_cpu_second": result.steps / cpu if cpu > 0 else None,
                "runs": n,
                "threads": threads,
                "steps": result.steps,
                "wall_time_s": result.wall_time,
                "steps_per_second": result.steps_per_second,
            }
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    best = max(entry["steps_per_second"] for entry in figures["runs"].values())
    figures["best_steps_per_second"] = best
    return figures


def mismatch_ratio(robot: Robot, n: int = 1000, repeats: int = 3) -> dict[str, Any]:
    """steps/s of N runs with a drawn model mismatch and without, alternating, side by side."""
    trajectory = paper(Formation(robot).coordinates(robot.home))
    controller = NumericalMethodsController(0.05, 0.6)
    spread = ModelErrorSpread.of(
        robot,
        {
            "joint_origin": 0.002,
            "encoder_offset": 0.005,
            "wheel_radius": 0.02,
            "slip": 0.03,
            "tool_offset": 0.003,
        },
    )
    tables = {
        "nominal": Variations.monte_carlo(n, dim=6, nv=robot.nv, gains=0.6, period=0.05),
        "mismatch": Variations.monte_carlo(n, dim=6, nv=robot.nv, gains=0.6, period=0.05, model_error=spread),
    }
    for variations in tables.values():  # compile or load
        simulate_batch(robot, controller, trajectory, variations)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    best: dict[str, dict[str, float]] = {}
    for _ in range(repeats):
        for name, variations in tables.items():
            cpu = time.process_time()
            result = simulate_batch(robot, controller, trajectory, variations)
            cpu = time.process_time() - cpu
            entry = {"steps_per_second": result.steps_per_second, "steps_per_cpu_second": result.steps / cpu}
            if name not in best or entry["steps_per_second"] > best[name]["steps_per_second"]:
                best[name] = entry
    nominal, mismatch = best["nominal"], best["mismatch"]
    return {
        "runs": n,
        "load_average_1min": load,
        **best,
        "ratio_mismatch_to_nominal": mismatch["steps_per_second"] / nominal["steps_per_second"],
        "ratio_per_cpu_second": mismatch["steps_per_cpu_second"] / nominal["steps_per_cpu_second"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="N up to 100")
    parser.add_argument("--mismatch", action="store_true", help="with a model mismatch against without")
    arguments = parser.parse_args()
    if arguments.mismatch:
        print(json.dumps(mismatch_ratio(load_robot(visuals=False)), indent=2))
        return
    figures = run(load_robot(visuals=False), (1, 10, 100) if arguments.quick else (1, 10, 100, 10_000))
    print(json.dumps(figures, indent=2))
    for entry in figures["runs"].values():
        print(
            f"N = {entry['runs']:>6}, {entry['threads']} thread(s): "
            f"{entry['steps_per_second'] / 1e6:.3f} × 10⁶ steps/s "
            f"({entry['steps']} steps in {entry['wall_time_s']:.3f} s; "
            f"{(entry['steps_per_cpu_second'] or 0) / 1e6:.3f} × 10⁶ steps per CPU second)"
        )
    load = figures["load_average_1min"]
    print(f"load average (1 min) at the start: {load}; goal ≥ {GOAL / 1e6:g} × 10⁶")


if __name__ == "__main__":
    main()
