"""The robot's own limits as one: joint positions, joint speeds and platform speeds as one box, the
mecanum wheel speeds as constant rows."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds
from ..kinematics.configuration import Configuration
from .joint_position import JointPositionLimit, JointRateBox
from .joint_velocity import JointVelocityLimit
from .limit import Limit
from .platform_velocity import PlatformVelocityLimit
from .wheel_speed import WheelSpeedLimit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["RobotLimits", "RobotLimitsBox"]


class RobotLimitsBox(NamedTuple):
    """What :class:`RobotLimits` computes its bounds from (the limit's own arrays, not copies:
    read-only to the caller): its position limit's
    :class:`~dualmm.limits.joint_position.JointRateBox`, the speed box (nv,) (its entries at the
    bounded joints are rewritten every period) and the wheel rows A (m, nv), linear_lower,
    linear_upper (m,) (m = 0 without a mecanum base)."""

    position: JointRateBox
    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    A: npt.NDArray[np.float64]
    linear_lower: npt.NDArray[np.float64]
    linear_upper: npt.NDArray[np.float64]


class RobotLimits(Limit):
    """The intersection of :class:`JointPositionLimit`, :class:`JointVelocityLimit`,
    :class:`PlatformVelocityLimit` and, with a mecanum base, :class:`WheelSpeedLimit`, in one limit:

        max(clip((q_min − q)/T0, ±q̇_max), −q̇_max) = clip((q_min − q)/T0, −q̇_max, q̇_max) ≤ q̇_j
        ≤ clip((q_max − q)/T0, −q̇_max, q̇_max)            (bounded joints)
        −q̇_max ≤ q̇_j ≤ q̇_max                              (continuous joints)
        |u_l|, |u_m|, |ω| ≤ platform_speed_limits,   −ω_w,max ≤ M [u_l, u_m, ω] ≤ ω_w,max.

    The same bits as ``VelocityBounds.combine`` of the four limits' bounds (tested): the speed box
    is constant, and each period one compiled call writes the bounded joints' entries
    (:meth:`JointPositionLimit.box_into`); the wheel rows are the wheel-speed limit's, shared.

    :meth:`compute` returns the same :class:`VelocityBounds` every period, its box rewritten in
    place (read-only to the caller): valid until the next ``compute`` of this limit; copy it to
    keep it. Checked once, at construction; every rewrite keeps lower ≤ upper, no NaN (q is a
    checked configuration, dt > 0).

    Args:
        robot: the robot.

    Attributes:
        parts: the limits it intersects, in the order above.
        bounds: the bounds :meth:`compute` rewrites and returns (the speed box before the first
            ``compute``).

    Raises:
        InvalidParameterError: as :class:`JointPositionLimit` (a joint with lower > upper).
    """

    def __init__(self, robot: Robot) -> None:
        position, joint_speed, platform_speed = (
            JointPositionLimit(robot),
            JointVelocityLimit(robot),
            PlatformVelocityLimit(robot),
        )
        wheels = WheelSpeedLimit(robot) if robot.base is not None else None
        self.parts: tuple[Limit, ...] = (position, joint_speed, platform_speed, *([wheels] if wheels else []))
        self._position = position
        constant = VelocityBounds.combine([joint_speed.bounds, platform_speed.bounds])  # fresh arrays
        self._lower, self._upper = constant.lower, constant.upper  # the box, written in place
        lower, upper = self._lower.view(), self._upper.view()
        lower.setflags(write=False)
        upper.setflags(write=False)
        rows = wheels.bounds if wheels is not None else constant
        self.bounds = VelocityBounds(lower, upper, rows.A, rows.linear_lower, rows.linear_upper)

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """:attr:`bounds` for the period ``dt`` [s] from ``configuration``, rewritten in place."""
        self._position.box_into(configuration, dt, self._lower, self._upper)
        return self.bounds

    def kernel_data(self) -> RobotLimitsBox:
        """The arrays :meth:`compute` reads (for a compiled loop that computes these bounds itself,
        :mod:`dualmm.limits.compiled_limits`)."""
        bounds = self.bounds
        return RobotLimitsBox(
            self._position.kernel_data(),
            bounds.lower,
            bounds.upper,
            bounds.A,
            bounds.linear_lower,
            bounds.linear_upper,
        )

    def __repr__(self) -> str:
        return f"RobotLimits({', '.join(type(limit).__name__ for limit in self.parts)})"
