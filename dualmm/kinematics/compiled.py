"""Compiled forward kinematics and frame Jacobians: what a compiled closed loop calls instead of Pinocchio.

A :class:`KinematicsTable` holds a Pinocchio model's joint tree and some frames (the two tools, and
any others) as flat arrays; :func:`frames_into`, a compiled kernel (numba, ``dualmm.core.compile``),
computes from q and the table, with no Python object and no allocation, the world placement of
every joint on the frames' paths and, for each frame f, its world position p_f (3,) [m], rotation
R_f (3, 3) and its ``LOCAL_WORLD_ALIGNED`` frame Jacobian J_f (6, nv) w.r.t. v, rows
[linear [m/s]; angular [rad/s]]: the numbers of ``pinocchio.computeJointJacobians``,
``updateFramePlacements`` and ``getFrameJacobian(model, data, f, LOCAL_WORLD_ALIGNED)`` (to
rounding; tested at 1e-12).

Placements. Joint i (Pinocchio's order, parents first) with parent λ(i), placement in its parent
M_λi = (R_λi, t_λi) (``model.jointPlacements[i]``) and joint motion M_J(q_i)::

    oMi = oMλ(i) · M_λi · M_J(q_i),     oMf = oMparent(f) · M_f     (``model.frames[f].placement``)

with M_J a rotation by the angle θ about the joint's axis a (a revolute joint: θ = q_i [rad]; a
continuous one, ``JointModelRevoluteUnbounded*``: [cos θ, sin θ] = q_i), a translation d a
(prismatic, d = q_i [m]), or, for the planar joint (SE(2)), q_i = [x, y, cos ψ, sin ψ]: a
translation (x, y, 0) and a rotation by ψ about z. An axis ±e_k (Pinocchio's RX/RY/RZ, PX/PY/PZ,
RUBX/…, and the ``Unaligned`` variants along a signed unit axis) rotates two columns of the
rotation; any other axis takes Rodrigues' formula R(a, θ) = cos θ I + sin θ [a]× + (1 − cos θ) a aᵀ.

Jacobian columns (LWA: origin at the frame point p, world axes), for each joint i on the path from
the root to the frame, with R_i, t_i its world rotation and position:

    revolute (any):  w = R_i a,   J[:3, v_i] = w × (p − t_i),   J[3:, v_i] = w
    prismatic:       J[:3, v_i] = R_i a,                      J[3:, v_i] = 0
    planar [u_l, u_m, ω] (the joint's own frame, DESIGN.md §2):
                     J[:3, v_i]     = R_i e_x,  J[:3, v_i + 1] = R_i e_y,   J[3:, v_i : v_i + 2] = 0
                     J[:3, v_i + 2] = R_i e_z × (p − t_i),   J[3:, v_i + 2] = R_i e_z

and 0 in the columns of joints off the path. The sines and cosines are :func:`sin_cos`'s (within
1.2e-16 of libm's, twice as fast).

From another compiled kernel (the generated loop), with the table's arrays, one workspace and the
outputs allocated once (the tools are frames 0 and 1 when the table was built from
``robot.tool_frame_ids``)::

    frames_into(q, joints, geometry, path, frame_joints, frame_geometry, placements, p, R, J)
    points_into(q, joints, geometry, path, frame_joints, frame_geometry, placements, p, J_linear)

:func:`points_into` is the same computation without the rotations R and the angular rows of J
(J_linear (k, 3, nv)): what a point task such as the formation reads.

:class:`CompiledKinematics` is the per-call wrapper; :func:`check_against_pinocchio` the check a
run makes once, at its first state. Other joints (free-flyer, spherical, translation,
universal, helical, ellipsoid, composite, mimic) have no table: :func:`unsupported_joints` names
them, and a loop over such a model keeps Pinocchio (a host stage).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.compile import compiled
from ..core.trig import sin_cos
from ..errors import InvalidParameterError, KinematicsMismatchError, UnsupportedJointError

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "CompiledKinematics",
    "KinematicsMismatchError",
    "KinematicsTable",
    "UnsupportedJointError",
    "check_against_pinocchio",
    "compiled_kinematics_supports",
    "frames_into",
    "kinematics_table",
    "points_into",
    "unsupported_joints",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

PLANAR, REVOLUTE, REVOLUTE_UNBOUNDED, PRISMATIC = 0, 1, 2, 3
"""Joint kinds (column ``KIND`` of :attr:`KinematicsTable.joints`)."""
GENERAL_AXIS = 3
"""Axis code of a joint whose axis is not ±e_x, ±e_y, ±e_z (codes 0, 1, 2)."""
PARENT, KIND, AXIS, IDX_Q, IDX_V, ROTATED = range(6)
"""Columns of :attr:`KinematicsTable.joints`."""

_KINDS = {
    "JointModelRX": (REVOLUTE, 0),
    "JointModelRY": (REVOLUTE, 1),
    "JointModelRZ": (REVOLUTE, 2),
    "JointModelRevoluteUnaligned": (REVOLUTE, GENERAL_AXIS),
    "JointModelRUBX": (REVOLUTE_UNBOUNDED, 0),
    "JointModelRUBY": (REVOLUTE_UNBOUNDED, 1),
    "JointModelRUBZ": (REVOLUTE_UNBOUNDED, 2),
    "JointModelRevoluteUnboundedUnaligned": (REVOLUTE_UNBOUNDED, GENERAL_AXIS),
    "JointModelPX": (PRISMATIC, 0),
    "JointModelPY": (PRISMATIC, 1),
    "JointModelPZ": (PRISMATIC, 2),
    "JointModelPrismaticUnaligned": (PRISMATIC, GENERAL_AXIS),
    "JointModelPlanar": (PLANAR, 2),
}
"""Pinocchio's joint types the kernel computes: (kind, axis code of the aligned types)."""


