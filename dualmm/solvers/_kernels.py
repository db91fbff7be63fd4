"""The solvers' compiled arithmetic: the Gram matrix, σ_min, the Cholesky right inverse, the QP set-up.

The minimum-(M-)norm solution of J v = b is v = v0 + M⁻¹Jᵀ G⁻¹ (b − J v0), G = J M⁻¹Jᵀ (+ λ²I when
damped), solved by one Cholesky factorisation of the (m, m) G: the one right-inverse path of every
solver. The keyword-only wrappers at the end allocate the outputs and hide the kernels' placeholder
arrays and flags (no weights, no secondary velocity).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled, compiled_inline, out_of_line

__all__ = [
    "certified_minimum_norm",
    "damping_kernel",
    "gram",
    "least_squares_cost",
    "minimum_norm",
    "minimum_norm_velocity",
    "residual_norm",
    "right_inverse",
    "smallest_singular_value",
    "stack_bounds",
]

FloatArray = npt.NDArray[np.float64]

_NONE = np.ones(0)  # the kernels' placeholder for "no weights" / "no secondary velocity"
_NONE.setflags(write=False)


@compiled
def gram_kernel(J: FloatArray, inverse: FloatArray, weighted: bool, G: FloatArray) -> None:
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


@compiled
def damping_kernel(sigma_min: float, threshold: float, max_damping: float) -> float:
    """λ = λ_max √(1 − (σ_min/ε)²) when σ_min < ε, else 0 (Maciejewski & Klein's variable damping; the
    damped solver's, :mod:`dualmm.solvers.damped`, flat and on each priority level)."""
    if sigma_min >= threshold:
        return 0.0
    ratio = sigma_min / threshold
    return max_damping * math.sqrt(1.0 - ratio * ratio)


@compiled
def cholesky(G: FloatArray, L: FloatArray) -> bool:
    """G = L Lᵀ into the lower triangle of ``L`` (m, m) (the rest zeroed); False when G is not
    numerically positive definite (a pivot ≤ 0)."""
    m = G.shape[0]
    for j in range(m):
        for i in range(j):
            L[i, j] = 0.0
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
    return True


@compiled
def cholesky_solve(
    J: FloatArray,
    L: FloatArray,
    b: FloatArray,
    inverse: FloatArray,
    weighted: bool,
    secondary: FloatArray,
    has_secondary: bool,
    y: FloatArray,
    v: FloatArray,
) -> None:
    """v = v0 + M⁻¹Jᵀ G⁻¹ (b − J v0) into ``v`` (nv,) with G = L Lᵀ (``y`` (m,): workspace)."""
    m, nv = J.shape
    for i in range(m):  # y = b − J v0
        total = b[i]
        if has_secondary:
            for k in range(nv):
                total -= J[i, k] * secondary[k]
        y[i] = total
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


CERTIFICATE_MARGIN = 1e-9
"""Relative margin of :func:`certainly_regular`'s first bound over threshold², far above the
rounding of its few products (≈ 20 ulp), so that a bound that passes holds for the exact G too."""


@compiled
def mean_eigenvalue_floor(L: FloatArray) -> float:
    """det G · ((m − 1) / trace G)^(m−1) ≤ λ_min(G) for G = L Lᵀ (m, m) positive definite, from its
    Cholesky factor L (lower triangular, m ≥ 1): det G = Π L_ii², trace G = ‖L‖²_F, and the other
    m − 1 eigenvalues' product is at most their arithmetic mean ≤ trace G / (m − 1) to the m − 1."""
    m = L.shape[0]
    determinant, trace = 1.0, 0.0
    for i in range(m):
        determinant *= L[i, i] * L[i, i]
        for k in range(i + 1):
            trace += L[i, k] * L[i, k]
    bound, ratio = determinant, (m - 1) / trace
    for _ in range(m - 1):
        bound *= ratio
    return bound


@compiled
def certainly_regular(L: FloatArray, threshold: float, column: FloatArray) -> bool:
    """Whether σ_min ≥ threshold for certain, from the Cholesky factor of G = L Lᵀ alone
    (the eigenvalues λ_1 ≤ … ≤ λ_m of G are positive). Two lower bounds of λ_min, cheaper first:

    1. by the arithmetic–geometric mean inequality on the m − 1 others,
       λ_min = det G / Π_{i>1} λ_i ≥ det G · ((m − 1) / trace G)^(m−1)
       (:func:`mean_eigenvalue_floor`): a few products, proving it when ≥ threshold² (1 +
       CERTIFICATE_MARGIN);
    2. else λ_min ≥ 1 / trace(G⁻¹) = 1 / ‖L⁻¹‖²_F, ‖L⁻¹‖²_F · threshold² ≤ 1 proving it (L⁻¹ by
       forward substitution, a chain of m(m + 1)/2 divisions: the costly one).

    False means "not proven" (the caller then computes σ_min). Either bound proves only what is
    true, so the caller's solution is the same bits whichever proves it. ``column`` (m,):
    workspace."""
    if mean_eigenvalue_floor(L) >= threshold * threshold * (1.0 + CERTIFICATE_MARGIN):
        return True  # (NaN, or 0 after an underflow: on to the second bound)
    m = L.shape[0]
    total = 0.0
    for j in range(m):  # column j of L⁻¹: L x = e_j by forward substitution
        for i in range(m):
            value = 1.0 if i == j else 0.0
            for k in range(j, i):
                value -= L[i, k] * column[k]
            column[i] = value / L[i, i] if i >= j else 0.0
            total += column[i] * column[i]
    return total * threshold * threshold <= 1.0


@compiled
def _right_inverse(
    J: FloatArray,
    G: FloatArray,
    b: FloatArray,
    inverse: FloatArray,
    weighted: bool,
    secondary: FloatArray,
    has_secondary: bool,
    v: FloatArray,
) -> bool:
    """v = v0 + M⁻¹Jᵀ G⁻¹ (b − J v0) into ``v`` (nv,) by a Cholesky solve of the symmetric (m, m) G;
    False (v untouched) when G is not numerically positive definite (a pivot ≤ 0)."""
    m = J.shape[0]
    L = np.empty((m, m))
    if not cholesky(G, L):
        return False
    cholesky_solve(J, L, b, inverse, weighted, secondary, has_secondary, np.empty(m), v)
    return True


@out_of_line
def smallest_singular_value_kernel(G: FloatArray) -> float:
    """√(smallest eigenvalue of the symmetric G), clamped at 0 (LAPACK ``syevd``)."""
    return math.sqrt(max(np.linalg.eigvalsh(G)[0], 0.0))


@compiled
def _minimum_norm(
    J: FloatArray,
    b: FloatArray,
    inverse: FloatArray,
    weighted: bool,
    secondary: FloatArray,
    has_secondary: bool,
    threshold: float,
    v: FloatArray,
) -> tuple[float, bool]:
    """G, σ_min, then (σ_min ≥ threshold) the Cholesky solve into ``v``: (σ_min, v computed?)."""
    m = J.shape[0]
    G = np.empty((m, m))
    gram_kernel(J, inverse, weighted, G)
    sigma_min = smallest_singular_value_kernel(G)
    if sigma_min < threshold:
        return sigma_min, False
    return sigma_min, _right_inverse(J, G, b, inverse, weighted, secondary, has_secondary, v)


@compiled_inline
def certified_minimum_norm(
    J: FloatArray,
    b: FloatArray,
    inverse: FloatArray,
    weighted: bool,
    secondary: FloatArray,
    has_secondary: bool,
    threshold: float,
    G: FloatArray,
    L: FloatArray,
    y: FloatArray,
    v: FloatArray,
) -> tuple[bool, float]:
    """v = v0 + M⁻¹Jᵀ G⁻¹ (b − J v0), G = J M⁻¹Jᵀ, into ``v`` when σ_min(J M^(-1/2)) ≥ threshold:
    (solved, σ_min). The test is first certified from the Cholesky factor
    (:func:`certainly_regular`); σ_min is computed (LAPACK) only when that proof fails, else NaN is
    returned in its place. G, L (m, m) and y (m,) are workspace; v is the same, bit for bit, as
    :func:`_minimum_norm`'s."""
    gram_kernel(J, inverse, weighted, G)
    sigma_min = math.nan
    if not (cholesky(G, L) and certainly_regular(L, threshold, y)):  # y: workspace until the solve
        sigma_min = smallest_singular_value_kernel(G)
        if sigma_min < threshold or not cholesky(G, L):
            return False, sigma_min
    cholesky_solve(J, L, b, inverse, weighted, secondary, has_secondary, y, v)
    return True, sigma_min


@out_of_line
def _least_squares_cost(
    J: FloatArray,
    b: FloatArray,
    epsilon: float,
    weights: FloatArray,
    weighted: bool,
    secondary: FloatArray,
    has_secondary: bool,
    H: FloatArray,
    f: FloatArray,
) -> None:
    """H = JᵀJ + εM (nv, nv), f = −Jᵀb − εM v0 (nv,) into ``H``, ``f``. A rare kernel: the qp's
    steps 2–3 (daqp, a few steps a run) call it, compiled once rather than inside each loop."""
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


@compiled
def _residual_norm(J: FloatArray, v: FloatArray, b: FloatArray) -> float:
    """‖J v − b‖ (Euclidean)."""
    total = 0.0
    for i in range(J.shape[0]):
        row = -b[i]
        for k in range(J.shape[1]):
            row += J[i, k] * v[k]
        total += row * row
    return math.sqrt(total)


@out_of_line
def _stack_bounds(
    lower: FloatArray,
    upper: FloatArray,
    linear_lower: FloatArray,
    linear_upper: FloatArray,
    stacked_lower: FloatArray,
    stacked_upper: FloatArray,
) -> None:
    """[lower, linear_lower] into ``stacked_lower``, [upper, linear_upper] into ``stacked_upper``
    (a rare kernel, as :func:`_least_squares_cost`)."""
    nv = lower.shape[0]
    for i in range(nv):
        stacked_lower[i] = lower[i]
        stacked_upper[i] = upper[i]
    for i in range(linear_lower.shape[0]):
        stacked_lower[nv + i] = linear_lower[i]
        stacked_upper[nv + i] = linear_upper[i]


# --- the typed wrappers ------------------------------------------------------------------------


def _optional(array: FloatArray | None) -> tuple[FloatArray, bool]:
    """(array, True), or the kernels' placeholder and False for None (no weights, no secondary)."""
    return (_NONE, False) if array is None else (array, True)


def gram(*, J: FloatArray, weights_inverse: FloatArray | None = None) -> FloatArray:
    """G = J M⁻¹ Jᵀ (m, m) for J (m, nv); M⁻¹ = diag(weights_inverse), I when None."""
    G = np.empty((J.shape[0], J.shape[0]))
    gram_kernel(J, *_optional(weights_inverse), G)
    return G


def smallest_singular_value(*, G: FloatArray) -> float:
    """σ_min of a matrix whose Gram matrix is the symmetric G: √(smallest eigenvalue), clamped at 0."""
    return smallest_singular_value_kernel(G)


def right_inverse(
    *,
    J: FloatArray,
    G: FloatArray,
    b: FloatArray,
    weights_inverse: FloatArray | None = None,
    secondary: FloatArray | None = None,
) -> FloatArray | None:
    """v = v0 + M⁻¹Jᵀ G⁻¹ (b − J v0) (nv,) for the symmetric G (m, m) = J M⁻¹Jᵀ (possibly damped);
    None when G is not numerically positive definite."""
    v = np.empty(J.shape[1])
    solved = _right_inverse(
        J,
        G,
        b,
        *_optional(weights_inverse),
        *_optional(secondary),
        v,
    )
    return v if solved else None


def minimum_norm(
    *,
    J: FloatArray,
    b: FloatArray,
    threshold: float,
    weights_inverse: FloatArray | None = None,
    secondary: FloatArray | None = None,
) -> tuple[FloatArray | None, float]:
    """(v, σ_min): v = v0 + M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹(b − J v0) (Eq. (11) when M = I and v0 = 0) and σ_min of
    J M^(-1/2), in one compiled call; v is None when σ_min < threshold or the Gram matrix is not
    numerically positive definite."""
    v = np.empty(J.shape[1])
    sigma_min, solved = _minimum_norm(
        J,
        b,
        *_optional(weights_inverse),
        *_optional(secondary),
        threshold,
        v,
    )
    return (v if solved else None), sigma_min


def minimum_norm_velocity(
    *,
    J: FloatArray,
    b: FloatArray,
    threshold: float,
    weights_inverse: FloatArray | None = None,
    secondary: FloatArray | None = None,
) -> FloatArray | None:
    """v of :func:`minimum_norm` (the same bits) without σ_min where the Cholesky factor already
    certifies σ_min ≥ threshold (:func:`certified_minimum_norm`); None when σ_min < threshold or
    the Gram matrix is not numerically positive definite."""
    m = J.shape[0]
    v = np.empty(J.shape[1])
    solved, _ = certified_minimum_norm(
        J,
        b,
        *_optional(weights_inverse),
        *_optional(secondary),
        threshold,
        np.empty((m, m)),
        np.empty((m, m)),
        np.empty(m),
        v,
    )
    return v if solved else None


def least_squares_cost(
    *,
    J: FloatArray,
    b: FloatArray,
    epsilon: float,
    weights: FloatArray | None = None,
    secondary: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """(H (nv, nv), f (nv,)) of ½vᵀHv + fᵀv = ½(‖J v − b‖² + ε‖v − v0‖²_M) + const:
    H = JᵀJ + εM, f = −Jᵀb − εM v0, M = diag(weights) (I when None), v0 = secondary (0 when None)."""
    nv = J.shape[1]
    H, f = np.empty((nv, nv)), np.empty(nv)
    _least_squares_cost(
        J,
        b,
        epsilon,
        *_optional(weights),
        *_optional(secondary),
        H,
        f,
    )
    return H, f


def residual_norm(*, J: FloatArray, v: FloatArray, b: FloatArray) -> float:
    """‖J v − b‖ for J (m, nv), v (nv,), b (m,)."""
    return _residual_norm(J, v, b)


def stack_bounds(
    *, lower: FloatArray, upper: FloatArray, linear_lower: FloatArray, linear_upper: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """([lower, linear_lower], [upper, linear_upper]) (nv + m,): a box and linear rows as daqp takes them."""
    size = lower.shape[0] + linear_lower.shape[0]
    stacked_lower, stacked_upper = np.empty(size), np.empty(size)
    _stack_bounds(lower, upper, linear_lower, linear_upper, stacked_lower, stacked_upper)
    return stacked_lower, stacked_upper
