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
elsewhere. :class:`~dualmm.kinematics.configuration.Configuration` and the compiled closed-loop step
(:mod:`dualmm.loop._fused_step`) both read the tools this way.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.compile import all_finite, compiled
from ..core.lie import UNIT_COMPLEX_TOLERANCE, configuration_error
from ..model.robot import Robot
from ..tasks._formation_kernels import task_into, verdict

__all__ = [
    "FORMATION_BAD_CONFIGURATION",
    "FORMATION_NOT_FINITE",
    "FORMATION_OK",
    "FORMATION_SINGULAR",
    "ToolKinematics",
    "tool_point_jacobian_into",
    "tool_rotation_into",
    "tools_and_formation_into",
]

FORMATION_OK, FORMATION_BAD_CONFIGURATION, FORMATION_SINGULAR, FORMATION_NOT_FINITE = 0, 1, 2, 3
"""Outcomes of :meth:`ToolKinematics.formation`."""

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
    constants: FloatArray,
    p_tools: FloatArray,
    R_tools: FloatArray,
    J_tools: FloatArray,
) -> tuple[int, int]:
    """The check of ``Robot.check_configuration`` on q ((code, index), code 0: q valid), then, for a
    valid q, the tools' p (2, 3), R (2, 3, 3) and J (2, 6, nv) into ``p_tools``, ``R_tools``,
    ``J_tools``. ``constants``: the tools' offsets (6), placement rotations (18), supports (2 nv)."""
    code, index = configuration_error(q, unit_pairs, UNIT_COMPLEX_TOLERANCE)
    if code != 0:
        return code, index
    nv = J_world.shape[1]
    offsets = constants[0:6].reshape(2, 3)
    rotations = constants[6:24].reshape(2, 3, 3)
    support = constants[24 : 24 + 2 * nv].reshape(2, nv)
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


@compiled
def tools_and_formation_into(
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    offsets: FloatArray,
    rotations: FloatArray,
    support: FloatArray,
    convention: int,
    points: FloatArray,
    J_tools: FloatArray,
    R_tools: FloatArray,
    state: FloatArray,
    grad: FloatArray,
    h: FloatArray,
    J: FloatArray,
) -> tuple[int, float]:
    """The two tools from the joint Jacobians ``J_world`` and their parent joints' placements
    (t1, R1), (t2, R2) — points (2, 3) and translational Jacobians (2, 3, nv)
    (:func:`tool_point_jacobian_into`; offsets (2, 3), support (2, nv)) and, when ``R_tools`` is
    (2, 3, 3), rotations R_parent R_offset (:func:`tool_rotation_into`; ``rotations`` (2, 3, 3)) —
    then the formation h (6,), J (6, nv) of :func:`dualmm.tasks._formation_kernels.task_into`
    (``state`` (6,), ``grad`` (3, 3): workspace): the formation's (code, value) of ``verdict``.
    What every compiled step (the paper's, the qp one, the refinement's corrections, the per-call
    formation) computes first."""
    for tool in range(2):
        t, R = (t1, R1) if tool == 0 else (t2, R2)  # the placement of the tool's parent joint
        tool_point_jacobian_into(J_world, t, R, offsets[tool], support[tool], points[tool], J_tools[tool])
        if R_tools.shape[0] == 2:
            tool_rotation_into(R, rotations[tool], R_tools[tool])
    state[0], state[1], state[2], state[3], state[4], state[5] = 0.0, np.inf, 0.0, np.inf, 0.0, np.inf
    task_into(points[0], points[1], J_tools[0], J_tools[1], convention, state, grad, h, J)
    return verdict(state)