@dataclass(frozen=True, eq=False)
class KinematicsTable:
    """A model's joint tree and some of its frames as the flat arrays :func:`frames_into` reads.

    Build it with :func:`kinematics_table`. Rows of the joint arrays are Pinocchio's joint ids (row
    0, the universe, unused); every array is read-only.

    Attributes:
        joints: (njoints, 6) int64: parent joint id, kind (PLANAR, REVOLUTE, REVOLUTE_UNBOUNDED,
            PRISMATIC), axis code (0, 1, 2: ±e_x, ±e_y, ±e_z; 3: a general axis), index into q,
            index into v, 1 where the joint's placement in its parent has a rotation (else the
            identity, skipped).
        geometry: (njoints, 16) float64: the placement in the parent, translation (3) [m] and
            rotation (9, row-major), the unit axis a (3), and the sign of an aligned axis (a = ±e_k).
        path: (m,) int64: the joints on the frames' paths to the root, in increasing order (the only
            placements computed).
        frame_joints: (k,) int64: each frame's parent joint.
        frame_geometry: (k, 12) float64: each frame's placement in its parent joint, translation (3)
            [m] and rotation (9, row-major).
        frame_ids: the k Pinocchio frame ids, in the order of the kernel's outputs.
        nq, nv: the model's configuration and velocity dimensions.
    """

    joints: IntArray
    geometry: FloatArray
    path: IntArray
    frame_joints: IntArray
    frame_geometry: FloatArray
    frame_ids: tuple[int, ...]
    nq: int
    nv: int

    @property
    def arrays(self) -> tuple[IntArray, FloatArray, IntArray, IntArray, FloatArray]:
        """(joints, geometry, path, frame_joints, frame_geometry): the table's arguments of
        :func:`frames_into`, in its order."""
        return self.joints, self.geometry, self.path, self.frame_joints, self.frame_geometry

    def workspace(self) -> FloatArray:
        """A new (njoints, 12) ``placements`` workspace of :func:`frames_into`."""
        return np.zeros((self.joints.shape[0], 12))


def unsupported_joints(model: pin.Model) -> tuple[str, ...]:
    """The joints of ``model`` the compiled kinematics cannot compute, each as ``'name' (type)``;
    empty when :func:`frames_into` computes every joint (see the module's docstring for the types)."""
    return tuple(
        f"{model.names[i]!r} ({model.joints[i].shortname()})"
        for i in range(1, model.njoints)
        if model.joints[i].shortname() not in _KINDS
    )


def compiled_kinematics_supports(model: pin.Model) -> bool:
    """Whether :func:`kinematics_table` builds a table of ``model`` (every joint of a type the kernel
    computes); otherwise :func:`unsupported_joints` says which joints are not."""
    return not unsupported_joints(model)


