"""The lexicographic minimum-(M-)norm velocity of priority levels, compiled (regular levels).

:mod:`dualmm.solvers.priorities` states the maths on an orthonormal basis Z_i (nv, r_i) of what the
levels above leave (u = M^(1/2) v, J̃ = J M^(-1/2), A_i = J̃_i Z_i, u ← u + Z_i A_i⁺ (b_i − J̃_i u),
Z_{i+1} = Z_i · null(A_i)). Where every level is regular — σ_min(A_i) ≥ the threshold, hence A_i of
full row rank m_i, which needs Σ m_i ≤ nv — the SVD of A_i is not needed: the Householder QR of its
transpose gives the same step and the same null space, as stably,

    A_iᵀ = Q [R; 0],  Q = H_0 ⋯ H_{m−1} (r_i, r_i),  R (m_i, m_i) upper triangular,
    A_i⁺ y = Q [R⁻ᵀ y; 0],   null(A_i) = Q[:, m_i:],   σ_min(A_i) = σ_min(R),

with L = Rᵀ the Cholesky factor of A_i A_iᵀ: σ_i ≥ threshold is certified from it
(λ_min ≥ 1/‖L⁻¹‖²_F, :func:`dualmm.solvers._kernels.certainly_regular`) and σ_i computed (LAPACK,
from L Lᵀ) only where that proof fails, or for every level when the caller wants the σ_i (the
per-call record). The minimum-norm solvers' ``solve`` on a problem with levels
(:func:`dualmm.solvers.priorities.lexicographic`) and the compiled loop's priority stage call this
one kernel.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled
from ._kernels import certainly_regular, smallest_singular_value_kernel

__all__ = ["LEVELS_OK", "LEVELS_SINGULAR", "level_arrays", "lexicographic_into"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

LEVELS_OK, LEVELS_SINGULAR = 0, 1
"""The codes of :func:`lexicographic_into`: every level solved; a level with σ_i < threshold (the
level and σ_i returned, v unset)."""


def level_arrays(levels: tuple[IntArray, ...]) -> tuple[IntArray, IntArray]:
    """(rows (Σ m_i,), starts (levels + 1,)): the rows of every level, highest first, concatenated,
    and where each level starts in them (the kernel's form of a problem's ``levels``)."""
    rows = np.concatenate(levels).astype(np.int64)
    starts = np.cumsum([0] + [level.shape[0] for level in levels]).astype(np.int64)
    return rows, starts


@compiled
def lexicographic_into(
    J: FloatArray,
    b: FloatArray,
    rows: IntArray,
    starts: IntArray,
    inverse: FloatArray,
    weighted: bool,
    secondary: FloatArray,
    has_secondary: bool,
    threshold: float,
    exact: bool,
    Z: FloatArray,
    W: FloatArray,
    L: FloatArray,
    G: FloatArray,
    work: FloatArray,
    sigmas: FloatArray,
    v: FloatArray,
) -> tuple[int, int, float]:
    """v (nv,) into ``v``: the lexicographic minimum-M-norm velocity (module docstring) of J v = b,
    J (m, nv), b (m,), the levels' ``rows`` and ``starts`` (:func:`level_arrays`, Σ m_i ≤ nv),
    M⁻¹ = diag(inverse) if ``weighted`` else I, v0 = ``secondary`` if ``has_secondary`` else 0.
    σ_i into ``sigmas`` (levels,) where computed (every level if ``exact``, else NaN where
    certified). Workspace: Z (nv, nv), W (nv, m), L, G (m, m), work (3 nv + m,).

    Returns:
        (code, level, σ): LEVELS_OK; LEVELS_SINGULAR with the first level whose σ_i < threshold and
        σ_i (v then unset).
    """
    nv = J.shape[1]
    scales, x, reflect = work[:nv], work[nv : 2 * nv], work[2 * nv : 3 * nv]
    column = work[3 * nv :]
    for i in range(nv):  # M^(-1/2); u = M^(1/2) v0 into v; Z = I
        scales[i] = math.sqrt(inverse[i]) if weighted else 1.0
        v[i] = secondary[i] / scales[i] if has_secondary else 0.0
        for j in range(nv):
            Z[i, j] = 1.0 if i == j else 0.0
    r = nv  # the columns of Z
    for level in range(starts.shape[0] - 1):
        start, m = starts[level], starts[level + 1] - starts[level]
        for a in range(m):  # W = A_iᵀ = Zᵀ J̃_iᵀ (r, m)
            row = rows[start + a]
            for c in range(r):
                total = 0.0
                for k in range(nv):
                    total += J[row, k] * scales[k] * Z[k, c]
                W[c, a] = total
        for a in range(m):  # Householder QR: w_a in W[a:, a], R's row a right of it, R[a, a] in L
            norm = 0.0
            for c in range(a, r):
                norm += W[c, a] * W[c, a]
            norm = math.sqrt(norm)
            alpha = -norm if W[a, a] >= 0.0 else norm
            half = norm * norm - W[a, a] * alpha  # ‖w‖²/2, w = x − α e_a
            W[a, a] -= alpha
            reflect[a] = half
            for e in range(a + 1, m):  # H_a = I − w wᵀ/half on the columns to the right
                total = 0.0
                for c in range(a, r):
                    total += W[c, a] * W[c, e]
                factor = total / half if half > 0.0 else 0.0
                for c in range(a, r):
                    W[c, e] -= factor * W[c, a]
            for e in range(m):  # L = Rᵀ
                L[e, a] = alpha if e == a else (W[a, e] if e > a else 0.0)
        sigmas[level] = math.nan
        if exact or not certainly_regular(L[:m, :m], threshold, column[:m]):
            for a in range(m):  # G = L Lᵀ = A_i A_iᵀ
                for c in range(a + 1):
                    total = 0.0
                    for e in range(c + 1):
                        total += L[a, e] * L[c, e]
                    G[a, c] = total
                    G[c, a] = total
            sigma = smallest_singular_value_kernel(G[:m, :m])
            sigmas[level] = sigma
            if sigma < threshold:
                return LEVELS_SINGULAR, level, sigma
        for a in range(m):  # z = R⁻ᵀ (b_i − J̃_i u) = L⁻¹ y into x[:m]; x[m:r] = 0
            row = rows[start + a]
            total = b[row]
            for k in range(nv):
                total -= J[row, k] * scales[k] * v[k]
            for c in range(a):
                total -= L[a, c] * x[c]
            x[a] = total / L[a, a]
        for c in range(m, r):
            x[c] = 0.0
        for a in range(m - 1, -1, -1):  # x = Q [z; 0] = H_0 ⋯ H_{m−1} [z; 0]
            total = 0.0
            for c in range(a, r):
                total += W[c, a] * x[c]
            factor = total / reflect[a] if reflect[a] > 0.0 else 0.0
            for c in range(a, r):
                x[c] -= factor * W[c, a]
        for k in range(nv):  # u += Z x;  Z ← Z Q, then its last r − m columns
            total = 0.0
            for c in range(r):
                total += Z[k, c] * x[c]
            v[k] += total
            for a in range(m):
                total = 0.0
                for c in range(a, r):
                    total += Z[k, c] * W[c, a]
                factor = total / reflect[a] if reflect[a] > 0.0 else 0.0
                for c in range(a, r):
                    Z[k, c] -= factor * W[c, a]
            for c in range(m, r):
                Z[k, c - m] = Z[k, c]
        r -= m
    for i in range(nv):  # v = M^(-1/2) u
        v[i] *= scales[i]
    return LEVELS_OK, -1, 0.0
