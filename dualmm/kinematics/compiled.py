"""Compiled forward kinematics and frame Jacobians: what a compiled closed loop calls instead of Pinocchio.

A :class:`KinematicsTable` holds a Pinocchio model's joint tree and some frames (the two tools, and
any others) as flat arrays; :func:`frames_into`, a compiled kernel (numba, ``dualmm._compile``),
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

and 0 in the columns of joints off the path. Other joints (free-flyer, spherical, translation,
universal, helical, ellipsoid, composite, mimic) have no table: :func:`unsupported_joints` names
them, and a loop over such a model keeps Pinocchio (a host stage).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .._compile import compiled
from ..errors import DualmmError, InvalidParameterError
from ..robot import Robot

__all__ = [
    "CompiledKinematics",
    "KinematicsMismatchError",
    "KinematicsTable",
    "UnsupportedJointError",
    "check_against_pinocchio",
    "compiled_kinematics_supports",
    "frames_into",
    "kinematics_table",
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


class UnsupportedJointError(DualmmError, ValueError):
    """A model with a joint the compiled kinematics do not compute (:func:`unsupported_joints`); the
    message names the joints. Such a model keeps Pinocchio's kinematics."""


class KinematicsMismatchError(DualmmError):
    """The compiled kinematics and Pinocchio disagree at a configuration
    (:func:`check_against_pinocchio`); the message names the largest difference."""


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
    path = np.array(sorted(on_path), dtype=np.int64)
    for array in (joints, geometry, path, frame_joints, frame_geometry):
        array.flags.writeable = False
    return KinematicsTable(
        joints, geometry, path, frame_joints, frame_geometry, ids, int(model.nq), int(model.nv)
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
    for c in range(12):
        placements[0, c] = 0.0
    placements[0, 3] = placements[0, 7] = placements[0, 11] = 1.0
    for index in range(path.shape[0]):
        i = path[index]
        parent, kind, axis, iq = joints[i, PARENT], joints[i, KIND], joints[i, AXIS], joints[i, IDX_Q]
        # oMλ · M_λi: t = t_λ + R_λ t_λi, R = R_λ R_λi (R_λ when R_λi = I)
        gx, gy, gz = geometry[i, 0], geometry[i, 1], geometry[i, 2]
        for r in range(3):
            a0, a1, a2 = (
                placements[parent, 3 + 3 * r],
                placements[parent, 4 + 3 * r],
                placements[parent, 5 + 3 * r],
            )
            placements[i, r] = placements[parent, r] + a0 * gx + a1 * gy + a2 * gz
            if joints[i, ROTATED]:
                for c in range(3):
                    placements[i, 3 + 3 * r + c] = (
                        a0 * geometry[i, 3 + c] + a1 * geometry[i, 6 + c] + a2 * geometry[i, 9 + c]
                    )
            else:
                placements[i, 3 + 3 * r], placements[i, 4 + 3 * r], placements[i, 5 + 3 * r] = a0, a1, a2
        # · M_J(q_i)
        if kind == PRISMATIC:
            d = q[iq]
            for r in range(3):
                if axis == GENERAL_AXIS:
                    w = (
                        placements[i, 3 + 3 * r] * geometry[i, 12]
                        + placements[i, 4 + 3 * r] * geometry[i, 13]
                        + placements[i, 5 + 3 * r] * geometry[i, 14]
                    )
                else:
                    w = geometry[i, 15] * placements[i, 3 + 3 * r + axis]
                placements[i, r] += d * w
            continue
        if kind == PLANAR:
            x, y, cos_t, sin_t = q[iq], q[iq + 1], q[iq + 2], q[iq + 3]
            for r in range(3):
                placements[i, r] += placements[i, 3 + 3 * r] * x + placements[i, 4 + 3 * r] * y
        elif kind == REVOLUTE:
            cos_t, sin_t = math.cos(q[iq]), math.sin(q[iq])
        else:
            cos_t, sin_t = q[iq], q[iq + 1]
        if axis == GENERAL_AXIS:  # R ← R R(a, θ), Rodrigues
            ax, ay, az = geometry[i, 12], geometry[i, 13], geometry[i, 14]
            k = 1.0 - cos_t
            m00, m01, m02 = cos_t + k * ax * ax, k * ax * ay - sin_t * az, k * ax * az + sin_t * ay
            m10, m11, m12 = k * ax * ay + sin_t * az, cos_t + k * ay * ay, k * ay * az - sin_t * ax
            m20, m21, m22 = k * ax * az - sin_t * ay, k * ay * az + sin_t * ax, cos_t + k * az * az
            for r in range(3):
                u0, u1, u2 = placements[i, 3 + 3 * r], placements[i, 4 + 3 * r], placements[i, 5 + 3 * r]
                placements[i, 3 + 3 * r] = u0 * m00 + u1 * m10 + u2 * m20
                placements[i, 4 + 3 * r] = u0 * m01 + u1 * m11 + u2 * m21
                placements[i, 5 + 3 * r] = u0 * m02 + u1 * m12 + u2 * m22
        else:  # a rotation about ±e_axis turns the two other columns (e_a, e_b), (a, b) cyclic after it
            sin_t *= geometry[i, 15]
            a = 3 + (axis + 1) % 3
            b = 3 + (axis + 2) % 3
            for r in range(0, 9, 3):
                ua, ub = placements[i, a + r], placements[i, b + r]
                placements[i, a + r] = cos_t * ua + sin_t * ub
                placements[i, b + r] = cos_t * ub - sin_t * ua
    nv = J.shape[2]
    for f in range(frame_joints.shape[0]):
        i = frame_joints[f]
        for r in range(3):  # oMf = oMi · M_f
            a0, a1, a2 = placements[i, 3 + 3 * r], placements[i, 4 + 3 * r], placements[i, 5 + 3 * r]
            p[f, r] = (
                placements[i, r]
                + a0 * frame_geometry[f, 0]
                + a1 * frame_geometry[f, 1]
                + a2 * frame_geometry[f, 2]
            )
            for c in range(3):
                R[f, r, c] = (
                    a0 * frame_geometry[f, 3 + c]
                    + a1 * frame_geometry[f, 6 + c]
                    + a2 * frame_geometry[f, 9 + c]
                )
        for r in range(6):
            for c in range(nv):
                J[f, r, c] = 0.0
        px, py, pz = p[f, 0], p[f, 1], p[f, 2]
        while i > 0:
            kind, axis, iv = joints[i, KIND], joints[i, AXIS], joints[i, IDX_V]
            if axis == GENERAL_AXIS:  # w = R_i a
                ax, ay, az = geometry[i, 12], geometry[i, 13], geometry[i, 14]
                wx = placements[i, 3] * ax + placements[i, 4] * ay + placements[i, 5] * az
                wy = placements[i, 6] * ax + placements[i, 7] * ay + placements[i, 8] * az
                wz = placements[i, 9] * ax + placements[i, 10] * ay + placements[i, 11] * az
            else:  # ± column ``axis`` of R_i
                sign = geometry[i, 15]
                wx, wy, wz = (
                    sign * placements[i, 3 + axis],
                    sign * placements[i, 6 + axis],
                    sign * placements[i, 9 + axis],
                )
            if kind == PRISMATIC:
                J[f, 0, iv], J[f, 1, iv], J[f, 2, iv] = wx, wy, wz
            else:
                if kind == PLANAR:  # u_l, u_m along the joint frame's x, y; ω about its z (w)
                    for r in range(3):
                        J[f, r, iv] = placements[i, 3 + 3 * r]
                        J[f, r, iv + 1] = placements[i, 4 + 3 * r]
                    iv += 2
                rx, ry, rz = px - placements[i, 0], py - placements[i, 1], pz - placements[i, 2]
                J[f, 0, iv], J[f, 1, iv], J[f, 2, iv] = (
                    wy * rz - wz * ry,
                    wz * rx - wx * rz,
                    wx * ry - wy * rx,
                )
                J[f, 3, iv], J[f, 4, iv], J[f, 5, iv] = wx, wy, wz
            i = joints[i, PARENT]


class CompiledKinematics:
    """The compiled kinematics of a robot's tools (and any other frames), per call from Python.

    Args:
        robot: the robot (:func:`dualmm.robot.load_robot`).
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
        ``p_tools``, ``R_tools``, ``J_tools`` of :class:`~dualmm.configuration.Configuration`."""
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
        InvalidArrayError: a bad q. InvalidParameterError: a tolerance not ≥ 0.
    """
    if not tolerance >= 0.0:
        raise InvalidParameterError(f"tolerance must be ≥ 0; got {tolerance}")
    q = robot.check_configuration(q)
    if table is None:
        table = kinematics_table(robot.model, robot.tool_frame_ids)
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
