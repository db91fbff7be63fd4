"""The kinematics of one configuration, computed once: forward kinematics, tool frames, Jacobians.

A :class:`Configuration` is the checked snapshot every task and limit reads (pink's
``Configuration``): q is checked once at construction, the joint placements, frame placements and
joint Jacobians are computed once, and nothing downstream re-checks q or recomputes kinematics.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .robot import Robot, _frame_id

__all__ = ["Configuration"]


class Configuration:
    """Kinematics of the robot at one configuration q (nq,).

    Attributes:
        robot: the robot.
        q: (nq,) read-only copy of the configuration.
        model, data: the robot's Pinocchio model and data, holding this configuration's joint
            placements ``oMi``, frame placements ``oMf`` and joint Jacobians (valid until the next
            Configuration of the same robot is built).
        p_tools: (2, 3) world positions of the two tool frames [m].
        R_tools: (2, 3, 3) world rotations of the two tool frames.
        J_tools: (2, 6, nv) ``LOCAL_WORLD_ALIGNED`` frame Jacobians of the tools with respect to v,
            rows [linear; angular].

    Raises:
        InvalidArrayError: q of the wrong shape, not finite, or with a non-unit [cos, sin] pair.
    """

    def __init__(self, robot: Robot, q: npt.ArrayLike) -> None:
        self.robot = robot
        q = robot.check_configuration(q).copy()
        q.setflags(write=False)
        self.q = q
        self.model, self.data = robot.model, robot.data
        pin.computeJointJacobians(self.model, self.data, q)  # also the joint placements oMi
        pin.updateFramePlacements(self.model, self.data)
        placements = [self.data.oMf[frame] for frame in robot.tool_frame_ids]
        self.p_tools = np.array([placement.translation for placement in placements])  # (2, 3)
        self.R_tools = np.array([placement.rotation for placement in placements])  # (2, 3, 3)
        self.J_tools = np.array([self.frame_jacobian(frame) for frame in robot.tool_frame_ids])  # (2, 6, nv)
        for array in (self.p_tools, self.R_tools, self.J_tools):
            array.setflags(write=False)

    def frame_placement(self, frame: int | str) -> pin.SE3:
        """World placement of a frame (a copy).

        Raises:
            UnknownFrameError: a frame name the model does not have.
        """
        return self.data.oMf[self._frame(frame)].copy()

    def frame_jacobian(self, frame: int | str) -> npt.NDArray[np.float64]:
        """(6, nv) ``LOCAL_WORLD_ALIGNED`` Jacobian of a frame with respect to v, rows [linear; angular].

        Raises:
            UnknownFrameError: a frame name the model does not have.
        """
        return pin.getFrameJacobian(self.model, self.data, self._frame(frame), pin.LOCAL_WORLD_ALIGNED)

    def joint_jacobian(self, joint_id: int) -> npt.NDArray[np.float64]:
        """(6, nv) ``LOCAL_WORLD_ALIGNED`` Jacobian at the origin of joint ``joint_id``, rows
        [linear; angular]."""
        return pin.getJointJacobian(self.model, self.data, joint_id, pin.LOCAL_WORLD_ALIGNED)

    def _frame(self, frame: int | str) -> int:
        return _frame_id(self.model, frame) if isinstance(frame, str) else int(frame)
