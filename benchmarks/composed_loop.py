"""The composed loop (``dualmm.loop.compose``, issue 22): per step against the bare Pinocchio calls,
and its compilation on a cold cache.

Per step, process CPU time, side by side in one process (interleaved repeats, medians and minima):

- ``bare_pinocchio``: ``computeJointJacobians`` + ``updateFramePlacements`` + two
  ``getFrameJacobian(LOCAL_WORLD_ALIGNED)`` from Python at the run's configurations: what a step of
  the loop of seams pays for its kinematics alone.
- ``composed_loop``: the default run's generated loop (the actuated plant, min_norm, the paper
  scenario, logging), all its steps in one call of ``run``.
- ``simulate``: the whole ``simulate`` call per step (its checks at entry, the trajectory's
  samples, the Result record included).
- ``composed_loop_qp``, ``simulate_qp``: the same for the qp solver under the default limits on the
  actuated plant (the README's example; the limits' v(k−1), ω_w(k−1) rewound to 0 before each
  repeat), its steps solved by step 1 or by daqp inside the loop (``qp_constrained_steps``).
- ``composed_loop_damped``: the damped solver's loop on the actuated plant (``--solver damped``).
- ``composed_loop_weighted``, ``composed_loop_euler``, ``composed_loop_paper_angles``: the default
  run with the weighted solver (:data:`WEIGHTS`), with Euler's integration (``--integrator euler``),
  with the paper's angles (``--angles paper``): the default loop's source, other arguments
  (issue 22: these and damped ≤ 0.6× bare).
- ``composed_loop_refine2``: the default run with two Gauss–Newton corrections a step (``--refine 2``),
  against ``composed_loop`` (refine 0).
- ``*_perturbed``: the same runs with noise, a measurement delay and a stuck joint
  (:data:`PERTURBATION`), against the runs without; ``composed_loop_refine2_perturbed`` against
  ``composed_loop_refine2``.

Then, in child processes on an empty ``NUMBA_CACHE_DIR``: the CPU seconds of the generated loop's
first call (its compilation) and of the whole ``dualmm simulate --no-plots --no-html`` process; and
in a second child on that cache the loop's first call (a load: numba's cache hits counted) and
the whole process again.

    python benchmarks/composed_loop.py            # 600 steps × 15 repeats, then the cold start
    python benchmarks/composed_loop.py --quick
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dualmm.control.controller import NumericalMethodsController
from dualmm.limits import default_limits
from dualmm.loop import compose
from dualmm.loop.host_stages import host_stages
from dualmm.loop.perturbation import Perturbation
from dualmm.loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD, HALTED, simulate
from dualmm.model.robot import Robot
from dualmm.plants import ActuatedPlant
from dualmm.robots.loading import load_robot
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper

GOAL = 0.5
"""Issue 22: the default run's step ≤ 0.5× the bare Pinocchio calls."""

GOAL_QP = 1.5
"""Issue 22: the qp run on the actuated plant with the default limits (the README's example) ≤ 1.5×."""

GOAL_DAMPED = 0.6
"""Issue 22: the damped, weighted, Euler and paper-angle runs ≤ 0.6× the bare Pinocchio calls."""

GOAL_REFINE = 2.0
"""Issue 22: refine 2 ≤ 2× refine 0 (the default run's composed loop)."""
GOAL_PERTURBED = 1.1
"""Issue 22: noise, delay and a stuck joint ≤ 1.1× the same run without."""

GOAL_COLD_CPU = 10.0
"""Issue 22: the default ``dualmm simulate --no-plots --no-html`` on an empty cache ≤ 10 s of CPU."""

GOAL_WARM_CPU = 3.0
"""Issue 22: the same on a filled cache ≤ 3 s of CPU."""

GOAL_FIRST_QP_MORE = 10.0
"""Issue 22: the first qp run (``--solver qp``, after the default run filled the cache) ≤ 10 s of CPU
more than a warm run."""

PERTURBATION = {"noise": 1e-3, "delay_steps": 2, "stuck_joint": "arm1_joint2"}
"""The perturbed runs: noise on h [m, rad], a measurement delay [periods], a stuck joint (v[4])."""

WEIGHTS = np.r_[4.0, 4.0, 4.0, np.ones(8)]
"""The weighted run's M: the platform's three velocities 4× dearer than the arms' (the control step's)."""

STUCK_INDEX = 4
"""v[4]: ``arm1_joint2``, :data:`PERTURBATION`'s stuck joint, as an index into v."""

PAPER_STEPS = 600
"""The paper scenario: 30 s at T0 = 0.05 s."""

REPEATS = 150
"""Round-robin repeats of a full run (``benchmarks/run.py`` too): the loops run their 600 steps in
0.3–2 ms, and 15 repeats' medians moved by ±7 % between runs."""


