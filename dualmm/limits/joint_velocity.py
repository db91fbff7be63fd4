"""Joint speed limits: |q̇_j| ≤ q̇_max,j for every one-DOF joint."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..core.bounds import VelocityBounds
from ..kinematics.configuration import Configuration
from .limit import Limit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["JointVelocityLimit"]


class JointVelocityLimit(Limit):
    """−q̇_max ≤ q̇ ≤ q̇_max for every one-DOF joint (the URDF's velocity limits, or the robot's
    default speed limit where the URDF gives none); the platform is not bounded (±inf).

    Args:
        robot: the robot.
    """

    def __init__(self, robot: Robot) -> None:
        speed = np.full(robot.nv, np.inf)
        speed[3:] = robot.joint_limits()[2]
        self.bounds = VelocityBounds.box(-speed, speed)
        """The constant box, the same object every period."""

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The constant box (it depends on neither the configuration nor the period)."""
        return self.bounds
