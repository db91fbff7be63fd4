"""The runs that went through the host stages: ``simulate`` per step (issue 22, item 1), and the bare
Pinocchio calls per step on the same robot and states, in the same process.

The pillar and doorway scenes with qp (the collision rows: coal distances), the 5-DOF youBot's
object pose with qp (a task stack with priorities) and the MuJoCo plant (the welded bar; the 5-DOF
youBot's object pose with qp) run every step through their host stages
(:mod:`dualmm.loop.host_stages`) in the one driver. Each run is assembled by the command line's own
helpers (``dualmm simulate`` with those options, the trajectory's whole duration), run once to warm
up, then ``repeat`` times; printed: process CPU time per step [µs], the minimum and the median, of
``simulate`` (whole: set-up and records included), of the composed loop's compiled call alone
(``loop``, a run whose stages all compile: its ``run`` from k = 0 over the whole run) and of the bare
Pinocchio calls (computeJointJacobians + updateFramePlacements + two getFrameJacobian
LOCAL_WORLD_ALIGNED, on the run's states), interleaved, and the ratios to bare.
The formation with the object's twist (``--task formation+twist``, min_norm, the actuated plant) and
the formation alone (the default run) are the compiled references (issue 22: formation+twist ≤ 1×
bare per step, the 5-DOF object pose with qp ≤ 2×). The same two stacks under the damped solver
(its priority levels compiled, :func:`dualmm.loop.priority_stages.damped_levels`): the twist's levels
are regular along the paper path (the QR kernel alone), the 5-DOF object pose's grasp level is below
ε = 0.04 at every step (σ_0 ≈ 0.015–0.02: the SVD levels' kernel every step).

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
    "default": [],
    "formation_twist": ["--task", "formation+twist"],
    "youbot5_object_pose_min_norm": ["--robot", "youbot5", "--task", "object-pose"],
    "formation_twist_damped": ["--task", "formation+twist", "--solver", "damped"],
    "youbot5_object_pose_damped": ["--robot", "youbot5", "--task", "object-pose", "--solver", "damped"],
    "pillar_qp": ["--scene", "pillar", "--solver", "qp"],
    "doorway_qp": ["--trajectory", "doorway", "--scene", "doorway", "--solver", "qp"],
    "youbot5_object_pose_qp": ["--robot", "youbot5", "--task", "object-pose", "--solver", "qp"],
    "mujoco_weld": ["--plant", "mujoco"],
    "mujoco_youbot5": ["--plant", "mujoco", "--robot", "youbot5", "--task", "object-pose", "--solver", "qp"],
}  # fmt: skip


def _run(argv: list[str], duration: float | None) -> tuple[float, Any, Any, Any]:
    """(CPU seconds per step of ``dualmm simulate ARGV`` as ``simulate`` runs it, its driver, robot,
    result)."""
    from dualmm.cli import build_parser
    from dualmm.cli.scenario import simulate_inputs
    from dualmm.loop import simulation

    extra = [] if duration is None else ["--duration", str(duration)]
    args = build_parser().parse_args(["simulate", *argv, *extra])
    robot, controller, trajectory, task, plant, q0, limits = simulate_inputs(args)
    drivers = []
    compose = simulation.compose

    def kept(**run: Any) -> Any:
        drivers.append(compose(**run))
        return drivers[-1]

    simulation.compose = kept  # type: ignore[assignment]
    try:
        started = time.process_time()
        result = simulation.simulate(
            robot, controller, trajectory, q0=q0, duration=args.duration, task=task,
            integrator=args.integrator, angles=args.angles, plant=plant, limits=limits,
        )  # fmt: skip
        elapsed = time.process_time() - started
    finally:
        simulation.compose = compose  # type: ignore[assignment]
    return elapsed / len(result.t), drivers[-1], robot, result


def _bare(robot: Any, Q: Any) -> float:
    """CPU seconds per state of the bare Pinocchio calls on the states Q (K, nq)."""
    import pinocchio as pin

    model, data = robot.model, robot.data
    frame1, frame2 = robot.tool_frame_ids
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    started = time.process_time()
    for q in Q:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, frame1, world)
        pin.getFrameJacobian(model, data, frame2, world)
    return (time.process_time() - started) / Q.shape[0]


def _loop(driver: Any) -> float | None:
    """CPU seconds per step of the driver's compiled loop over the whole run from k = 0 (None for an
    all-host run, or one the loop hands steps to the host)."""
    if driver.loop is None or driver.host_steps:
        return None
    rows = driver.Q.shape[0]
    driver.progress[0] = 0
    started = time.process_time()
    driver.loop.run(0, rows, *driver.arguments)
    return (time.process_time() - started) / rows


def measure(repeat: int = 5, duration: float | None = None, only: list[str] | None = None) -> dict[str, Any]:
    """Per case: CPU µs per step (minimum and median of ``repeat`` runs after one warm-up) of
    ``simulate``, of the compiled loop alone and of the bare Pinocchio calls, interleaved, with the
    medians' ratios to bare."""
    out = {}
    for name, argv in CASES.items():
        if only and name not in only:
            continue
        _run(argv, 0.5)
        samples: dict[str, list[float]] = {"simulate": [], "loop": [], "bare": []}
        for _ in range(repeat):
            per_step, driver, robot, result = _run(argv, duration)
            samples["simulate"].append(1e6 * per_step)
            samples["bare"].append(1e6 * _bare(robot, result.q))
            loop = _loop(driver)
            if loop is not None:
                samples["loop"].append(1e6 * loop)
        figures: dict[str, Any] = {"repeats": repeat, "compiled": driver.compiled}
        bare = statistics.median(samples["bare"])
        for part, values in samples.items():
            if values:
                figures[f"{part}_min_us"] = min(values)
                figures[f"{part}_median_us"] = statistics.median(values)
                if part != "bare":
                    figures[f"{part}_over_bare"] = statistics.median(values) / bare
        out[name] = figures
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="2 s runs, 2 repeats")
    parser.add_argument("--repeat", type=int, default=5, help="runs per case (default 5)")
    parser.add_argument("--only", nargs="*", default=None, help="case names (default: all)")
    args = parser.parse_args()
    figures = measure(2, 2.0, args.only) if args.quick else measure(args.repeat, None, args.only)
    print(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()
