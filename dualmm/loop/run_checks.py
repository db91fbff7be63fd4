"""One place that checks a run's physical sanity before it starts: :func:`check_run`.

:func:`dualmm.loop.simulation.simulate` calls it after its own argument checks, and so do the command
line (before it starts a live viewer or writes anything) and the sweep (through ``simulate``): all
three refuse the same runs, each with a :class:`~dualmm.errors.DualmmError` saying what was given,
what is expected and what to do.

What is checked:

- **q0 within the joint limits**: a start outside them names the joint, its limits and by how
  much it is outside (beyond :data:`Q0_TOLERANCE`); a robot cannot start where it cannot be.
- **enough periods**: the run holds at least :data:`MIN_PERIODS` control periods, so the law has
  a few steps to act and the verdict measures something.
- **gains and noise of the task's size**: a vector of gains or of noise standard deviations has
  one value per task row.
- **d > 0 on hd**: the desired distance between the tools stays positive at every control
  instant (d = 0 puts both tools at one point: the formation's angles are undefined there).
- **obstacles the distance checks can see**: a moving obstacle travels at most its own smallest
  half-size plus the safety distance in one period (speed × T0); faster, it could pass through
  the robot between two control instants unseen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..core.run_limits import check_run_size
from ..errors import InvalidParameterError
from ..limits import CollisionAvoidanceLimit, Limit
from ..model.robot import Robot
from ..scene.obstacles import Obstacle, Scene
from ..tasks import Task
from ..trajectories import Trajectory

__all__ = ["MIN_PERIODS", "Q0_TOLERANCE", "check_run", "obstacle_travel_limit"]

MIN_PERIODS = 4
"""Fewest control periods a run may have (``duration / period``)."""

Q0_TOLERANCE = 1e-9
"""How far q0 may sit outside a joint limit [rad or m] (round-off of a value written at the limit)."""

_SAMPLES_AT_ONCE = 100_000  # hd checked in chunks of this many instants (bounded memory)


def check_run(
    robot: Robot,
    trajectory: Trajectory,
    q0: npt.ArrayLike,
    *,
    period: float,
    duration: float,
    task: Task | None = None,
    gains: npt.ArrayLike | None = None,
    noise: npt.ArrayLike | None = None,
    scene: Scene | None = None,
    safety_distance: float | None = None,
    limits: Sequence[Limit] = (),
    desired: npt.NDArray[np.float64] | None = None,
) -> None:
    """Refuse a run that cannot mean what it says (see the module docstring).

    Args:
        robot: the robot.
        trajectory: hd(t); its ``d`` row (the formation's 4th) is checked when ``task`` is led by
            the formation (or None: the formation).
        q0: (nq,) start configuration.
        period: T0 [s].
        duration: simulated time [s].
        task: what the controller tracks (None: the formation, 6 rows).
        gains: W's diagonal, a scalar or one value per task row (None: not checked).
        noise: noise standard deviations, a scalar or one per task row (None: no noise).
        scene: obstacles whose motions are checked against T0 (None: none).
        safety_distance: d_s [m] (None: :data:`dualmm.limits.collision_avoidance.DEFAULT_SAFETY_DISTANCE`).
        limits: the run's limits: the scene and d_s of a
            :class:`~dualmm.limits.CollisionAvoidanceLimit` among them are checked too.
        desired: hd already sampled at the run's K + 1 control instants k T0, (K + 1, dim), whose
            d row is checked (``simulate``'s series: the trajectory is not sampled a second time);
            None: sampled here, in blocks.

    Raises:
        InvalidParameterError: the first problem found, with the fix; a run whose series would
            not fit in memory (:func:`dualmm.core.run_limits.check_run_size`) first.
    """
    dim = 6 if task is None else int(task.dim)
    check_run_size(duration, period, robot.nq, robot.nv, dim)  # first: hd is sampled below
    _check_periods(period, duration)
    _check_q0(robot, np.asarray(q0, dtype=float))
    for name, values in (("gains", gains), ("noise", noise)):
        if values is not None:
            _check_rows(name, values, dim, task)
    if task is None or _led_by_formation(task):
        if desired is None:
            _check_distance(trajectory, period, duration)
        else:
            _check_distances(trajectory, np.arange(desired.shape[0]) * period, desired[:, 3])
    if scene is not None:
        _check_obstacles(scene, period, duration, safety_distance)
    for limit in limits:
        if isinstance(limit, CollisionAvoidanceLimit) and limit.collision_model.scene is not None:
            _check_obstacles(limit.collision_model.scene, period, duration, limit.safety_distance)


def _check_periods(period: float, duration: float) -> None:
    periods = math.floor(duration / period + 1e-9)
    if periods < MIN_PERIODS:
        raise InvalidParameterError(
            f"a run of {duration:g} s at a period of {period:g} s has {periods} control period"
            f"{'' if periods == 1 else 's'}; it needs at least {MIN_PERIODS}: give a shorter period "
            f"(at most {duration / MIN_PERIODS:g} s) or a longer duration"
        )


def _check_q0(robot: Robot, q0: npt.NDArray[np.float64]) -> None:
    lower, upper, _ = robot.joint_limits()  # (nv − 3,) each; ∓inf for continuous joints
    values = q0[robot.joint_q_indices]
    below, above = lower - values, values - upper
    outside = np.maximum(below, above)
    if np.any(outside > Q0_TOLERANCE):
        i = int(np.argmax(outside))
        side = "below its lower" if below[i] > 0 else "above its upper"
        name = robot.joint_names[i]
        raise InvalidParameterError(
            f"q0: joint {name!r} starts at {values[i]:.6g}, {outside[i]:.3g} {side} limit (limits "
            f"[{lower[i]:.6g}, {upper[i]:.6g}]); start within the limits (--q0 {name}=VALUE, or the "
            "robot's home)"
        )


def _check_rows(name: str, values: npt.ArrayLike, dim: int, task: Task | None) -> None:
    array = np.asarray(values, dtype=float)
    if array.ndim == 0 or array.size == 1:
        return
    if array.ndim != 1 or array.shape[0] != dim:
        labels = ", ".join(task.labels) if task is not None else "x, y, z, d, theta, phi"
        raise InvalidParameterError(
            f"{name} has {array.size} values but the task has {dim} rows ({labels}); give one "
            "value for all rows, or one per row"
        )


def _led_by_formation(task: Task) -> bool:
    from .held_rows import leading_formation

    return leading_formation(task) is not None


def _check_distance(trajectory: Trajectory, period: float, duration: float) -> None:
    """d (row 3 of the formation) > 0 at every control instant k T0, k = 0 … K, sampled in blocks."""
    instants = math.floor(duration / period + 1e-9) + 2  # hd(k) and hd(k + 1) of the last step
    for start in range(0, instants, _SAMPLES_AT_ONCE):
        t = np.arange(start, min(instants, start + _SAMPLES_AT_ONCE)) * period
        _check_distances(trajectory, t, np.asarray(trajectory.sample(t), dtype=float)[:, 3])


def _check_distances(
    trajectory: Trajectory, t: npt.NDArray[np.floating], d: npt.NDArray[np.floating]
) -> None:
    """d > 0 (NaN refused too) at the times t [s]; raises naming the first time it is not."""
    bad = ~(d > 0.0)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InvalidParameterError(
            f"trajectory {trajectory.name!r}: the desired distance d between the tools is "
            f"{d[k]:g} m at t = {t[k]:g} s; d must stay > 0 (the tools cannot meet: the formation's "
            "angles are undefined there): move the trajectory's d above 0"
        )


def obstacle_travel_limit(obstacle: Obstacle, safety_distance: float) -> float:
    """The farthest [m] ``obstacle`` may travel in one control period: its smallest half-size plus
    the safety distance, so that two successive positions overlap what lies between them."""
    if obstacle.shape == "box":
        half = 0.5 * float(np.min(obstacle.size))  # type: ignore[arg-type]
    elif obstacle.shape == "cylinder":
        half = min(float(obstacle.radius), 0.5 * float(obstacle.length))  # type: ignore[arg-type]
    else:
        half = float(obstacle.radius)  # type: ignore[arg-type]
    return half + safety_distance


def _check_obstacles(scene: Scene, period: float, duration: float, safety_distance: float | None) -> None:
    if safety_distance is None:
        from ..limits.collision_avoidance import DEFAULT_SAFETY_DISTANCE

        safety_distance = DEFAULT_SAFETY_DISTANCE
    for obstacle in scene.obstacles:
        motion = obstacle.motion
        if motion is None:
            continue
        steps = np.diff(motion.positions, axis=0)
        spans = np.diff(motion.t)
        during = (motion.t[1:] > 0.0) & (motion.t[:-1] < duration + period)  # segments the run sees
        if not np.any(during):
            continue
        speeds = np.linalg.norm(steps, axis=1)[during] / spans[during]  # [m/s]
        k = int(np.argmax(speeds))
        travel = float(speeds[k]) * period
        limit = obstacle_travel_limit(obstacle, safety_distance)
        if travel > limit:
            t0 = float(motion.t[:-1][during][k])
            raise InvalidParameterError(
                f"obstacle {obstacle.name!r} moves at {speeds[k]:.3g} m/s (from t = {t0:g} s): "
                f"{travel:.3g} m in one period of {period:g} s, more than the {limit:.3g} m (its "
                f"smallest half-size + d_s) the distance checks can see between two control "
                f"instants; slow its motion below {limit / period:.3g} m/s or shorten the period"
            )
