"""The cost of collision avoidance: the qp step with the damper rows against the qp step without them.

States: :func:`dualmm.loop.simulation.simulate` with the qp solver, the default limits and the collision
limit on the paper scenario through the bundled ``pillar`` scene, with the carried object and every
pair class checked (untimed), keeping the steps where 1 to 16 pairs give rows. On each of these
states, timed round-robin in one process, one period as the loop of ``simulate`` runs it:

- ``qp_step``: ``Configuration(robot, q)``, ``FormationTask.compute``, the default limits combined
  (``VelocityBounds.combine``), ``controller.step`` (the qp solver);
- ``qp_step_collision``: the same with ``CollisionAvoidanceLimit`` among the limits (broad phase,
  coal distances, rows), the qp then solving with the rows. Since the broad phase bounds each
  pair by the exact shapes (bounding spheres, core capsules, separating directions), coal runs on
  ≈ 6.9 pairs a state here (13.4 with the bounding capsules before), about as many as give rows;
  its distances come from ``pinocchio.computeDistance`` without the GJK warm start, the
  placements and results read over the C++ memory, the rows from one compiled call;
- ``collision_compute``: ``CollisionAvoidanceLimit.compute`` alone;
- ``solve`` / ``solve_collision``: the solver call alone on the two problems.

Goal: qp_step_collision ≤ 2.5 × qp_step.

Run alone: ``python benchmarks/collision.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the working tree, not an installed dualmm

from dualmm.robots.loading import load_robot
from timing import compare

from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import CollisionAvoidanceLimit, VelocityBounds, default_limits
from dualmm.loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD, simulate
from dualmm.model.robot import Robot
from dualmm.scene.carried_object import CarriedObject
from dualmm.scene.obstacles import load_scene
from dualmm.solvers import VelocityProblem
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper

MAX_ACTIVE = 16
"""Largest number of rows of the states timed."""

GOAL_RATIO = 2.5
"""Goal: qp_step_collision / qp_step at most this."""


def run(robot: Robot, steps: int, repeat: int) -> dict[str, Any]:
    """Ratios and per-step times [µs] on the states with 1 to 16 rows (``steps`` periods of the
    pillar run, at least the 400 that reach the pillar)."""
    period = DEFAULT_PERIOD
    carried = CarriedObject.between_tools(Configuration(robot, robot.home).p_tools)
    limit = CollisionAvoidanceLimit(robot, load_scene("pillar"), carried)
    plain_limits = default_limits(robot)
    all_limits = [*plain_limits, limit]
    controller = NumericalMethodsController(period, DEFAULT_GAINS, solver="qp")
    trajectory = paper(Formation(robot).coordinates(robot.home))
    duration = max(steps, 400) * period
    run_ = simulate(robot, controller, trajectory, duration=duration, limits=all_limits)
    qs = run_.q[:-1]
    hd = trajectory.sample(np.arange(len(qs) + 1) * period)
    rows = np.array([limit.compute(Configuration(robot, q), period).A.shape[0] for q in qs])
    chosen = np.flatnonzero((rows >= 1) & (rows <= MAX_ACTIVE)).tolist()
    task = FormationTask(robot)

    def step(k: int, limits: list[Any]) -> Any:
        configuration = Configuration(robot, qs[k])
        h, J = task.compute(configuration)
        bounds = VelocityBounds.combine([each.compute(configuration, period) for each in limits])
        return controller.step(configuration, task, h, J, hd[k], hd[k + 1], bounds)

    problems = {}
    for k in chosen:  # the two problems of each state, for the solver-only timings
        configuration = Configuration(robot, qs[k])
        h, J = task.compute(configuration)
        b = controller.build(h, J, hd[k], hd[k + 1]).b
        problems[k] = tuple(
            VelocityProblem(
                J, b, VelocityBounds.combine([each.compute(configuration, period) for each in group])
            )
            for group in (plain_limits, all_limits)
        )

    def qp_step() -> None:
        for k in chosen:
            step(k, plain_limits)

    def qp_step_collision() -> None:
        for k in chosen:
            step(k, all_limits)

    def collision_compute() -> None:
        for k in chosen:
            limit.compute(Configuration(robot, qs[k]), period)

    def solve() -> None:
        for k in chosen:
            controller.solver.solve(problems[k][0])

    def solve_collision() -> None:
        for k in chosen:
            controller.solver.solve(problems[k][1])

    timings = compare(
        {
            "qp_step": qp_step,
            "qp_step_collision": qp_step_collision,
            "collision_compute": collision_compute,
            "solve": solve,
            "solve_collision": solve_collision,
        },
        calls=len(chosen),
        repeat=repeat,
    )
    step_ratio = timings["qp_step_collision"].min_us / timings["qp_step"].min_us
    return {
        "states": len(chosen),
        "rows": {"median": float(np.median(rows[chosen])), "max": int(rows[chosen].max())},
        "pairs_checked": len(limit.collision_model.first),
        "timings": {name: timing.as_dict() for name, timing in timings.items()},
        "step_ratio": step_ratio,
        "solve_ratio": timings["solve_collision"].min_us / timings["solve"].min_us,
        "goal_ratio": GOAL_RATIO,
        "goal_met": bool(step_ratio <= GOAL_RATIO),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args(argv)
    results = run(load_robot(), 600, 3 if args.quick else 15)
    print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
