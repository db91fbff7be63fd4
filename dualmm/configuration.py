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

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["Configuration"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Configuration:
    """The kinematics of one configuration q of a robot.

    Args:
        robot: the robot (:func:`dualmm.robot.load_robot`).
        q: (nq,) configuration (:meth:`dualmm.robot.Robot.configuration` builds one).

    Attributes:
        robot: the robot.
        q: (nq,) the configuration, a read-only copy.
        p_tools: (2, 3) world positions of the tool frames (arm 1, arm 2) [m], Eq. (1).
        R_tools: (2, 3, 3) world rotations of the tool frames.
        J_tools: (2, 6, nv) their ``LOCAL_WORLD_ALIGNED`` frame Jacobians w.r.t. v, rows
            [linear [m/s]; angular [rad/s]].
        model, data: the robot's Pinocchio model and data, holding this configuration's joint
            placements (``data.oMi``), the tools' frame placements (``data.oMf``) and the joint
            Jacobians (``data.J``): valid until the next Configuration of the same robot is built
            (the robot has one ``pinocchio.Data``).

    Raises:
        InvalidArrayError: q of the wrong shape, non-finite, or with a [cos, sin] pair off the
            unit circle.
    """

    __slots__ = ("J_tools", "R_tools", "data", "model", "p_tools", "q", "robot")

    def __init__(self, robot: Robot, q: npt.ArrayLike) -> None:
        q = robot.check_configuration(q).copy()
        q.setflags(write=False)
        model, data = robot.model, robot.data
        pin.computeJointJacobians(model, data, q)  # also the joint placements data.oMi
        J_tools = np.empty((2, 6, model.nv))
        p_tools = np.empty((2, 3))
        R_tools = np.empty((2, 3, 3))
        for i, (frame_id, (translation, rotation)) in enumerate(
            zip(robot.tool_frame_ids, robot.tool_placement_views)
        ):
            # getFrameJacobian places its frame (data.oMf[frame_id], whose views these are) on the way
            J_tools[i] = pin.getFrameJacobian(model, data, frame_id, _LWA)
            p_tools[i] = translation
            R_tools[i] = rotation
        for array in (J_tools, p_tools, R_tools):
            array.setflags(write=False)
        self.robot, self.q, self.model, self.data = robot, q, model, data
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
