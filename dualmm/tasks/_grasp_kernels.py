"""The grasp tasks' arithmetic, compiled: the object's twist, the tools' relative orientation and the
object's pose beyond the formation, with their singular sets as codes.

Every kernel reads the tools as :class:`~dualmm.kinematics.configuration.Configuration` holds them
and the compiled loop's kinematics computes them (:func:`dualmm.kinematics.compiled.frames_into`):
world points ``p_tools`` (2, 3) [m], world rotations ``R_tools`` (2, 3, 3) and LOCAL_WORLD_ALIGNED
frame Jacobians ``J_tools`` (2, 6, nv) (rows 0–2 ṗ, rows 3–5 ω, with respect to v). Each writes
its rows h (m,) and their Jacobian J (m, nv) and returns (code, value): :data:`GRASP_OK` or the
first singular test that failed, in the order the module docstrings of
:mod:`dualmm.tasks.object_twist_task`, :mod:`dualmm.tasks.relative_orientation_task` and
:mod:`dualmm.tasks.object_pose_task` give (their formulas, their frames), with the quantity that
failed it (a distance [m], a sine, an angle [rad]). The tasks' ``compute`` and the compiled
loop's task stage call these same kernels; :func:`dualmm.tasks._grasp_geometry.raise_if_singular_grasp`
turns a code into the task's :class:`~dualmm.errors.SingularGraspError`.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled, compiled_once
from ._formation_kernels import SINGULAR_DISTANCE, SINGULAR_SINE

__all__ = [
    "GRASP_HALF_TURN",
    "GRASP_OK",
    "GRASP_QUARTER_TURN",
    "GRASP_ROLL_ALONG",
    "GRASP_TOOL1_ALONG",
    "GRASP_TOOL2_ALONG",
    "GRASP_TOO_CLOSE",
    "GRASP_VERTICAL",
    "SINGULAR_ANGLE",
    "log_jacobian_into",
    "log_rotation_kernel",
    "object_pose_into",
    "relative_orientation_into",
    "twist_into",
]

FloatArray = npt.NDArray[np.float64]

SINGULAR_ANGLE = 1e-6
"""Smallest distance [rad] of ‖ρ‖ from π (the log map's cut) that is accepted."""

GRASP_OK, GRASP_TOO_CLOSE, GRASP_TOOL1_ALONG, GRASP_TOOL2_ALONG = 0, 1, 2, 3
GRASP_VERTICAL, GRASP_ROLL_ALONG, GRASP_HALF_TURN, GRASP_QUARTER_TURN = 4, 5, 6, 7
"""The kernels' codes: regular; d < SINGULAR_DISTANCE (value d); tool 1's, tool 2's axis along the
segment (the sine); the object vertical (sine to the z axis); tool 1's roll axis along the segment
(the sine); ‖ρ‖ within SINGULAR_ANGLE of π (‖ρ‖); the segment ≥ 90° from its reference direction
in tool 1's frame (s0·t/d)."""


@compiled
def _dot(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@compiled
def _cross(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@compiled
def _combine(
    alpha: float, a: tuple[float, float, float], beta: float, b: tuple[float, float, float]
) -> tuple[float, float, float]:
    """α a + β b."""
    return (alpha * a[0] + beta * b[0], alpha * a[1] + beta * b[1], alpha * a[2] + beta * b[2])


@compiled
def _segment(p_tools: FloatArray) -> tuple[tuple[float, float, float], float, tuple[float, float, float]]:
    """(r, d, u): r = p2 − p1 (world) [m], d = ‖r‖, u = r / d."""
    r = (p_tools[1, 0] - p_tools[0, 0], p_tools[1, 1] - p_tools[0, 1], p_tools[1, 2] - p_tools[0, 2])
    d = math.sqrt(_dot(r, r))
    return r, d, (r[0] / d, r[1] / d, r[2] / d)


@compiled
def _column(R_tools: FloatArray, tool: int, column: int) -> tuple[float, float, float]:
    """Column ``column`` of tool ``tool``'s world rotation: that tool axis in the world."""
    return (R_tools[tool, 0, column], R_tools[tool, 1, column], R_tools[tool, 2, column])


@compiled
def twist_into(
    p_tools: FloatArray, R_tools: FloatArray, J_tools: FloatArray, column: int, h: FloatArray, J: FloatArray
) -> tuple[int, float]:
    """τ = atan2(S, C) (1,) into ``h`` and ∂τ/∂v (1, nv) into ``J`` for the tool axis ``column``
    (0, 1, 2: x, y, z) (:mod:`dualmm.tasks.object_twist_task`): S = u·(a1 × a2),
    C = a1·a2 − (u·a1)(u·a2), dτ = (C dS − S dC)/(S² + C²). (code, value): GRASP_TOO_CLOSE,
    GRASP_TOOL1_ALONG, GRASP_TOOL2_ALONG (sine < SINGULAR_SINE), else GRASP_OK."""
    _, d, u = _segment(p_tools)
    if d < SINGULAR_DISTANCE:
        return GRASP_TOO_CLOSE, d
    a1, a2 = _column(R_tools, 0, column), _column(R_tools, 1, column)
    ua1, ua2, a12 = _dot(u, a1), _dot(u, a2), _dot(a1, a2)
    for tool in range(2):
        ua = ua1 if tool == 0 else ua2
        sine = math.sqrt(max(0.0, 1.0 - ua * ua))
        if sine < SINGULAR_SINE:
            return GRASP_TOOL1_ALONG + tool, sine
    a1xa2 = _cross(a1, a2)
    S, C = _dot(u, a1xa2), a12 - ua1 * ua2
    dS_dtheta1, dS_dtheta2 = _combine(ua1, a2, -a12, u), _combine(a12, u, -ua2, a1)
    dC_dtheta1 = _combine(1.0, a1xa2, -ua2, _cross(a1, u))
    dC_dtheta2 = _combine(-1.0, a1xa2, -ua1, _cross(a2, u))
    dS_du, dC_du = a1xa2, _combine(-ua2, a1, -ua1, a2)
    scale = 1.0 / (S * S + C * C)
    g_theta1 = _combine(scale * C, dS_dtheta1, -scale * S, dC_dtheta1)  # ∂τ/∂ϑ1 (3,)
    g_theta2 = _combine(scale * C, dS_dtheta2, -scale * S, dC_dtheta2)
    g_u = _combine(scale * C, dS_du, -scale * S, dC_du)
    along = _dot(g_u, u)
    g_r = ((g_u[0] - along * u[0]) / d, (g_u[1] - along * u[1]) / d, (g_u[2] - along * u[2]) / d)
    h[0] = math.atan2(S, C)
    for j in range(J.shape[1]):
        total = 0.0
        for i in range(3):
            total += g_theta1[i] * J_tools[0, 3 + i, j] + g_theta2[i] * J_tools[1, 3 + i, j]
            total += g_r[i] * (J_tools[1, i, j] - J_tools[0, i, j])
        J[0, j] = total
    return GRASP_OK, 0.0


@compiled
def log_rotation_kernel(R: FloatArray, rho: FloatArray) -> float:
    """ρ (3,) into ``rho`` and θ = ‖ρ‖ ∈ [0, π] returned: the rotation vector of the rotation matrix
    R (3, 3), θ = atan2(|vee(R − Rᵀ)|/2, (tr R − 1)/2), the axis from the skew part below a quarter
    turn and from the symmetric part R + Rᵀ − 2 cos θ I = 2(1 − cos θ) n nᵀ above
    (:mod:`dualmm.tasks.relative_orientation_task`)."""
    sine_axis = (0.5 * (R[2, 1] - R[1, 2]), 0.5 * (R[0, 2] - R[2, 0]), 0.5 * (R[1, 0] - R[0, 1]))
    cosine = 0.5 * ((R[0, 0] + R[1, 1] + R[2, 2]) - 1.0)
    sine = math.sqrt(_dot(sine_axis, sine_axis))
    angle = math.atan2(sine, cosine)
    if cosine > 0.0:  # θ < π/2: the skew part holds the axis well
        factor = angle / sine if sine > 0.0 else 1.0
        for i in range(3):
            rho[i] = sine_axis[i] * factor
        return angle
    column, largest = 0, -math.inf
    for i in range(3):  # the largest diagonal entry of (1 − cos θ) n nᵀ: its column is along n
        entry = R[i, i] - cosine
        if entry > largest:
            column, largest = i, entry
    outer = (
        0.5 * (R[0, column] + R[column, 0]) - (cosine if column == 0 else 0.0),
        0.5 * (R[1, column] + R[column, 1]) - (cosine if column == 1 else 0.0),
        0.5 * (R[2, column] + R[column, 2]) - (cosine if column == 2 else 0.0),
    )
    norm = math.sqrt(_dot(outer, outer))
    signed = angle if _dot(outer, sine_axis) >= 0.0 else -angle
    for i in range(3):
        rho[i] = signed * (outer[i] / norm)
    return angle


@compiled
def log_jacobian_into(rho: FloatArray, angle: float, Jlog: FloatArray) -> None:
    """Jlog(ρ) = I + ½[ρ]× + (1/θ² − cot(θ/2)/(2θ)) [ρ]×² (3, 3) into ``Jlog``, the inverse right
    Jacobian of SO(3) at ρ of norm θ = ``angle`` < π (the coefficient 1/12 below θ = 1e-6)."""
    if angle < 1e-6:
        coefficient = 1.0 / 12.0
    else:
        coefficient = 1.0 / angle**2 - 1.0 / (2.0 * angle * math.tan(0.5 * angle))
    x, y, z = rho[0], rho[1], rho[2]
    skew = ((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0))
    for i in range(3):
        for j in range(3):
            square = skew[i][0] * skew[0][j] + skew[i][1] * skew[1][j] + skew[i][2] * skew[2][j]
            Jlog[i, j] = (1.0 if i == j else 0.0) + 0.5 * skew[i][j] + coefficient * square


@compiled_once
def relative_orientation_into(
    R_tools: FloatArray, J_tools: FloatArray, reference: FloatArray, h: FloatArray, J: FloatArray
) -> tuple[int, float]:
    """ρ = log(R_refᵀ R1ᵀ R2) (3,) into ``h`` and Jlog(ρ) R2ᵀ (J_ω,2 − J_ω,1) (3, nv) into ``J``
    (:mod:`dualmm.tasks.relative_orientation_task`), R_ref = ``reference`` (3, 3). (code, value):
    GRASP_HALF_TURN (‖ρ‖ > π − SINGULAR_ANGLE), else GRASP_OK."""
    relative = np.empty((3, 3))  # R_refᵀ R1ᵀ R2
    for i in range(3):
        for j in range(3):
            total = 0.0
            for a in range(3):
                inner = 0.0  # (R1ᵀ R2)[a, j]
                for c in range(3):
                    inner += R_tools[0, c, a] * R_tools[1, c, j]
                total += reference[a, i] * inner
            relative[i, j] = total
    angle = log_rotation_kernel(relative, h)
    if angle > math.pi - SINGULAR_ANGLE:
        return GRASP_HALF_TURN, angle
    Jlog = np.empty((3, 3))
    log_jacobian_into(h, angle, Jlog)
    front = np.empty((3, 3))  # Jlog R2ᵀ
    for i in range(3):
        for j in range(3):
            total = 0.0
            for a in range(3):
                total += Jlog[i, a] * R_tools[1, j, a]
            front[i, j] = total
    for j in range(J.shape[1]):
        w = (
            J_tools[1, 3, j] - J_tools[0, 3, j],
            J_tools[1, 4, j] - J_tools[0, 4, j],
            J_tools[1, 5, j] - J_tools[0, 5, j],
        )
        for i in range(3):
            J[i, j] = front[i, 0] * w[0] + front[i, 1] * w[1] + front[i, 2] * w[2]
    return GRASP_OK, 0.0


@compiled
def object_pose_into(
    p_tools: FloatArray,
    R_tools: FloatArray,
    J_tools: FloatArray,
    column: int,
    reference: FloatArray,
    segment_direction: FloatArray,
    across: FloatArray,
    h: FloatArray,
    J: FloatArray,
) -> tuple[int, float]:
    """g = [β, ρ (3), t_a, t_b] (6,) into ``h`` and J (6, nv) into ``J``
    (:mod:`dualmm.tasks.object_pose_task`): β the roll of tool 1's axis ``column`` about the segment,
    ρ of :func:`relative_orientation_into` about ``reference`` (3, 3), t = R1ᵀ(p2 − p1) across the
    reference direction s0 = ``segment_direction`` (3,) (``across`` (2, 3): b1, b2 in tool 1's
    frame). (code, value): GRASP_TOO_CLOSE, GRASP_VERTICAL, GRASP_ROLL_ALONG, GRASP_HALF_TURN,
    GRASP_QUARTER_TURN in this order, else GRASP_OK."""
    r, d, u = _segment(p_tools)
    if d < SINGULAR_DISTANCE:
        return GRASP_TOO_CLOSE, d
    nv = J.shape[1]
    # the roll β: e_h = (ẑ × u)/|ẑ × u|, e_up = u × e_h, β = atan2(a1·e_up, a1·e_h)
    a1 = _column(R_tools, 0, column)
    horizontal = math.hypot(u[0], u[1])  # cos θ
    if horizontal < SINGULAR_SINE:
        return GRASP_VERTICAL, horizontal
    e_h = (-u[1] / horizontal, u[0] / horizontal, 0.0 / horizontal)
    e_up = _cross(u, e_h)
    a, b = _dot(a1, e_h), _dot(a1, e_up)
    n2 = a * a + b * b  # sin² of the angle between a1 and u
    if n2 < SINGULAR_SINE**2:
        return GRASP_ROLL_ALONG, math.sqrt(n2)
    g = _combine(a, _cross(a1, e_up), -b, _cross(a1, e_h))
    g = (g[0] / n2, g[1] / n2, g[2] / n2)
    k = _combine(g[2] / horizontal, e_h, -_dot(e_h, g), e_up)
    k = (k[0] / d, k[1] / d, k[2] / d)
    h[0] = math.atan2(b, a)
    for j in range(nv):
        roll = 0.0
        for i in range(3):
            roll += g[i] * J_tools[0, 3 + i, j]
        for i in range(3):
            roll -= k[i] * (J_tools[1, i, j] - J_tools[0, i, j])
        J[0, j] = roll
    # ρ, rows 1–3
    code, value = relative_orientation_into(R_tools, J_tools, reference, h[1:4], J[1:4])
    if code != GRASP_OK:
        return code, value
    # t = R1ᵀ r, rows 4–5 across s0; ṫ = R1ᵀ(ṙ + r × ω1)
    t = (
        R_tools[0, 0, 0] * r[0] + R_tools[0, 1, 0] * r[1] + R_tools[0, 2, 0] * r[2],
        R_tools[0, 0, 1] * r[0] + R_tools[0, 1, 1] * r[1] + R_tools[0, 2, 1] * r[2],
        R_tools[0, 0, 2] * r[0] + R_tools[0, 1, 2] * r[1] + R_tools[0, 2, 2] * r[2],
    )
    s0 = (segment_direction[0], segment_direction[1], segment_direction[2])
    along = _dot(s0, t) / d
    if along < SINGULAR_SINE:
        return GRASP_QUARTER_TURN, along
    b1 = (across[0, 0], across[0, 1], across[0, 2])
    b2 = (across[1, 0], across[1, 1], across[1, 2])
    h[4], h[5] = _dot(b1, t), _dot(b2, t)
    for j in range(nv):
        omega = (J_tools[0, 3, j], J_tools[0, 4, j], J_tools[0, 5, j])
        turn = _cross(r, omega)
        w = (
            J_tools[1, 0, j] - J_tools[0, 0, j] + turn[0],
            J_tools[1, 1, j] - J_tools[0, 1, j] + turn[1],
            J_tools[1, 2, j] - J_tools[0, 2, j] + turn[2],
        )
        t_dot = (
            R_tools[0, 0, 0] * w[0] + R_tools[0, 1, 0] * w[1] + R_tools[0, 2, 0] * w[2],
            R_tools[0, 0, 1] * w[0] + R_tools[0, 1, 1] * w[1] + R_tools[0, 2, 1] * w[2],
            R_tools[0, 0, 2] * w[0] + R_tools[0, 1, 2] * w[1] + R_tools[0, 2, 2] * w[2],
        )
        J[4, j], J[5, j] = _dot(b1, t_dot), _dot(b2, t_dot)
    return GRASP_OK, 0.0
