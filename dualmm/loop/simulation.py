"""The closed loop of Fig. 2: measure the task, command v(k), move the robot, record.

:func:`simulate` validates everything once, then runs each period t_k = k·T0 (T0 =
``controller.period``) as::

    configuration = Configuration(robot, q(k))                      forward kinematics, tool Jacobians
    h(k), J(k)    = task.compute(configuration)                     Eq. (4), (6) for the formation
    bounds        = ∩ limit.compute(configuration, T0)               only if controller.uses_limits
    v(k)          = controller.step(…, h(k), J(k), hd(k), hd(k+1), bounds)   Eq. (10)–(11)
    q(k+1), v     = plant.step(q(k), v(k), T0)                      exact on SE(2) or Eq. (5) Euler

Those are the seams' per-call APIs; one driver (:class:`dualmm.loop.driver.ComposedSteps`) runs the
stages of the run: compiled, a chunk of steps in one call, where every stage has a kernel
(:mod:`dualmm.loop.compose`), else the host stages of :mod:`dualmm.loop.host_stages`, which call
exactly the lines above. Per step only what can go wrong at run time is checked: a finite state (the
configuration), a regular task, a finite command. Perturbations for robustness studies: Gaussian
measurement noise on h, a delay of the measured state by a whole number of periods (the limits are
then computed at the configuration predicted from the delayed one by the commands sent since), and
one joint stuck (its velocity forced to 0 whatever the controller asks). A run never produces NaN: a
failing step stops it, and the result keeps every step done so far; Ctrl-C does the same, with the
status ``"interrupted"``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from ..control.controller import (
    Controller,
    DescribedController,
    PlantFollowingController,
)
from ..control.refinement import law_residual
from ..core.checks import as_array, choice, non_negative_int, positive_finite
from ..core.run_limits import MAX_DELAY_STEPS, MAX_NOISE_STD, MAX_SEED, check_period, check_run_size
from ..errors import DualmmError, InvalidParameterError, UnknownJointError
from ..kinematics.configuration import Configuration
from ..limits import Limit, default_limits
from ..model.model_error import ModelError
from ..model.robot import Robot
from ..plants import ActuatedPlant, IdealPlant, Plant, check_integrator
from ..results.grasp import TOOL_RELATIVE_POSE
from ..results.result import Result
from ..solvers import STATUSES
from ..tasks import FormationTask, Task, check_angles
from ..trajectories import Trajectory
from .compose import KINEMATICS, KinematicsChoice, composable, compose
from .held_rows import leading_formation, with_held_rows
from .host_stages import host_stages
from .mismatch import Mismatch, check_mismatch
from .perturbation import Perturbation
from .run_checks import check_run
from .steps import NonFinite, Steps

__all__ = ["CHUNK_SECONDS", "DEFAULT_GAINS", "DEFAULT_PERIOD", "HALTED", "PROGRESS_MIN_STEPS", "simulate"]

DEFAULT_PERIOD = 0.05
"""Default control period T0 [s] of the command line and the examples (20 Hz)."""

DEFAULT_GAINS = 0.9
"""Default W = 0.9 I: the error shrinks by 10 % a period, time constant T0 / (1 − w) = 0.5 s."""

HALTED = "halted"
"""``solver_status`` of the row where a stopped run halted (v = 0, no solution)."""

PROGRESS_MIN_STEPS = 2000
"""Runs of at least this many steps show a progress bar when stderr is a terminal."""

CHUNK_SECONDS = 0.1
"""About how long one call of the steps lasts (a composed loop runs a chunk of steps a call): the
delay of Ctrl-C and the progress bar's period."""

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
    kinematics: KinematicsChoice = "auto",
    model_error: ModelError | None = None,
) -> Result:
    """Run the closed loop of Fig. 2 and record it.

    Args:
        robot: the robot (:func:`dualmm.robots.loading.load_robot`).
        controller: a :class:`~dualmm.control.controller.Controller`, e.g.
            :class:`~dualmm.control.controller.NumericalMethodsController`; its ``period`` is T0 [s].
        trajectory: the desired task value hd(t), of the task's ``dim``; the controller gets the
            exact hd(k), hd(k+1). A trajectory of the leading rows of a
            :class:`~dualmm.tasks.TaskStack` (e.g. a formation trajectory for
            ``TaskStack([FormationTask, ObjectTwistTask])``) has the other rows held at their
            value at q0 (:func:`dualmm.loop.held_rows.with_held_rows`: "keep the grasp").
        q0: (nq,) start configuration; default ``robot.home``.
        duration: simulated time [s], rounded to a whole number of periods; default
            ``trajectory.duration``.
        task: what the controller tracks; default ``FormationTask(robot, angles)``.
        limits: the limits a controller that uses limits (``uses_limits``, the qp solver) gets
            at every step, intersected; default :func:`dualmm.limits.default_limits`.
        plant: what the robot does with the command; default ``ActuatedPlant(integrator)``
            (the robot's speed, acceleration and position limits applied to the command;
            ``IdealPlant(integrator)`` moves the robot exactly as commanded, the paper's). The
            plant owns the state: each step starts from the q its previous step returned. Its
            ``records()`` (one row per recorded state, row 0 at reset) go into ``Result.extras``,
            cut to the result's rows.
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
        kinematics: ``"auto"``: a run whose every stage compiles (the formation task or a stack
            of it and the grasp tasks, with priorities for min_norm, weighted, damped and qp, a
            minimum-norm or the damped solver without limits or the qp solver with the default
            limits, the ideal or actuated plant, refined or not except with qp; noise, delay and a
            stuck joint as its stages, refined or not) runs as the composed loop
            (:mod:`dualmm.loop.compose`) with the compiled kinematics
            (:mod:`dualmm.kinematics.compiled`, checked against Pinocchio at q0)
            where they cover the robot's joints; ``"compiled"`` requires that; ``"pinocchio"``
            keeps Pinocchio's kinematics. Every run has one driver
            (:class:`dualmm.loop.driver.ComposedSteps`): a run that does not compile whole runs
            every step through its host stages (:mod:`dualmm.loop.host_stages`: Pinocchio, the
            task's, limits', controller's and plant's own calls). ``parameters["kinematics"]`` says
            which kinematics ran (``"compiled"`` or ``"pinocchio"``), ``parameters["stages"]`` the
            stages of a step (``"compiled"``: the compiled stages, empty when none; ``"host"``: the
            host stages, which take every step of a run without compiled stages and a step the
            compiled ones hand over).
        model_error: the plant moves a robot that differs from the controller's model (joint
            origins, encoder offsets, wheel radius, slip, tools: :mod:`dualmm.model.model_error`;
            on the composed loop of a minimum-norm solver, :mod:`dualmm.loop.mismatch`). ``h``,
            ``e`` are then what the controller believed; ``extras["h_true"]``, ``extras["e_true"]``
            the true ones, which the summary's errors and verdict report.

    Returns:
        The :class:`~dualmm.results.result.Result`, with the tools' relative pose T1⁻¹T2 in
        ``extras["tool_relative_pose"]`` (K, 7) (:mod:`dualmm.results.grasp`): ``status``
        ``"completed"``; ``"stopped"`` with the ``reason`` when a step failed (singular task or
        J, infeasible problem, non-finite state or command); or ``"interrupted"`` when Ctrl-C
        (KeyboardInterrupt) arrived during the run. A stopped or interrupted run keeps every
        step before, and the state where it
        ended with the command v = 0 when its task value could be measured. Every row of ``v`` is
        an applied velocity: the last one is what the plant applies over one more period from
        the final state under the command computed there (``extras["v_command"]``'s last row on
        the actuated plant), the state that period reaches not recorded.
        With a controller that reports its gains (``settings``), ``extras["law_residual"]``
        (K,) is max_i |e_i(k+1) − W_i e_i(k)|, the residual of the law of Eq. (8) per period
        (:func:`dualmm.control.refinement.law_residual`; NaN on the last row).

    Raises:
        InvalidArrayError: q0 malformed.
        InvalidParameterError: a robot, controller, trajectory, task, limit or plant of the wrong
            kind; a trajectory of another dim than the task; gains that do not fit the task; bad
            duration, integrator, angles, noise (above :data:`~dualmm.core.run_limits.MAX_NOISE_STD`),
            delay, seed (not in [0, 2⁶³ − 1]) or stuck-joint index; a period below
            :data:`~dualmm.core.run_limits.MIN_PERIOD`; a run whose series would not fit in the memory
            available.
        UnknownJointError: a stuck-joint name the robot does not have.
        UnsupportedJointError, KinematicsMismatchError: ``kinematics="compiled"`` on a robot the
            compiled kinematics do not cover, or that disagree with Pinocchio at q0.
    """
    _expect("robot", robot, Robot)
    if not isinstance(controller, Controller):
        raise InvalidParameterError(
            "controller must have period, uses_limits and step() (dualmm.control.controller.Controller); "
            f"got {controller!r}"
        )
    _expect("trajectory", trajectory, Trajectory)
    period = check_period("controller.period", controller.period)
    q0 = robot.check_configuration(robot.home if q0 is None else q0).copy()
    duration = positive_finite("duration", trajectory.duration if duration is None else duration)
    model_integrator = check_integrator("integrator", integrator)
    task = FormationTask(robot, check_angles(angles)) if task is None else _expect("task", task, Task)
    if trajectory.dim != task.dim:  # rows of a stack the trajectory lacks: held at their start value
        trajectory = with_held_rows(trajectory, task, Configuration(robot, q0))
    uses_limits = bool(controller.uses_limits)
    if limits is None:  # the defaults are built only for a controller that uses them
        limits = default_limits(robot) if uses_limits else []
    limits = [_expect("limits[i]", limit, Limit) for limit in limits]
    plant = ActuatedPlant(model_integrator) if plant is None else _expect("plant", plant, Plant)
    if isinstance(controller, PlantFollowingController):  # a predicting controller integrates as the plant
        controller.follow_plant(
            plant.integrator if isinstance(plant, (IdealPlant, ActuatedPlant)) else model_integrator
        )
    settings = controller.settings(task) if isinstance(controller, DescribedController) else {}
    noise_std = _noise(noise, task.dim)
    delay_steps = _delay(delay_steps)
    stuck_index = None if stuck_joint is None else _velocity_index(robot, stuck_joint)
    noise_seed = non_negative_int("seed", seed, MAX_SEED)
    kinematics = choice("kinematics", kinematics, KINEMATICS)  # type: ignore[assignment]
    # K states, K − 1 steps; refused before allocating if the series would not fit in memory
    n_rows = check_run_size(duration, period, robot.nq, robot.nv, task.dim)
    hd = np.empty((n_rows + 1, task.dim))  # hd(k) and hd(k + 1) of every step, checked by check_run
    hd[:] = trajectory.sample(np.arange(n_rows + 1) * period)
    check_run(
        robot,
        trajectory,
        q0,
        period=period,
        duration=duration,
        task=task,
        gains=settings.get("gains"),
        noise=noise_std,
        limits=limits,
        desired=hd,
    )

    plan = composable(task, controller, plant, limits if uses_limits else None, robot.nv)
    if kinematics == "compiled" and plan is None:
        raise InvalidParameterError(
            "kinematics='compiled' needs a run the composed loop covers (the formation task or a "
            "stack of it and the grasp tasks, a min_norm, weighted or damped solver without limits or "
            "the qp solver under limits that declare kernels, "
            "the ideal or actuated plant, no refinement with qp); use kinematics='auto' or "
            "'pinocchio' for this run"
        )
    if model_error is not None:  # only the composed loop knows the true robot
        check_mismatch(robot, model_error, controller, plan, kinematics)
    mismatch = None if model_error is None else Mismatch.of(robot, model_error, n_rows, task.dim)
    # Q, V, H, hd (K + 1, dim: hd(k) and hd(k+1), sampled above) and P, the tools' relative pose
    # T1⁻¹T2 recorded by the step from its kinematics
    Q, V, H = np.empty((n_rows, robot.nq)), np.zeros((n_rows, robot.nv)), np.empty((n_rows, task.dim))
    P = np.empty((n_rows, 7))
    statuses = np.full(n_rows, HALTED, dtype=f"<U{max(map(len, [*STATUSES, HALTED]))}")
    bar = _progress_bar(n_rows, progress)
    plant.reset(robot, q0, period)
    for limit in limits:
        limit.reset(np.zeros(robot.nv))
    Q[0] = q0
    perturbation = Perturbation.of(
        rows=n_rows, dim=task.dim, nv=robot.nv, noise_std=noise_std, seed=noise_seed,
        delay_steps=delay_steps, stuck_index=stuck_index, predict_euler=model_integrator == "euler",
    )  # fmt: skip
    host = host_stages(
        robot, task, controller, limits, plant, series=(Q, V, H, hd, P), statuses=statuses,
        period=period, integrator=model_integrator, perturbation=perturbation,
    )  # fmt: skip
    step = compose(
        robot=robot, task=task, controller=controller, plant=plant, options=plan,
        series=(Q, V, H, hd, P), statuses=statuses, period=period, kinematics=kinematics, host=host,
        perturbation=perturbation, mismatch=mismatch,
    )  # fmt: skip
    start = time.perf_counter()
    status, reason = _run(step, n_rows, period, callback, Q, V, bar)
    step.close()
    wall_time = time.perf_counter() - start
    parameters = {
        "period": period,
        "duration": (n_rows - 1) * period,
        "gains": settings.get("gains"),
        "solver": settings.get("solver"),
        "refinement": settings.get("refinement"),
        "angles": None if (formation := leading_formation(task)) is None else formation.angles,
        "integrator": integrator,
        "trajectory": {"name": trajectory.name, **trajectory.parameters},
        "robot": robot.record(),  # enough to rebuild it: load_robot_from_spec
        "task": {
            "name": type(task).__name__,
            "labels": list(task.labels),
            "units": list(task.units),
            "angle_rows": list(task.angle_rows),
            "levels": None if task.levels is None else [level.tolist() for level in task.levels],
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
        "kinematics": "compiled" if step.compiled else "pinocchio",
        "stages": {part: list(names) for part, names in step.plan.items()},
    }
    if model_error is not None:
        parameters["model_error"] = model_error.record()
    rows = step.rows
    series = (Q[:rows], V[:rows], H[:rows], hd[:rows], statuses[:rows])
    # a step that fails after the plant moved leaves the plant one row ahead of the result
    extras = {name: np.array(series_of[:rows]) for name, series_of in plant.records().items()}
    extras[TOOL_RELATIVE_POSE] = P[:rows]  # the grasp stress of every run
    if mismatch is not None:
        extras.update(mismatch.records(task, hd, rows))
    commands = extras.get("v_command")
    if commands is not None and rows and commands.shape == (rows, robot.nv):
        commands[rows - 1] = V[rows - 1]  # the last state's command
    if rows:
        V[rows - 1] = _applied_at_end(plant, Q[:rows], V[:rows], period)
    return _record(robot, task, *series, parameters, status, reason, wall_time, extras)


def _applied_at_end(
    plant: Plant, Q: npt.NDArray[np.float64], V: npt.NDArray[np.float64], period: float
) -> npt.NDArray[np.float64]:
    """The last row of ``v``: the velocity the plant applies over one more period from the final
    state Q[-1] under the command computed there (V[-1]; 0 where the run halted), so that every
    row of ``v`` is an applied velocity. The plant takes that period (an actuated plant from the
    velocity applied before, V[-2]); the state it reaches is not recorded. A plant that fails
    there (e.g. MuJoCo's physics after the step that stopped the run) applies nothing: 0."""
    if isinstance(plant, ActuatedPlant):  # v(k−1) of the last period (a composed loop ran them)
        plant.continue_from(V[-2] if V.shape[0] > 1 else np.zeros(V.shape[1]))
    try:
        _, applied = plant.step(Q[-1].copy(), V[-1].copy(), period)
    except DualmmError:
        return np.zeros(V.shape[1])
    applied = np.asarray(applied, dtype=np.float64)
    return applied if applied.shape == V[-1].shape and np.all(np.isfinite(applied)) else np.zeros(V.shape[1])


def _run(
    step: Steps,
    n_rows: int,
    period: float,
    callback: Callback | None,
    Q: npt.NDArray[np.float64],
    V: npt.NDArray[np.float64],
    bar: Any,
) -> tuple[str, str]:
    """Every step, in chunks of about :data:`CHUNK_SECONDS` (one step when a callback watches each),
    the callback and the progress bar; (status, reason) at the end. A failed or interrupted step
    ends the run; what was done is kept."""
    done, chunk = 0, 1
    try:
        while done < n_rows:
            stop = min(n_rows, done + chunk)
            start = time.perf_counter()
            try:
                step.advance(done, stop)
            except (DualmmError, NonFinite) as exc:
                k = step.k
                return "stopped", f"t = {k * period:.6g} s (step {k}): {type(exc).__name__}: {exc}"
            if callback is not None:
                callback(done, done * period, Q[done], V[done])
            else:  # the next chunk sized to CHUNK_SECONDS, at most ×8 the last one
                elapsed = time.perf_counter() - start
                chunk = max(1, min(8 * chunk, int(chunk * CHUNK_SECONDS / max(elapsed, 1e-9))))
            if bar is not None:
                bar.update(stop - done)
            done = stop
    except KeyboardInterrupt:  # Ctrl-C: keep what was done, say where it ended
        k = step.k
        return (
            "interrupted",
            f"t = {k * period:.6g} s (step {k}): interrupted by the user (KeyboardInterrupt)",
        )
    finally:
        if bar is not None:
            bar.close()
    return "completed", ""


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
    e = task.difference(hd, H)
    if parameters["gains"] is not None:  # the residual of the law e(k+1) = W e(k), per period
        extras = {**extras, "law_residual": law_residual(e, parameters["gains"], task.angle_rows)}
    wheels = np.zeros((rows, 4)) if robot.base is None else robot.base.wheel_speeds(V[:, :3])
    joints = robot.joint_positions(Q).reshape(rows, robot.nv - 3)  # all rows in one call
    lower, upper, max_speed = robot.joint_limits()
    limits = {
        "joint_names": _joint_names(robot),
        "lower": lower.tolist(),
        "upper": upper.tolist(),
        "max_speed": max_speed.tolist(),
        "max_wheel_speed": None if robot.base is None else float(robot.base.max_wheel_speed),
        "wheel_matrix": None if robot.base is None else robot.base.matrix.tolist(),
        "platform_speed": np.asarray(robot.platform_speed_limits).tolist(),
        "joint_acceleration": robot.actuators.joint_accelerations(robot.joint_names).tolist(),
        "wheel_acceleration": None if robot.base is None else robot.actuators.wheel_acceleration,
    }
    return Result(
        t=np.arange(rows) * parameters["period"],
        q=Q,
        v=V,
        h=H,
        hd=hd,
        e=e,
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
    if type(noise) in (int, float):  # a scalar (the default 0, the CLI's), without numpy's cost
        scalar = float(cast(float, noise))
        if scalar == 0.0:
            return None
        if 0.0 < scalar <= MAX_NOISE_STD:
            return np.full(dim, scalar)
    std = as_array("noise", noise, np.shape(noise))
    if std.ndim > 1 or std.size not in (1, dim) or np.any(std < 0.0) or np.any(std > MAX_NOISE_STD):
        raise InvalidParameterError(
            f"noise must be a standard deviation in [0, {MAX_NOISE_STD:g}] "
            f"(dualmm.core.run_limits.MAX_NOISE_STD), scalar or ({dim},) (one per task row); got {noise!r}"
        )
    return np.broadcast_to(std, (dim,)).copy() if np.any(std > 0.0) else None


def _delay(delay_steps: Any) -> int:
    return non_negative_int("delay_steps (periods)", delay_steps, MAX_DELAY_STEPS)


def _joint_names(robot: Robot) -> list[str]:
    """Names of the one-DOF joints, in the order of v[3:]."""
    return list(robot.joint_names)


def _velocity_index(robot: Robot, joint: str | int) -> int:
    """Index into v of a joint given by name or index."""
    if isinstance(joint, str):
        names = _joint_names(robot)
        if joint not in names:
            raise UnknownJointError(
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
