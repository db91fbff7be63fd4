"""The mecanum wheel acceleration limit: |ω_w(k) − ω_w(k−1)| ≤ a_w T0, linear rows on [u_l, u_m, ω]."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds
from ..core.compile import compiled, copy_into
from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from .limit import Limit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["WheelAccelerationLimit", "WheelAccelerationRows", "wheel_speeds_into"]


class WheelAccelerationRows(NamedTuple):
    """What :class:`WheelAccelerationLimit` computes its rows from (the limit's own arrays, not
    copies): a_w [rad/s²], the mecanum matrix M (4, 3), the rows [M 0] (4, nv) and the box
    (nv,) of +inf; ``wheels`` (4,) is ω_w(k−1), the state :meth:`WheelAccelerationLimit.update`
    writes in place (:func:`wheel_speeds_into`)."""

    acceleration: float
    matrix: npt.NDArray[np.float64]
    rows: npt.NDArray[np.float64]
    box: npt.NDArray[np.float64]
    wheels: npt.NDArray[np.float64]


@compiled
def wheel_speeds_into(
    matrix: npt.NDArray[np.float64], v: npt.NDArray[np.float64], wheels: npt.NDArray[np.float64]
) -> None:
    """ω_w = M [u_l, u_m, ω] (4,) into ``wheels`` from v (nv,): the BLAS product numpy's
    ``matrix @ v[:3]`` computes (``np.dot``), one compiled call."""
    copy_into(np.dot(matrix, v[:3]), wheels)


class WheelAccelerationLimit(Limit):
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
        self.acceleration = float(acceleration)
        """a_w [rad/s²]."""
        self._rows = np.zeros((4, robot.nv))  # wheel speeds = M [u_l, u_m, ω]
        self._rows[:, :3] = robot.base.matrix
        self._rows.setflags(write=False)
        self._matrix = np.ascontiguousarray(robot.base.matrix, dtype=np.float64)
        self._box = np.full(robot.nv, np.inf)
        self._wheels = np.zeros(4)  # ω_w(k−1)

    def reset(self, v0: npt.NDArray[np.float64]) -> None:
        """ω_w(−1) = M v0[:3] (written in place)."""
        wheel_speeds_into(self._matrix, np.ascontiguousarray(v0, dtype=np.float64), self._wheels)

    def update(self, v_applied: npt.NDArray[np.float64]) -> None:
        """ω_w(k−1) for the next period: the wheel speeds of the velocity applied over this one
        (written in place)."""
        wheel_speeds_into(self._matrix, np.ascontiguousarray(v_applied, dtype=np.float64), self._wheels)

    def kernel_data(self) -> WheelAccelerationRows:
        """The arrays :meth:`compute` reads and the state array (for a compiled loop that computes
        these rows and updates ω_w(k−1) itself, :mod:`dualmm.limits.compiled_limits`)."""
        return WheelAccelerationRows(self.acceleration, self._matrix, self._rows, self._box, self._wheels)

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The rows above for the period ``dt`` [s]."""
        step = self.acceleration * dt
        return VelocityBounds(-self._box, self._box, self._rows, self._wheels - step, self._wheels + step)

    def __repr__(self) -> str:
        return f"WheelAccelerationLimit(a_w={self.acceleration:g} rad/s²)"
