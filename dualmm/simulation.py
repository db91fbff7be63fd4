"""The closed loop of Fig. 2: measure the task, command v(k), move the robot, record.

:func:`simulate` validates everything once, then runs each period t_k = k·T0 (T0 =
``controller.period``) as::

    configuration = Configuration(robot, q(k))                      forward kinematics, tool Jacobians
    h(k), J(k)    = task.compute(configuration)                     Eq. (4), (6) for the formation
    bounds        = ∩ limit.compute(configuration, T0)               only if controller.uses_limits
    v(k)          = controller.step(…, h(k), J(k), hd(k), hd(k+1), bounds)   Eq. (10)–(11)
    q(k+1), v     = plant.step(q(k), v(k), T0)                      exact on SE(2) or Eq. (5) Euler

Per step only what can go wrong at run time is checked: a finite state (the configuration), a
regular task, a finite command. Perturbations for robustness studies: Gaussian measurement noise
on h, a delay of the measured state by a whole number of periods (the limits are then computed at
the configuration predicted from the delayed one by the commands sent since), and one joint stuck
(its velocity forced to 0 whatever the controller asks). A run never produces NaN: a failing step
stops it, and the result keeps every step done so far; Ctrl-C does the same, with the status
``"interrupted"``.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._checks import as_array, positive_finite
from ._compile import all_finite
from .configuration import Configuration
from .controller import Controller, DescribedController
from .errors import DualmmError, InvalidParameterError, UnknownFrameError
from .grasp import RelativePoseRecorder
from .held_rows import with_held_rows
from .limits import Limit, VelocityBounds, default_limits
from .plants import IdealPlant, Integrator, Plant, check_integrator, integrate
from .result import Result
from .robot import Robot
from .solvers import STATUSES
from .tasks import FormationTask, Task, check_angles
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
    controller: Controller,
    trajectory: Trajectory,
    q0: npt.ArrayLike | None = None,
    duration: float | None = None,
    *,
    task: Task | None = None,
    limits: Sequence[Limit] | None = None,
    plant: Plant | None = None,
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
        controller: a :class:`~dualmm.controller.Controller`, e.g.
            :class:`~dualmm.controller.NumericalMethodsController`; its ``period`` is T0 [s].
        trajectory: the desired task value hd(t), of the task's ``dim``; the controller gets the
            exact hd(k), hd(k+1). A trajectory of the leading rows of a
            :class:`~dualmm.tasks.TaskStack` (e.g. a formation trajectory for
            ``TaskStack([FormationTask, ObjectTwistTask])``) has the other rows held at their
            value at q0 (:func:`dualmm.held_rows.with_held_rows`: "keep the grasp").
        q0: (nq,) start configuration; default ``robot.home``.
        duration: simulated time [s], rounded to a whole number of periods; default
            ``trajectory.duration``.
        task: what the controller tracks; default ``FormationTask(robot, angles)``.
        limits: the limits a controller that uses limits (``uses_limits``, the qp solver) gets
            at every step, intersected; default :func:`dualmm.limits.default_limits`.
        plant: what the robot does with the command; default ``IdealPlant(integrator)``.
        integrator: ``"lie"`` (``pinocchio.integrate``, exact on SE(2)) or ``"euler"`` (the
            paper's forward Euler on Eq. (5)): the default plant's, and the model the limits'
            prediction under a delay integrates with.
        angles: the default formation task's angle convention, ``"spherical"`` or ``"paper"``.
        noise: standard deviation of the Gaussian noise added to the measured h, a scalar or
            (dim,) per row (e.g. [m, m, m, m, rad, rad]); the recorded h stays the true one.
        delay_steps: the controller sees the task value and Jacobian of this many periods ago
            (the start state until then). The limits are computed at the configuration
            predicted from that delayed one by integrating the commands sent since, so that
            they hold at the true state.
        stuck_joint: a joint name (e.g. ``"arm1_joint2"``) or an index into v whose velocity is
            forced to 0 after the controller's command (a fault the controller does not know of).
        seed: seed of the noise generator.
        progress: show a tqdm progress bar; default when stderr is a terminal and the run has
            at least :data:`PROGRESS_MIN_STEPS` steps.
        callback: called as ``callback(k, t_k, q_k, v_k)`` after every step (e.g. a live viewer).

    Returns:
        The :class:`~dualmm.result.Result`, with the tools' relative pose T1⁻¹T2 in
        ``extras["tool_relative_pose"]`` (K, 7) (:mod:`dualmm.grasp`): ``status``
        ``"completed"``; ``"stopped"`` with the ``reason`` when a step failed (singular task or
        J, infeasible problem, non-finite state or command); or ``"interrupted"`` when Ctrl-C
        (KeyboardInterrupt) arrived during the run. A stopped or interrupted run keeps every
        step before, and the state where it ended with v = 0 when its task value could be
        measured.

    Raises:
        InvalidArrayError: q0 malformed.
        InvalidParameterError: a robot, controller, trajectory, task, limit or plant of the wrong
            kind; a trajectory of another dim than the task; gains that do not fit the task; bad
            duration, integrator, angles, noise, delay or stuck-joint index.
        UnknownFrameError: a stuck-joint name the robot does not have.
    """
    _expect("robot", robot, Robot)
    if not isinstance(controller, Controller):
        raise InvalidParameterError(
            "controller must have period, uses_limits and step() (dualmm.controller.Controller); "
            f"got {controller!r}"
        )
    _expect("trajectory", trajectory, Trajectory)
    period = positive_finite("controller.period", controller.period)
    q0 = robot.check_configuration(robot.home if q0 is None else q0).copy()
    duration = positive_finite("duration", trajectory.duration if duration is None else duration)
    model_integrator = check_integrator("integrator", integrator)
    task = FormationTask(robot, check_angles(angles)) if task is None else _expect("task", task, Task)
    if trajectory.dim != task.dim:  # rows of a stack the trajectory lacks: held at their start value
        trajectory = with_held_rows(trajectory, task, Configuration(robot, q0))
    settings = controller.settings(task) if isinstance(controller, DescribedController) else {}
    uses_limits = bool(controller.uses_limits)
    limits = list(default_limits(robot) if limits is None else limits)
    for limit in limits:
        _expect("limits[i]", limit, Limit)
    plant = IdealPlant(model_integrator) if plant is None else _expect("plant", plant, Plant)
    noise_std = _noise(noise, task.dim)
    delay_steps = _delay(delay_steps)
    stuck_index = None if stuck_joint is None else _velocity_index(robot, stuck_joint)
    rng = np.random.default_rng(seed)

    n_rows = max(1, round(duration / period)) + 1  # K states, K − 1 steps
    hd = trajectory.sample(np.arange(n_rows + 1) * period)  # (K + 1, dim): hd(k) and hd(k+1)
    Q = np.empty((n_rows, robot.nq))
    V = np.zeros((n_rows, robot.nv))
    H = np.empty((n_rows, task.dim))
    statuses = np.full(n_rows, HALTED, dtype=f"<U{max(map(len, [*STATUSES, HALTED]))}")
    measured: deque[tuple[Configuration, npt.NDArray[np.float64], npt.NDArray[np.float64]]] = deque(
        maxlen=delay_steps + 1
    )
    sent: deque[npt.NDArray[np.float64]] = deque(maxlen=delay_steps)  # commands since measured[0]
    bar = _progress_bar(n_rows, progress)
    bar_stride = max(1, n_rows // 200)
    relative_pose = RelativePoseRecorder(n_rows)  # the grasp stress of every run

    plant.reset(robot, q0, period)
    for limit in limits:
        limit.reset(np.zeros(robot.nv))
    rows, status, reason = 0, "completed", ""
    q_k = q0
    start = time.perf_counter()
    k = 0
    try:
        for k in range(n_rows):
            t_k = k * period
            try:
                configuration = Configuration(robot, q_k)  # the finite-state check of the step
                h_k, J_k = task.compute(configuration)
                Q[k], H[k] = q_k, h_k
                relative_pose.record(k, configuration)
                rows = k + 1  # the state is recorded; v(k) = 0 unless the command succeeds
                measured.append((configuration, h_k, J_k))
                configuration_seen, h_seen, J_seen = measured[0]
                if noise_std is not None:
                    h_seen = h_seen + noise_std * rng.standard_normal(task.dim)
                bounds = None
                if uses_limits:
                    at = (
                        configuration
                        if not sent
                        else _predicted(robot, configuration_seen, sent, period, model_integrator)
                    )
                    bounds = VelocityBounds.combine([limit.compute(at, period) for limit in limits])
                solution = controller.step(configuration_seen, task, h_seen, J_seen, hd[k], hd[k + 1], bounds)
                v_k = solution.v
                if delay_steps:
                    sent.append(v_k)
                if stuck_index is not None:
                    v_k = np.array(v_k, dtype=np.float64)
                    v_k[stuck_index] = 0.0
                if not all_finite(np.asarray(v_k, dtype=np.float64).ravel()):
                    raise _NonFinite(f"the command v is not finite: {np.asarray(v_k)!r}")
                V[k], statuses[k] = v_k, solution.status
                if k + 1 < n_rows:
                    q_k, v_applied = plant.step(q_k, V[k].copy(), period)
                    V[k] = v_applied
                    for limit in limits:
                        limit.update(v_applied)
            except (DualmmError, _NonFinite) as exc:
                status = "stopped"
                reason = f"t = {t_k:.6g} s (step {k}): {type(exc).__name__}: {exc}"
                break
            if callback is not None:
                callback(k, t_k, Q[k], V[k])
            if bar is not None and k % bar_stride == 0:
                bar.update(min(bar_stride, n_rows - bar.n))
    except KeyboardInterrupt:  # Ctrl-C: keep what was done, say where it ended
        status = "interrupted"
        reason = f"t = {k * period:.6g} s (step {k}): interrupted by the user (KeyboardInterrupt)"
    finally:
        if bar is not None:
            bar.close()
    wall_time = time.perf_counter() - start
    parameters = {
        "period": period,
        "duration": (n_rows - 1) * period,
        "gains": settings.get("gains"),
        "solver": settings.get("solver"),
        "angles": task.angles if isinstance(task, FormationTask) else None,
        "integrator": integrator,
        "trajectory": {"name": trajectory.name, **trajectory.parameters},
        "robot": {"name": robot.name, "urdf": str(robot.urdf_path), "tools": list(robot.tools)},
        "task": {
            "name": type(task).__name__,
            "labels": list(task.labels),
            "units": list(task.units),
            "angle_rows": list(task.angle_rows),
        },
        "controller": repr(controller),
        "plant": repr(plant),
        "limits": [repr(limit) for limit in limits] if uses_limits else [],
        "perturbations": {
            "noise": None if noise_std is None else noise_std.tolist(),
            "delay_steps": delay_steps,
            "stuck_joint": stuck_joint,
            "seed": seed,
        },
        "q0": q0.tolist(),
    }
    series = (Q[:rows], V[:rows], H[:rows], hd[:rows], statuses[:rows])
    extras = {**plant.records(), **relative_pose.records(rows)}
    return _record(robot, task, *series, parameters, status, reason, wall_time, extras)


class _NonFinite(Exception):
    """Internal: the loop produced a non-finite value."""


def _predicted(
    robot: Robot,
    measured: Configuration,
    commands: deque[npt.NDArray[np.float64]],
    period: float,
    integrator: Integrator,
) -> Configuration:
    """The configuration reached from a measured one by the commands sent since (one a period)."""
    q = measured.q
    for v in commands:
        q = integrate(robot.model, q, v, period, integrator)
    return Configuration(robot, q)


def _record(
    robot: Robot,
    task: Task,
    Q: npt.NDArray[np.float64],
    V: npt.NDArray[np.float64],
    H: npt.NDArray[np.float64],
    hd: npt.NDArray[np.float64],
    solver_status: npt.NDArray[np.str_],
    parameters: dict[str, Any],
    status: str,
    reason: str,
    wall_time: float,
    extras: dict[str, npt.NDArray[Any]],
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
        e=task.difference(hd, H),
        wheels=wheels,
        joints=joints,
        solver_status=solver_status,
        parameters=parameters,
        limits=limits,
        status=status,
        reason=reason,
        wall_time=wall_time,
        extras=extras,
    )


# --- argument checks -------------------------------------------------------------------------


def _expect(name: str, value: Any, kind: type) -> Any:
    """``value`` if it is a ``kind``, else InvalidParameterError."""
    if not isinstance(value, kind):
        raise InvalidParameterError(f"{name} must be a {kind.__module__}.{kind.__name__}; got {value!r}")
    return value


def _noise(noise: float | npt.ArrayLike, dim: int) -> npt.NDArray[np.float64] | None:
    """(dim,) noise standard deviations from a scalar or (dim,), or None for no noise."""
    std = as_array("noise", noise, np.shape(noise))
    if std.ndim > 1 or std.size not in (1, dim) or np.any(std < 0.0):
        raise InvalidParameterError(
            f"noise must be a standard deviation ≥ 0, scalar or ({dim},) (one per task row); got {noise!r}"
        )
    return np.broadcast_to(std, (dim,)).copy() if np.any(std > 0.0) else None


def _delay(delay_steps: Any) -> int:
    if isinstance(delay_steps, bool) or not isinstance(delay_steps, (int, np.integer)) or delay_steps < 0:
        raise InvalidParameterError(f"delay_steps must be an integer ≥ 0 (periods); got {delay_steps!r}")
    return int(delay_steps)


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


def _progress_bar(total: int, progress: bool | None) -> Any:
    if progress is None:
        progress = total >= PROGRESS_MIN_STEPS and sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="simulate", leave=False)
