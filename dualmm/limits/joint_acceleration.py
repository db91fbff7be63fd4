"""Joint acceleration limits over one period, with the braking distance to the position limits."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.bounds import _bounds_error, intersect_into
from ..core.compile import compiled, copy_into
from .joint_position import joint_position_kernel, joint_rate
from .kernel_limit import KernelLimit
from .limit import LimitKernel

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "JointAccelerationLimit",
    "braking_speed",
    "joint_acceleration_bounds_into",
    "joint_acceleration_update_into",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class JointAccelerationLimit(KernelLimit):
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
        idx_v = (3 + limited).astype(np.int64)
        # joints without position limits (continuous) get an infinite room: no braking bound
        idx_q = robot.joint_q_indices[limited].astype(np.int64)
        position = joint_position_kernel(robot)
        floats = np.concatenate([position.floats, lower[limited], upper[limited], acceleration[limited]])
        integers = np.concatenate([[position.integers.shape[0] // 2], position.integers, idx_q, idx_v])
        self._idx_v, self._acceleration = idx_v, acceleration[limited].astype(np.float64)
        self._previous = np.zeros(robot.nv)
        kernel = LimitKernel(
            __name__, "joint_acceleration_bounds_into", robot.nv, 0, floats.astype(np.float64),
            integers.astype(np.int64), self._previous, "joint_acceleration_update_into",
        )  # fmt: skip
        super().__init__(robot.nv, [kernel])

    @property
    def acceleration(self) -> npt.NDArray[np.float64]:
        """(nv,) the acceleration limit of each component of v, inf where there is none."""
        full = np.full(self._nv, np.inf)
        full[self._idx_v] = self._acceleration
        return full

    def reset(self, v0: npt.NDArray[np.float64]) -> None:
        """v(−1) = v0 (nv,), the velocity before the run (written in place)."""
        self._previous[:] = v0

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


@compiled
def joint_acceleration_bounds_into(
    q: FloatArray,
    period: float,
    floats: FloatArray,
    integers: IntArray,
    state: FloatArray,
    scratch: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    A: FloatArray,
    linear_lower: FloatArray,
    linear_upper: FloatArray,
    row: int,
) -> bool:
    """The class docstring's box intersected into ``lower``, ``upper``, v(k−1) = ``state`` (nv,).
    Packed: floats = [the position limit's q_min, q_max, q̇_max (n each), the limited joints'
    q_min, q_max, a (l each)], integers = [n, the position limit's indices into q, into v (n each),
    the limited joints' indices into q, into v (l each)]. False where the position-rate box or this
    box would be refused (NaN: a NaN acceleration)."""
    nv = lower.shape[0]
    n = integers[0]
    limited = (integers.shape[0] - 1 - 2 * n) // 2
    rate_lower, rate_upper = scratch[0:nv], scratch[nv : 2 * nv]
    own_lower, own_upper = scratch[2 * nv : 3 * nv], scratch[3 * nv : 4 * nv]
    for i in range(nv):
        rate_lower[i], rate_upper[i] = -math.inf, math.inf
        own_lower[i], own_upper[i] = -math.inf, math.inf
    for j in range(n):  # JointPositionLimit's box, the braking bound's floor
        low, high = joint_rate(q[integers[1 + j]], floats[j], floats[n + j], floats[2 * n + j], period)
        rate_lower[integers[1 + n + j]], rate_upper[integers[1 + n + j]] = low, high
    empty = floats[0:0]
    if _bounds_error(rate_lower, rate_upper, empty, empty, empty)[0]:
        return False
    first, start = 1 + 2 * n, 3 * n
    _acceleration_box(
        q,
        state,
        rate_lower,
        rate_upper,
        integers[first : first + limited],
        integers[first + limited : first + 2 * limited],
        floats[start : start + limited],
        floats[start + limited : start + 2 * limited],
        floats[start + 2 * limited : start + 3 * limited],
        period,
        own_lower,
        own_upper,
    )
    intersect_into(lower, upper, own_lower, own_upper)
    return _bounds_error(own_lower, own_upper, empty, empty, empty)[0] == 0


@compiled
def joint_acceleration_update_into(
    v: FloatArray, floats: FloatArray, integers: IntArray, state: FloatArray
) -> None:
    """v(k−1) = v for the next period, into ``state`` (nv,)."""
    copy_into(v, state)
