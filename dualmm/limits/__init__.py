"""Limits: bounds on v over one control period, one class a file; the qp solver takes their union.

- :class:`VelocityBounds` (``velocity_bounds.py``): a box and linear rows on v.
- :class:`Limit` (``limit.py``): the interface, ``compute(configuration, dt) -> VelocityBounds``;
  :class:`LimitKernel`, the spec of a compiled kernel a limit declares (``kernels()``);
  :class:`KernelLimit` (``kernel_limit.py``), a limit computed by its kernels, as the composed loop
  computes it.
- :class:`JointPositionLimit`, :class:`JointVelocityLimit`, :class:`PlatformVelocityLimit`,
  :class:`WheelSpeedLimit`: the robot's joint, platform and mecanum wheel limits.
- :class:`JointAccelerationLimit`, :class:`WheelAccelerationLimit`: |v(k) − v(k−1)| ≤ a·T0 (stateful,
  with the braking distance to the joint position limits), from ``robot.actuators``.
- :class:`JointTorqueLimit`: the quasi-static joint torques (gravity, the payload, the commanded
  acceleration's inertia) at the next configuration within the motors' torque limits.
- :class:`CollisionAvoidanceLimit`: velocity-damper rows keeping the arms, the platform, the
  carried object and the scene's obstacles apart (coal distances).
- :class:`RobotLimits`: the four above as one limit (one compiled call a period).
- :class:`CombinedLimits`: any list of limits as one (their intersection in one ``compute``), what a
  per-call control loop calls once a period.
- :func:`default_limits`: all of them that apply to a robot, as one :class:`RobotLimits`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..core.bounds import VelocityBounds
from .collision_avoidance import CollisionAvoidanceLimit
from .combined_limits import CombinedLimits
from .joint_acceleration import JointAccelerationLimit
from .joint_position import JointPositionLimit
from .joint_torque import JointTorqueLimit
from .joint_velocity import JointVelocityLimit
from .kernel_limit import KernelLimit
from .limit import Limit, LimitKernel
from .platform_velocity import PlatformVelocityLimit
from .robot_limits import RobotLimits
from .wheel_acceleration import WheelAccelerationLimit
from .wheel_speed import WheelSpeedLimit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "CollisionAvoidanceLimit",
    "CombinedLimits",
    "JointAccelerationLimit",
    "JointPositionLimit",
    "JointTorqueLimit",
    "JointVelocityLimit",
    "KernelLimit",
    "Limit",
    "LimitKernel",
    "PlatformVelocityLimit",
    "RobotLimits",
    "VelocityBounds",
    "WheelAccelerationLimit",
    "WheelSpeedLimit",
    "default_limits",
]


def default_limits(robot: Robot) -> list[Limit]:
    """The robot's joint position and speed limits, its platform speed limits and, with a
    mecanum base, the wheel-speed limit: one :class:`RobotLimits` (their intersection, the same
    bits as combining the four, in one compiled call a period); then the acceleration limits
    ``robot.actuators`` has (joints, and wheels of a mecanum base)."""
    limits: list[Limit] = [RobotLimits(robot)]
    if robot.actuators.joint_acceleration is not None:
        limits.append(JointAccelerationLimit(robot))
    if robot.base is not None and robot.actuators.wheel_acceleration is not None:
        limits.append(WheelAccelerationLimit(robot))
    return limits
