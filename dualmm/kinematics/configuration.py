"""One configuration of the robot and its kinematics, computed once: what tasks and limits read.

``Configuration(robot, q)`` checks q once (shape, finite, unit [cos, sin] pairs), then runs the
forward kinematics and the joint Jacobians (``pinocchio.computeJointJacobians``) and reads the two
tool frames: their world placements and their 6-D frame Jacobians in ``LOCAL_WORLD_ALIGNED``
(origin at the tool, axes of the world), with respect to v = [u_l, u_m, ω, q̇...] (the planar
base's columns w.r.t. the platform-frame velocity of Eq. (5), DESIGN.md §2)::

    [ṗ_i; ω_i] = J_tools[i] v,     J_tools[i] = [J_i (3, nv) translation; (3, nv) rotation]

Nothing downstream re-checks q or recomputes kinematics.
"""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

if TYPE_CHECKING:
    from ..model.robot import Robot
    from .tool_kinematics import ToolKinematics

__all__ = ["Configuration", "tool_kinematics"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Configuration:
    """The kinematics of one configuration q of a robot.

    Args:
        robot: the robot (:func:`dualmm.robots.loading.load_robot`).
        q: (nq,) configuration (:meth:`dualmm.model.robot.Robot.configuration` builds one).

    Attributes:
        robot: the robot.
        q: (nq,) the configuration, a read-only copy.
        p_tools: (2, 3) world positions of the tool frames (arm 1, arm 2) [m], Eq. (1).
        R_tools: (2, 3, 3) world rotations of the tool frames; column 0, the tool's x axis,
            points out of the gripper on every bundled robot (DESIGN.md §3b).
        J_tools: (2, 6, nv) their ``LOCAL_WORLD_ALIGNED`` frame Jacobians w.r.t. v, rows
            [linear [m/s]; angular [rad/s]].
        model, data: the robot's Pinocchio model and data, holding this configuration's joint
            placements (``data.oMi``) and the joint Jacobians (``data.J``): valid until the next
            Configuration of the same robot is built (the robot has one ``pinocchio.Data``).
            ``data.oMf`` is not updated (:meth:`frame_placement` places a frame).

    Raises:
        InvalidArrayError: q of the wrong shape, non-finite, or with a [cos, sin] pair off the
            unit circle.
    """

    __slots__ = ("J_tools", "R_tools", "data", "model", "p_tools", "q", "robot")

    def __init__(self, robot: Robot, q: npt.ArrayLike) -> None:
        tools = _TOOLS.get(robot) or tool_kinematics(robot)
        if not (q.__class__ is np.ndarray and q.dtype == np.float64 and q.shape == tools.q_shape):  # type: ignore[union-attr]
            q = robot.check_configuration(q)  # converts, or raises naming the culprit
        q = q.copy()  # type: ignore[union-attr]
        J_tools, p_tools, R_tools = np.empty(tools.J_shape), np.empty((2, 3)), np.empty((2, 3, 3))
        if tools.compute(q, p_tools, R_tools, J_tools)[0]:
            robot.check_configuration(q)  # raises, naming the entry
        for array in (q, J_tools, p_tools, R_tools):
            array.setflags(write=False)
        self.robot, self.q, self.model, self.data = robot, q, robot.model, robot.data
        self.p_tools, self.R_tools, self.J_tools = p_tools, R_tools, J_tools

    def frame_placement(self, frame: int | str) -> pin.SE3:
        """World placement of a frame (by id or name), a copy.

        Raises:
            UnknownFrameError: a name the model does not have.
        """
        return pin.updateFramePlacement(self.model, self.data, self.robot.frame_id(frame)).copy()

    def frame_jacobian(self, frame: int | str) -> npt.NDArray[np.float64]:
        """(6, nv) ``LOCAL_WORLD_ALIGNED`` Jacobian of a frame (by id or name) w.r.t. v.

        Raises:
            UnknownFrameError: a name the model does not have.
        """
        return pin.getFrameJacobian(self.model, self.data, self.robot.frame_id(frame), _LWA)

    def joint_jacobian(self, joint_id: int) -> npt.NDArray[np.float64]:
        """(6, nv) ``LOCAL_WORLD_ALIGNED`` Jacobian of a joint's origin w.r.t. v."""
        return pin.getJointJacobian(self.model, self.data, int(joint_id), _LWA)

    def __repr__(self) -> str:
        return f"Configuration(robot={self.robot.name!r}, q={np.array2string(self.q, precision=4)})"


_TOOLS: weakref.WeakKeyDictionary[Robot, ToolKinematics] = weakref.WeakKeyDictionary()


def tool_kinematics(robot: Robot) -> ToolKinematics:
    """The robot's one :class:`~dualmm.kinematics.tool_kinematics.ToolKinematics`, built on first use (its
    views of ``robot.data`` follow every Pinocchio update): what Configuration, Formation and the
    compiled steps share."""
    tools = _TOOLS.get(robot)
    if tools is None:  # the first use on this robot
        from .tool_kinematics import ToolKinematics  # imports robot.py, which imports this module

        tools = _TOOLS[robot] = ToolKinematics(robot)
    return tools
