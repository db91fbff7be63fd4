"""Platform speed limits: |u_l|, |u_m| [m/s] and |ω| [rad/s] of Eq. (5)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..core.bounds import VelocityBounds
from ..kinematics.configuration import Configuration
from .limit import Limit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["PlatformVelocityLimit"]


class PlatformVelocityLimit(Limit):
    """|[u_l, u_m, ω]| ≤ ``robot.platform_speed_limits`` componentwise; the joints are not bounded.

    Args:
        robot: the robot.
    """

    def __init__(self, robot: Robot) -> None:
        speed = np.full(robot.nv, np.inf)
        speed[:3] = robot.platform_speed_limits
        self.bounds = VelocityBounds.box(-speed, speed)
        """The constant box, the same object every period."""

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The constant box."""
        return self.bounds
