"""Compiled kernels of :mod:`dualmm.limits.collision_avoidance`: the broad phase and the damper rows.

Each runs a few dozen flops a call; numpy would spend about 1 µs per operation on such small
arrays (see :mod:`dualmm._compile`).
"""

from __future__ import annotations

import math

import numpy as np

from .._compile import compiled


@compiled
def bounding_gaps(
    frames: np.ndarray,
    frame_of: np.ndarray,
    local_ends: np.ndarray,
    radii: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    gaps: np.ndarray,
) -> None:
    """Fill ``gaps`` (P,) with each pair's bounding-capsule gap [m], a lower bound of its distance.

    Body g is held by the capsule of axis ``local_ends[g]`` (2, 3) (its two end points, in the
    frame ``frames[frame_of[g]]`` (4, 4)) and radius ``radii[g]``; gap_k = (distance between the
    two axes) − r_first − r_second.
    """
    ends = np.empty((local_ends.shape[0], 2, 3))  # world frame
    for g in range(local_ends.shape[0]):
        H = frames[frame_of[g]]
        for e in range(2):
            for i in range(3):
                ends[g, e, i] = (
                    H[i, 0] * local_ends[g, e, 0]
                    + H[i, 1] * local_ends[g, e, 1]
                    + H[i, 2] * local_ends[g, e, 2]
                    + H[i, 3]
                )
    for k in range(first.shape[0]):
        gaps[k] = _segment_distance(ends[first[k]], ends[second[k]]) - radii[first[k]] - radii[second[k]]


@compiled
def _segment_distance(one: np.ndarray, other: np.ndarray) -> float:
    """Distance between the segments ``one`` (2, 3) and ``other`` (2, 3) (either may be a point),
    after Ericson, Real-Time Collision Detection (2005), §5.1.9; scalar code (no allocation)."""
    d1x, d1y, d1z = one[1, 0] - one[0, 0], one[1, 1] - one[0, 1], one[1, 2] - one[0, 2]
    d2x, d2y, d2z = other[1, 0] - other[0, 0], other[1, 1] - other[0, 1], other[1, 2] - other[0, 2]
    rx, ry, rz = one[0, 0] - other[0, 0], one[0, 1] - other[0, 1], one[0, 2] - other[0, 2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-18
    s = t = 0.0
    if a <= eps and e > eps:
        t = min(max(f / e, 0.0), 1.0)
    elif a > eps:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denominator = a * e - b * b
            s = min(max((b * f - c * e) / denominator, 0.0), 1.0) if denominator > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    gx = rx + s * d1x - t * d2x
    gy = ry + s * d1y - t * d2y
    gz = rz + s * d1z - t * d2z
    return math.sqrt(gx * gx + gy * gy + gz * gz)


@compiled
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
