"""The tools' placements and frame Jacobians from Pinocchio's joint Jacobians, in one compiled pass.

After ``pinocchio.computeJointJacobians`` the data holds each joint's placement (``data.oMi``) and
the joint Jacobians in the world frame (``data.J``, (6, nv), columns [linear; angular] of the
joint axes at the world origin). A tool frame i, rigidly attached to its parent joint at the
placement (offset o_i, rotation R_o,i), is then placed and differentiated without another
Pinocchio call, with Pinocchio's own arithmetic (the same IEEE operations as
``updateFramePlacement`` and ``getFrameJacobian(..., LOCAL_WORLD_ALIGNED)``, so the same bits):

    p_i = R_parent o_i + t_parent,   R_i = R_parent R_o,i,
    J_i[:3, j] = J_world[:3, j] − p_i × J_world[3:, j],   J_i[3:, j] = J_world[3:, j]

for the columns j of the joints on the path from the root to the tool (the tool's support), 0
elsewhere. :class:`~dualmm.kinematics.configuration.Configuration` and the refinement's compiled
prediction (:mod:`dualmm.control._refinement_kernels`) both read the tools this way.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.compile import compiled
from ..core.lie import UNIT_COMPLEX_TOLERANCE, configuration_error
from ..model.robot import Robot

__all__ = [
    "ToolKinematics",
    "tool_point_jacobian_into",
    "tool_rotation_into",
]

FloatArray = npt.NDArray[np.float64]


@compiled
def tool_point_jacobian_into(
    J_world: FloatArray,
    t: FloatArray,
    R: FloatArray,
    offset: FloatArray,
    support: FloatArray,
    p: FloatArray,
    J_linear: FloatArray,
) -> None:
    """p = R offset + t (3,) and the translational LOCAL_WORLD_ALIGNED frame Jacobian (3, nv) of that
    point, J_world[:3] − p × J_world[3:] on the columns where ``support`` is nonzero, 0 elsewhere."""
    for i in range(3):
        p[i] = R[i, 0] * offset[0] + R[i, 1] * offset[1] + R[i, 2] * offset[2] + t[i]
    for j in range(J_world.shape[1]):
        if support[j] == 0.0:
            for i in range(3):
                J_linear[i, j] = 0.0
            continue
        wx, wy, wz = J_world[3, j], J_world[4, j], J_world[5, j]
        J_linear[0, j] = J_world[0, j] - (p[1] * wz - p[2] * wy)
        J_linear[1, j] = J_world[1, j] - (p[2] * wx - p[0] * wz)
        J_linear[2, j] = J_world[2, j] - (p[0] * wy - p[1] * wx)


@compiled
def tool_rotation_into(R: FloatArray, rotation: FloatArray, R_tool: FloatArray) -> None:
    """R_tool (3, 3) = R rotation: the tool's world rotation from its parent joint's R and its
    placement rotation in that joint (the arithmetic of ``updateFramePlacement``)."""
    for i in range(3):
        for j in range(3):
            R_tool[i, j] = R[i, 0] * rotation[0, j] + R[i, 1] * rotation[1, j] + R[i, 2] * rotation[2, j]


@compiled
def _configuration_kinematics(
    q: FloatArray,
    unit_pairs: npt.NDArray[np.int64],
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    offsets: FloatArray,
    rotations: FloatArray,
    support: FloatArray,
    p_tools: FloatArray,
    R_tools: FloatArray,
    J_tools: FloatArray,
) -> tuple[int, int]:
    """The check of ``Robot.check_configuration`` on q ((code, index), code 0: q valid), then, for a
    valid q, the tools' p (2, 3), R (2, 3, 3) and J (2, 6, nv) into ``p_tools``, ``R_tools``,
    ``J_tools``, from the tools' offsets (2, 3), placement rotations (2, 3, 3) and supports (2, nv)
    (:class:`ToolKinematics`; separate arrays, not reshaped views of ``constants``: numba compiles
    the reshapes' code, a quarter of this kernel's compilation)."""
    code, index = configuration_error(q, unit_pairs, UNIT_COMPLEX_TOLERANCE)
    if code != 0:
        return code, index
    nv = J_world.shape[1]
    for tool in range(2):
        t, R = (t1, R1) if tool == 0 else (t2, R2)
        J = J_tools[tool]
        tool_point_jacobian_into(J_world, t, R, offsets[tool], support[tool], p_tools[tool], J[0:3])
        tool_rotation_into(R, rotations[tool], R_tools[tool])
        for j in range(nv):
            on = support[tool, j] != 0.0
            for i in range(3):
                J[3 + i, j] = J_world[3 + i, j] if on else 0.0
    return 0, 0


class ToolKinematics:
    """A robot's tool geometry for the compiled passes: each tool's parent joint, its placement in
    that joint (offset, rotation) and its support (the velocity components that move it), and the
    views of the parent joints' placements in ``robot.data.oMi`` (Pinocchio updates them in place).

    Args:
        robot: the robot.

    Attributes:
        parent_joints: the two tools' parent joint ids.
        offsets: (2, 3) the tools' positions in their parent joints' frames [m].
        rotations: (2, 3, 3) the tools' rotations in their parent joints' frames.
        supports: (2, nv) 1.0 where a velocity component moves the tool, else 0.0.
        parent_placements: ((t1, R1), (t2, R2)) views of the parent joints' world placements.
        q_shape, J_shape: (nq,) and (2, 6, nv), the shapes of q and of the tools' Jacobians.
        constants: [offsets (6), rotations (18), supports (2 nv)]: the packed layout
            ``Formation.task``'s and the refinement's compiled passes read
            (:func:`dualmm.tasks._formation_kernels._formation_kinematics`); this class's own pass
            takes the three arrays.

    Use :func:`dualmm.kinematics.configuration.tool_kinematics` for a robot's one shared instance.
    """

    def __init__(self, robot: Robot) -> None:
        model, data = robot.model, robot.data
        frames = [model.frames[frame] for frame in robot.tool_frame_ids]
        self.parent_joints = tuple(int(frame.parentJoint) for frame in frames)
        self.offsets = np.array([frame.placement.translation for frame in frames])
        supports = np.zeros((2, model.nv))
        for tool, joint in enumerate(self.parent_joints):
            while joint > 0:  # the joints from the root to the tool's parent move it
                joint_model = model.joints[joint]
                supports[tool, joint_model.idx_v : joint_model.idx_v + joint_model.nv] = 1.0
                joint = model.parents[joint]
        self.supports = supports
        self.q_shape, self.J_shape = (model.nq,), (2, 6, model.nv)
        self.parent_placements = tuple(
            (data.oMi[joint].translation, data.oMi[joint].rotation) for joint in self.parent_joints
        )
        self.rotations = np.array([frame.placement.rotation for frame in frames])
        self.model, self.data, self.unit_pairs = model, data, robot.unit_pairs
        self.constants = np.concatenate([self.offsets.ravel(), self.rotations.ravel(), supports.ravel()])
        (self._t1, self._R1), (self._t2, self._R2) = self.parent_placements
        self.J_world = data.J  # a view: Pinocchio keeps the buffer in place

    def compute(
        self, q: FloatArray, p_tools: FloatArray, R_tools: FloatArray, J_tools: FloatArray
    ) -> tuple[int, int]:
        """``pinocchio.computeJointJacobians`` at the float64 (nq,) q, then the check of q and the
        tools' p (2, 3), R (2, 3, 3), J (2, 6, nv) into the given arrays in one compiled pass:
        (0, 0), or the (code, index) of :func:`dualmm.core.lie.configuration_error` (outputs unset)."""
        pin.computeJointJacobians(self.model, self.data, q)  # also the joint placements data.oMi
        return _configuration_kinematics(
            q,
            self.unit_pairs,
            self.J_world,
            self._t1,
            self._R1,
            self._t2,
            self._R2,
            self.offsets,
            self.rotations,
            self.supports,
            p_tools,
            R_tools,
            J_tools,
        )