def _cpu_compare(contenders: Mapping[str, Callable[[], object]], units: int, repeat: int) -> dict[str, Any]:
    """Per-unit process CPU time [µs] of each contender, timed round-robin after one warm-up call."""
    for function in contenders.values():
        function()
    samples: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(repeat):
        for name, function in contenders.items():
            start = time.process_time_ns()
            function()
            samples[name].append((time.process_time_ns() - start) / units / 1e3)
    return {
        name: {"min_us": min(values), "median_us": statistics.median(values), "repeats": repeat}
        for name, values in samples.items()
    }


def _default_run(
    robot: Robot,
    steps: int,
    solver: str = "min_norm",
    refine: int = 0,
    perturbed: bool = False,
    parts: tuple[np.ndarray | None, int, int | None] | None = None,
    integrator: str = "lie",
    angles: str = "spherical",
) -> tuple[compose.ComposedSteps, np.ndarray]:
    """The composed loop of the default run (paper scenario, actuated plant, min_norm; with
    ``solver="qp"`` the qp solver under the default limits, the README's example; ``"weighted"``
    with :data:`WEIGHTS`; ``perturbed``: with :data:`PERTURBATION`; ``parts``: with these (noise std
    (6,) or None, delay steps, stuck index or None) instead; ``integrator``, ``angles``: the plant's
    state update and the formation's angles), run once; (its steps, the configurations it visited)."""
    period = DEFAULT_PERIOD
    options = {"weights": WEIGHTS} if solver == "weighted" else {}
    controller = NumericalMethodsController(period, DEFAULT_GAINS, solver=solver, refine=refine, **options)
    task = FormationTask(robot, angles)
    plant = ActuatedPlant(integrator)
    h0 = Formation(robot, angles).coordinates(robot.home)
    rows = steps + 1
    Q, V, H = np.empty((rows, robot.nq)), np.zeros((rows, robot.nv)), np.empty((rows, 6))
    HD, P = paper(h0).sample(np.arange(rows + 1) * period), np.empty((rows, 7))
    Q[0] = robot.home
    plant.reset(robot, robot.home, period)
    limits = default_limits(robot) if solver == "qp" else None
    for limit in limits or []:
        limit.reset(np.zeros(robot.nv))
    options = compose.composable(task, controller, plant, limits, robot.nv)
    if options is None:
        raise RuntimeError(f"the default run with {solver} is not composable: dualmm.loop.compose changed")
    statuses = np.full(rows, HALTED, dtype="<U16")
    noise, delay, stuck = (
        (np.full(6, PERTURBATION["noise"]), PERTURBATION["delay_steps"], STUCK_INDEX)
        if perturbed
        else (None, 0, None)
    )
    if parts is not None:
        noise, delay, stuck = parts
    perturbation = Perturbation.of(
        rows=rows, dim=6, nv=robot.nv, noise_std=noise, seed=0, delay_steps=delay, stuck_index=stuck,
        predict_euler=False,
    )  # fmt: skip
    host = host_stages(
        robot, task, controller, limits or [], plant, series=(Q, V, H, HD, P), statuses=statuses,
        period=period, integrator=integrator, perturbation=perturbation,
    )  # fmt: skip
    steps_ = compose.compose(
        robot=robot, task=task, controller=controller, plant=plant, options=options,
        series=(Q, V, H, HD, P), statuses=statuses, period=period, kinematics="auto", host=host,
        perturbation=perturbation,
    )  # fmt: skip
    if not steps_.compiled:
        raise RuntimeError("the default run fell back to Pinocchio's kinematics")
    steps_.advance(0, rows)
    if steps_.host_steps:
        raise RuntimeError(f"{steps_.host_steps} steps of the default run were handed to the seams")
    return steps_, Q.copy()


def _qp_states(composed: compose.ComposedSteps) -> Callable[[], None]:
    """What rewinds a composed qp loop to its first step: the limits' v(k−1) and ω_w(k−1) at 0."""
    arguments = dict(zip(composed.names, composed.arguments, strict=True))
    states = [value for name, value in arguments.items() if name.startswith("limit_state")]

    def rewind() -> None:
        for state in states:
            state[:] = 0.0

    return rewind


