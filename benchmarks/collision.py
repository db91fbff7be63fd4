"""The cost of collision avoidance: the qp step with the damper rows against the qp step without them.

States: the qp closed loop of the paper scenario through the bundled ``pillar`` scene with the
carried object and every pair class checked (untimed), keeping the steps where 1 to 16 pairs give
rows. On each of these states, timed round-robin in one process:

- ``qp_step``: what a qp control period of the seam architecture does without collision rows —
  ``Configuration(robot, q)``, the formation task from it (``formation_task`` on its tool
  positions and Jacobians), ``robot.velocity_bounds(q, T0)``, ``controller.build`` and
  ``controller.solve``;
- ``qp_step_collision``: the same plus ``CollisionAvoidanceLimit.compute`` (broad phase, coal
  distances, rows) and ``VelocityBounds.combine``, the qp then solving with the rows;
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

from timing import compare

from dualmm.bounds import VelocityBounds
from dualmm.carried_object import CarriedObject
from dualmm.configuration import Configuration
from dualmm.controller import NumericalMethodsController
from dualmm.formation import Formation, formation_task
from dualmm.limits import CollisionAvoidanceLimit
from dualmm.robot import Robot, load_robot
from dualmm.scene import load_scene
from dualmm.simulation import DEFAULT_GAINS, DEFAULT_PERIOD
from dualmm.trajectories import paper

MAX_ACTIVE = 16
"""Largest number of rows of the states timed."""

GOAL_RATIO = 2.5
"""Goal: qp_step_collision / qp_step at most this."""


def states(
    robot: Robot, limit: CollisionAvoidanceLimit, steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q (K, nq), hd (K + 1, 6), rows per step (K,)) of the qp + collision closed loop through the pillar."""
    formation = Formation(robot)
    controller = NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS, solver="qp")
    hd = paper(formation.coordinates(robot.home)).sample(np.arange(steps + 1) * DEFAULT_PERIOD)
    qs, rows = np.empty((steps, robot.nq)), np.empty(steps, dtype=int)
    q = robot.home
    limit.reset(np.zeros(robot.nv))
    for k in range(steps):
        qs[k] = q
        collision = limit.compute(Configuration(robot, q), DEFAULT_PERIOD)
        rows[k] = collision.A.shape[0]
        bounds = VelocityBounds.combine([robot.velocity_bounds(q, DEFAULT_PERIOD), collision])
        h, J = formation.task(q)
        v = controller.solve(controller.build(h, J, hd[k], hd[k + 1], bounds)).v
        q = robot.integrate(q, v, DEFAULT_PERIOD)
        limit.update(v)
    return qs, hd, rows


def run(robot: Robot, steps: int, repeat: int) -> dict[str, Any]:
    """Ratios and per-step times [µs] on the states with 1 to 16 rows (``steps`` periods of the
    pillar run, at least the 400 that reach the pillar)."""
    carried = CarriedObject.between_tools(Configuration(robot, robot.home).p_tools)
    limit = CollisionAvoidanceLimit(robot, load_scene("pillar"), carried)
    qs, hd, rows = states(robot, limit, max(steps, 400))
    chosen = np.flatnonzero((rows >= 1) & (rows <= MAX_ACTIVE))
    formation = Formation(robot)
    controller = NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS, solver="qp")
    period = DEFAULT_PERIOD
    problems = {}
    for k in chosen:  # the two problems of each state, for the solver-only timings
        q = qs[k]
        h, J = formation.task(q)
        plain = robot.velocity_bounds(q, period)
        stacked = VelocityBounds.combine([plain, limit.compute(Configuration(robot, q), period)])
        problems[k] = (
            controller.build(h, J, hd[k], hd[k + 1], plain),
            controller.build(h, J, hd[k], hd[k + 1], stacked),
        )

    def task(configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        p, J = configuration.p_tools, configuration.J_tools
        return formation_task(p[0], p[1], J[0, :3], J[1, :3])

    def qp_step() -> None:
        for k in chosen:
            q = qs[k]
            h, J = task(Configuration(robot, q))
            controller.solve(controller.build(h, J, hd[k], hd[k + 1], robot.velocity_bounds(q, period)))

    def qp_step_collision() -> None:
        for k in chosen:
            q = qs[k]
            configuration = Configuration(robot, q)
            h, J = task(configuration)
            collision = limit.compute(configuration, period)
            bounds = VelocityBounds.combine([robot.velocity_bounds(q, period), collision])
            controller.solve(controller.build(h, J, hd[k], hd[k + 1], bounds))

    def solve() -> None:
        for k in chosen:
            controller.solve(problems[k][0])

    def solve_collision() -> None:
        for k in chosen:
            controller.solve(problems[k][1])

    timings = compare(
        {
            "qp_step": qp_step,
            "qp_step_collision": qp_step_collision,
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
