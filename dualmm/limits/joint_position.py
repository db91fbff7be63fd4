"""Joint position limits over one period, as a box on the joint speeds."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds
from ..core.compile import compiled
from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from .limit import Limit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["JointPositionLimit", "JointRateBox"]


class JointRateBox(NamedTuple):
    """What the compiled box of :class:`JointPositionLimit` reads, for each bounded joint j: its
    index into q and into v, its position limits q_min, q_max [rad or m] and its speed limit
    q̇_max [rad/s or m/s] (the limit's own arrays, not copies: read-only to the caller)."""

    idx_q: npt.NDArray[np.int64]
    idx_v: npt.NDArray[np.int64]
    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    max_speed: npt.NDArray[np.float64]


class JointPositionLimit(Limit):
    """Every bounded joint stays within [q_min, q_max] after the period T0:

        clip((q_min − q)/T0, −q̇_max, q̇_max) ≤ q̇ ≤ clip((q_max − q)/T0, −q̇_max, q̇_max),

    so a joint already outside its limits may only move back, at up to q̇_max. Continuous joints
    and the platform are not bounded (±inf).

    Args:
        robot: the robot whose URDF limits are used.

    Raises:
        InvalidParameterError: a joint whose lower limit exceeds its upper limit.
    """

    def __init__(self, robot: Robot) -> None:
        lower, upper, max_speed = robot.joint_limits()
        bounded = np.isfinite(lower) & np.isfinite(upper)
        self._idx_q = robot.joint_q_indices[bounded]
        self._idx_v = (3 + np.arange(robot.nv - 3))[bounded]
        self._lower, self._upper, self._max_speed = lower[bounded], upper[bounded], max_speed[bounded]
        crossed = self._lower > self._upper
        if np.any(crossed):
            j = int(self._idx_v[np.argmax(crossed)])
            raise InvalidParameterError(
                f"joint limits must have lower ≤ upper; got v[{j}] in [{lower[j - 3]}, {upper[j - 3]}]"
            )
        self._nv = robot.nv
        self._no_rows, self._no_limits = np.zeros((0, robot.nv)), np.zeros(0)

    def kernel_data(self) -> JointRateBox:
        """The arrays :meth:`box_into` passes to its compiled kernel (for a compiled loop that
        computes this box itself, :mod:`dualmm.limits.compiled_limits`)."""
        return JointRateBox(self._idx_q, self._idx_v, self._lower, self._upper, self._max_speed)

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The box above for the period ``dt`` [s] from ``configuration``."""
        lower, upper = np.full(self._nv, -np.inf), np.full(self._nv, np.inf)
        self.box_into(configuration, dt, lower, upper)
        return VelocityBounds(lower, upper, self._no_rows, self._no_limits, self._no_limits)

    def box_into(
        self,
        configuration: Configuration,
        dt: float,
        lower: npt.NDArray[np.float64],
        upper: npt.NDArray[np.float64],
    ) -> None:
        """The bounded joints' entries of the box into ``lower``, ``upper`` (float64 (nv,)) in one
        compiled call, the other entries left as they are; each written pair has lower ≤ upper
        within [−q̇_max, q̇_max] (q_min ≤ q_max, checked at construction)."""
        _joint_rate_box(
            configuration.q,
            self._idx_q,
            self._idx_v,
            self._lower,
            self._upper,
            self._max_speed,
            dt,
            lower,
            upper,
        )


@compiled
def _joint_rate_box(
    q: npt.NDArray[np.float64],
    idx_q: npt.NDArray[np.int64],
    idx_v: npt.NDArray[np.int64],
    position_lower: npt.NDArray[np.float64],
    position_upper: npt.NDArray[np.float64],
    max_speed: npt.NDArray[np.float64],
    period: float,
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
) -> None:
    """For each bounded joint j (position q[idx_q[j]], velocity v[idx_v[j]]), into ``lower``,
    ``upper``: clip((q_min − q)/T0, −q̇_max, q̇_max) and clip((q_max − q)/T0, −q̇_max, q̇_max)."""
    for j in range(idx_q.shape[0]):
        position = q[idx_q[j]]
        limit = max_speed[j]
        lower[idx_v[j]] = min(max((position_lower[j] - position) / period, -limit), limit)
        upper[idx_v[j]] = min(max((position_upper[j] - position) / period, -limit), limit)