def kinematics_table(model: pin.Model, frame_ids: Sequence[int]) -> KinematicsTable:
    """The :class:`KinematicsTable` of ``model`` for the frames ``frame_ids`` (e.g. a robot's
    ``tool_frame_ids``, then any others), in that order.

    Raises:
        UnsupportedJointError: a joint of a type the kernel does not compute (named).
        InvalidParameterError: no frame, or a frame id outside ``0 … model.nframes − 1``.
    """
    unsupported = unsupported_joints(model)
    if unsupported:
        raise UnsupportedJointError(
            f"the compiled kinematics compute revolute, continuous, prismatic and planar joints; "
            f"model {model.name!r} has {', '.join(unsupported)}: use Pinocchio's kinematics"
        )
    ids = tuple(int(f) for f in frame_ids)
    if not ids or any(not 0 <= f < model.nframes for f in ids):
        raise InvalidParameterError(
            f"frame_ids must be one or more frame ids in 0 … {model.nframes - 1}; got {list(frame_ids)}"
        )
    n = model.njoints
    joints = np.zeros((n, 6), dtype=np.int64)
    geometry = np.zeros((n, 16))
    q_neutral = pin.neutral(model)
    for i in range(1, n):
        joint_model = model.joints[i]
        kind, axis_code = _KINDS[joint_model.shortname()]
        placement = model.jointPlacements[i]
        rotated = not np.array_equal(placement.rotation, np.eye(3))
        joints[i] = model.parents[i], kind, axis_code, joint_model.idx_q, joint_model.idx_v, rotated
        geometry[i, 0:3] = placement.translation
        geometry[i, 3:12] = placement.rotation.ravel()
        axis, sign = np.array([0.0, 0.0, 1.0]), 1.0  # the planar joint's rotation axis
        if kind != PLANAR:  # the axis from the motion subspace S = [linear; angular] (6, 1)
            joint_data = joint_model.createData()
            joint_model.calc(joint_data, q_neutral)
            S = np.asarray(joint_data.S).ravel()
            axis = S[0:3] if kind == PRISMATIC else S[3:6]
            aligned = np.flatnonzero(axis)
            if aligned.size == 1 and abs(axis[aligned[0]]) == 1.0:  # ±e_k: the cheap rotation
                axis_code, sign = int(aligned[0]), float(axis[aligned[0]])
            else:
                axis_code = GENERAL_AXIS
            joints[i, AXIS] = axis_code
        geometry[i, 12:15], geometry[i, 15] = axis, sign
    frames = [model.frames[f] for f in ids]
    frame_joints = np.array([frame.parentJoint for frame in frames], dtype=np.int64)
    frame_geometry = np.array(
        [np.concatenate([frame.placement.translation, frame.placement.rotation.ravel()]) for frame in frames]
    )
    on_path = set()
    for joint in frame_joints.tolist():
        while joint > 0:
            on_path.add(int(joint))
            joint = model.parents[joint]
    path = np.array(sorted(on_path), dtype=np.int64)  # Pinocchio numbers a parent before its children
    for array in (joints, geometry, path, frame_joints, frame_geometry):
        array.flags.writeable = False
    return KinematicsTable(
        joints, geometry, path, frame_joints, frame_geometry, ids, int(model.nq), int(model.nv)
    )


@compiled
def _turn(
    u0: float, u1: float, u2: float, w0: float, w1: float, w2: float, cos_t: float, sin_t: float
) -> tuple[float, float, float, float, float, float]:
    """Two columns u, w of a rotation turned by θ in their plane: (cos θ u + sin θ w, cos θ w − sin θ u)."""
    return (
        cos_t * u0 + sin_t * w0,
        cos_t * u1 + sin_t * w1,
        cos_t * u2 + sin_t * w2,
        cos_t * w0 - sin_t * u0,
        cos_t * w1 - sin_t * u1,
        cos_t * w2 - sin_t * u2,
    )


