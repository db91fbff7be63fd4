"""Compiled kernels of :mod:`dualmm.limits.collision_avoidance`: the broad phase and the damper rows.

Each runs a few dozen flops a call; numpy would spend about 1 µs per operation on such small
arrays (see :mod:`dualmm._kernels`, whose compilation and cache settings these share).
"""

from __future__ import annotations

import math

import numpy as np

from .._kernels import _compile


@_compile
def bounding_gaps(
    placements: np.ndarray,
    joints: np.ndarray,
    local_centres: np.ndarray,
    centres: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    radii_sum: np.ndarray,
    gaps: np.ndarray,
) -> None:
    """Fill ``gaps`` (P,) with each pair's bounding-sphere gap [m], a lower bound of its distance.

    ``placements`` (njoints, 4, 4) are the joint placements oMi; body g < len(joints) is on joint
    ``joints[g]`` with its sphere centred at ``local_centres[g]`` (joint frame); its world centre
    goes to ``centres[g]``, the other rows of ``centres`` (object, scene) being given.
    gap_k = ‖c_first − c_second‖ − (r_first + r_second).
    """
    for g in range(joints.shape[0]):
        H = placements[joints[g]]
        for i in range(3):
            centres[g, i] = (
                H[i, 0] * local_centres[g, 0]
                + H[i, 1] * local_centres[g, 1]
                + H[i, 2] * local_centres[g, 2]
                + H[i, 3]
            )
    for k in range(first.shape[0]):
        a, b = first[k], second[k]
        dx = centres[a, 0] - centres[b, 0]
        dy = centres[a, 1] - centres[b, 1]
        dz = centres[a, 2] - centres[b, 2]
        gaps[k] = math.sqrt(dx * dx + dy * dy + dz * dz) - radii_sum[k]


@_compile
def add_normal_row(
    row: np.ndarray, sign: float, normal: np.ndarray, point: np.ndarray, origin: np.ndarray, J6: np.ndarray
) -> None:
    """row += sign · [n; (p − o) × n] · J6: the normal speed n · J(p) of the point p of a body whose
    (6, nv) Jacobian J6 = [linear; angular] is taken about the point o."""
    rx, ry, rz = point[0] - origin[0], point[1] - origin[1], point[2] - origin[2]
    nx, ny, nz = normal[0], normal[1], normal[2]
    w3, w4, w5 = ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx  # (p − o) × n
    for c in range(row.shape[0]):
        row[c] += sign * (
            nx * J6[0, c] + ny * J6[1, c] + nz * J6[2, c] + w3 * J6[3, c] + w4 * J6[4, c] + w5 * J6[5, c]
        )
