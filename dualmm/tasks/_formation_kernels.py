"""The formation task's arithmetic, compiled: h = [c, d, θ, φ] (Eq. (2)–(4)) and its Jacobian (Eq. (6)).

With r = p2 − p1, ρ² = r_x² + r_y², d = ‖r‖:

- ``"spherical"``: θ = atan2(r_z, ρ), φ = atan2(r_y, r_x); ∂θ/∂r = [−r_z r_x/ρ, −r_z r_y/ρ, ρ]/d².
- ``"paper"``: θ = atan2(r_z, r_x), φ = atan2(r_y, r_x); ∂θ/∂r = [−r_z, 0, r_x]/(r_x² + r_z²).
- both: ∂d/∂r = rᵀ/d, ∂φ/∂r = [−r_y, r_x, 0]/ρ².

J = [(J1 + J2)/2; ∂(d, θ, φ)/∂r · (J2 − J1)] from the tools' translational Jacobians J1, J2.
Each kernel loops over a batch inside, so one formation and 10⁴ of the analytic model run the same
code. The keyword-only wrappers at the end allocate the outputs and raise
:class:`~dualmm.errors.SingularFormationError` where the kernels report a singular segment.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.compile import all_finite, compiled
from ..core.lie import UNIT_COMPLEX_TOLERANCE, configuration_error
from ..errors import SingularFormationError
from ..kinematics.tool_kinematics import ToolKinematics, tool_point_jacobian_into, tool_rotation_into

__all__ = [
    "ANGLE_CONVENTIONS",
    "FORMATION_BAD_CONFIGURATION",
    "FORMATION_NOT_FINITE",
    "FORMATION_OK",
    "FORMATION_SINGULAR",
    "SINGULAR_DISTANCE",
    "SINGULAR_SINE",
    "AngleConvention",
    "formation_into",
    "formation_of_tools",
    "formation_task_batch",
    "formation_task_one",
    "formation_values",
    "shape_gradients",
    "tool_formation",
    "tools_and_formation_into",
]

FloatArray = npt.NDArray[np.float64]

AngleConvention = Literal["spherical", "paper"]
ANGLE_CONVENTIONS: tuple[AngleConvention, ...] = ("spherical", "paper")

SINGULAR_DISTANCE = 1e-6
"""Smallest tool separation d [m] for which the angles θ, φ are defined."""

SINGULAR_SINE = 1e-6
"""Smallest sine of the angle between r and the convention's singular axis; below it, the angle
gradients (which grow like 1/(d·sine)) are refused."""

_SPHERICAL, _PAPER = 0, 1
_CODES = {"spherical": _SPHERICAL, "paper": _PAPER}
_REGULAR, _TOO_CLOSE, _VERTICAL, _OFF_PLANE = 0, 1, 2, 3  # singularity codes of the kernels


@compiled
def _segment(
    rx: float, ry: float, rz: float, convention: int, gradient: bool, grad: npt.NDArray[np.float64]
) -> tuple[float, float, float, float, float]:
    """(d, θ, φ, ρ², d²) of the segment r and, if ``gradient``, ∂(d, θ, φ)/∂r into ``grad`` (3, 3)."""
    rho2 = rx * rx + ry * ry  # distance² of r from the vertical
    d2 = rho2 + rz * rz
    d = math.sqrt(d2)
    rho = math.sqrt(rho2)
    theta = math.atan2(rz, rho) if convention == _SPHERICAL else math.atan2(rz, rx)
    phi = math.atan2(ry, rx)
    if gradient:
        grad[0, 0] = rx / d
        grad[0, 1] = ry / d
        grad[0, 2] = rz / d
        if convention == _SPHERICAL:
            grad[1, 0] = -rz * rx / (rho * d2)
            grad[1, 1] = -rz * ry / (rho * d2)
            grad[1, 2] = rho / d2
        else:
            xz2 = rx * rx + rz * rz
            grad[1, 0] = -rz / xz2
            grad[1, 1] = 0.0
            grad[1, 2] = rx / xz2
        grad[2, 0] = -ry / rho2
        grad[2, 1] = rx / rho2
        grad[2, 2] = 0.0
    return d, theta, phi, rho2, d2


@compiled
def _regularity(
    state: npt.NDArray[np.float64],
    rx: float,
    d: float,
    rho2: float,
    d2: float,
    convention: int,
    min_distance: float,
    min_sine: float,
) -> None:
    """Fold one segment into ``state`` = [too close?, min d, vertical?, min sine to the vertical,
    off plane?, min |r_x|/d]: d < min_distance, ρ² < min_sine² d², and (paper) r_x² < min_sine² d²."""
    floor = min_sine * min_sine * d2  # sine < min_sine ⇔ distance² < min_sine² d²
    if d < min_distance:
        state[0] = 1.0
    state[1] = min(state[1], d)
    if rho2 < floor:
        state[2] = 1.0
    state[3] = min(state[3], math.sqrt(rho2 / d2))
    if convention == _PAPER:
        if rx * rx < floor:
            state[4] = 1.0
        state[5] = min(state[5], abs(rx) / d)


@compiled
def verdict(state: npt.NDArray[np.float64]) -> tuple[int, float]:
    """(code, value) of a folded ``state``: the first failing test in the order of the codes."""
    for code in (_TOO_CLOSE, _VERTICAL, _OFF_PLANE):
        if state[2 * code - 2] != 0.0:
            return code, state[2 * code - 1]
    return _REGULAR, 0.0


@compiled
def _coordinates(
    h: npt.NDArray[np.float64],
    p1: npt.NDArray[np.float64],
    p2: npt.NDArray[np.float64],
    d: float,
    theta: float,
    phi: float,
) -> None:
    """h (6,) = [(p1 + p2)/2, d, θ, φ] (Eq. (2)–(4)), in place."""
    for i in range(3):
        h[i] = 0.5 * (p1[i] + p2[i])
    h[3] = d
    h[4] = theta
    h[5] = phi


@compiled
def _values_kernel(
    P1: npt.NDArray[np.float64], P2: npt.NDArray[np.float64], convention: int, H: npt.NDArray[np.float64]
) -> None:
    """h (N, 6) into ``H`` from N pairs of tool positions (N, 3); no regularity test."""
    unused = np.empty((3, 3))
    for k in range(P1.shape[0]):
        rx, ry, rz = P2[k, 0] - P1[k, 0], P2[k, 1] - P1[k, 1], P2[k, 2] - P1[k, 2]
        d, theta, phi, _, _ = _segment(rx, ry, rz, convention, False, unused)
        _coordinates(H[k], P1[k], P2[k], d, theta, phi)


@compiled
def _gradients_kernel(
    R: npt.NDArray[np.float64],
    convention: int,
    min_distance: float,
    min_sine: float,
    grad: npt.NDArray[np.float64],
) -> tuple[int, float]:
    """∂(d, θ, φ)/∂r (N, 3, 3) into ``grad`` for N segments R (N, 3); (code, value) of the batch."""
    state = np.array([0.0, np.inf, 0.0, np.inf, 0.0, np.inf])
    for k in range(R.shape[0]):
        rx, ry, rz = R[k, 0], R[k, 1], R[k, 2]
        d, _, _, rho2, d2 = _segment(rx, ry, rz, convention, True, grad[k])
        _regularity(state, rx, d, rho2, d2, convention, min_distance, min_sine)
    return verdict(state)


@compiled
def task_into(
    p1: npt.NDArray[np.float64],
    p2: npt.NDArray[np.float64],
    J1: npt.NDArray[np.float64],
    J2: npt.NDArray[np.float64],
    convention: int,
    state: npt.NDArray[np.float64],
    grad: npt.NDArray[np.float64],
    h: npt.NDArray[np.float64],
    J: npt.NDArray[np.float64],
) -> None:
    """One formation: h (6,) into ``h`` and J (6, nv) into ``J`` from p1, p2 (3,) and J1, J2 (3, nv)
    (Eq. (4), and the chain rule of Eq. (6) by blocks); the segment folded into ``state``."""
    rx, ry, rz = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
    d, theta, phi, rho2, d2 = _segment(rx, ry, rz, convention, True, grad)
    _regularity(state, rx, d, rho2, d2, convention, SINGULAR_DISTANCE, SINGULAR_SINE)
    _coordinates(h, p1, p2, d, theta, phi)
    for j in range(J1.shape[1]):
        dx = J2[0, j] - J1[0, j]
        dy = J2[1, j] - J1[1, j]
        dz = J2[2, j] - J1[2, j]
        for i in range(3):
            J[i, j] = 0.5 * (J1[i, j] + J2[i, j])
            J[3 + i, j] = grad[i, 0] * dx + grad[i, 1] * dy + grad[i, 2] * dz


@compiled
def formation_into(
    p_tools: npt.NDArray[np.float64],
    J_tools: npt.NDArray[np.float64],
    convention: int,
    state: npt.NDArray[np.float64],
    grad: npt.NDArray[np.float64],
    h: npt.NDArray[np.float64],
    J: npt.NDArray[np.float64],
) -> tuple[int, float]:
    """The formation task of a compiled loop: h (6,) into ``h`` and J (6, nv) into ``J`` (Eq. (4),
    (6), :func:`task_into`) from the tools' world points ``p_tools`` (k ≥ 2, 3) [m] and their
    LOCAL_WORLD_ALIGNED frame Jacobians ``J_tools`` (k ≥ 2, 6, nv) (tools 0 and 1, the linear rows
    read), as :func:`dualmm.kinematics.compiled.frames_into` computes them; ``state`` (6,) and
    ``grad`` (3, 3) are workspace. Returns the formation's (code, value) of :func:`verdict`."""
    state[0], state[1], state[2], state[3], state[4], state[5] = 0.0, np.inf, 0.0, np.inf, 0.0, np.inf
    task_into(p_tools[0], p_tools[1], J_tools[0, :3], J_tools[1, :3], convention, state, grad, h, J)
    return verdict(state)


