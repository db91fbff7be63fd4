"""The cost of the Gauss–Newton refinement (issue 18) against the plain step, side by side.

Along the states of the paper scenario's refined run (min_norm, T0 = 0.05 s, W = 0.9), each
contender does, per state, what the closed loop does for the command: ``Configuration(robot, q)``
→ ``task.compute`` → ``controller.step`` (the plain step: Pinocchio plus the solve), with
``refine`` = 0, 1, 2, 3. The early stop is switched off (``refine_tolerance`` = 1e-300) so that N
refinements are N predictions, N kinematics evaluations and N solves at every state;
``default_tolerance`` times N = 3 with the default 1e-13, where the third correction is mostly
skipped (its evaluation is not).

The formation task with min_norm is the refinement's compiled case (``dualmm/control/_refinement_kernels.py``):
each refinement is ``pinocchio.computeJointJacobians`` at the prediction and one compiled call
(kinematics, h, J, the residual, the stop test, the minimum-norm solve, the next prediction); the
refined commands are the bits the seams (``Configuration`` + ``task.compute`` + a solver solve
per correction, the contender before) gave, so the law residuals below did not change.

``per_refinement_over_plain`` = (t(N) − t(0)) / N / t(0). Goal: ≤ 1.5 for N = 1.
``law_residual`` is the largest max_i |e_i(k+1) − W_i e_i(k)| of the run with each N (untimed).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from control_step import desired_formation
from timing import compare

from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.configuration import Configuration
from dualmm.loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD, simulate
from dualmm.model.robot import Robot
from dualmm.plants import IdealPlant
from dualmm.tasks import FormationTask
from dualmm.trajectories import SampledTrajectory

NO_EARLY_STOP = 1e-300
REFINEMENTS = (1, 2, 3)


def steps(
    robot: Robot, controller: NumericalMethodsController, visited: np.ndarray, hd: np.ndarray
) -> Callable[[], None]:
    """f(): the command at every visited state (K, nq): configuration, task, controller step."""
    task = FormationTask(robot)

    def run() -> None:
        for k in range(visited.shape[0]):
            configuration = Configuration(robot, visited[k])
            h, J = task.compute(configuration)
            controller.step(configuration, task, h, J, hd[k], hd[k + 1], None)

    return run


def run(robot: Robot, count: int, repeat: int, period: float = DEFAULT_PERIOD) -> dict[str, Any]:
    """Per-step times [µs] of the plain and refined commands, the cost per refinement and the
    law residual each N leaves (on a run of ``count`` periods)."""
    hd = desired_formation(robot, count, period)
    times = np.arange(count + 1) * period
    trajectory = SampledTrajectory(times, hd, name="paper")
    controllers = {
        f"refine_{n}": NumericalMethodsController(
            period, DEFAULT_GAINS, refine=n, refine_tolerance=NO_EARLY_STOP
        )
        for n in (0, *REFINEMENTS)
    }
    controllers["default_tolerance_3"] = NumericalMethodsController(period, DEFAULT_GAINS, refine=3)
    residuals = {}
    for name, controller in controllers.items():
        result = simulate(robot, controller, trajectory, duration=(count - 1) * period, plant=IdealPlant())
        residuals[name] = float(np.nanmax(result.extras["law_residual"]))
    visited = simulate(
        robot, controllers["refine_3"], trajectory, duration=(count - 1) * period, plant=IdealPlant()
    ).q
    timings = compare(
        {name: steps(robot, controller, visited, hd) for name, controller in controllers.items()},
        calls=visited.shape[0],
        repeat=repeat,
    )
    plain = timings["refine_0"].min_us
    return {
        "steps": int(visited.shape[0]),
        "period": period,
        "per_step": {name: t.as_dict() for name, t in timings.items()},
        "per_refinement_over_plain": {
            str(n): (timings[f"refine_{n}"].min_us - plain) / n / plain for n in REFINEMENTS
        },
        "law_residual": residuals,
    }
