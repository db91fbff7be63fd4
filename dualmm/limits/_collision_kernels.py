"""Compiled kernels of :mod:`dualmm.limits.collision_avoidance`: the broad phase and the damper rows.

Each runs a few hundred flops a call, where numpy's per-operation overhead would dominate (see
:mod:`dualmm.core.compile`).

Bounds of the broad phase. Every body is described in its own frame (its ``geometry_data.oMg``)
by a row of ``bodies`` (:func:`body_row`): its shape (a sphere, capsule or cylinder of radius r
and half-length L along its z axis, a box of half extents h; any other geometry by the sphere
about its bounding box), a core segment and radius whose capsule holds it, and the radius of the
sphere about its centre that holds it. For two convex bodies A and B with centres c_A, c_B and
any unit direction u, the separation along u,

    s(u) = u · (c_B − c_A) − σ_A(u) − σ_B(u),    σ(u) = max over the body of u · (x − c),

is at most their signed distance (equal to it along the distance's normal), with σ in closed
form and symmetric (σ(−u) = σ(u)): r (sphere), L|u·e| + r (capsule), L|u·e| + r √(1 − (u·e)²)
(cylinder), Σ_i h_i |u·b_i| (box, axes b_i). The bound of a pair is the largest of: the gap of
the two bounding spheres, the gap of the two core capsules (the segment distance less the radii)
and s(u) along the line between the cores' closest points and, for a box, along the line from the
box to the other core's closest point. All are lower bounds of the distance; each is exact for
some pairs (two spheres, a sphere against a box or a capsule's core against a sphere).
"""

from __future__ import annotations

import math

import numpy as np

from ..core.compile import compiled

SPHERE, CAPSULE, CYLINDER, BOX = 0, 1, 2, 3
"""Shapes of :func:`body_row` (any other geometry is bounded by a sphere)."""

BODY_COLUMNS = 11
"""Columns of a row of ``bodies``: shape, size (3), centre in the body frame (3), core axis (0, 1,
2, or −1 for a point), core half-length, core radius, bounding-sphere radius."""

ROBOT_BODY, OBJECT_BODY, SCENE_BODY = 0, 1, 2
"""Kinds of bodies of :func:`damper_rows`: moved by the joints of ``support``, the carried object,
or a scene body (no velocity Jacobian)."""