@compiled
def _task_batch_kernel(
    P1: npt.NDArray[np.float64],
    P2: npt.NDArray[np.float64],
    J1: npt.NDArray[np.float64],
    J2: npt.NDArray[np.float64],
    convention: int,
    H: npt.NDArray[np.float64],
    J: npt.NDArray[np.float64],
) -> tuple[int, float]:
    """:func:`task_into` for N formations: P1, P2 (N, 3), J1, J2 (N, 3, nv) → H (N, 6), J (N, 6, nv)."""
    state = np.array([0.0, np.inf, 0.0, np.inf, 0.0, np.inf])
    grad = np.empty((3, 3))
    for k in range(P1.shape[0]):
        task_into(P1[k], P2[k], J1[k], J2[k], convention, state, grad, H[k], J[k])
    return verdict(state)


@compiled
def _task_one_kernel(
    p1: npt.NDArray[np.float64],
    p2: npt.NDArray[np.float64],
    J1: npt.NDArray[np.float64],
    J2: npt.NDArray[np.float64],
    convention: int,
    h: npt.NDArray[np.float64],
    J: npt.NDArray[np.float64],
) -> tuple[int, float]:
    """:func:`task_into` for one formation (no batch axes)."""
    state = np.array([0.0, np.inf, 0.0, np.inf, 0.0, np.inf])
    task_into(p1, p2, J1, J2, convention, state, np.empty((3, 3)), h, J)
    return verdict(state)