@compiled
def frames_into(
    q: FloatArray,
    joints: IntArray,
    geometry: FloatArray,
    path: IntArray,
    frame_joints: IntArray,
    frame_geometry: FloatArray,
    placements: FloatArray,
    p: FloatArray,
    R: FloatArray,
    J: FloatArray,
) -> None:
    """The world placements of the joints on the frames' paths and each frame's p, R and
    ``LOCAL_WORLD_ALIGNED`` Jacobian J at the (nq,) q (module docstring), allocation-free.

    Args:
        q: (nq,) the configuration (unit [cos, sin] pairs: not checked here).
        joints, geometry, path, frame_joints, frame_geometry: :attr:`KinematicsTable.arrays`.
        placements: (njoints, 12) workspace; on return row i holds oMi of each joint i on the path,
            translation (3) [m] and rotation (9, row-major), and row 0 the identity.
        p: (k, 3) output: the frames' world positions [m].
        R: (k, 3, 3) output: the frames' world rotations.
        J: (k, 6, nv) output: the frames' LWA Jacobians w.r.t. v, rows [linear; angular].
    """
    _placements_into(q, joints, geometry, path, placements)
    for f in range(frame_joints.shape[0]):
        _frame_point_into(f, frame_joints, frame_geometry, placements, p)
        _frame_rotation_into(f, frame_joints, frame_geometry, placements, R)
        _frame_jacobian_into(f, joints, geometry, frame_joints, placements, p, J)


@compiled
def points_into(
    q: FloatArray,
    joints: IntArray,
    geometry: FloatArray,
    path: IntArray,
    frame_joints: IntArray,
    frame_geometry: FloatArray,
    placements: FloatArray,
    p: FloatArray,
    J: FloatArray,
) -> None:
    """:func:`frames_into` without the frames' rotations and the Jacobians' angular rows: each
    frame's world position p (k, 3) [m] and the linear rows J (k, 3, nv) of its LWA Jacobian, the
    same numbers (the same code: what a point task, e.g. the formation, reads). The refinement's
    predictions q⁺ (:mod:`dualmm.loop.refine_stages`) need no more."""
    _placements_into(q, joints, geometry, path, placements)
    for f in range(frame_joints.shape[0]):
        _frame_point_into(f, frame_joints, frame_geometry, placements, p)
        _frame_jacobian_into(f, joints, geometry, frame_joints, placements, p, J)


