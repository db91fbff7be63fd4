"""The closed loop of Fig. 2: measure h(k), J(k), command v(k), integrate q(k+1).

At every instant t_k = k·T0 (T0 = ``controller.period``)::

    h(k), J(k) = Formation(robot, angles).task(q(k))              Eq. (4), (6)
    v(k)       = controller(h(k), J(k), hd(k), hd(k+1), bounds)    Eq. (10)–(11)
    q(k+1)     = robot.integrate(q(k), v(k), T0, integrator)       exact on SE(2) or Eq. (5) Euler

Perturbations for robustness studies: Gaussian measurement noise on h, a delay of the measured
state by a whole number of periods, and one joint stuck (its velocity forced to 0 whatever the
controller asks). A run never produces NaN: a failing solve (singular task, infeasible QP), a
singular formation or a non-finite state stops it, and the result keeps every step done so far.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from ._checks import as_array, choice, non_negative_int, positive_finite
from ._kernels import all_finite
from .angles import TASK_DIM, task_difference
from .errors import DualmmError, InvalidParameterError, UnknownFrameError
from .formation import Formation, check_angles
from .result import Result
from .robot import Robot
from .run_limits import MAX_DELAY_STEPS, MAX_NOISE_STD, MAX_SEED, check_period, check_run_size
from .solvers import STATUSES
from .trajectories import Trajectory

__all__ = ["DEFAULT_GAINS", "DEFAULT_PERIOD", "HALTED", "PROGRESS_MIN_STEPS", "simulate"]

DEFAULT_PERIOD = 0.05
"""Default control period T0 [s] of the command line and the examples (20 Hz)."""

DEFAULT_GAINS = 0.9
"""Default W = 0.9 I: the error shrinks by 10 % a period, time constant T0 / (1 − w) = 0.5 s."""

HALTED = "halted"
"""``solver_status`` of the row where a stopped run halted (v = 0, no solution)."""

PROGRESS_MIN_STEPS = 2000
"""Runs of at least this many steps show a progress bar when stderr is a terminal."""

Callback = Callable[[int, float, npt.NDArray[np.float64], npt.NDArray[np.float64]], Any]


def simulate(
    robot: Robot,
    controller: Any,
    trajectory: Trajectory,
    q0: npt.ArrayLike | None = None,
    duration: float | None = None,
    integrator: str = "lie",
    angles: str = "spherical",
    noise: float | npt.ArrayLike = 0.0,
    delay_steps: int = 0,
    stuck_joint: str | int | None = None,
    seed: int = 0,
    progress: bool | None = None,
    callback: Callback | None = None,
) -> Result:
    """Run the closed loop of Fig. 2 and record it.

    Args:
        robot: the robot (:func:`dualmm.robot.load_robot`).
        controller: a :class:`dualmm.controller.NumericalMethodsController`; its ``period`` is
            T0 [s]. A ``qp`` solver gets ``robot.velocity_bounds(q, T0)`` at every step.
        trajectory: the desired formation hd(t); the controller gets the exact hd(k), hd(k+1).
        q0: (nq,) start configuration; default ``robot.home``.
        duration: simulated time [s], rounded to a whole number of periods; default
            ``trajectory.duration``.
        integrator: ``"lie"`` (``pinocchio.integrate``, exact on SE(2)) or ``"euler"`` (the
            paper's forward Euler on Eq. (5)).
        angles: formation angle convention, ``"spherical"`` or ``"paper"``.
        noise: standard deviation of the Gaussian noise added to the measured h, a scalar or
            (6,) per coordinate [m, m, m, m, rad, rad]; the recorded h stays the true one.
        delay_steps: the controller sees the state (h, J and the bounds) of this many periods
            ago (the start state until then).
        stuck_joint: a joint name (e.g. ``"arm1_joint2"``) or an index into v whose velocity is
            forced to 0 after the controller's command.
        seed: seed of the noise generator.
        progress: show a tqdm progress bar; default when stderr is a terminal and the run has
            at least :data:`PROGRESS_MIN_STEPS` steps.
        callback: called as ``callback(k, t_k, q_k, v_k)`` after every step (e.g. a live viewer).

    Returns:
        The :class:`~dualmm.result.Result`: ``status`` ``"completed"``, or ``"stopped"`` with the
        ``reason``; a stopped run keeps every step before the failure, and the state where it
        stopped with v = 0 (the robot halts) when its formation could be measured.

    Raises:
        InvalidArrayError: q0 malformed.
        InvalidParameterError: bad duration, integrator, angles, noise (above
            :data:`~dualmm.run_limits.MAX_NOISE_STD`), delay, seed (not in [0, 2⁶³ − 1]) or
            stuck-joint index; a period below :data:`~dualmm.run_limits.MIN_PERIOD`; a run whose
            series would not fit in the memory available.
        UnknownFrameError: a stuck-joint name the robot does not have.
    """
    period = check_period("controller.period", controller.period)
    q0 = robot.check_configuration(robot.home if q0 is None else q0)
    duration = positive_finite("duration", trajectory.duration if duration is None else duration)
    choice("integrator", integrator, ("lie", "euler"))
    formation = Formation(robot, check_angles(angles))
    noise_std = _noise(noise)
    delay_steps = _delay(delay_steps)
    stuck_index = None if stuck_joint is None else _velocity_index(robot, stuck_joint)
    uses_bounds = _uses_bounds(controller)
    rng = np.random.default_rng(non_negative_int("seed", seed, MAX_SEED))

    n_rows = check_run_size(duration, period, robot.nq, robot.nv)  # K states, K − 1 steps; fits in memory
    hd = trajectory.sample(np.arange(n_rows + 1) * period)  # (K + 1, 6): hd(k) and hd(k+1)
    Q = np.empty((n_rows, robot.nq))
    V = np.zeros((n_rows, robot.nv))
    H = np.empty((n_rows, TASK_DIM))
    statuses = np.full(n_rows, HALTED, dtype=f"<U{max(map(len, [*STATUSES, HALTED]))}")
    history: deque[tuple[Any, ...]] = deque(maxlen=delay_steps + 1)
    bar = _progress_bar(n_rows, progress)
    bar_stride = max(1, n_rows // 200)

    rows, status, reason = 0, "completed", ""
    q_k = q0
    start = time.perf_counter()
    for k in range(n_rows):
        t_k = k * period
        try:
            h_k, J_k = formation.task(q_k)
            Q[k], H[k] = q_k, h_k
            rows = k + 1  # the state is recorded; v(k) = 0 unless the command succeeds
            history.append((h_k, J_k, q_k))
            h_seen, J_seen, q_seen = history[0]
            if noise_std is not None:
                h_seen = h_seen + noise_std * rng.standard_normal(TASK_DIM)
            bounds = robot.velocity_bounds(q_seen, period) if uses_bounds else None
            solution = controller.solve(controller.build(h_seen, J_seen, hd[k], hd[k + 1], bounds=bounds))
            v_k = solution.v
            if stuck_index is not None:
                v_k = np.array(v_k, dtype=np.float64)
                v_k[stuck_index] = 0.0
            if not all_finite(np.asarray(v_k, dtype=np.float64).ravel()):
                raise _NonFinite(f"the command v is not finite: {np.asarray(v_k)!r}")
            V[k], statuses[k] = v_k, solution.status
            if k + 1 < n_rows:
                q_k = robot.integrate(q_k, v_k, period, method=integrator)
        except (DualmmError, _NonFinite) as exc:
            status = "stopped"
            reason = f"t = {t_k:.6g} s (step {k}): {type(exc).__name__}: {exc}"
            break
        if callback is not None:
            callback(k, t_k, Q[k], V[k])
        if bar is not None and k % bar_stride == 0:
            bar.update(min(bar_stride, n_rows - bar.n))
    wall_time = time.perf_counter() - start
    if bar is not None:
        bar.close()
    parameters = {
        "period": period,
        "duration": (n_rows - 1) * period,
        "gains": _controller_attribute(controller, "gains"),
        "solver": _solver_name(controller),
        "angles": formation.angles,
        "integrator": integrator,
        "trajectory": {"name": trajectory.name, **trajectory.parameters},
        "robot": {"name": robot.name, "urdf": str(robot.urdf_path), "tools": list(robot.tools)},
        "perturbations": {
            "noise": None if noise_std is None else noise_std.tolist(),
            "delay_steps": delay_steps,
            "stuck_joint": stuck_joint,
            "seed": seed,
        },
        "q0": q0.tolist(),
    }
    series = (Q[:rows], V[:rows], H[:rows], hd[:rows], statuses[:rows])
    return _record(robot, *series, parameters, status, reason, wall_time)


class _NonFinite(Exception):
    """Internal: the loop produced a non-finite value."""


def _record(
    robot: Robot,
    Q: npt.NDArray[np.float64],
    V: npt.NDArray[np.float64],
    H: npt.NDArray[np.float64],
    hd: npt.NDArray[np.float64],
    solver_status: npt.NDArray[np.str_],
    parameters: dict[str, Any],
    status: str,
    reason: str,
    wall_time: float,
) -> Result:
    """Assemble the Result from the recorded rows (K, ·) and the run's settings."""
    rows = Q.shape[0]
    wheels = np.zeros((rows, 4)) if robot.base is None else robot.base.wheel_speeds(V[:, :3])
    joints = robot.joint_positions(Q).reshape(rows, robot.nv - 3)  # all rows in one call
    lower, upper, max_speed = robot.joint_limits()
    limits = {
        "joint_names": _joint_names(robot),
        "lower": lower.tolist(),
        "upper": upper.tolist(),
        "max_speed": max_speed.tolist(),
        "max_wheel_speed": None if robot.base is None else float(robot.base.max_wheel_speed),
        "platform_speed": np.asarray(robot.platform_speed_limits).tolist(),
    }
    return Result(
        t=np.arange(rows) * parameters["period"],
        q=Q,
        v=V,
        h=H,
        hd=hd,
        e=task_difference(hd, H),
        wheels=wheels,
        joints=joints,
        solver_status=solver_status,
        parameters=parameters,
        limits=limits,
        status=status,
        reason=reason,
        wall_time=wall_time,
    )


# --- argument checks -------------------------------------------------------------------------


def _noise(noise: float | npt.ArrayLike) -> npt.NDArray[np.float64] | None:
    """(6,) noise standard deviations from a scalar or (6,), or None for no noise."""
    std = as_array("noise", noise, np.shape(noise))
    if std.ndim > 1 or std.size not in (1, TASK_DIM) or np.any(std < 0.0) or np.any(std > MAX_NOISE_STD):
        raise InvalidParameterError(
            f"noise must be a standard deviation in [0, {MAX_NOISE_STD:g}] "
            f"(dualmm.run_limits.MAX_NOISE_STD), scalar or (6,); got {noise!r}"
        )
    return np.broadcast_to(std, (TASK_DIM,)).copy() if np.any(std > 0.0) else None


def _delay(delay_steps: Any) -> int:
    return non_negative_int("delay_steps (periods)", delay_steps, MAX_DELAY_STEPS)


def _joint_names(robot: Robot) -> list[str]:
    """Names of the one-DOF joints, in the order of v[3:]."""
    model = robot.model
    joints = sorted(range(2, model.njoints), key=lambda j: model.joints[j].idx_v)
    return [model.names[j] for j in joints]


def _velocity_index(robot: Robot, joint: str | int) -> int:
    """Index into v of a joint given by name or index."""
    if isinstance(joint, str):
        names = _joint_names(robot)
        if joint not in names:
            raise UnknownFrameError(
                f"unknown joint {joint!r} for stuck_joint; the robot has: {', '.join(names)}"
            )
        return 3 + names.index(joint)
    if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 0 <= joint < robot.nv:
        raise InvalidParameterError(
            f"stuck_joint must be a joint name or an index in [0, {robot.nv}); got {joint!r}"
        )
    return int(joint)


def _solver_name(controller: Any) -> str | None:
    solver = getattr(controller, "solver", None)
    if solver is None or isinstance(solver, str):
        return solver
    return str(getattr(solver, "name", type(solver).__name__))


def _uses_bounds(controller: Any) -> bool:
    """True if the controller's solver enforces velocity bounds (the ``qp`` solver)."""
    return bool(getattr(controller.solver, "enforces_bounds", False))


def _controller_attribute(controller: Any, name: str) -> Any:
    value = getattr(controller, name, None)
    return np.asarray(value).tolist() if value is not None else None


def _progress_bar(total: int, progress: bool | None) -> Any:
    if progress is None:
        progress = total >= PROGRESS_MIN_STEPS and sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="simulate", leave=False)
