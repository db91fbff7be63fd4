"""Joint position limits over one period, as a box on the joint speeds."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled
from ..errors import InvalidParameterError
from .kernel_limit import KernelLimit
from .limit import LimitKernel

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["JointPositionLimit", "joint_position_bounds_into", "joint_position_kernel"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class JointPositionLimit(KernelLimit):
    """Every bounded joint stays within [q_min, q_max] after the period T0:

        clip((q_min − q)/T0, −q̇_max, q̇_max) ≤ q̇ ≤ clip((q_max − q)/T0, −q̇_max, q̇_max),

    so a joint already outside its limits may only move back, at up to q̇_max. Continuous joints
    and the platform are not bounded (±inf). One kernel, :func:`joint_position_bounds_into`.

    Args:
        robot: the robot whose URDF limits are used.

    Raises:
        InvalidParameterError: a joint whose lower limit exceeds its upper limit.
    """

    def __init__(self, robot: Robot) -> None:
        super().__init__(robot.nv, [joint_position_kernel(robot)])


def joint_position_kernel(robot: Robot) -> LimitKernel:
    """The kernel of :class:`JointPositionLimit` for ``robot``: floats = [q_min, q_max, q̇_max] of
    the n bounded joints, integers = [their indices into q, into v].

    Raises:
        InvalidParameterError: a joint whose lower limit exceeds its upper limit.
    """
    lower, upper, max_speed = robot.joint_limits()
    bounded = np.isfinite(lower) & np.isfinite(upper)
    idx_q = robot.joint_q_indices[bounded].astype(np.int64)
    idx_v = (3 + np.arange(robot.nv - 3))[bounded].astype(np.int64)
    crossed = lower[bounded] > upper[bounded]
    if np.any(crossed):
        j = int(idx_v[np.argmax(crossed)])
        raise InvalidParameterError(
            f"joint limits must have lower ≤ upper; got v[{j}] in [{lower[j - 3]}, {upper[j - 3]}]"
        )
    floats = np.concatenate([lower[bounded], upper[bounded], max_speed[bounded]]).astype(np.float64)
    return LimitKernel(
        __name__, "joint_position_bounds_into", robot.nv, 0, floats, np.concatenate([idx_q, idx_v])
    )


@compiled
def joint_rate(
    position: float, position_lower: float, position_upper: float, limit: float, period: float
) -> tuple[float, float]:
    """(clip((q_min − q)/T0, −q̇_max, q̇_max), clip((q_max − q)/T0, −q̇_max, q̇_max)) of one joint."""
    low = min(max((position_lower - position) / period, -limit), limit)
    high = min(max((position_upper - position) / period, -limit), limit)
    return low, high


@compiled
def joint_position_bounds_into(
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
    """The class docstring's box of each bounded joint j (position q[idx_q[j]], velocity
    v[idx_v[j]]) intersected into ``lower``, ``upper``; never refused (q_min ≤ q_max, a checked q,
    T0 > 0)."""
    n = integers.shape[0] // 2
    for j in range(n):
        i = integers[n + j]
        low, high = joint_rate(q[integers[j]], floats[j], floats[n + j], floats[2 * n + j], period)
        lower[i] = lower[i] if lower[i] > low else low
        upper[i] = upper[i] if upper[i] < high else high
    return True