# --- the typed wrappers ------------------------------------------------------------------------


def convention_code(angles: AngleConvention) -> int:
    """The kernels' integer code of an angle convention (checked by the caller)."""
    return _CODES[angles]


def formation_task_one(
    *,
    p1: npt.NDArray[np.float64],
    p2: npt.NDArray[np.float64],
    J1: npt.NDArray[np.float64],
    J2: npt.NDArray[np.float64],
    angles: AngleConvention,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(h (6,), J (6, nv)) of one formation from float64 p1, p2 (3,) and J1, J2 (3, nv).

    Raises:
        SingularFormationError: d < SINGULAR_DISTANCE or r near the convention's singular set.
    """
    h, J = np.empty(6), np.empty((6, J1.shape[1]))
    raise_if_singular(*_task_one_kernel(p1, p2, J1, J2, _CODES[angles], h, J), angles)
    return h, J


def formation_of_tools(
    *,
    p_tools: npt.NDArray[np.float64],
    J_tools: npt.NDArray[np.float64],
    angles: AngleConvention,
    singular: Literal["raise", "allow"] = "raise",
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(h (6,), J (6, nv)) of the tools' world points ``p_tools`` (2, 3) [m] and their
    LOCAL_WORLD_ALIGNED Jacobians ``J_tools`` (2, 6, nv), read-only float64 arrays as a
    :class:`~dualmm.kinematics.configuration.Configuration` holds them, by the compiled loop's own
    kernel :func:`formation_into` (which the loop passes its tools read only: one compilation
    serves both). ``singular="allow"`` returns them at a singular formation too: h is then that
    of ``atan2`` (its value at 0/0 is 0), J may hold inf or NaN.

    Raises:
        SingularFormationError: (``singular="raise"``) d < SINGULAR_DISTANCE or r near the
            convention's singular set.
    """
    h, J = np.empty(6), np.empty((6, J_tools.shape[2]))
    code, value = formation_into(p_tools, J_tools, _CODES[angles], np.empty(6), np.empty((3, 3)), h, J)
    if singular == "raise":
        raise_if_singular(code, value, angles)
    return h, J


def formation_task_batch(
    *,
    P1: npt.NDArray[np.float64],
    P2: npt.NDArray[np.float64],
    J1: npt.NDArray[np.float64],
    J2: npt.NDArray[np.float64],
    angles: AngleConvention,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(H (N, 6), J (N, 6, nv)) from C-ordered float64 P1, P2 (N, 3) and J1, J2 (N, 3, nv).

    Raises:
        SingularFormationError: some formation of the batch is singular.
    """
    H, J = np.empty((P1.shape[0], 6)), np.empty((P1.shape[0], 6, J1.shape[2]))
    raise_if_singular(*_task_batch_kernel(P1, P2, J1, J2, _CODES[angles], H, J), angles)
    return H, J


def formation_values(
    *, P1: npt.NDArray[np.float64], P2: npt.NDArray[np.float64], angles: AngleConvention
) -> npt.NDArray[np.float64]:
    """H (N, 6) from C-ordered float64 P1, P2 (N, 3); no singularity test (atan2(0, 0) = 0)."""
    H = np.empty((P1.shape[0], 6))
    _values_kernel(P1, P2, _CODES[angles], H)
    return H


def shape_gradients(*, R: npt.NDArray[np.float64], angles: AngleConvention) -> npt.NDArray[np.float64]:
    """∂(d, θ, φ)/∂r (N, 3, 3) for C-ordered float64 segments R (N, 3).

    Raises:
        SingularFormationError: some segment is singular.
    """
    grad = np.empty((R.shape[0], 3, 3))
    raise_if_singular(*_gradients_kernel(R, _CODES[angles], SINGULAR_DISTANCE, SINGULAR_SINE, grad), angles)
    return grad


def raise_if_singular(code: int, value: float, angles: str) -> None:
    """Raise SingularFormationError for a kernel's singularity code; ``value`` is the smallest d, or
    sine to the singular set, over the batch."""
    if code == _TOO_CLOSE:
        raise SingularFormationError(
            f"the tools are {value:.3g} m apart (< {SINGULAR_DISTANCE} m): the object's angles are undefined"
        )
    if code == _VERTICAL:
        raise SingularFormationError(
            f"the object is vertical (sine to the z axis {value:.3g} "
            f"< {SINGULAR_SINE}): φ is undefined in the {angles!r} convention"
        )
    if code == _OFF_PLANE:
        raise SingularFormationError(
            f"the object is perpendicular to the world X axis, e.g. along world Y (r_x/d = "
            f"{value:.3g} < {SINGULAR_SINE}): in the 'paper' convention "
            "θ = atan2(r_z, r_x) and φ = atan2(r_y, r_x) then vary alike and J loses rank; "
            "use angles='spherical'"
        )


FORMATION_OK, FORMATION_BAD_CONFIGURATION, FORMATION_SINGULAR, FORMATION_NOT_FINITE = 0, 1, 2, 3
"""Outcomes of :func:`tool_formation`."""


@compiled
def tools_and_formation_into(
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    offsets: FloatArray,
    rotations: FloatArray,
    support: FloatArray,
    convention: int,
    points: FloatArray,
    J_tools: FloatArray,
    R_tools: FloatArray,
    state: FloatArray,
    grad: FloatArray,
    h: FloatArray,
    J: FloatArray,
) -> tuple[int, float]:
    """The two tools from the joint Jacobians ``J_world`` and their parent joints' placements
    (t1, R1), (t2, R2) — points (2, 3) and translational Jacobians (2, 3, nv)
    (:func:`tool_point_jacobian_into`; offsets (2, 3), support (2, nv)) and, when ``R_tools`` is
    (2, 3, 3), rotations R_parent R_offset (:func:`tool_rotation_into`; ``rotations`` (2, 3, 3)) —
    then the formation h (6,), J (6, nv) of :func:`dualmm.tasks._formation_kernels.task_into`
    (``state`` (6,), ``grad`` (3, 3): workspace): the formation's (code, value) of ``verdict``.
    What every compiled step (the paper's, the qp one, the refinement's corrections, the per-call
    formation) computes first."""
    for tool in range(2):
        t, R = (t1, R1) if tool == 0 else (t2, R2)  # the placement of the tool's parent joint
        tool_point_jacobian_into(J_world, t, R, offsets[tool], support[tool], points[tool], J_tools[tool])
        if R_tools.shape[0] == 2:
            tool_rotation_into(R, rotations[tool], R_tools[tool])
    state[0], state[1], state[2], state[3], state[4], state[5] = 0.0, np.inf, 0.0, np.inf, 0.0, np.inf
    task_into(points[0], points[1], J_tools[0], J_tools[1], convention, state, grad, h, J)
    return verdict(state)


@compiled
def _formation_kinematics(
    q: FloatArray,
    unit_pairs: npt.NDArray[np.int64],
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    constants: FloatArray,
    convention: int,
    work: FloatArray,
    h: FloatArray,
    J: FloatArray,
) -> tuple[int, int, float]:
    """The check of q, the tools' points and translational Jacobians (as :func:`_configuration_kinematics`)
    and the formation h (6,), J (6, nv) of :func:`dualmm.tasks._formation_kernels.task_into` into
    ``h``, ``J``: (outcome, code, value) — FORMATION_OK; FORMATION_BAD_CONFIGURATION with the code and
    index of :func:`dualmm.core.lie.configuration_error`; FORMATION_SINGULAR with the formation's
    (code, value) of ``verdict``; FORMATION_NOT_FINITE (h or J overflowed float64)."""
    code, index = configuration_error(q, unit_pairs, UNIT_COMPLEX_TOLERANCE)
    if code != 0:
        return FORMATION_BAD_CONFIGURATION, code, float(index)
    nv = J_world.shape[1]
    offsets = constants[0:6].reshape(2, 3)
    support = constants[24 : 24 + 2 * nv].reshape(2, nv)
    points = work[0:6].reshape(2, 3)
    state, grad = work[6:12], work[12:21].reshape(3, 3)
    J_linear = work[21 : 21 + 6 * nv].reshape(2, 3, nv)
    no_rotations = work[0:0].reshape(0, 3, 3)
    code, value = tools_and_formation_into(
        J_world, t1, R1, t2, R2, offsets, no_rotations, support, convention,
        points, J_linear, no_rotations, state, grad, h, J,
    )  # fmt: skip
    if code != 0:
        return FORMATION_SINGULAR, code, value
    if not (all_finite(h) and all_finite(J.ravel())):
        return FORMATION_NOT_FINITE, 0, 0.0
    return FORMATION_OK, 0, 0.0


def tool_formation(
    tools: ToolKinematics, q: FloatArray, convention: int, work: FloatArray, h: FloatArray, J: FloatArray
) -> tuple[int, int, float]:
    """``pinocchio.computeJointJacobians`` at the float64 (nq,) q, then, in one compiled pass, the
    check of q, the tools' points and Jacobians and the formation h (6,), J (6, nv) of angle
    convention ``convention`` (a code of :func:`dualmm.tasks._formation_kernels.convention_code`)
    into ``h``, ``J`` (``work``: (21 + 6 nv,) workspace): the (outcome, code, value) of
    :func:`_formation_kinematics`. The same
    arithmetic as a :class:`~dualmm.kinematics.configuration.Configuration` read by
    :meth:`dualmm.tasks.FormationTask.compute`, without the Configuration."""
    pin.computeJointJacobians(tools.model, tools.data, q)
    return _formation_kinematics(
        q,
        tools.unit_pairs,
        tools.J_world,
        tools.parent_placements[0][0],
        tools.parent_placements[0][1],
        tools.parent_placements[1][0],
        tools.parent_placements[1][1],
        tools.constants,
        convention,
        work,
        h,
        J,
    )