def per_step(robot: Robot, steps: int, repeat: int) -> dict[str, Any]:
    """The composed loops (the default run, and the qp on the actuated plant with the default limits),
    ``simulate`` of each and the bare Pinocchio calls per step (process CPU time)."""
    composed, Q = _default_run(robot, steps)
    composed_qp, _ = _default_run(robot, steps, "qp")
    composed_damped, _ = _default_run(robot, steps, "damped")
    variants = {  # the same loop's source as the default run's: weights, Euler and angles are its arguments
        "composed_loop_weighted": _default_run(robot, steps, "weighted")[0],
        "composed_loop_euler": _default_run(robot, steps, integrator="euler")[0],
        "composed_loop_paper_angles": _default_run(robot, steps, angles="paper")[0],
    }
    composed_refine, _ = _default_run(robot, steps, refine=2)
    perturbed, _ = _default_run(robot, steps, perturbed=True)
    perturbed_qp, _ = _default_run(robot, steps, "qp", perturbed=True)
    perturbed_refine, _ = _default_run(robot, steps, refine=2, perturbed=True)
    rewind = _qp_states(composed_qp)
    rewind_perturbed = _qp_states(perturbed_qp)
    constrained = int(np.sum(composed_qp.solver_codes == 2)) if composed_qp.solver_codes is not None else 0
    rows = Q.shape[0]
    loop, arguments = composed.loop, composed.arguments
    loop_qp, arguments_qp = composed_qp.loop, composed_qp.arguments
    loop_damped, arguments_damped = composed_damped.loop, composed_damped.arguments
    loop_refine, arguments_refine = composed_refine.loop, composed_refine.arguments
    model, data = robot.model, robot.data
    frame1, frame2 = robot.tool_frame_ids
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def bare() -> None:
        for i in range(rows):
            pin.computeJointJacobians(model, data, Q[i])
            pin.updateFramePlacements(model, data)
            pin.getFrameJacobian(model, data, frame1, world)
            pin.getFrameJacobian(model, data, frame2, world)

    controller = NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS)
    controller_qp = NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS, solver="qp")
    trajectory = paper(Formation(robot).coordinates(robot.home))

    def whole() -> None:
        simulate(robot, controller, trajectory, duration=steps * DEFAULT_PERIOD, progress=False)

    def whole_qp() -> None:
        simulate(robot, controller_qp, trajectory, duration=steps * DEFAULT_PERIOD, progress=False)

    def qp() -> None:
        rewind()
        loop_qp.run(0, rows, *arguments_qp)

    def qp_perturbed() -> None:
        rewind_perturbed()
        perturbed_qp.loop.run(0, rows, *perturbed_qp.arguments)

    def whole_perturbed() -> None:
        simulate(
            robot, controller, trajectory, duration=steps * DEFAULT_PERIOD, progress=False, **PERTURBATION
        )

    def whole_qp_perturbed() -> None:
        simulate(
            robot, controller_qp, trajectory, duration=steps * DEFAULT_PERIOD, progress=False, **PERTURBATION
        )

    timings = _cpu_compare(
        {
            "bare_pinocchio": bare,
            "composed_loop": lambda: loop.run(0, rows, *arguments),
            "simulate": whole,
            "composed_loop_qp": qp,
            "simulate_qp": whole_qp,
            "composed_loop_damped": lambda: loop_damped.run(0, rows, *arguments_damped),
            **{name: functools.partial(v.loop.run, 0, rows, *v.arguments) for name, v in variants.items()},
            "composed_loop_refine2": lambda: loop_refine.run(0, rows, *arguments_refine),
            "composed_loop_perturbed": lambda: perturbed.loop.run(0, rows, *perturbed.arguments),
            "composed_loop_refine2_perturbed": lambda: perturbed_refine.loop.run(
                0, rows, *perturbed_refine.arguments
            ),
            "simulate_perturbed": whole_perturbed,
            "composed_loop_qp_perturbed": qp_perturbed,
            "simulate_qp_perturbed": whole_qp_perturbed,
        },
        rows,
        repeat,
    )
    reference = timings["bare_pinocchio"]["median_us"]
    return {
        "steps": rows,
        "qp_constrained_steps": constrained,
        "per_step_cpu_us": timings,
        "over_bare_pinocchio_median": {name: t["median_us"] / reference for name, t in timings.items()},
        "over_bare_pinocchio_min": {
            name: t["min_us"] / timings["bare_pinocchio"]["min_us"] for name, t in timings.items()
        },
        "perturbed_over_unperturbed_median": {
            name: timings[f"{name}_perturbed"]["median_us"] / timings[name]["median_us"]
            for name in (
                "composed_loop",
                "simulate",
                "composed_loop_qp",
                "simulate_qp",
                "composed_loop_refine2",
            )
        },
        "goal": GOAL,
        "goal_qp": GOAL_QP,
        "goal_damped": GOAL_DAMPED,
        "refine2_over_refine0_median": timings["composed_loop_refine2"]["median_us"]
        / timings["composed_loop"]["median_us"],
        "goal_refine": GOAL_REFINE,
        "goal_perturbed": GOAL_PERTURBED,
        "goal_cold_cpu_s": GOAL_COLD_CPU,
        "goal_warm_cpu_s": GOAL_WARM_CPU,
        "goal_first_qp_more_cpu_s": GOAL_FIRST_QP_MORE,
    }


