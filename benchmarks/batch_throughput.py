"""The batched engine (``dualmm.simulate_batch``, issue 25): simulated steps per second in total.

The paper scenario (30 s at T0 = 0.05 s, 601 steps a run), the actuated plant, the per-run table only
(no series kept), against the number of runs N (1, 10, 100, 10⁴) and the number of threads (1, 2),
after one warm-up batch that compiles or loads the generated module: min_norm (``runs``) and the qp
solver under the default limits (``qp``: joint and wheel speed boxes and rows, joint and wheel
acceleration limits; daqp in the steps where the minimum-norm velocity breaks a bound), with
``qp_over_min_norm``, the ratio of their steps/s measured side by side (robust to the load). Goals:
≥ 2 × 10⁶ steps/s in total with min_norm, ≥ 0.5 × 10⁶ with qp, on this 2-core machine. Wall time
of the engine (``BatchResult.wall_time``): the
machine's load matters; say it beside the figures. ``steps_per_cpu_second`` (the process's CPU
time, every thread's) is robust to the load: × the cores is what an idle machine would do.

    python benchmarks/batch_throughput.py            # N up to 10⁴
    python benchmarks/batch_throughput.py --quick    # N up to 100
    python benchmarks/batch_throughput.py --solvers qp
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
from dualmm.trajectories import line, paper

GOAL = 2e6
"""Issue 25: ≥ 2 × 10⁶ simulated steps per second in total (actuated, min_norm, table only)."""

GOAL_QP = 0.5e6
"""Issue 25: ≥ 0.5 × 10⁶ with the qp solver and the default limits."""

SOLVERS = ("min_norm", "qp")
SECTIONS = {"min_norm": "runs", "qp": "qp"}
"""The figures' section of each solver (min_norm's keeps its historical name)."""


def run(
    robot: Robot, sizes: tuple[int, ...] = (1, 10, 100, 10_000), solvers: tuple[str, ...] = SOLVERS
) -> dict[str, Any]:
    """steps/s for each solver, N and thread count (the solvers interleaved at each N and thread
    count), with the load average at the start and the end."""
    trajectory = paper(Formation(robot).coordinates(robot.home))
    controllers = {solver: NumericalMethodsController(0.05, 0.6, solver=solver) for solver in solvers}

    def batch(solver: str, n: int, threads: int) -> Any:
        variations = Variations.of(n, dim=6, nv=robot.nv, gains=0.6, period=0.05)
        return simulate_batch(robot, controllers[solver], trajectory, variations, threads=threads)

    for solver in solvers:
        batch(solver, 2, 1)  # compile or load
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    figures: dict[str, Any] = {
        "load_average_1min": load, "goal_steps_per_second": GOAL, "goal_qp_steps_per_second": GOAL_QP,
    }  # fmt: skip
    for solver in solvers:
        figures[SECTIONS[solver]] = {}
    for n in sizes:
        for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            for solver in solvers:
                cpu = time.process_time()
                result = batch(solver, n, threads)
                cpu = time.process_time() - cpu
                figures[SECTIONS[solver]][f"{n}x{threads}"] = {
                    "solver": solver,
                    "cpu_s": cpu,
                    "steps_per_cpu_second": result.steps / cpu if cpu > 0 else None,
                    "runs": n,
                    "threads": threads,
                    "steps": result.steps,
                    "daqp_steps": int(result.columns["daqp_steps"].sum()),
                    "host_reruns": int((result.columns["host_step"] >= 0).sum()),
                    "wall_time_s": result.wall_time,
                    "steps_per_second": result.steps_per_second,
                }
    figures["load_average_1min_end"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    for solver in solvers:
        best = max(entry["steps_per_second"] for entry in figures[SECTIONS[solver]].values())
        figures["best_steps_per_second" if solver == "min_norm" else f"best_{solver}_steps_per_second"] = best
    if {"min_norm", "qp"} <= set(solvers):
        figures["qp_over_min_norm"] = {
            key: entry["steps_per_second"] / figures["runs"][key]["steps_per_second"]
            for key, entry in figures["qp"].items()
        }
    figures["fast_line"] = fast_line(robot, min(1000, max(sizes)), solvers)
    return figures


def fast_line(robot: Robot, n: int, solvers: tuple[str, ...] = SOLVERS) -> dict[str, Any]:
    """The too-fast line (1 m/s for 8 s; the wheels allow 0.475 m/s), where the bounds are active in
    most steps: ``n`` runs on every core per solver, steps/s, per CPU second, the share of the steps
    daqp solved, the host reruns."""
    h0 = Formation(robot).coordinates(robot.home)
    trajectory = line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0, duration=8.0)
    variations = Variations.of(n, dim=6, nv=robot.nv, gains=0.6, period=0.05)
    figures: dict[str, Any] = {"runs": n}
    for solver in solvers:
        controller = NumericalMethodsController(0.05, 0.6, solver=solver)
        warm_up = Variations.of(2, dim=6, nv=robot.nv, gains=0.6, period=0.05)
        simulate_batch(robot, controller, trajectory, warm_up, duration=8.0)  # compile or load
        cpu = time.process_time()
        result = simulate_batch(robot, controller, trajectory, variations, duration=8.0)
        cpu = time.process_time() - cpu
        figures[solver] = {
            "steps": result.steps,
            "steps_per_second": result.steps_per_second,
            "steps_per_cpu_second": result.steps / cpu if cpu > 0 else None,
            "daqp_share": float(result.columns["daqp_steps"].sum() / max(result.steps, 1)),
            "host_reruns": int((result.columns["host_step"] >= 0).sum()),
        }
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
    parser.add_argument("--solvers", default=",".join(SOLVERS), help="min_norm, qp or both (default)")
    parser.add_argument("--mismatch", action="store_true", help="with a model mismatch against without")
    arguments = parser.parse_args()
    if arguments.mismatch:
        print(json.dumps(mismatch_ratio(load_robot(visuals=False)), indent=2))
        return
    solvers = tuple(arguments.solvers.split(","))
    figures = run(
        load_robot(visuals=False), (1, 10, 100) if arguments.quick else (1, 10, 100, 10_000), solvers
    )
    print(json.dumps(figures, indent=2))
    for solver in solvers:
        for entry in figures[SECTIONS[solver]].values():
            print(
                f"{solver:>8}: N = {entry['runs']:>6}, {entry['threads']} thread(s): "
                f"{entry['steps_per_second'] / 1e6:.3f} × 10⁶ steps/s "
                f"({entry['steps']} steps in {entry['wall_time_s']:.3f} s; "
                f"{(entry['steps_per_cpu_second'] or 0) / 1e6:.3f} × 10⁶ steps per CPU second)"
            )
    fast = figures["fast_line"]
    for solver in solvers:
        entry = fast[solver]
        print(
            f"too-fast line, {solver:>8}, N = {fast['runs']}: {entry['steps_per_second'] / 1e6:.3f} × 10⁶ "
            f"steps/s, {(entry['steps_per_cpu_second'] or 0) / 1e6:.3f} × 10⁶ per CPU second, daqp in "
            f"{100 * entry['daqp_share']:.0f} % of the steps, {entry['host_reruns']} host reruns"
        )
    print(
        f"load average (1 min) at the start: {figures['load_average_1min']}, at the end: "
        f"{figures['load_average_1min_end']}; goals ≥ {GOAL / 1e6:g} × 10⁶ (min_norm), "
        f"≥ {GOAL_QP / 1e6:g} × 10⁶ (qp)"
    )


if __name__ == "__main__":
    main()