def body_row(
    shape: int, size: tuple[float, float, float], centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> list[float]:
    """The row of ``bodies`` (:data:`BODY_COLUMNS`) of a body in its own frame [m]: a ``SPHERE``
    (size (r, 0, 0), about ``centre``), ``CAPSULE`` or ``CYLINDER`` (size (r, L, 0), axis z, L the
    half-length), ``BOX`` (size: the half extents)."""
    if shape == BOX:
        axis = int(np.argmax(size))
        others = [size[i] for i in range(3) if i != axis]
        core, half, radius = axis, size[axis], math.hypot(*others)
        reach = math.hypot(*size)
    elif shape in (CAPSULE, CYLINDER):
        core, half, radius = 2, size[1], size[0]
        reach = size[1] + size[0] if shape == CAPSULE else math.hypot(size[0], size[1])
    else:
        core, half, radius, reach = -1, 0.0, size[0], size[0]
    return [float(shape), *size, *centre, float(core), half, radius, reach]


@compiled
def collision_candidates(
    placements: np.ndarray,
    bodies: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    cutoff: float,
    bounds: np.ndarray,
    candidates: np.ndarray,
) -> int:
    """The broad phase: bound every pair's distance, list the pairs whose bound is below ``cutoff``.

    Args:
        placements: (G, 12) world placement of each body (rotation column-major, translation: the
            layout of ``geometry_data.oMg``).
        bodies: (G, :data:`BODY_COLUMNS`) the bodies (:func:`body_row`).
        first, second: (P,) the bodies of each pair.
        cutoff: [m] pairs whose bound is at least this are skipped.
        bounds: (P,) out: a lower bound of each pair's distance [m] (module docstring); ``cutoff``
            for the pairs whose bounding spheres are that far apart.
        candidates: (P,) out: the indices of the pairs below ``cutoff``, ascending, first.

    Returns:
        The number of candidates.
    """
    count = bodies.shape[0]
    centres = np.empty((count, 3))  # world frame
    ends = np.empty((count, 2, 3))  # the core segment's ends
    for g in range(count):
        frame = placements[g]
        for i in range(3):
            centres[g, i] = frame[9 + i] + (
                frame[i] * bodies[g, 4] + frame[3 + i] * bodies[g, 5] + frame[6 + i] * bodies[g, 6]
            )
        axis = int(bodies[g, 7])
        for i in range(3):
            half = bodies[g, 8] * frame[3 * axis + i] if axis >= 0 else 0.0
            ends[g, 0, i] = centres[g, i] - half
            ends[g, 1, i] = centres[g, i] + half
    closest = np.empty((2, 3))  # the cores' closest points
    directions = np.empty((3, 3))  # the separating directions tried, from the first body to the second
    outside = np.empty(3)
    found = 0
    for k in range(first.shape[0]):
        a, b = first[k], second[k]
        dx = centres[b, 0] - centres[a, 0]
        dy = centres[b, 1] - centres[a, 1]
        dz = centres[b, 2] - centres[a, 2]
        reach = cutoff + bodies[a, 10] + bodies[b, 10]
        if dx * dx + dy * dy + dz * dz >= reach * reach and reach >= 0.0:  # the spheres: ≥ cutoff apart
            bounds[k] = cutoff
            continue
        bound = math.sqrt(dx * dx + dy * dy + dz * dz) - bodies[a, 10] - bodies[b, 10]
        _closest_points(ends, a, b, closest)
        for i in range(3):
            directions[0, i] = closest[1, i] - closest[0, i]
        core_gap = math.sqrt(directions[0, 0] ** 2 + directions[0, 1] ** 2 + directions[0, 2] ** 2)
        bound = max(bound, core_gap - bodies[a, 9] - bodies[b, 9])
        tried = 1
        for side in range(2):  # a box: from the box to the other core's closest point
            g = a if side == 0 else b
            if int(bodies[g, 0]) != BOX or bound >= cutoff:
                continue
            frame = placements[g]
            sign = 1.0 if side == 0 else -1.0
            for i in range(3):  # Rᵀ (p − t) less its clamp to the box, in the box frame
                local = 0.0
                for j in range(3):
                    local += frame[3 * i + j] * (closest[1 - side, j] - frame[9 + j])
                outside[i] = local - min(max(local, -bodies[g, 1 + i]), bodies[g, 1 + i])
            for i in range(3):
                directions[tried, i] = sign * (
                    frame[i] * outside[0] + frame[3 + i] * outside[1] + frame[6 + i] * outside[2]
                )
            tried += 1
        for t in range(tried):
            if bound >= cutoff:
                break
            norm = math.sqrt(directions[t, 0] ** 2 + directions[t, 1] ** 2 + directions[t, 2] ** 2)
            if not norm > 1e-12:
                continue
            ux, uy, uz = directions[t, 0] / norm, directions[t, 1] / norm, directions[t, 2] / norm
            separation = ux * dx + uy * dy + uz * dz  # u · (c_b − c_a), less σ_a(u) and σ_b(−u):
            for side in range(2):
                g = a if side == 0 else b
                frame, shape = placements[g], int(bodies[g, 0])
                if shape == SPHERE:
                    separation -= bodies[g, 1]
                elif shape == BOX:
                    for i in range(3):
                        separation -= bodies[g, 1 + i] * abs(
                            ux * frame[3 * i] + uy * frame[3 * i + 1] + uz * frame[3 * i + 2]
                        )
                else:
                    along = ux * frame[6] + uy * frame[7] + uz * frame[8]  # u · e, e the body's z axis
                    separation -= bodies[g, 2] * abs(along)
                    if shape == CAPSULE:
                        separation -= bodies[g, 1]
                    else:
                        separation -= bodies[g, 1] * math.sqrt(max(0.0, 1.0 - along * along))
            bound = max(bound, separation)
        bounds[k] = bound
        if not bound >= cutoff:  # NaN (an unbounded body) is a candidate
            candidates[found] = k
            found += 1
    return found


@compiled
def _closest_points(ends: np.ndarray, one: int, other: int, closest: np.ndarray) -> None:
    """The closest points of the segments ``ends[one]`` and ``ends[other]`` ((2, 3) each; either
    may be a point) into ``closest`` (2, 3), after Ericson, Real-Time Collision Detection (2005),
    §5.1.9."""
    p0x, p0y, p0z = ends[one, 0, 0], ends[one, 0, 1], ends[one, 0, 2]
    q0x, q0y, q0z = ends[other, 0, 0], ends[other, 0, 1], ends[other, 0, 2]
    d1x, d1y, d1z = ends[one, 1, 0] - p0x, ends[one, 1, 1] - p0y, ends[one, 1, 2] - p0z
    d2x, d2y, d2z = ends[other, 1, 0] - q0x, ends[other, 1, 1] - q0y, ends[other, 1, 2] - q0z
    rx, ry, rz = p0x - q0x, p0y - q0y, p0z - q0z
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
    closest[0, 0], closest[0, 1], closest[0, 2] = p0x + s * d1x, p0y + s * d1y, p0z + s * d1z
    closest[1, 0], closest[1, 1], closest[1, 2] = q0x + t * d2x, q0y + t * d2y, q0z + t * d2z


@compiled
def damper_rows(
    results: np.ndarray,
    distance_column: int,
    normal_column: int,
    candidates: np.ndarray,
    count: int,
    influence: float,
    first: np.ndarray,
    second: np.ndarray,
    kind: np.ndarray,
    support: np.ndarray,
    J_world: np.ndarray,
    p_tools: np.ndarray,
    J_tools: np.ndarray,
    rate: float,
    target: float,
    A: np.ndarray,
    lower: np.ndarray,
    pairs: np.ndarray,
    distances: np.ndarray,
    witness: np.ndarray,
) -> int:
    """The rows of the first ``count`` candidate pairs closer than ``influence``: their index into
    ``pairs``, distance d into ``distances``, [n; p_i; p_j] into ``witness`` (m, 3, 3), and the
    velocity-damper rows A (m, nv), lower (m,), A[r] = n · (J_j(p_j) − J_i(p_i)),
    lower[r] = −rate (d − target); returns m (the outputs hold at least ``count`` rows).

    Pair k joins bodies ``first[k]`` (i) and ``second[k]`` (j); ``results[k]`` holds its distance
    at ``distance_column`` and, from ``normal_column`` on, the unit normal n from i to j and the
    witness points p_i on i and p_j on j (world frame). The normal speed of the point p of a body
    is n · J(p) v with, by its ``kind``:

    - a robot body: Σ_c over the columns c of v that move it (``support[body]``, (nv,) bool) of
      n · Jv_c + (p × n) · Jω_c, from Pinocchio's world-frame joint Jacobians ``J_world`` (6, nv)
      = [Jv; Jω] (``data.J``: the velocity of the point at the world origin, so p moves at
      Jv + Jω × p);
    - the carried object: n · ċ + ((p − c) × n) · ω with [ċ; ω] = [(J1 + J2)/2; [e/d]× (J2 − J1)] v
      from the tool positions ``p_tools`` (2, 3) and Jacobians ``J_tools`` (2, 6, nv)
      (:meth:`dualmm.scene.carried_object.CarriedObject.motion_jacobian`);
    - a scene body: 0.
    """
    m = 0
    for c in range(count):
        k = candidates[c]
        d = results[k, distance_column]
        if not d < influence:
            continue
        pairs[m] = k
        distances[m] = d
        for i in range(3):
            for j in range(3):
                witness[m, i, j] = results[k, normal_column + 3 * i + j]
        m += 1
    nv = A.shape[1]
    centre = np.empty(3)
    axis = np.empty(3)
    for i in range(3):
        centre[i] = 0.5 * (p_tools[0, i] + p_tools[1, i])
        axis[i] = p_tools[1, i] - p_tools[0, i]
    length = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    for i in range(3):
        axis[i] /= max(length * length, 1e-300)  # e / d
    for r in range(m):
        pair = pairs[r]
        nx, ny, nz = witness[r, 0, 0], witness[r, 0, 1], witness[r, 0, 2]
        for c in range(nv):
            A[r, c] = 0.0
        for side in range(2):
            body = first[pair] if side == 0 else second[pair]
            sign = -1.0 if side == 0 else 1.0
            px, py, pz = witness[r, 1 + side, 0], witness[r, 1 + side, 1], witness[r, 1 + side, 2]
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
    return m
