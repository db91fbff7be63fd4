"""Compiled (numba) kernels of the control loop's formulas: the one implementation of each.

numpy spends about 1 µs per call on arrays of a few entries, so a control step written as numpy
operations costs tens of µs whatever the maths. The kernels below run the loop's small formulas
in one compiled call each (≈ 0.3 µs of dispatch): the finiteness test of every checked input,
the formation coordinates and their Jacobian (Eq. (3)–(4), (6)), and the minimum-(M-)norm solve
of Eq. (11). Each kernel loops over a batch inside, so one configuration (a batch of one) and
10⁴ configurations of the analytic model go through the same code. The callers in
:mod:`dualmm.formation` and :mod:`dualmm.solvers.base` check arguments and raise; the kernels
only compute (and report singular formations as a code).

Compiled code is cached on disk (numba's ``cache=True``): in ``NUMBA_CACHE_DIR`` when set, else
next to this file (``__pycache__``), else, where the package directory is read-only, in the
user's cache directory (``~/.cache/numba``); with no writable directory at all the kernels are
compiled once per process. The first call of each kernel (per argument layout) in a fresh
environment compiles it; later processes load it from the cache.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

SPHERICAL = 0
"""Code of the ``"spherical"`` angle convention: θ = atan2(r_z, ρ), φ = atan2(r_y, r_x)."""
PAPER = 1
"""Code of the ``"paper"`` angle convention: θ = atan2(r_z, r_x), φ = atan2(r_y, r_x)."""

REGULAR = 0
"""Formation code: every segment regular."""
TOO_CLOSE = 1
"""Formation code: some d < min_distance (the value reported: the smallest d)."""
VERTICAL = 2
"""Formation code: some r within min_sine of the vertical (value: the smallest sine)."""
OFF_PLANE = 3
"""Formation code, paper convention: some r within min_sine of the plane r_x = 0 (value: the
smallest |r_x|/d)."""


def _compile(function: Callable[..., Any]) -> Callable[..., Any]:
    """``function`` compiled by numba in nopython mode on its first call, cached on disk when some
    cache directory is writable (else compiled once per process); division by zero gives inf/NaN
    as in numpy rather than raising."""
    try:
        return numba.njit(cache=True, error_model="numpy", nogil=True)(function)
    except RuntimeError:  # numba found no writable cache directory
        return numba.njit(error_model="numpy", nogil=True)(function)


@_compile
def all_finite(flat: np.ndarray) -> bool:
    """Whether every entry of the 1-D array ``flat`` is finite (no NaN, no ±inf)."""
    for value in flat:
        if not math.isfinite(value):
            return False
    return True


@_compile
def _segment(rx: float, ry: float, rz: float, convention: int, gradient: bool, grad: np.ndarray):
    """(d, θ, φ, ρ², d²) of the segment r = [rx, ry, rz] and, if ``gradient``, ∂(d, θ, φ)/∂r in
    ``grad`` (3, 3): ∂d/∂r = rᵀ/d; spherical ∂θ/∂r = [−r_z r_x/ρ, −r_z r_y/ρ, ρ]/d²; paper
    ∂θ/∂r = [−r_z, 0, r_x]/(r_x² + r_z²); ∂φ/∂r = [−r_y, r_x, 0]/ρ² (ρ² = r_x² + r_y²)."""
    rho2 = rx * rx + ry * ry  # distance² of r from the vertical
    d2 = rho2 + rz * rz
    d = math.sqrt(d2)
    rho = math.sqrt(rho2)
    theta = math.atan2(rz, rho) if convention == SPHERICAL else math.atan2(rz, rx)
    phi = math.atan2(ry, rx)
    if gradient:
        grad[0, 0] = rx / d
        grad[0, 1] = ry / d
        grad[0, 2] = rz / d
        if convention == SPHERICAL:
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


@_compile
def _regularity(
    state: np.ndarray,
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
    if convention == PAPER:
        if rx * rx < floor:
            state[4] = 1.0
        state[5] = min(state[5], abs(rx) / d)


@_compile
def _verdict(state: np.ndarray):
    """(code, value) of a folded ``state``: the first failing test in the order of the codes."""
    for code in (TOO_CLOSE, VERTICAL, OFF_PLANE):
        if state[2 * code - 2] != 0.0:
            return code, state[2 * code - 1]
    return REGULAR, 0.0


@_compile
def _coordinates(h: np.ndarray, p1: np.ndarray, p2: np.ndarray, d: float, theta: float, phi: float) -> None:
    """h (6,) = [(p1 + p2)/2, d, θ, φ] (Eq. (2)–(4)), in place."""
    for i in range(3):
        h[i] = 0.5 * (p1[i] + p2[i])
    h[3] = d
    h[4] = theta
    h[5] = phi


@_compile
def formation_coordinates(P1: np.ndarray, P2: np.ndarray, convention: int, H: np.ndarray) -> None:
    """h (N, 6) into ``H`` from N pairs of tool positions P1, P2 (N, 3) (Eq. (2)–(4)); no
    regularity test (at d = 0 the angles are atan2's value at 0/0, i.e. 0)."""
    unused = np.empty((3, 3))
    for k in range(P1.shape[0]):
        rx, ry, rz = P2[k, 0] - P1[k, 0], P2[k, 1] - P1[k, 1], P2[k, 2] - P1[k, 2]
        d, theta, phi, _, _ = _segment(rx, ry, rz, convention, False, unused)
        _coordinates(H[k], P1[k], P2[k], d, theta, phi)


@_compile
def shape_gradient(R: np.ndarray, convention: int, min_distance: float, min_sine: float, grad: np.ndarray):
    """∂(d, θ, φ)/∂r (N, 3, 3) into ``grad`` for N segments R (N, 3). Returns (code, value)."""
    state = np.array([0.0, np.inf, 0.0, np.inf, 0.0, np.inf])
    for k in range(R.shape[0]):
        rx, ry, rz = R[k, 0], R[k, 1], R[k, 2]
        d, _, _, rho2, d2 = _segment(rx, ry, rz, convention, True, grad[k])
        _regularity(state, rx, d, rho2, d2, convention, min_distance, min_sine)
    return _verdict(state)


@_compile
def _task_into(
    p1: np.ndarray,
    p2: np.ndarray,
    J1: np.ndarray,
    J2: np.ndarray,
    convention: int,
    min_distance: float,
    min_sine: float,
    state: np.ndarray,
    grad: np.ndarray,
    h: np.ndarray,
    J: np.ndarray,
) -> None:
    """One formation: h (6,) into ``h``, J (6, nv) into ``J`` from p1, p2 (3,), J1, J2 (3, nv):
    h = [(p1 + p2)/2, d, θ, φ] (Eq. (4)) and the chain rule of Eq. (6) by blocks,
    J = [(J1 + J2)/2; ∂(d, θ, φ)/∂r · (J2 − J1)]; the segment folded into ``state``."""
    rx, ry, rz = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
    d, theta, phi, rho2, d2 = _segment(rx, ry, rz, convention, True, grad)
    _regularity(state, rx, d, rho2, d2, convention, min_distance, min_sine)
    _coordinates(h, p1, p2, d, theta, phi)
    for j in range(J1.shape[1]):
        dx = J2[0, j] - J1[0, j]
        dy = J2[1, j] - J1[1, j]
        dz = J2[2, j] - J1[2, j]
        for i in range(3):
            J[i, j] = 0.5 * (J1[i, j] + J2[i, j])
            J[3 + i, j] = grad[i, 0] * dx + grad[i, 1] * dy + grad[i, 2] * dz


@_compile
def formation_task(
    P1: np.ndarray,
    P2: np.ndarray,
    J1: np.ndarray,
    J2: np.ndarray,
    convention: int,
    min_distance: float,
    min_sine: float,
    H: np.ndarray,
    J: np.ndarray,
) -> tuple[int, float]:
    """:func:`_task_into` for N formations: P1, P2 (N, 3), J1, J2 (N, 3, nv) → H (N, 6), J (N, 6, nv).
    Returns (code, value) of :func:`_verdict`."""
    state = np.array([0.0, np.inf, 0.0, np.inf, 0.0, np.inf])
    grad = np.empty((3, 3))
    for k in range(P1.shape[0]):
        _task_into(P1[k], P2[k], J1[k], J2[k], convention, min_distance, min_sine, state, grad, H[k], J[k])
    return _verdict(state)


@_compile
def formation_task_one(
    p1: np.ndarray,
    p2: np.ndarray,
    J1: np.ndarray,
    J2: np.ndarray,
    convention: int,
    min_distance: float,
    min_sine: float,
    h: np.ndarray,
    J: np.ndarray,
) -> tuple[int, float]:
    """:func:`_task_into` for one formation (the control loop's call, without batch axes)."""
    state = np.array([0.0, np.inf, 0.0, np.inf, 0.0, np.inf])
    _task_into(p1, p2, J1, J2, convention, min_distance, min_sine, state, np.empty((3, 3)), h, J)
    return _verdict(state)


@_compile
def wrap(angle: float) -> float:
    """An angle [rad] wrapped to (−π, π]: π − ((π − angle) mod 2π), the modulo of numpy (sign of 2π)."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


@_compile
def wrap_all(angles: np.ndarray, wrapped: np.ndarray) -> None:
    """``wrapped[k]`` = :func:`wrap` (``angles[k]``) for 1-D arrays of one length."""
    for k in range(angles.shape[0]):
        wrapped[k] = wrap(angles[k])


@_compile
def wrap_columns(rows: np.ndarray, first: int, stop: int) -> None:
    """Wrap columns ``first:stop`` of every row of ``rows`` (N, m) to (−π, π] in place (:func:`wrap`)."""
    for k in range(rows.shape[0]):
        for i in range(first, stop):
            rows[k, i] = wrap(rows[k, i])


@_compile
def gram(J: np.ndarray, inverse: np.ndarray, weighted: bool, G: np.ndarray) -> None:
    """G = J M⁻¹ Jᵀ (m, m) into ``G`` for J (m, nv), M⁻¹ = diag(inverse) if ``weighted`` else I."""
    m, nv = J.shape
    for i in range(m):
        for j in range(i + 1):
            total = 0.0
            if weighted:
                for k in range(nv):
                    total += J[i, k] * inverse[k] * J[j, k]
            else:
                for k in range(nv):
                    total += J[i, k] * J[j, k]
            G[i, j] = total
            G[j, i] = total


@_compile
def right_inverse(
    J: np.ndarray,
    G: np.ndarray,
    b: np.ndarray,
    inverse: np.ndarray,
    weighted: bool,
    secondary: np.ndarray,
    has_secondary: bool,
    v: np.ndarray,
) -> bool:
    """v = v0 + M⁻¹Jᵀ G⁻¹ (b − J v0) into ``v`` (nv,) by a Cholesky solve of the symmetric (m, m) G
    (v0 = ``secondary`` if ``has_secondary``, else 0; M⁻¹ = diag(inverse) if ``weighted``, else I);
    False (v untouched) when G is not numerically positive definite (a pivot ≤ 0), for the
    caller's LU."""
    m, nv = J.shape
    y = np.empty(m)  # b − J v0, then G⁻¹(b − J v0)
    for i in range(m):
        total = b[i]
        if has_secondary:
            for k in range(nv):
                total -= J[i, k] * secondary[k]
        y[i] = total
    L = np.zeros((m, m))  # G = L Lᵀ
    for j in range(m):
        pivot = G[j, j]
        for k in range(j):
            pivot -= L[j, k] * L[j, k]
        if not pivot > 0.0:
            return False
        L[j, j] = math.sqrt(pivot)
        for i in range(j + 1, m):
            total = G[i, j]
            for k in range(j):
                total -= L[i, k] * L[j, k]
            L[i, j] = total / L[j, j]
    for i in range(m):  # L y = y, then Lᵀ y = y, in place
        total = y[i]
        for k in range(i):
            total -= L[i, k] * y[k]
        y[i] = total / L[i, i]
    for i in range(m - 1, -1, -1):
        total = y[i]
        for k in range(i + 1, m):
            total -= L[k, i] * y[k]
        y[i] = total / L[i, i]
    for k in range(nv):
        total = 0.0
        for i in range(m):
            total += J[i, k] * y[i]
        if weighted:
            total *= inverse[k]
        v[k] = total + secondary[k] if has_secondary else total
    return True


@_compile
def smallest_singular_value(G: np.ndarray) -> float:
    """σ_min of a matrix whose Gram matrix is the symmetric G (m, m): √(smallest eigenvalue of G),
    clamped at 0. The eigenvalue by LAPACK (``syevd``, numba's ``eigvalsh``): a cyclic Jacobi
    iteration written in numba measured no cheaper on the 6 × 6 (3.4 against 3.2 µs per call)."""
    return math.sqrt(max(np.linalg.eigvalsh(G)[0], 0.0))


SOLVED = 0
"""Code of :func:`minimum_norm`: v computed."""
SINGULAR = 1
"""Code of :func:`minimum_norm`: σ_min < threshold; v untouched."""
NOT_DEFINITE = 2
"""Code of :func:`minimum_norm`: the Cholesky solve failed (G not numerically positive definite);
v untouched, G filled, for the caller's LU."""


@_compile
def minimum_norm(
    J: np.ndarray,
    b: np.ndarray,
    inverse: np.ndarray,
    weighted: bool,
    secondary: np.ndarray,
    has_secondary: bool,
    threshold: float,
    G: np.ndarray,
    v: np.ndarray,
) -> tuple[float, int]:
    """Eq. (11) and its weighted form in one call: G = J M⁻¹Jᵀ into ``G`` (:func:`gram`), σ_min
    (:func:`smallest_singular_value`), then, when σ_min ≥ threshold, v = v0 + M⁻¹Jᵀ G⁻¹ (b − J v0)
    into ``v`` (:func:`right_inverse`). Returns (σ_min, :data:`SOLVED`, :data:`SINGULAR` or
    :data:`NOT_DEFINITE`)."""
    gram(J, inverse, weighted, G)
    sigma_min = smallest_singular_value(G)
    if sigma_min < threshold:
        return sigma_min, SINGULAR
    if not right_inverse(J, G, b, inverse, weighted, secondary, has_secondary, v):
        return sigma_min, NOT_DEFINITE
    return sigma_min, SOLVED


@_compile
def joint_rate_bounds(
    q: np.ndarray,
    idx_q: np.ndarray,
    idx_v: np.ndarray,
    position_lower: np.ndarray,
    position_upper: np.ndarray,
    max_speed: np.ndarray,
    period: float,
    speed_box: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> None:
    """The box on v (nv,) for one period into ``lower``, ``upper``: ∓speed_box everywhere, then
    for each bounded joint j (position q[idx_q[j]], velocity v[idx_v[j]])
    clip((q_min − q)/T0, −q̇_max, q̇_max) ≤ q̇ ≤ clip((q_max − q)/T0, −q̇_max, q̇_max)."""
    for i in range(speed_box.shape[0]):
        lower[i] = -speed_box[i]
        upper[i] = speed_box[i]
    for j in range(idx_q.shape[0]):
        position = q[idx_q[j]]
        limit = max_speed[j]
        lower[idx_v[j]] = min(max((position_lower[j] - position) / period, -limit), limit)
        upper[idx_v[j]] = min(max((position_upper[j] - position) / period, -limit), limit)


@_compile
def bounds_violation(
    v: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    A: np.ndarray,
    linear_lower: np.ndarray,
    linear_upper: np.ndarray,
) -> float:
    """max(0, lower − v, v − upper, linear_lower − A v, A v − linear_upper) over every entry; NaN in v
    gives NaN."""
    worst = 0.0
    for k in range(v.shape[0]):
        if not math.isfinite(v[k]):
            return math.nan
        worst = max(worst, lower[k] - v[k], v[k] - upper[k])
    for i in range(A.shape[0]):
        total = 0.0
        for k in range(v.shape[0]):
            total += A[i, k] * v[k]
        worst = max(worst, linear_lower[i] - total, total - linear_upper[i])
    return worst


@_compile
def least_squares_cost(
    J: np.ndarray,
    b: np.ndarray,
    epsilon: float,
    weights: np.ndarray,
    weighted: bool,
    secondary: np.ndarray,
    has_secondary: bool,
    H: np.ndarray,
    f: np.ndarray,
) -> None:
    """H (nv, nv) = JᵀJ + εM and f (nv,) = −Jᵀb − εM v0 into ``H``, ``f``: ½vᵀHv + fᵀv =
    ½(‖J v − b‖² + ε‖v − v0‖²_M) + const, for J (m, nv), M = diag(weights) if ``weighted`` else I,
    v0 = ``secondary`` if ``has_secondary`` else 0."""
    m, nv = J.shape
    for i in range(nv):
        for j in range(i + 1):
            total = 0.0
            for k in range(m):
                total += J[k, i] * J[k, j]
            H[i, j] = total
            H[j, i] = total
        epsilon_weight = epsilon * weights[i] if weighted else epsilon
        H[i, i] += epsilon_weight
        total = 0.0
        for k in range(m):
            total -= J[k, i] * b[k]
        f[i] = total - epsilon_weight * secondary[i] if has_secondary else total


@_compile
def residual_norm(J: np.ndarray, v: np.ndarray, b: np.ndarray) -> float:
    """‖J v − b‖ (Euclidean) for J (m, nv), v (nv,), b (m,)."""
    total = 0.0
    for i in range(J.shape[0]):
        row = -b[i]
        for k in range(J.shape[1]):
            row += J[i, k] * v[k]
        total += row * row
    return math.sqrt(total)


@_compile
def stack_bounds(
    lower: np.ndarray,
    upper: np.ndarray,
    linear_lower: np.ndarray,
    linear_upper: np.ndarray,
    stacked_lower: np.ndarray,
    stacked_upper: np.ndarray,
) -> None:
    """``stacked_lower`` = [lower, linear_lower], ``stacked_upper`` = [upper, linear_upper] (nv + m,):
    the bounds of a box (nv,) and of linear rows (m,) as one vector each, as daqp takes them."""
    nv = lower.shape[0]
    for i in range(nv):
        stacked_lower[i] = lower[i]
        stacked_upper[i] = upper[i]
    for i in range(linear_lower.shape[0]):
        stacked_lower[nv + i] = linear_lower[i]
        stacked_upper[nv + i] = linear_upper[i]


@_compile
def configuration_error(q: np.ndarray, pair_starts: np.ndarray, tolerance: float) -> int:
    """-2 if q has a NaN/inf entry, else the first j whose [cos, sin] pair q[pair_starts[j]:+2]
    has |cos² + sin² − 1| > tolerance, else -1 (q is a valid configuration)."""
    for value in q:
        if not math.isfinite(value):
            return -2
    for j in range(pair_starts.shape[0]):
        i = pair_starts[j]
        if abs(q[i] * q[i] + q[i + 1] * q[i + 1] - 1.0) > tolerance:
            return j
    return -1


@_compile
def task_velocity(
    J: np.ndarray,
    h: np.ndarray,
    hd_now: np.ndarray,
    hd_next: np.ndarray,
    angle_first: int,
    angle_stop: int,
    period: float,
    gains_over_period: np.ndarray,
    b: np.ndarray,
) -> bool:
    """b (m,) of Eq. (10) into ``b``: b = wrap(hd(k+1) − h)/T0 − (W/T0) wrap(hd(k) − h), the
    differences of :func:`dualmm.angles.task_difference` (columns angle_first:angle_stop wrapped by
    :func:`wrap_columns`). False (b unspecified) if an entry of J (the task Jacobian, only
    checked here), h, hd_now or hd_next is not finite."""
    for i in range(J.shape[0]):
        for k in range(J.shape[1]):
            if not math.isfinite(J[i, k]):
                return False
    m = h.shape[0]
    differences = np.empty((2, m))  # e(k), hd(k+1) − h(k)
    for i in range(m):
        if not (math.isfinite(h[i]) and math.isfinite(hd_now[i]) and math.isfinite(hd_next[i])):
            return False
        differences[0, i] = hd_now[i] - h[i]
        differences[1, i] = hd_next[i] - h[i]
    wrap_columns(differences, angle_first, angle_stop)
    for i in range(m):
        b[i] = differences[1, i] / period - gains_over_period[i] * differences[0, i]
    return True


@_compile
def analytic_tools(
    Q: np.ndarray,
    mount_x: np.ndarray,
    h_alt: np.ndarray,
    lengths: np.ndarray,
    jacobian: bool,
    P: np.ndarray,
    JT: np.ndarray,
) -> None:
    """Tool positions (2, N, 3) into ``P`` and, if ``jacobian``, their Jacobians w.r.t. v (2, N, 3, 11)
    into ``JT`` for N youBot configurations Q (N, 12), arm-major (each arm's block contiguous),
    Eq. (1) differentiated by hand.

    Arm i (mount ±a = mount_x[i], links l1..l4 = lengths[i]), α = q1 + ψ, q23 = q2 + q3, q234 = q23 + q4:
    reach r = l2 cos q2 + l3 cos q23 + l4 cos q234, rise = l2 sin q2 + l3 sin q23 + l4 sin q234,
    p = [x + a cos ψ + r cos α, y + a sin ψ + r sin α, h_alt + l1 + rise]. Columns w.r.t.
    [ẋ, ẏ, ψ̇, q̇]: ∂p/∂ψ = [−a sin ψ − r sin α, a cos ψ + r cos α, 0], ∂p/∂q1 = [−r sin α, r cos α, 0],
    ∂p/∂q_j (j = 2..4) = [∂r/∂q_j cos α, ∂r/∂q_j sin α, ∂rise/∂q_j]; then the platform columns times
    R(ψ) of Eq. (5), [ẋ, ẏ] = R(ψ)[u_l, u_m]: ∂p/∂u_l = [cos ψ, sin ψ, 0], ∂p/∂u_m = [−sin ψ, cos ψ, 0].
    """
    for n in range(Q.shape[0]):
        x, y, cos_psi, sin_psi = Q[n, 0], Q[n, 1], Q[n, 2], Q[n, 3]
        psi = math.atan2(sin_psi, cos_psi)
        for arm in range(2):
            l1, l2, l3, l4 = lengths[arm, 0], lengths[arm, 1], lengths[arm, 2], lengths[arm, 3]
            base = 4 + 4 * arm
            q2 = Q[n, base + 1]
            q23 = q2 + Q[n, base + 2]
            q234 = q23 + Q[n, base + 3]
            alpha = Q[n, base] + psi
            cos_a, sin_a = math.cos(alpha), math.sin(alpha)
            tip_cos, tip_sin = l4 * math.cos(q234), l4 * math.sin(q234)
            forearm_cos, forearm_sin = l3 * math.cos(q23) + tip_cos, l3 * math.sin(q23) + tip_sin
            reach = l2 * math.cos(q2) + forearm_cos
            rise = l2 * math.sin(q2) + forearm_sin
            mount_cos, mount_sin = mount_x[arm] * cos_psi, mount_x[arm] * sin_psi
            P[arm, n, 0] = x + mount_cos + reach * cos_a
            P[arm, n, 1] = y + mount_sin + reach * sin_a
            P[arm, n, 2] = h_alt[arm] + l1 + rise
            if not jacobian:
                continue
            J = JT[arm, n]
            J[:, :] = 0.0
            J[0, 0], J[1, 0] = cos_psi, sin_psi  # ∂p/∂u_l
            J[0, 1], J[1, 1] = -sin_psi, cos_psi  # ∂p/∂u_m
            J[0, 2] = -mount_sin - reach * sin_a  # ∂p/∂ω = ∂p/∂ψ
            J[1, 2] = mount_cos + reach * cos_a
            col = 3 + 4 * arm
            J[0, col], J[1, col] = -reach * sin_a, reach * cos_a  # ∂p/∂q1
            d_reach = (-rise, -forearm_sin, -tip_sin)  # ∂r/∂q2, ∂r/∂q3, ∂r/∂q4
            d_rise = (reach, forearm_cos, tip_cos)
            for j in range(3):
                J[0, col + 1 + j] = d_reach[j] * cos_a
                J[1, col + 1 + j] = d_reach[j] * sin_a
                J[2, col + 1 + j] = d_rise[j]
