"""The runs of a batch that need the host: run again through :func:`dualmm.simulate`, whole.

Inside a batch there is no host to take a step only the loop of seams finishes (a qp step whose
daqp call at step 2 is not optimal — the solver's retry, recovery and clipping —, a bound check the
seams' ``VelocityBounds`` refuses, or any daqp step without daqp's C entry point: the composed
loop's code HOST, :mod:`dualmm.loop.qp_stages`). The compiled run stops there, before it changes
anything of step k; :func:`rerun` then runs the same run through :func:`dualmm.simulate` (which
takes step k on the seams and every other step on the same composed loop), so the run's row and
series are those of ``simulate`` by construction. The table says which runs that was
(``host_step``: the step k the compiled loop handed over, −1 for the others).

On the paper scenario and the too-fast line (1 m/s) with qp and the default limits no step goes to
the host (measured: 0 of 601 and 0 of 161 steps, W = 0.6 and 0.9, ideal and actuated plant):
rerunning is for the rare runs, not a second loop.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..control.controller import NumericalMethodsController
from ..core.lie import Integrator
from ..loop.simulation import HALTED, simulate
from ..model.actuators import Actuators
from ..model.robot import Robot
from ..plants import ActuatedPlant, IdealPlant
from ..results.result import Result
from ..trajectories import Trajectory
from ._kernels import summarize_into
from .result import STOP_CODES
from .variations import Variations

__all__ = ["rerun", "robot_with", "run_actuators", "summarize_result"]

FloatArray = npt.NDArray[np.float64]


def rerun(
    robot: Robot,
    actuators: Actuators | None,
    controller: NumericalMethodsController,
    trajectory: Trajectory,
    variations: Variations,
    run: int,
    q0: FloatArray,
    duration: float,
    plant: str,
    integrator: Integrator,
    angles: str,
) -> Result:
    """Run ``run`` of ``variations`` through :func:`dualmm.simulate`: the controller's solver with the
    run's gains and period, from its q0 (``q0``, the nominal q0 ⊕ its offset), its noise, seed, delay
    and stuck joint, on ``plant`` ("actuated": with ``actuators``, the run's, when not None)."""
    robot = robot_with(robot, actuators)
    own = NumericalMethodsController(
        float(variations.period[run]), variations.gains[run].copy(), solver=controller.solver
    )
    stuck = int(variations.stuck_index[run])
    noise = variations.noise[run]
    return simulate(
        robot, own, trajectory, q0=q0, duration=duration,
        plant=ActuatedPlant(integrator) if plant == "actuated" else IdealPlant(integrator),
        integrator=integrator, angles=angles, noise=noise.copy() if np.any(noise > 0.0) else 0.0,
        seed=int(variations.seed[run]), delay_steps=int(variations.delay_steps[run]),
        stuck_joint=None if stuck < 0 else stuck, progress=False,
    )  # fmt: skip


def robot_with(robot: Robot, actuators: Actuators | None) -> Robot:
    """``robot`` with other ``actuators`` (a shallow copy that shares its model and data, used on
    this thread only), or ``robot`` itself for None."""
    if actuators is None:
        return robot
    own = copy.copy(robot)
    own.actuators = actuators
    return own


def run_actuators(robot: Robot, variations: Variations, run: int) -> Actuators | None:
    """Run ``run``'s actuators: the robot's with the run's lags and limits; None when it has the
    robot's own."""
    own = robot.actuators
    joint_tau, wheel_tau = variations.joint_time_constant[run], variations.wheel_time_constant[run]
    acceleration = variations.joint_acceleration[run]
    if math.isnan(joint_tau) and math.isnan(wheel_tau) and math.isnan(acceleration):
        return None
    return Actuators(
        joint_acceleration=own.joint_acceleration
        if math.isnan(acceleration)
        else (None if math.isinf(acceleration) else float(acceleration)),
        wheel_acceleration=own.wheel_acceleration,
        joint_time_constant=own.joint_time_constant if math.isnan(joint_tau) else float(joint_tau),
        wheel_time_constant=own.wheel_time_constant if math.isnan(wheel_tau) else float(wheel_tau),
    )


def summarize_result(
    result: Result,
    gains: FloatArray,
    angle_rows: npt.NDArray[np.int64],
    joint_q: npt.NDArray[np.int64],
    limits: Sequence[FloatArray],
    wheel_matrix: FloatArray,
    max_wheel_speed: float,
    row: FloatArray,
) -> tuple[int, int]:
    """The run's table row into ``row`` (:func:`dualmm.batch._kernels.summarize_into` on its series,
    as the batch summarizes its own runs); (code, steps done): the steps before the row where the
    run halted (all of them for a completed run), the code of :data:`~dualmm.batch.result.STOP_CODES`
    of the error that stopped it."""
    halted = np.flatnonzero(result.solver_status == HALTED)
    done = int(halted[0]) if result.status != "completed" and halted.size else len(result.t)
    lower, upper, max_speed = limits
    summarize_into(
        done, result.q, result.v, result.h, result.hd, angle_rows, gains, joint_q, lower, upper,
        max_speed, wheel_matrix, max_wheel_speed, row,
    )  # fmt: skip
    if result.status == "completed":
        return 0, done
    for error, code in STOP_CODES.items():
        if f": {error}: " in result.reason:
            return code, done
    return STOP_CODES["DualmmError"], done
