"""Joint acceleration limits over one period, with the braking distance to the position limits."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds
from ..core.compile import compiled
from ..kinematics.configuration import Configuration
from .joint_position import JointPositionLimit, JointRateBox
from .limit import Limit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["JointAccelerationBox", "JointAccelerationLimit", "braking_speed"]


class JointAccelerationBox(NamedTuple):
    """What the compiled box of :class:`JointAccelerationLimit` reads (the limit's own arrays, not
    copies): its position limit's :class:`~dualmm.limits.joint_position.JointRateBox`, and for each
    limited joint j its index into q and into v, its position limits [rad or m] and its
    acceleration limit a_j [rad/s² or m/s²]; ``previous`` (nv,) is v(k−1), the state
    :meth:`JointAccelerationLimit.update` writes in place."""

    position: JointRateBox
    idx_q: npt.NDArray[np.int64]
    idx_v: npt.NDArray[np.int64]
    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    acceleration: npt.NDArray[np.float64]
    previous: npt.NDArray[np.float64]


class JointAccelerationLimit(Limit):
    """|q̇_j(k) − q̇_j(k−1)| ≤ a_j T0 for every joint with an acceleration limit a_j, and the
    speed from which the joint can still stop before its position limits.

    v(k−1) is the velocity applied over the previous period (:meth:`update`; 0 before the run,
    :meth:`reset`). Braking (Flacco et al. 2015, Del Prete 2018, as pink's ``AccelerationLimit``,
    here for the discrete period): a joint held at q̇ for one period then slowed by a T0 each
    period until it rests covers T0·S(q̇), S(q̇) = Σ_{i≥0} max(0, q̇ − i·aT0); the box is

        max(q̇(k−1) − aT0, −β(q − q_min)) ≤ q̇ ≤ min(q̇(k−1) + aT0, β(q_max − q)),

    β(Δ) = :func:`braking_speed` the largest q̇ with T0·S(q̇) ≤ Δ (about √(2aΔ) − aT0/2). It is
    recursively feasible: if q̇(k−1) obeyed it, q̇(k−1) − aT0 obeys it at the next period, so a
    run that starts at rest inside the limits never faces an empty box; where the braking bound
    falls below q̇(k−1) − aT0 (a joint that moved otherwise), full braking q̇(k−1) − aT0 is kept.
    The braking bound is never above the :class:`~dualmm.limits.JointPositionLimit` rate; where
    the box would leave that rate's box (a joint that cannot brake in time, or round-off), it is
    widened to touch it: the position limit prevails, and the qp's rows are never contradictory.

    Args:
        robot: the robot; its ``actuators.joint_accelerations`` give a [rad/s², m/s²] (joints
            without one are not bounded).
    """

    def __init__(self, robot: Robot) -> None:
        acceleration = robot.actuators.joint_accelerations(robot.joint_names)
        lower, upper, _ = robot.joint_limits()
        limited = np.flatnonzero(np.isfinite(acceleration))
        self._idx_v = (3 + limited).astype(np.int64)
        # joints without position limits (continuous) get an infinite room: no braking bound
        self._idx_q = robot.joint_q_indices[limited].astype(np.int64)
        self._acceleration = acceleration[limited]
        self._lower, self._upper = lower[limited], upper[limited]
        self._nv = robot.nv
        self._position = JointPositionLimit(robot)
        self._previous = np.zeros(robot.nv)
        self._no_rows, self._no_limits = np.zeros((0, robot.nv)), np.zeros(0)

    @property
    def acceleration(self) -> npt.NDArray[np.float64]:
        """(nv,) the acceleration limit of each component of v, inf where there is none."""
        full = np.full(self._nv, np.inf)
        full[self._idx_v] = self._acceleration
        return full

    def reset(self, v0: npt.NDArray[np.float64]) -> None:
        """v(−1) = v0 (nv,), the velocity before the run (written in place)."""
        self._previous[:] = v0

    def update(self, v_applied: npt.NDArray[np.float64]) -> None:
        """v(k−1) for the next period: the velocity applied over this one (written in place)."""
        self._previous[:] = v_applied

    def kernel_data(self) -> JointAccelerationBox:
        """The arrays :meth:`compute` passes to its compiled kernels, and the state array (for a
        compiled loop that computes this box and updates v(k−1) itself,
        :mod:`dualmm.limits.compiled_limits`)."""
        return JointAccelerationBox(
            self._position.kernel_data(),
            self._idx_q,
            self._idx_v,
            self._lower,
            self._upper,
            self._acceleration,
            self._previous,
        )

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The box above for the period ``dt`` [s] from ``configuration``."""
        lower, upper = np.full(self._nv, -np.inf), np.full(self._nv, np.inf)
        position = self._position.compute(configuration, dt)
        _acceleration_box(
            configuration.q,
            self._previous,
            position.lower,
            position.upper,
            self._idx_q,
            self._idx_v,
            self._lower,
            self._upper,
            self._acceleration,
            dt,
            lower,
            upper,
        )
        return VelocityBounds(lower, upper, self._no_rows, self._no_limits, self._no_limits)

    def __repr__(self) -> str:
        largest = np.max(self._acceleration, initial=0.0)
        return f"JointAccelerationLimit({self._idx_v.size} joints, a ≤ {largest:g})"


