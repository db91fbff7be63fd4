"""Joint speed limits: |q̇_j| ≤ q̇_max,j for every one-DOF joint."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .kernel_limit import KernelLimit, constant_bounds

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["JointVelocityLimit"]


class JointVelocityLimit(KernelLimit):
    """−q̇_max ≤ q̇ ≤ q̇_max for every one-DOF joint (the URDF's velocity limits, or the robot's
    default speed limit where the URDF gives none); the platform is not bounded (±inf).

    A constant box (:func:`~dualmm.limits.kernel_limit.constant_bounds`): :attr:`bounds`, the same
    object every period.

    Args:
        robot: the robot.
    """

    def __init__(self, robot: Robot) -> None:
        speed = np.full(robot.nv, np.inf)
        speed[3:] = robot.joint_limits()[2]
        super().__init__(robot.nv, [constant_bounds(-speed, speed)])
