"""The runs whose every step goes through the host stages: ``simulate`` per step (issue 22, item 1).

The pillar and doorway scenes with qp (the collision rows: coal distances), the 5-DOF youBot's
object pose with qp (a task stack with priorities) and the MuJoCo plant (the welded bar; the 5-DOF
youBot's object pose with qp) run every step through their host stages
(:mod:`dualmm.loop.host_stages`) in the one driver. Each run is assembled by the command line's own
helpers (``dualmm simulate`` with those options, the trajectory's whole duration), run once to warm
up, then ``repeat`` times; printed: process CPU time per step [µs], the minimum and the median.

Before/after a change, run it on both trees, alternating (the machine's load moves the absolute
figures; compare runs taken in turn):

    PYTHONPATH=/path/to/old/tree python benchmarks/hosted_runs.py
    python benchmarks/hosted_runs.py
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

CASES = {
    "pillar_qp": ["--scene", "pillar", "--solver", "qp"],
    "doorway_qp": ["--trajectory", "doorway", "--scene", "doorway", "--solver", "qp"],
    "youbot5_object_pose_qp": ["--robot", "youbot5", "--task", "object-pose", "--solver", "qp"],
    "mujoco_weld": ["--plant", "mujoco"],
    "mujoco_youbot5": ["--plant", "mujoco", "--robot", "youbot5", "--task", "object-pose", "--solver", "qp"],
}  # fmt: skip


def _run(argv: list[str], duration: float | None) -> float:
    """CPU seconds per step of ``dualmm simulate ARGV`` as ``simulate`` runs it."""
    from dualmm.cli import build_parser
    from dualmm.cli.scenario import simulate_inputs
    from dualmm.loop.simulation import simulate

    extra = [] if duration is None else ["--duration", str(duration)]
    args = build_parser().parse_args(["simulate", *argv, *extra])
    robot, controller, trajectory, task, plant, q0, limits = simulate_inputs(args)
    started = time.process_time()
    result = simulate(
        robot, controller, trajectory, q0=q0, duration=args.duration, task=task, integrator=args.integrator,
        angles=args.angles, plant=plant, limits=limits,
    )  # fmt: skip
    return (time.process_time() - started) / len(result.t)


def measure(repeat: int = 5, duration: float | None = None) -> dict[str, Any]:
    """Per case: CPU µs per step, the minimum and the median of ``repeat`` runs after one warm-up."""
    out = {}
    for name, argv in CASES.items():
        _run(argv, 0.5)
        samples = [1e6 * _run(argv, duration) for _ in range(repeat)]
        out[name] = {"min_us": min(samples), "median_us": statistics.median(samples), "repeats": repeat}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="2 s runs, 2 repeats")
    args = parser.parse_args()
    print(json.dumps(measure(2, 2.0) if args.quick else measure(), indent=1))


if __name__ == "__main__":
    main()