def braking_speed(room: float, acceleration: float, period: float) -> float:
    """β(Δ): the largest speed q̇ ≥ 0 held for one period from which braking by a·T0 a period
    stops within the distance Δ ≥ 0: T0·S(q̇) = Δ with S(q̇) = Σ_{i≥0} max(0, q̇ − i·aT0).

    With D = Δ/T0, b = aT0 and n the largest integer with b·n(n+1)/2 ≤ D (the whole periods
    of braking): β = D/(n + 1) + b·n/2. β(0) = 0; β(Δ) ≤ Δ/T0; β ≈ √(2aΔ) − b/2 for large Δ.
    A negative or NaN room gives 0; an infinite one inf.
    """
    return float(_braking_speed(room, acceleration, period))


@compiled
def _braking_speed(room: float, acceleration: float, period: float) -> float:
    if not room > 0.0:
        return 0.0
    if math.isinf(room):
        return math.inf
    distance = room / period  # D [rad/s · periods]
    step = acceleration * period  # b [rad/s]
    n = math.floor((math.sqrt(1.0 + 8.0 * distance / step) - 1.0) / 2.0)
    while n > 0 and step * n * (n + 1) / 2.0 > distance:  # round-off at a knot
        n -= 1
    while step * (n + 1) * (n + 2) / 2.0 <= distance:
        n += 1
    return distance / (n + 1) + step * n / 2.0


@compiled
def _acceleration_box(
    q: npt.NDArray[np.float64],
    previous: npt.NDArray[np.float64],
    position_rate_lower: npt.NDArray[np.float64],
    position_rate_upper: npt.NDArray[np.float64],
    idx_q: npt.NDArray[np.int64],
    idx_v: npt.NDArray[np.int64],
    position_lower: npt.NDArray[np.float64],
    position_upper: npt.NDArray[np.float64],
    acceleration: npt.NDArray[np.float64],
    period: float,
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
) -> None:
    """For each limited joint j, into ``lower``/``upper`` at idx_v[j]: the class docstring's box."""
    for j in range(idx_v.shape[0]):
        v_previous = previous[idx_v[j]]
        step = acceleration[j] * period
        position = q[idx_q[j]]
        up = _braking_speed(position_upper[j] - position, acceleration[j], period)
        down = _braking_speed(position - position_lower[j], acceleration[j], period)
        high = max(min(v_previous + step, up), v_previous - step)
        low = min(max(v_previous - step, -down), v_previous + step, high)
        # keep a point of the position-rate box: the position limit prevails
        upper[idx_v[j]] = max(high, position_rate_lower[idx_v[j]])
        lower[idx_v[j]] = min(low, position_rate_upper[idx_v[j]])