@compiled
def _placements_into(
    q: FloatArray, joints: IntArray, geometry: FloatArray, path: IntArray, placements: FloatArray
) -> None:
    """oMi of every joint i on ``path`` into row i of ``placements`` (row 0: the identity)."""
    P, G = placements, geometry  # short names for the unrolled formulas
    for c in range(12):
        P[0, c] = 0.0
    P[0, 3] = P[0, 7] = P[0, 11] = 1.0
    for index in range(path.shape[0]):  # sin θ, cos θ of the revolute joints first: independent
        i = path[index]  # calls that overlap; kept in oMi's translation until it is computed
        if joints[i, KIND] == REVOLUTE:
            P[i, 0], P[i, 1] = sin_cos(q[joints[i, IDX_Q]])
    for index in range(path.shape[0]):
        i = path[index]
        parent, kind, axis, iq = joints[i, PARENT], joints[i, KIND], joints[i, AXIS], joints[i, IDX_Q]
        # fmt: off
        r00, r01, r02 = P[parent, 3], P[parent, 4], P[parent, 5]
        r10, r11, r12 = P[parent, 6], P[parent, 7], P[parent, 8]
        r20, r21, r22 = P[parent, 9], P[parent, 10], P[parent, 11]
        # oMλ · M_λi: t = t_λ + R_λ t_λi, R = R_λ R_λi (R_λ when R_λi = I)
        t0 = P[parent, 0] + r00 * G[i, 0] + r01 * G[i, 1] + r02 * G[i, 2]
        t1 = P[parent, 1] + r10 * G[i, 0] + r11 * G[i, 1] + r12 * G[i, 2]
        t2 = P[parent, 2] + r20 * G[i, 0] + r21 * G[i, 1] + r22 * G[i, 2]
        if joints[i, ROTATED]:
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
                r00 * G[i, 3] + r01 * G[i, 6] + r02 * G[i, 9],
                r00 * G[i, 4] + r01 * G[i, 7] + r02 * G[i, 10],
                r00 * G[i, 5] + r01 * G[i, 8] + r02 * G[i, 11],
                r10 * G[i, 3] + r11 * G[i, 6] + r12 * G[i, 9],
                r10 * G[i, 4] + r11 * G[i, 7] + r12 * G[i, 10],
                r10 * G[i, 5] + r11 * G[i, 8] + r12 * G[i, 11],
                r20 * G[i, 3] + r21 * G[i, 6] + r22 * G[i, 9],
                r20 * G[i, 4] + r21 * G[i, 7] + r22 * G[i, 10],
                r20 * G[i, 5] + r21 * G[i, 8] + r22 * G[i, 11],
            )
        # · M_J(q_i)
        if kind == PRISMATIC:  # t ← t + d R a
            if axis == GENERAL_AXIS:
                ax, ay, az = G[i, 12], G[i, 13], G[i, 14]
                u0 = r00 * ax + r01 * ay + r02 * az
                u1 = r10 * ax + r11 * ay + r12 * az
                u2 = r20 * ax + r21 * ay + r22 * az
            elif axis == 0:
                u0, u1, u2 = r00, r10, r20
            elif axis == 1:
                u0, u1, u2 = r01, r11, r21
            else:
                u0, u1, u2 = r02, r12, r22
            d = q[iq] * G[i, 15]  # the sign of an aligned axis (1 for a general one)
            t0, t1, t2 = t0 + d * u0, t1 + d * u1, t2 + d * u2
        else:
            if kind == PLANAR:
                x, y, cos_t, sin_t = q[iq], q[iq + 1], q[iq + 2], q[iq + 3]
                t0, t1, t2 = t0 + r00 * x + r01 * y, t1 + r10 * x + r11 * y, t2 + r20 * x + r21 * y
            elif kind == REVOLUTE:
                sin_t, cos_t = P[i, 0], P[i, 1]
            else:
                cos_t, sin_t = q[iq], q[iq + 1]
            if axis == GENERAL_AXIS:  # R ← R R(a, θ), Rodrigues
                ax, ay, az = G[i, 12], G[i, 13], G[i, 14]
                k = 1.0 - cos_t
                m00, m01, m02 = cos_t + k * ax * ax, k * ax * ay - sin_t * az, k * ax * az + sin_t * ay
                m10, m11, m12 = k * ax * ay + sin_t * az, cos_t + k * ay * ay, k * ay * az - sin_t * ax
                m20, m21, m22 = k * ax * az - sin_t * ay, k * ay * az + sin_t * ax, cos_t + k * az * az
                r00, r01, r02 = (r00 * m00 + r01 * m10 + r02 * m20, r00 * m01 + r01 * m11 + r02 * m21,
                                 r00 * m02 + r01 * m12 + r02 * m22)
                r10, r11, r12 = (r10 * m00 + r11 * m10 + r12 * m20, r10 * m01 + r11 * m11 + r12 * m21,
                                 r10 * m02 + r11 * m12 + r12 * m22)
                r20, r21, r22 = (r20 * m00 + r21 * m10 + r22 * m20, r20 * m01 + r21 * m11 + r22 * m21,
                                 r20 * m02 + r21 * m12 + r22 * m22)
            else:  # about ±e_axis: the two other columns (u, w), cyclic after it, turn by ±θ
                sin_t *= G[i, 15]
                if axis == 0:
                    r01, r11, r21, r02, r12, r22 = _turn(r01, r11, r21, r02, r12, r22, cos_t, sin_t)
                elif axis == 1:
                    r02, r12, r22, r00, r10, r20 = _turn(r02, r12, r22, r00, r10, r20, cos_t, sin_t)
                else:
                    r00, r10, r20, r01, r11, r21 = _turn(r00, r10, r20, r01, r11, r21, cos_t, sin_t)
        P[i, 0], P[i, 1], P[i, 2], P[i, 3], P[i, 4], P[i, 5] = t0, t1, t2, r00, r01, r02
        P[i, 6], P[i, 7], P[i, 8], P[i, 9], P[i, 10], P[i, 11] = r10, r11, r12, r20, r21, r22
        # fmt: on


@compiled
def _frame_point_into(
    f: int, frame_joints: IntArray, frame_geometry: FloatArray, placements: FloatArray, p: FloatArray
) -> None:
    """p[f], the world position of frame f: the translation of oMf = oMi · M_f."""
    P, F, i = placements, frame_geometry, frame_joints[f]
    for r in range(3):
        p[f, r] = P[i, r] + P[i, 3 + 3 * r] * F[f, 0] + P[i, 4 + 3 * r] * F[f, 1] + P[i, 5 + 3 * r] * F[f, 2]


