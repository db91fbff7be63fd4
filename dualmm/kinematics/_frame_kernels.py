"""The arithmetic of :func:`dualmm.kinematics.compiled.frames_into` and ``points_into``, compiled: the
joint placements oMi along the frames' paths, then each frame's point, rotation and
``LOCAL_WORLD_ALIGNED`` Jacobian (the formulas: :mod:`dualmm.kinematics.compiled`'s docstring).

Split from the table and its wrappers so that the two kernels share one copy of each formula: the
point and the Jacobian of a frame are the same code in both, so the same bits.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled, compiled_once
from ..core.trig import sin_cos

__all__ = [
    "AXIS",
    "GENERAL_AXIS",
    "IDX_Q",
    "IDX_V",
    "KIND",
    "PARENT",
    "PLANAR",
    "PRISMATIC",
    "REVOLUTE",
    "REVOLUTE_UNBOUNDED",
    "ROTATED",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

PLANAR, REVOLUTE, REVOLUTE_UNBOUNDED, PRISMATIC = 0, 1, 2, 3
"""Joint kinds (column ``KIND`` of :attr:`KinematicsTable.joints`)."""
GENERAL_AXIS = 3
"""Axis code of a joint whose axis is not ±e_x, ±e_y, ±e_z (codes 0, 1, 2)."""
PARENT, KIND, AXIS, IDX_Q, IDX_V, ROTATED = range(6)
"""Columns of :attr:`KinematicsTable.joints`."""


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


@compiled_once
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
