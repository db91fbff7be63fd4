"""Simulation throughput: ``simulate`` on the paper scenario with its logging, and cost per step vs length.

Each run is the whole ``simulate`` call (checks, the closed loop, the Result record with wheel
speeds and joint angles), min_norm solver, T0 = ``DEFAULT_PERIOD``, the paper trajectory stretched
to the run's length so every run makes the same motion. ``per_step`` for each length should stay
flat (a linear total cost); ``growth`` is per-step time at the longest run over the shortest.
"""

from __future__ import annotations

from typing import Any

from timing import compare

from dualmm.control.controller import NumericalMethodsController
from dualmm.loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD, simulate
from dualmm.model.robot import Robot
from dualmm.plants import IdealPlant
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper


def run(robot: Robot, lengths: tuple[int, ...], repeat: int, solver: str = "min_norm") -> dict[str, Any]:
    """Per-step times [µs] and steps/s of ``simulate`` runs of each length (steps)."""
    h0 = Formation(robot).coordinates(robot.home)
    controller = NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS, solver=solver)
    statuses = {}

    def simulation(steps: int):
        duration = steps * DEFAULT_PERIOD
        trajectory = paper(h0, duration=duration)

        def run_once() -> None:
            result = simulate(  # the paper's loop: the ideal plant (v_ref = v)
                robot, controller, trajectory, duration=duration, progress=False, plant=IdealPlant()
            )
            statuses[steps] = (result.status, result.t.shape[0])

        return run_once

    timings = compare(
        {str(steps): simulation(steps) for steps in lengths},
        calls={str(steps): steps for steps in lengths},
        repeat=repeat,
    )
    per_step = {name: t.as_dict() for name, t in timings.items()}
    shortest, longest = str(min(lengths)), str(max(lengths))
    return {
        "solver": solver,
        "period": DEFAULT_PERIOD,
        "lengths": list(lengths),
        "status": {str(steps): status for steps, (status, _) in statuses.items()},
        "per_step": per_step,
        "steps_per_second": {name: 1e6 / t.min_us for name, t in timings.items()},
        "growth": timings[longest].min_us / timings[shortest].min_us,
    }
