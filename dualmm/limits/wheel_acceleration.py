"""The mecanum wheel acceleration limit: |ω_w(k) − ω_w(k−1)| ≤ a_w T0, linear rows on [u_l, u_m, ω]."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled, copy_into
from ..errors import InvalidParameterError
from .kernel_limit import KernelLimit
from .limit import LimitKernel

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "WheelAccelerationLimit",
    "wheel_acceleration_bounds_into",
    "wheel_acceleration_update_into",
    "wheel_speeds_into",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

_MATRIX, _ROWS = 1, 13  # the packed floats: [a_w, M (4 × 3), the rows [M 0] (4 × nv)]


@compiled
def wheel_speeds_into(
    matrix: npt.NDArray[np.float64], v: npt.NDArray[np.float64], wheels: npt.NDArray[np.float64]
) -> None:
    """ω_w = M [u_l, u_m, ω] (4,) into ``wheels`` from v (nv,): the BLAS product numpy's
    ``matrix @ v[:3]`` computes (``np.dot``), one compiled call."""
    copy_into(np.dot(matrix, v[:3]), wheels)


class WheelAccelerationLimit(KernelLimit):
    """M v_p(k−1) − a_w T0 ≤ M v_p ≤ M v_p(k−1) + a_w T0: four linear rows, M the mecanum matrix
    of :class:`~dualmm.model.mecanum.MecanumBase` (wheels FL, FR, RL, RR), v_p = [u_l, u_m, ω].

    v_p(k−1) is the platform velocity applied over the previous period (:meth:`update`; 0
    before the run). v_p = v_p(k−1) always satisfies the rows, so with the wheel-speed rows of
    :class:`~dualmm.limits.WheelSpeedLimit` the set is never empty.

    Args:
        robot: a robot with a mecanum base and ``robot.actuators.wheel_acceleration`` a_w [rad/s²].

    Raises:
        InvalidParameterError: the robot has no mecanum base or no wheel acceleration limit.
    """

    def __init__(self, robot: Robot) -> None:
        if robot.base is None:
            raise InvalidParameterError(
                f"robot {robot.name!r} has no mecanum base: no wheel acceleration limit"
            )
        acceleration = robot.actuators.wheel_acceleration
        if acceleration is None:
            raise InvalidParameterError(
                f"robot {robot.name!r} has no wheel acceleration limit (robot.actuators.wheel_acceleration)"
            )
        rows = np.zeros((4, robot.nv))  # wheel speeds = M [u_l, u_m, ω]
        rows[:, :3] = robot.base.matrix
        matrix = np.ascontiguousarray(robot.base.matrix, dtype=np.float64)
        self._wheels = np.zeros(4)  # ω_w(k−1)
        floats = np.concatenate([[float(acceleration)], matrix.ravel(), rows.ravel()])
        kernel = LimitKernel(
            __name__, "wheel_acceleration_bounds_into", robot.nv, 4, floats, state=self._wheels,
            update="wheel_acceleration_update_into",
        )  # fmt: skip
        super().__init__(robot.nv, [kernel])

    @property
    def acceleration(self) -> float:
        """a_w [rad/s²]."""
        return float(self._kernels[0].floats[0])

    def reset(self, v0: npt.NDArray[np.float64]) -> None:
        """ω_w(−1) = M v0[:3] (written in place): the update kernel's, as after a period of v0."""
        kernel = self._kernels[0]
        wheel_acceleration_update_into(
            np.ascontiguousarray(v0, dtype=np.float64), kernel.floats, kernel.integers, self._wheels
        )

    def __repr__(self) -> str:
        return f"WheelAccelerationLimit(a_w={self.acceleration:g} rad/s²)"


@compiled
def wheel_acceleration_bounds_into(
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
    """The four rows ω_w(k−1) ± a_w T0 on M v_p (ω_w(k−1) = ``state`` (4,)) at rows row … row + 3,
    the box unbounded; False where a row's bounds are NaN or crossed (a NaN or negative a_w)."""
    nv = lower.shape[0]
    step = floats[0] * period
    ok = True
    for w in range(4):
        for j in range(nv):
            A[row + w, j] = floats[_ROWS + w * nv + j]
        low, high = state[w] - step, state[w] + step
        linear_lower[row + w], linear_upper[row + w] = low, high
        ok = ok and low <= high
    return ok


@compiled
def wheel_acceleration_update_into(
    v: FloatArray, floats: FloatArray, integers: IntArray, state: FloatArray
) -> None:
    """ω_w(k−1) = M v[:3] for the next period, into ``state`` (4,) (:func:`wheel_speeds_into`)."""
    wheel_speeds_into(floats[_MATRIX:_ROWS].reshape(4, 3), v, state)
