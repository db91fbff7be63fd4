"""The robot's own limits as one: joint positions, joint speeds and platform speeds as one box, the
mecanum wheel speeds as constant rows."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .joint_position import JointPositionLimit
from .joint_velocity import JointVelocityLimit
from .kernel_limit import KernelLimit
from .limit import Limit
from .platform_velocity import PlatformVelocityLimit
from .wheel_speed import WheelSpeedLimit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["RobotLimits"]


class RobotLimits(KernelLimit):
    """The intersection of :class:`JointPositionLimit`, :class:`JointVelocityLimit`,
    :class:`PlatformVelocityLimit` and, with a mecanum base, :class:`WheelSpeedLimit`, in one limit:

        max(clip((q_min − q)/T0, ±q̇_max), −q̇_max) = clip((q_min − q)/T0, −q̇_max, q̇_max) ≤ q̇_j
        ≤ clip((q_max − q)/T0, −q̇_max, q̇_max)            (bounded joints)
        −q̇_max ≤ q̇_j ≤ q̇_max                              (continuous joints)
        |u_l|, |u_m|, |ω| ≤ platform_speed_limits,   −ω_w,max ≤ M [u_l, u_m, ω] ≤ ω_w,max.

    Its kernels are its parts' (joint speeds, platform speeds, wheel speeds, joint positions, in
    that order): the same bits as ``VelocityBounds.combine`` of the four limits' bounds (the wheel
    speeds' box is unbounded; the joint position rates, within ±q̇_max, replace the speed box's
    entries of the bounded joints). The three constant parts are computed once, at construction.

    :meth:`compute` returns the same :class:`VelocityBounds` every period, rewritten in place (read
    only to the caller): valid until the next ``compute`` of this limit; copy it to keep it.

    Args:
        robot: the robot.

    Attributes:
        parts: the limits it intersects, in the order of the formula above.
        bounds: the bounds :meth:`compute` rewrites and returns.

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
        kernels = [
            kernel
            for part in (joint_speed, platform_speed, *([wheels] if wheels else []), position)
            for kernel in part.kernels() or ()
        ]
        super().__init__(robot.nv, kernels, reuse=True)

    def __repr__(self) -> str:
        return f"RobotLimits({', '.join(type(limit).__name__ for limit in self.parts)})"
