"""The mecanum wheel-speed limit: |ω_w| ≤ ω_w,max for each wheel, linear rows on [u_l, u_m, ω]."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidParameterError
from .kernel_limit import KernelLimit, constant_bounds

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["WheelSpeedLimit"]


class WheelSpeedLimit(KernelLimit):
    """−ω_w,max ≤ M [u_l, u_m, ω] ≤ ω_w,max: four linear rows, M the mecanum matrix of
    :class:`~dualmm.model.mecanum.MecanumBase` (wheels FL, FR, RL, RR).

    Constant rows (:func:`~dualmm.limits.kernel_limit.constant_bounds`): :attr:`bounds`, the same
    object every period.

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
        super().__init__(robot.nv, [constant_bounds(-unbounded, unbounded, rows, -limit, limit)])
