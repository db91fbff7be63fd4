"""Compiled kernels of :mod:`dualmm.limits.collision_avoidance`: the broad phase and the damper rows.

Each runs a few dozen flops a call, where numpy's per-operation overhead would dominate (see
:mod:`dualmm._compile`).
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
    cutoff: float,
    gaps: np.ndarray,
) -> None:
    """Fill ``gaps`` (P,) with a lower bound of each pair's distance [m]: the bounding-capsule gap
    where it is below ``cutoff``, otherwise some bound ≥ ``cutoff``.

    Body g is held by the capsule of axis ``local_ends[g]`` (2, 3) (its two end points, in the
    frame ``frames[frame_of[g]]`` (4, 4)) and radius ``radii[g]``; gap_k = (distance between the
    two axes) − r_first − r_second. The capsule is held in turn by the sphere about its axis'
    middle of radius (half the axis) + r: a pair whose spheres are ``cutoff`` apart gets that
    sphere gap, without the segment distance.
    """
    count = local_ends.shape[0]
    ends = np.empty((count, 2, 3))  # world frame
    middles = np.empty((count, 3))
    reach = np.empty(count)  # the bounding sphere's radius
    for g in range(count):
        H = frames[frame_of[g]]
        for e in range(2):
            for i in range(3):
                ends[g, e, i] = (
                    H[i, 0] * local_ends[g, e, 0]
                    + H[i, 1] * local_ends[g, e, 1]
                    + H[i, 2] * local_ends[g, e, 2]
                    + H[i, 3]
                )
        half = 0.0
        for i in range(3):
            middles[g, i] = 0.5 * (ends[g, 0, i] + ends[g, 1, i])
            half += (ends[g, 1, i] - ends[g, 0, i]) ** 2
        reach[g] = 0.5 * math.sqrt(half) + radii[g]
    for k in range(first.shape[0]):
        a, b = first[k], second[k]
        dx, dy, dz = (
            middles[a, 0] - middles[b, 0],
            middles[a, 1] - middles[b, 1],
            middles[a, 2] - middles[b, 2],
        )
        spheres = math.sqrt(dx * dx + dy * dy + dz * dz) - reach[a] - reach[b]
        if spheres >= cutoff:
            gaps[k] = spheres
        else:
            gaps[k] = _segment_distance(ends[a], ends[b]) - radii[a] - radii[b]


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


ROBOT_BODY, OBJECT_BODY, SCENE_BODY = 0, 1, 2
"""Kinds of bodies of :func:`damper_rows`: moved by the joints of ``support``, the carried object,
or a scene body (no velocity Jacobian)."""


@compiled
def damper_rows(
    first: np.ndarray,
    second: np.ndarray,
    distances: np.ndarray,
    normals: np.ndarray,
    points: np.ndarray,
    kind: np.ndarray,
    support: np.ndarray,
    J_world: np.ndarray,
    p_tools: np.ndarray,
    J_tools: np.ndarray,
    rate: float,
    target: float,
    A: np.ndarray,
    lower: np.ndarray,
) -> None:
    """Fill the velocity-damper rows A (m, nv), lower (m,) of m pairs, A[r] = n · (J_j(p_j) − J_i(p_i)),
    lower[r] = −rate (d − target).

    Pair r joins bodies ``first[r]`` (i) and ``second[r]`` (j) at distance ``distances[r]``, unit
    normal ``normals[r]`` (3,) from i to j and witness points ``points[r]`` (2, 3) on i and on j.
    The normal speed of the point p of a body is n · J(p) v with, by its ``kind``:

    - a robot body: Σ_c over the columns c of v that move it (``support[body]``, (nv,) bool) of
      n · Jv_c + (p × n) · Jω_c, from Pinocchio's world-frame joint Jacobians ``J_world`` (6, nv)
      = [Jv; Jω] (``data.J``: the velocity of the point at the world origin, so p moves at
      Jv + Jω × p);
    - the carried object: n · ċ + ((p − c) × n) · ω with [ċ; ω] = [(J1 + J2)/2; [e/d]× (J2 − J1)] v
      from the tool positions ``p_tools`` (2, 3) and Jacobians ``J_tools`` (2, 6, nv)
      (:meth:`dualmm.carried_object.CarriedObject.motion_jacobian`);
    - a scene body: 0.
    """
    nv = A.shape[1]
    centre = np.empty(3)
    axis = np.empty(3)
    for i in range(3):
        centre[i] = 0.5 * (p_tools[0, i] + p_tools[1, i])
        axis[i] = p_tools[1, i] - p_tools[0, i]
    length = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    for i in range(3):
        axis[i] /= max(length * length, 1e-300)  # e / d
    for r in range(first.shape[0]):
        nx, ny, nz = normals[r, 0], normals[r, 1], normals[r, 2]
        for c in range(nv):
            A[r, c] = 0.0
        for side in range(2):
            body = first[r] if side == 0 else second[r]
            sign = -1.0 if side == 0 else 1.0
            px, py, pz = points[r, side, 0], points[r, side, 1], points[r, side, 2]
            if kind[body] == 0:  # ROBOT_BODY
                wx, wy, wz = py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx  # p × n
                for c in range(nv):
                    if support[body, c]:
                        A[r, c] += sign * (
                            nx * J_world[0, c]
                            + ny * J_world[1, c]
                            + nz * J_world[2, c]
                            + wx * J_world[3, c]
                            + wy * J_world[4, c]
                            + wz * J_world[5, c]
                        )
            elif kind[body] == 1:  # OBJECT_BODY
                rx, ry, rz = px - centre[0], py - centre[1], pz - centre[2]
                wx, wy, wz = ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx  # (p − c) × n
                # w · ω = w · (a × u) = (w × a) · u, a = e/d, u = (J2 − J1) v
                ax, ay, az = axis[0], axis[1], axis[2]
                gx, gy, gz = wy * az - wz * ay, wz * ax - wx * az, wx * ay - wy * ax  # w × a
                for c in range(nv):
                    ux = J_tools[1, 0, c] - J_tools[0, 0, c]
                    uy = J_tools[1, 1, c] - J_tools[0, 1, c]
                    uz = J_tools[1, 2, c] - J_tools[0, 2, c]
                    mean = 0.5 * (
                        nx * (J_tools[0, 0, c] + J_tools[1, 0, c])
                        + ny * (J_tools[0, 1, c] + J_tools[1, 1, c])
                        + nz * (J_tools[0, 2, c] + J_tools[1, 2, c])
                    )
                    A[r, c] += sign * (mean + gx * ux + gy * uy + gz * uz)
        lower[r] = -rate * (distances[r] - target)
