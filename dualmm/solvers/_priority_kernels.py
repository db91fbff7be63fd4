"""The lexicographic minimum-(M-)norm velocity of priority levels, compiled (regular levels).

:mod:`dualmm.solvers.priorities` states the maths on an orthonormal basis Z_i of what the levels
above leave (u = M^(1/2) v, J̃ = J M^(-1/2), A_i = J̃_i Z_i, u ← u + Z_i A_i⁺ (b_i − J̃_i u),
Z_{i+1} = Z_i · null(A_i), from u = u0 = M^(1/2) v0). Where every level is regular —
σ_i = σ_min(A_i) ≥ the threshold, so A_i has full row rank m_i, which needs Σ m_i ≤ nv — every level
is met exactly, and each step u − u0 gains lies in the row space of the stacked J̃ (Z_i A_iᵀ =
P_i J̃_iᵀ, P_i = Z_i Z_iᵀ the projector onto the null space of the levels above): the lexicographic
velocity is then the minimum-norm solution of the whole stack, u = u0 + J̃⁺(b − J̃ u0). It is
computed as stably as the SVD path, by one Householder QR of J̃ᵀ with the rows of J̃ in level order:

    J̃ᵀ = Q [R; 0],   u = u0 + Q [R⁻ᵀ (b − J̃ u0); 0],   L = Rᵀ: L Lᵀ = J̃ J̃ᵀ,

and L's diagonal block of level i is the Cholesky factor of the Schur complement
G_ii − G_i,<i G_<i⁻¹ G_<i,i = J̃_i P_i J̃_iᵀ = A_i A_iᵀ, so σ_i = σ_min(L_ii): certified ≥ threshold
from L_ii (λ_min ≥ 1/‖L_ii⁻¹‖²_F, :func:`dualmm.solvers._kernels.certainly_regular`) and computed
(LAPACK, from L_ii L_iiᵀ) only where that proof fails, or for every level when the caller wants
the σ_i (the per-call record); the first level below the threshold is refused, as the SVD path
refuses it. The minimum-norm solvers' ``solve`` on a problem with levels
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
    certified). Workspace: W (nv, m), L, G (m, m), work (3 nv + m,).

    Returns:
        (code, level, σ): LEVELS_OK; LEVELS_SINGULAR with the first level whose σ_i < threshold and
        σ_i (v then unset).
    """
    nv, m = J.shape[1], rows.shape[0]
    scales, x, reflect, column = work[:nv], work[nv : 2 * nv], work[2 * nv : 3 * nv], work[3 * nv :]
    for k in range(nv):  # M^(-1/2) and u0 = M^(1/2) v0
        scales[k] = math.sqrt(inverse[k]) if weighted else 1.0
        x[k] = secondary[k] / scales[k] if has_secondary else 0.0
    for a in range(m):  # W = J̃ᵀ, the rows in level order; y = b − J̃ u0 into column
        row = rows[a]
        residual = b[row]
        for k in range(nv):
            W[k, a] = J[row, k] * scales[k]
            residual -= W[k, a] * x[k]
        column[a] = residual
    for k in range(nv):
        v[k] = x[k]
    for a in range(m):  # Householder QR: w_a in W[a:, a], R's row a right of it, L = Rᵀ
        norm = 0.0
        for c in range(a, nv):
            norm += W[c, a] * W[c, a]
        norm = math.sqrt(norm)
        alpha = -norm if W[a, a] >= 0.0 else norm
        half = norm * norm - W[a, a] * alpha  # ‖w‖²/2, w = W[a:, a] − α e_a
        W[a, a] -= alpha
        reflect[a] = half
        for e in range(a + 1, m):  # H_a = I − w wᵀ/half on the columns to the right
            total = 0.0
            for c in range(a, nv):
                total += W[c, a] * W[c, e]
            factor = total / half if half > 0.0 else 0.0
            for c in range(a, nv):
                W[c, e] -= factor * W[c, a]
        for e in range(m):
            L[e, a] = alpha if e == a else (W[a, e] if e > a else 0.0)
    for level in range(starts.shape[0] - 1):  # σ_i of L's diagonal blocks, highest level first
        start, stop = starts[level], starts[level + 1]
        block = L[start:stop, start:stop]
        sigmas[level] = math.nan
        if exact or not certainly_regular(block, threshold, x[: stop - start]):
            gram = G[: stop - start, : stop - start]
            for a in range(stop - start):  # L_ii L_iiᵀ = A_i A_iᵀ
                for c in range(a + 1):
                    total = 0.0
                    for e in range(c + 1):
                        total += block[a, e] * block[c, e]
                    gram[a, c] = total
                    gram[c, a] = total
            sigma = smallest_singular_value_kernel(gram)
            sigmas[level] = sigma
            if sigma < threshold:
                return LEVELS_SINGULAR, level, sigma
    for a in range(m):  # z = R⁻ᵀ y = L⁻¹ y into x[:m]; x[m:] = 0
        total = column[a]
        for c in range(a):
            total -= L[a, c] * x[c]
        x[a] = total / L[a, a]
    for c in range(m, nv):
        x[c] = 0.0
    for a in range(m - 1, -1, -1):  # x = Q [z; 0] = H_0 ⋯ H_{m−1} [z; 0]
        total = 0.0
        for c in range(a, nv):
            total += W[c, a] * x[c]
        factor = total / reflect[a] if reflect[a] > 0.0 else 0.0
        for c in range(a, nv):
            x[c] -= factor * W[c, a]
    for k in range(nv):  # v = M^(-1/2) (u0 + x)
        v[k] = scales[k] * (v[k] + x[k])
    return LEVELS_OK, -1, 0.0
