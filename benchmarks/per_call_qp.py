"""The public per-call qp step under the default limits, three ways, in one process (session 18).

    python benchmarks/per_call_qp.py [repeats]

Along the paper scenario (600 steps, T0 = 0.05 s, W = 0.9), interleaved round-robin
(``timing.compare``), per-step minima against the bare Pinocchio calls on the visited states:

- ``combined``: ``control_step.closed_loop(robot, "qp", hd)``, the benchmark's step: ``Configuration``,
  ``FormationTask.compute``, one ``CombinedLimits(default_limits(robot))``, ``controller.command``
  (the qp's first step compiled), the limits' ``update``, ``robot.integrate``;
- ``separate``: ``Formation.task``, ``Configuration``, ``VelocityBounds.combine`` of the three limits'
  ``compute``, ``solver.velocity(controller.build(...))``, every limit's ``update``: the same
  velocities by the general path;
- ``separate_without_update``: the same without ``update``, so that the acceleration limits see
  v(k−1) = 0 at every step (what ``control_step.py`` measured before session 18: daqp in 524 of
  600 steps).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the working tree's dualmm

import numpy as np
from control_step import closed_loop, desired_formation
from jacobians import bare_pinocchio_calls
from timing import compare, loop

from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import VelocityBounds, default_limits
from dualmm.loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD
from dualmm.robots.loading import load_robot
from dualmm.tasks.formation import Formation

STEPS = 600


def separate(robot, hd, update: bool):  # type: ignore[no-untyped-def]
    """f(): the qp closed loop by the general path (the module docstring's ``separate``)."""
    formation, limits = Formation(robot), default_limits(robot)
    controller = NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS, solver="qp")

    def run() -> None:
        for limit in limits:
            limit.reset(np.zeros(robot.nv))
        q = robot.home
        for k in range(STEPS):
            h, J = formation.task(q)
            configuration = Configuration(robot, q)
            bounds = VelocityBounds.combine(
                [limit.compute(configuration, DEFAULT_PERIOD) for limit in limits]
            )
            v = controller.solver.velocity(controller.build(h, J, hd[k], hd[k + 1], bounds))
            if update:
                for limit in limits:
                    limit.update(v)
            q = robot.integrate(q, v, DEFAULT_PERIOD)

    return run


def main(repeats: int) -> None:
    robot = load_robot()
    hd = desired_formation(robot, STEPS)
    combined = closed_loop(robot, "qp", hd)
    visited = combined().copy()
    bare = bare_pinocchio_calls(robot)
    timings = compare(
        {
            "combined": combined,
            "separate": separate(robot, hd, True),
            "separate_without_update": separate(robot, hd, False),
            "bare_pinocchio": loop(lambda i: bare(visited[i]), STEPS),
        },
        calls=STEPS,
        repeat=repeats,
    )
    reference = timings["bare_pinocchio"].min_us
    for name, timing in timings.items():
        print(f"{name:24s} {timing.min_us:7.2f} µs a step  {timing.min_us / reference:6.2f}× bare")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 9)
