"""The relative pose T1⁻¹T2 of the two tool frames, as [t, quaternion], in one compiled call.

From the tools' world placements (p_i [m], R_i), tool 2 seen from tool 1 is::

    t = R1ᵀ (p2 − p1)   [m], in tool 1's frame
    R = R1ᵀ R2

recorded as Pinocchio's XYZQUAT [t_x, t_y, t_z, q_x, q_y, q_z, q_w] (``pinocchio.SE3ToXYZQUAT`` of
``T1.actInv(T2)``). The quaternion is Eigen's ``Quaternion(Matrix3)`` (Shoemake's algorithm, the
one ``SE3ToXYZQUAT`` runs), so its sign convention is Pinocchio's: with tr R > 0, w = √(1 + tr R)/2
> 0; else the largest diagonal entry R_ii picks the component q_i = √(R_ii − R_jj − R_kk + 1)/2 > 0
((i, j, k) a cyclic permutation of (x, y, z)) and the others follow from the off-diagonal sums and
differences.

The closed loops record it every period from the kinematics the step already has (the grasp stress of
:mod:`dualmm.results.grasp`); :func:`relative_pose_into` is the compiled kernel they call (inside another
kernel or from Python), :func:`relative_pose` and :func:`rotation_quaternion` the typed wrappers.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled

__all__ = ["relative_pose", "relative_pose_into", "rotation_quaternion", "rotation_quaternion_into"]

FloatArray = npt.NDArray[np.float64]


@compiled
def _quaternion_into(m: tuple[float, ...], out: FloatArray, at: int) -> None:
    """out[at : at + 4] = (x, y, z, w) of the rotation m, its 9 entries row-major (m[3 i + j] = R_ij),
    by the arithmetic of Eigen's ``Quaternion(Matrix3)``."""
    trace = m[0] + (m[4] + m[8])  # Eigen's sum of three: the first plus the sum of the other two
    if trace > 0.0:
        t = math.sqrt(trace + 1.0)
        out[at + 3] = 0.5 * t
        t = 0.5 / t
        out[at] = (m[7] - m[5]) * t
        out[at + 1] = (m[2] - m[6]) * t
        out[at + 2] = (m[3] - m[1]) * t
        return
    i = 0
    if m[4] > m[0]:
        i = 1
    if m[8] > m[4 * i]:
        i = 2
    j = (i + 1) % 3
    k = (j + 1) % 3
    t = math.sqrt(m[4 * i] - m[4 * j] - m[4 * k] + 1.0)
    out[at + i] = 0.5 * t
    t = 0.5 / t
    out[at + 3] = (m[3 * k + j] - m[3 * j + k]) * t
    out[at + j] = (m[3 * j + i] + m[3 * i + j]) * t
    out[at + k] = (m[3 * k + i] + m[3 * i + k]) * t


@compiled
def rotation_quaternion_into(R: FloatArray, out: FloatArray) -> None:
    """out (4,) = the quaternion (x, y, z, w) of the rotation matrix R (3, 3), as Eigen computes it."""
    m = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    _quaternion_into(m, out, 0)


@compiled
def relative_pose_into(
    p1: FloatArray, R1: FloatArray, p2: FloatArray, R2: FloatArray, out: FloatArray
) -> None:
    """out (7,) = [R1ᵀ(p2 − p1), quaternion (x, y, z, w) of R1ᵀR2]: T1⁻¹T2 in XYZQUAT order, from the
    tools' world positions p1, p2 (3,) [m] and rotations R1, R2 (3, 3)."""
    dx, dy, dz = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
    for i in range(3):
        out[i] = R1[0, i] * dx + R1[1, i] * dy + R1[2, i] * dz
    m = (
        R1[0, 0] * R2[0, 0] + R1[1, 0] * R2[1, 0] + R1[2, 0] * R2[2, 0],
        R1[0, 0] * R2[0, 1] + R1[1, 0] * R2[1, 1] + R1[2, 0] * R2[2, 1],
        R1[0, 0] * R2[0, 2] + R1[1, 0] * R2[1, 2] + R1[2, 0] * R2[2, 2],
        R1[0, 1] * R2[0, 0] + R1[1, 1] * R2[1, 0] + R1[2, 1] * R2[2, 0],
        R1[0, 1] * R2[0, 1] + R1[1, 1] * R2[1, 1] + R1[2, 1] * R2[2, 1],
        R1[0, 1] * R2[0, 2] + R1[1, 1] * R2[1, 2] + R1[2, 1] * R2[2, 2],
        R1[0, 2] * R2[0, 0] + R1[1, 2] * R2[1, 0] + R1[2, 2] * R2[2, 0],
        R1[0, 2] * R2[0, 1] + R1[1, 2] * R2[1, 1] + R1[2, 2] * R2[2, 1],
        R1[0, 2] * R2[0, 2] + R1[1, 2] * R2[1, 2] + R1[2, 2] * R2[2, 2],
    )  # R1ᵀ R2, row-major
    _quaternion_into(m, out, 3)


def relative_pose(
    *, p_tool1: npt.ArrayLike, R_tool1: npt.ArrayLike, p_tool2: npt.ArrayLike, R_tool2: npt.ArrayLike
) -> FloatArray:
    """(7,) T1⁻¹T2 = [t (3) [m], quaternion (x, y, z, w)] of two world placements (p (3,) [m], R (3, 3))
    (:func:`relative_pose_into`)."""
    pose = np.empty(7)
    p1, R1, p2, R2 = (np.asarray(x, dtype=np.float64) for x in (p_tool1, R_tool1, p_tool2, R_tool2))
    relative_pose_into(p1, R1, p2, R2, pose)
    return pose


def rotation_quaternion(*, rotation: npt.ArrayLike) -> FloatArray:
    """(4,) the quaternion (x, y, z, w) of a rotation matrix (3, 3), Eigen's ``Quaternion(Matrix3)``."""
    quaternion = np.empty(4)
    rotation_quaternion_into(np.asarray(rotation, dtype=np.float64), quaternion)
    return quaternion
