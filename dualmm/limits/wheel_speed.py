"""The mecanum wheel-speed limit: |ω_w| ≤ ω_w,max for each wheel, linear rows on [u_l, u_m, ω]."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..core.bounds import VelocityBounds
from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from .limit import Limit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["WheelSpeedLimit"]


class WheelSpeedLimit(Limit):
    """−ω_w,max ≤ M [u_l, u_m, ω] ≤ ω_w,max: four linear rows, M the mecanum matrix of
    :class:`~dualmm.model.mecanum.MecanumBase` (wheels FL, FR, RL, RR).

    Args:
        robot: a robot with a mecanum base (``robot.base``).

    Raises:
        InvalidParameterError: the robot has no mecanum base.
    """

    def __init__(self, robot: Robot) -> None:
        if robot.base is None:
            raise InvalidParameterError(f"robot {robot.name!r} has no mecanum base: no wheel-speed limit")
        rows = np.zeros((4, robot.nv))  # wheel speeds = M [u_l, u_m, ω]
        rows[:, :3] = robot.base.matrix
        limit = np.full(4, robot.base.max_wheel_speed)
        unbounded = np.full(robot.nv, np.inf)
        self.bounds = VelocityBounds(-unbounded, unbounded, rows, -limit, limit)
        """The constant rows, the same object every period."""
        for array in (rows, limit):
            array.setflags(write=False)

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The constant rows."""
        return self.bounds
