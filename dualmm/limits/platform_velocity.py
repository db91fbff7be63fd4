"""Platform speed limits: |u_l|, |u_m| [m/s] and |ω| [rad/s] of Eq. (5)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .kernel_limit import KernelLimit, constant_bounds

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["PlatformVelocityLimit"]


class PlatformVelocityLimit(KernelLimit):
    """|[u_l, u_m, ω]| ≤ ``robot.platform_speed_limits`` componentwise; the joints are not bounded.

    A constant box (:func:`~dualmm.limits.kernel_limit.constant_bounds`): :attr:`bounds`, the same
    object every period.

    Args:
        robot: the robot.
    """

    def __init__(self, robot: Robot) -> None:
        speed = np.full(robot.nv, np.inf)
        speed[:3] = robot.platform_speed_limits
        super().__init__(robot.nv, [constant_bounds(-speed, speed)])
