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

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.compile import compiled, out_of_line
from ..errors import InvalidParameterError, KinematicsMismatchError, UnsupportedJointError
from ._frame_kernels import (
    AXIS,
    GENERAL_AXIS,
    PLANAR,
    PRISMATIC,
    REVOLUTE,
    REVOLUTE_UNBOUNDED,
    _frame_jacobian_into,
    _frame_point_into,
    _frame_rotation_into,
    _placements_into,
)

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


@out_of_line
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


_REFERENCE_DATA: weakref.WeakKeyDictionary[Robot, pin.Data] = weakref.WeakKeyDictionary()
"""A Pinocchio data of a robot's model for :func:`check_against_pinocchio`, made at its first
check (not ``robot.data``, whose placements a Configuration's views follow; making one a check
cost three quarters of the check's time, 35 of 51 µs). Like ``robot.data`` and the other
per-robot caches (``_TOOLS``, ``_TABLES``), it serves one thread at a time per robot."""


def check_against_pinocchio(
    robot: Robot, q: npt.ArrayLike, *, tolerance: float = 1e-12, table: KinematicsTable | None = None
) -> float:
    """Compare the compiled kinematics of ``table`` (default: the robot's tools) with Pinocchio's
    (``computeJointJacobians``, ``updateFramePlacements``, ``getFrameJacobian(…, LOCAL_WORLD_ALIGNED)``
    on a data of its own, :data:`_REFERENCE_DATA`) at q: the largest difference
    |compiled − Pinocchio| / max(1, |Pinocchio|) over every frame's p, R and J, if it is at most
    ``tolerance``.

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
    model = robot.model
    data = _REFERENCE_DATA.get(robot)
    if data is None:
        data = _REFERENCE_DATA[robot] = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    theirs = np.empty((k, 12 + 6 * table.nv))  # a row a frame: p (3), R (9), J (6 nv), as ``ours``
    for f, frame in enumerate(table.frame_ids):
        placement = data.oMf[frame]
        theirs[f, :3] = placement.translation
        theirs[f, 3:12] = placement.rotation.ravel()
        theirs[f, 12:] = pin.getFrameJacobian(
            model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).ravel()
    ours = np.concatenate((p, R.reshape(k, 9), J.reshape(k, -1)), axis=1)
    difference = np.abs(ours - theirs) / np.maximum(1.0, np.abs(theirs))
    difference[np.isnan(difference)] = np.inf
    worst_at = int(np.argmax(difference))  # the first of the largest, frame by frame, p, R then J
    worst = float(difference.flat[worst_at])
    if worst > tolerance:
        f, column = divmod(worst_at, theirs.shape[1])
        name, entry = (
            ("p", (column,))
            if column < 3
            else ("R", divmod(column - 3, 3))
            if column < 12
            else ("J", divmod(column - 12, table.nv))
        )
        where = (
            f"frame {model.frames[table.frame_ids[f]].name!r} {name}[{', '.join(str(e) for e in entry)}]: "
            f"compiled {ours[f, column]!r}, Pinocchio {theirs[f, column]!r}"
        )
        raise KinematicsMismatchError(
            f"the compiled kinematics disagree with Pinocchio at q = {q.tolist()}: {where} "
            f"(difference {worst:.3g} > tolerance {tolerance:g}); use Pinocchio's kinematics for this robot"
        )
    return worst