_FIRST_CALL = textwrap.dedent(
    """
    import json, resource, sys, time
    from dualmm.loop import generated
    original = generated.first_call
    figures = {}

    def timed(loop, arguments):
        start = time.process_time()
        cached = loop.cached
        result = original(loop, arguments)
        figures.update(first_call_cpu_s=time.process_time() - start, cached_before=cached,
                       cache_hits=sum(loop.run.stats.cache_hits.values()),
                       cache_misses=sum(loop.run.stats.cache_misses.values()))
        return result

    generated.first_call = timed
    from dualmm.cli import main
    options = ["--duration", "1", "--no-plots", "--no-html", "--out", sys.argv[1], *sys.argv[2:]]
    code = main(["simulate", *options])
    usage = resource.getrusage(resource.RUSAGE_SELF)
    figures.update(exit=code, process_cpu_s=usage.ru_utime + usage.ru_stime)
    print(json.dumps(figures))
    """
)


COLD_RUNS = {"cold": (), "warm": (), "first_qp": ("--solver", "qp")}
"""The children of :func:`cold_start`, in order, on one cache: the default run compiles (``cold``),
then loads (``warm``), then the first qp run compiles what the qp loop adds (``first_qp``)."""


def cold_start() -> dict[str, Any]:
    """The children of :data:`COLD_RUNS` on one empty numba cache, in order."""
    runs = {}
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        environment = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for name, options in COLD_RUNS.items():
            completed = subprocess.run(
                [sys.executable, "-c", _FIRST_CALL, str(Path(out) / name), *options],
                env=environment, check=True, capture_output=True, text=True,
            )  # fmt: skip
            runs[name] = json.loads(completed.stdout.strip().splitlines()[-1])
            runs[name]["notice_printed"] = "compiling the control loop" in completed.stderr
    return runs


def run(robot: Robot, steps: int, repeat: int, *, cold: bool = True) -> dict[str, Any]:
    """Every figure of the section."""
    figures = per_step(robot, steps, repeat)
    if cold:
        figures["cold_start"] = cold_start()
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help=f"3 repeats (else {REPEATS})")
    parser.add_argument("--no-cold", action="store_true", help="without the cold-start children")
    arguments = parser.parse_args()
    figures = run(
        load_robot(visuals=False), PAPER_STEPS, 3 if arguments.quick else REPEATS, cold=not arguments.no_cold
    )
    print(json.dumps(figures, indent=2))
    ratio = figures["over_bare_pinocchio_median"]
    times = figures["per_step_cpu_us"]
    print(
        f"per step (CPU, median): bare Pinocchio {times['bare_pinocchio']['median_us']:.2f} µs, "
        f"composed loop {times['composed_loop']['median_us']:.3f} µs ({ratio['composed_loop']:.3f}× bare, "
        f"goal ≤ {GOAL}), simulate {times['simulate']['median_us']:.2f} µs ({ratio['simulate']:.2f}×)"
    )
    print(
        f"qp, actuated, default limits: composed loop {times['composed_loop_qp']['median_us']:.3f} µs "
        f"({ratio['composed_loop_qp']:.3f}× bare, goal ≤ {GOAL_QP}; daqp in "
        f"{figures['qp_constrained_steps']} of {figures['steps']} steps), simulate "
        f"{times['simulate_qp']['median_us']:.2f} µs ({ratio['simulate_qp']:.2f}×)"
    )
    print(
        f"damped, actuated: composed loop {times['composed_loop_damped']['median_us']:.3f} µs "
        f"({ratio['composed_loop_damped']:.3f}× bare, goal ≤ {GOAL_DAMPED})"
    )
    print(
        f"refine 2, actuated: composed loop {times['composed_loop_refine2']['median_us']:.3f} µs "
        f"({figures['refine2_over_refine0_median']:.2f}× refine 0, goal ≤ {GOAL_REFINE})"
    )
    print(
        f"noise + delay + stuck joint over the same run without (goal ≤ {GOAL_PERTURBED}): "
        + ", ".join(
            f"{name} {value:.3f}×" for name, value in figures["perturbed_over_unperturbed_median"].items()
        )
    )
    for name, entry in figures.get("cold_start", {}).items():
        print(
            f"{name} cache: loop's first call {entry['first_call_cpu_s']:.2f} s CPU (cache hits "
            f"{entry['cache_hits']}, misses {entry['cache_misses']}), whole process "
            f"{entry['process_cpu_s']:.2f} s CPU, notice "
            f"{'printed' if entry['notice_printed'] else 'not printed'}"
        )


if __name__ == "__main__":
    main()