@compiled
def _formation_kinematics(
    q: FloatArray,
    unit_pairs: npt.NDArray[np.int64],
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    constants: FloatArray,
    convention: int,
    work: FloatArray,
    h: FloatArray,
    J: FloatArray,
) -> tuple[int, int, float]:
    """The check of q, the tools' points and translational Jacobians (as :func:`_configuration_kinematics`)
    and the formation h (6,), J (6, nv) of :func:`dualmm.tasks._formation_kernels.task_into` into
    ``h``, ``J``: (outcome, code, value) — FORMATION_OK; FORMATION_BAD_CONFIGURATION with the code and
    index of :func:`dualmm.core.lie.configuration_error`; FORMATION_SINGULAR with the formation's
    (code, value) of ``verdict``; FORMATION_NOT_FINITE (h or J overflowed float64)."""
    code, index = configuration_error(q, unit_pairs, UNIT_COMPLEX_TOLERANCE)
    if code != 0:
        return FORMATION_BAD_CONFIGURATION, code, float(index)
    nv = J_world.shape[1]
    offsets = constants[0:6].reshape(2, 3)
    support = constants[24 : 24 + 2 * nv].reshape(2, nv)
    points = work[0:6].reshape(2, 3)
    state, grad = work[6:12], work[12:21].reshape(3, 3)
    J_linear = work[21 : 21 + 6 * nv].reshape(2, 3, nv)
    no_rotations = work[0:0].reshape(0, 3, 3)
    code, value = tools_and_formation_into(
        J_world, t1, R1, t2, R2, offsets, no_rotations, support, convention,
        points, J_linear, no_rotations, state, grad, h, J,
    )  # fmt: skip
    if code != 0:
        return FORMATION_SINGULAR, code, value
    if not (all_finite(h) and all_finite(J.ravel())):
        return FORMATION_NOT_FINITE, 0, 0.0
    return FORMATION_OK, 0, 0.0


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
        constants: [offsets (6), rotations (18), supports (2 nv)]: the layout the compiled passes
            read.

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
        self._model, self._data, self._nq, self._unit_pairs = model, data, model.nq, robot.unit_pairs
        self.constants = np.concatenate([self.offsets.ravel(), self.rotations.ravel(), supports.ravel()])
        (self._t1, self._R1), (self._t2, self._R2) = self.parent_placements
        self._J_world = data.J  # a view: Pinocchio keeps the buffer in place
        self._formation_work = np.empty(21 + 6 * model.nv)  # workspace of _formation_kinematics

    def compute(
        self, q: FloatArray, p_tools: FloatArray, R_tools: FloatArray, J_tools: FloatArray
    ) -> tuple[int, int]:
        """``pinocchio.computeJointJacobians`` at the float64 (nq,) q, then the check of q and the
        tools' p (2, 3), R (2, 3, 3), J (2, 6, nv) into the given arrays in one compiled pass:
        (0, 0), or the (code, index) of :func:`dualmm.core.lie.configuration_error` (outputs unset)."""
        pin.computeJointJacobians(self._model, self._data, q)  # also the joint placements data.oMi
        return _configuration_kinematics(
            q,
            self._unit_pairs,
            self._J_world,
            self._t1,
            self._R1,
            self._t2,
            self._R2,
            self.constants,
            p_tools,
            R_tools,
            J_tools,
        )

    def formation(
        self, q: FloatArray, convention: int, h: FloatArray, J: FloatArray
    ) -> tuple[int, int, float]:
        """``pinocchio.computeJointJacobians`` at the float64 (nq,) q, then, in one compiled pass, the
        check of q, the tools' points and Jacobians and the formation h (6,), J (6, nv) of angle
        convention ``convention`` (a code of :func:`dualmm.tasks._formation_kernels.convention_code`)
        into ``h``, ``J``: the (outcome, code, value) of :func:`_formation_kinematics`. The same
        arithmetic as a :class:`~dualmm.kinematics.configuration.Configuration` read by
        :meth:`dualmm.tasks.FormationTask.compute`, without the Configuration."""
        pin.computeJointJacobians(self._model, self._data, q)
        return _formation_kinematics(
            q,
            self._unit_pairs,
            self._J_world,
            self._t1,
            self._R1,
            self._t2,
            self._R2,
            self.constants,
            convention,
            self._formation_work,
            h,
            J,
        )