@compiled
def _frame_rotation_into(
    f: int, frame_joints: IntArray, frame_geometry: FloatArray, placements: FloatArray, R: FloatArray
) -> None:
    """R[f], the world rotation of frame f: the rotation of oMf = oMi · M_f."""
    P, F, i = placements, frame_geometry, frame_joints[f]
    for r in range(3):
        a0, a1, a2 = P[i, 3 + 3 * r], P[i, 4 + 3 * r], P[i, 5 + 3 * r]
        R[f, r, 0] = a0 * F[f, 3] + a1 * F[f, 6] + a2 * F[f, 9]
        R[f, r, 1] = a0 * F[f, 4] + a1 * F[f, 7] + a2 * F[f, 10]
        R[f, r, 2] = a0 * F[f, 5] + a1 * F[f, 8] + a2 * F[f, 11]


@compiled
def _frame_jacobian_into(
    f: int,
    joints: IntArray,
    geometry: FloatArray,
    frame_joints: IntArray,
    placements: FloatArray,
    p: FloatArray,
    J: FloatArray,
) -> None:
    """J[f] (6 or 3, nv), the LWA Jacobian of frame f at its point p[f] (module docstring), its
    linear rows alone when J has 3 rows."""
    P, G, i = placements, geometry, frame_joints[f]
    rows, nv = J.shape[1], J.shape[2]
    angular = rows == 6
    for r in range(rows):
        for c in range(nv):
            J[f, r, c] = 0.0
    px, py, pz = p[f, 0], p[f, 1], p[f, 2]
    # fmt: off
    while i > 0:
        kind, axis, iv = joints[i, KIND], joints[i, AXIS], joints[i, IDX_V]
        if axis == GENERAL_AXIS:  # w = R_i a
            wx = P[i, 3] * G[i, 12] + P[i, 4] * G[i, 13] + P[i, 5] * G[i, 14]
            wy = P[i, 6] * G[i, 12] + P[i, 7] * G[i, 13] + P[i, 8] * G[i, 14]
            wz = P[i, 9] * G[i, 12] + P[i, 10] * G[i, 13] + P[i, 11] * G[i, 14]
        else:  # ± column ``axis`` of R_i
            wx, wy, wz = G[i, 15] * P[i, 3 + axis], G[i, 15] * P[i, 6 + axis], G[i, 15] * P[i, 9 + axis]
        if kind == PRISMATIC:
            J[f, 0, iv], J[f, 1, iv], J[f, 2, iv] = wx, wy, wz
        else:
            if kind == PLANAR:  # u_l, u_m along the joint frame's x, y; ω about its z (w)
                J[f, 0, iv], J[f, 1, iv], J[f, 2, iv] = P[i, 3], P[i, 6], P[i, 9]
                J[f, 0, iv + 1], J[f, 1, iv + 1], J[f, 2, iv + 1] = P[i, 4], P[i, 7], P[i, 10]
                iv += 2
            rx, ry, rz = px - P[i, 0], py - P[i, 1], pz - P[i, 2]
            J[f, 0, iv], J[f, 1, iv], J[f, 2, iv] = (
                wy * rz - wz * ry,
                wz * rx - wx * rz,
                wx * ry - wy * rx,
            )
            if angular:
                J[f, 3, iv], J[f, 4, iv], J[f, 5, iv] = wx, wy, wz
        i = joints[i, PARENT]
    # fmt: on


class CompiledKinematics:
    """The compiled kinematics of a robot's tools (and any other frames), per call from Python.

    Args:
        robot: the robot (:func:`dualmm.robots.loading.load_robot`).
        extra_frames: further frames (names or ids) computed after the two tools.

    Attributes:
        robot: the robot.
        table: its :class:`KinematicsTable` (frames: the two tools, then ``extra_frames``).

    Raises:
        UnsupportedJointError: the robot has a joint the kernel does not compute.
        UnknownFrameError: an extra frame the model does not have.
    """

    def __init__(self, robot: Robot, *, extra_frames: Sequence[int | str] = ()) -> None:
        self.robot = robot
        frame_ids = (*robot.tool_frame_ids, *(robot.frame_id(frame) for frame in extra_frames))
        self.table = kinematics_table(robot.model, frame_ids)
        self._placements = self.table.workspace()

    def frames(self, q: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Every frame's world position p (k, 3) [m], rotation R (k, 3, 3) and LOCAL_WORLD_ALIGNED
        Jacobian J (k, 6, nv) w.r.t. v at q (nq,), new arrays.

        Raises:
            InvalidArrayError: q of the wrong shape, non-finite or with a [cos, sin] pair off the
                unit circle.
        """
        q = self.robot.check_configuration(q)
        k, nv = len(self.table.frame_ids), self.table.nv
        p, R, J = np.empty((k, 3)), np.empty((k, 3, 3)), np.empty((k, 6, nv))
        frames_into(q, *self.table.arrays, self._placements, p, R, J)
        return p, R, J

    def tools(self, q: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The two tools' p (2, 3) [m], R (2, 3, 3), J (2, 6, nv) at q (as :meth:`frames`): the
        ``p_tools``, ``R_tools``, ``J_tools`` of :class:`~dualmm.kinematics.configuration.Configuration`."""
        p, R, J = self.frames(q)
        return p[:2], R[:2], J[:2]


def check_against_pinocchio(
    robot: Robot, q: npt.ArrayLike, *, tolerance: float = 1e-12, table: KinematicsTable | None = None
) -> float:
    """Compare the compiled kinematics of ``table`` (default: the robot's tools) with Pinocchio's
    (``computeJointJacobians``, ``updateFramePlacements``, ``getFrameJacobian(…, LOCAL_WORLD_ALIGNED)``
    on a data of its own) at q: the largest difference |compiled − Pinocchio| / max(1, |Pinocchio|)
    over every frame's p, R and J, if it is at most ``tolerance``.

    Raises:
        KinematicsMismatchError: a difference above ``tolerance`` (or NaN); the message names the
            frame, the entry and both values.
        UnsupportedJointError: the robot has a joint the kernel does not compute.
        InvalidArrayError: a bad q.
        InvalidParameterError: a tolerance not ≥ 0, or a table of another model.
    """
    if not tolerance >= 0.0:
        raise InvalidParameterError(f"tolerance must be ≥ 0; got {tolerance}")
    q = robot.check_configuration(q)
    if table is None:
        table = kinematics_table(robot.model, robot.tool_frame_ids)
    elif (table.nq, table.nv, table.joints.shape[0]) != (robot.nq, robot.nv, robot.model.njoints):
        raise InvalidParameterError(
            f"table is of a model with nq = {table.nq}, nv = {table.nv}, {table.joints.shape[0]} joints; "
            f"the robot has nq = {robot.nq}, nv = {robot.nv}, {robot.model.njoints} joints"
        )
    k = len(table.frame_ids)
    p, R, J = np.empty((k, 3)), np.empty((k, 3, 3)), np.empty((k, 6, table.nv))
    frames_into(q, *table.arrays, table.workspace(), p, R, J)
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    worst, where = -1.0, ""
    for f, frame in enumerate(table.frame_ids):
        expected = (
            ("p", p[f], data.oMf[frame].translation),
            ("R", R[f], data.oMf[frame].rotation),
            ("J", J[f], pin.getFrameJacobian(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)),
        )
        for name, ours, theirs in expected:
            difference = np.abs(ours - theirs) / np.maximum(1.0, np.abs(theirs))
            difference[np.isnan(difference)] = np.inf
            entry = np.unravel_index(int(np.argmax(difference)), difference.shape)
            if difference[entry] > worst:
                worst = float(difference[entry])
                index = ", ".join(str(int(e)) for e in entry)
                where = (
                    f"frame {model.frames[frame].name!r} {name}[{index}]: compiled {ours[entry]!r}, "
                    f"Pinocchio {theirs[entry]!r}"
                )
    if worst > tolerance:
        raise KinematicsMismatchError(
            f"the compiled kinematics disagree with Pinocchio at q = {q.tolist()}: {where} "
            f"(difference {worst:.3g} > tolerance {tolerance:g}); use Pinocchio's kinematics for this robot"
        )
    return worst
