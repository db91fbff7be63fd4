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

Where a level is below the threshold (the damped solver damps it) or Σ m_i > nv, the levels are
solved one after the other by the SVD of each in the null space of the levels above
(:func:`damped_levels_into`, the maths in :mod:`dualmm.solvers.priorities`): the damped solver's
``solve`` and the compiled loop's damped level stage call that kernel after this one's refusal.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled, out_of_line
from ._daqp_kernel import DaqpCall, is_optimal, quadprog
from ._kernels import certainly_regular, damping_kernel, smallest_singular_value_kernel

__all__ = [
    "DAMPING_CONSTANT",
    "DAMPING_NONE",
    "DAMPING_VARIABLE",
    "LEVELS_OK",
    "LEVELS_SINGULAR",
    "LEVEL_FLAT",
    "LEVEL_MET",
    "LEVEL_NOT_MET",
    "LEVEL_STOP",
    "damped_levels_into",
    "level_arrays",
    "lexicographic_into",
    "qp_level_arrays",
    "qp_level_into",
]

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


DAMPING_NONE, DAMPING_VARIABLE, DAMPING_CONSTANT = 0, 1, 2
"""How :func:`damped_levels_into` treats a level whose σ_i < threshold: refused (min_norm, weighted);
damped by λ = :func:`~dualmm.solvers._kernels.damping_kernel` (σ_i, threshold, λ_max) (the damped
solver); damped by λ = λ_max (the qp solver without bounds: its regularised least squares)."""

_EPS = float(np.finfo(np.float64).eps)


@out_of_line
def damped_levels_into(
    J: FloatArray,
    b: FloatArray,
    rows: IntArray,
    starts: IntArray,
    inverse: FloatArray,
    weighted: bool,
    secondary: FloatArray,
    has_secondary: bool,
    threshold: float,
    damping: int,
    max_damping: float,
    sigmas: FloatArray,
    lambdas: FloatArray,
    v: FloatArray,
) -> tuple[int, int, float]:
    """v (nv,) into ``v``: the lexicographic velocity of :mod:`dualmm.solvers.priorities` by the SVD
    of each level in the null space of the levels above, damped where a level is rank-deficient
    (u = M^(1/2) v, J̃ = J M^(-1/2), u = u0 = M^(1/2) v0, Z_0 = I (nv, nv); for each level i):

        A_i = J̃_i Z_i = U Σ Vᵀ (full),   σ_i = σ_min(m_i, r_i)  (r_i the columns of Z_i),
        u ← u + Z_i V_k diag(σ/(σ² + λ_i²)) U_kᵀ (b_i − J̃_i u),   k = min(m_i, r_i),
        Z_i+1 = Z_i V[:, rank:],   rank = #{σ > max(m_i, r_i) · eps · max(1, σ_1)},

    λ_i = 0 where σ_i ≥ ``threshold``, else by ``damping`` (:data:`DAMPING_NONE` …, λ_max =
    ``max_damping``); a level with nothing left (r_i = 0) has σ_i = λ_i = 0 and no step. J (m, nv),
    b (m,), the levels' ``rows`` and ``starts`` (:func:`level_arrays`; any Σ m_i), M⁻¹ = diag(inverse)
    if ``weighted`` else I, v0 = ``secondary`` if ``has_secondary`` else 0; σ_i, λ_i into ``sigmas``,
    ``lambdas`` (levels,). Out of line: the compiled loop calls it only on a step whose levels are
    not all regular (:func:`lexicographic_into` first).

    Returns:
        (code, level, σ): LEVELS_OK; LEVELS_SINGULAR (``damping`` DAMPING_NONE only) with the first
        level whose σ_i < threshold and σ_i (v then unset).

    Raises:
        LinAlgError: (from LAPACK) J or b not finite, or the SVD not converging.
    """
    nv = J.shape[1]
    scales, u = np.empty(nv), np.empty(nv)
    for c in range(nv):  # M^(-1/2) and u0 = M^(1/2) v0
        scales[c] = math.sqrt(inverse[c]) if weighted else 1.0
        u[c] = secondary[c] / scales[c] if has_secondary else 0.0
    Z = np.eye(nv)
    for level in range(starts.shape[0] - 1):
        start, stop = starts[level], starts[level + 1]
        m, r = stop - start, Z.shape[1]
        sigmas[level], lambdas[level] = 0.0, 0.0
        if r == 0:  # nothing left for this level
            continue
        A = np.zeros((m, r))
        residual = np.empty(m)  # b_i − J̃_i u
        for a in range(m):
            row = rows[start + a]
            total = b[row]
            for c in range(nv):
                scaled = J[row, c] * scales[c]
                total -= scaled * u[c]
                for j in range(r):
                    A[a, j] += scaled * Z[c, j]
            residual[a] = total
        U, sigma, Vt = np.linalg.svd(A)
        k = min(m, r)
        sigma_i = sigma[k - 1]
        lam = 0.0
        if sigma_i < threshold:
            if damping == DAMPING_NONE:
                return LEVELS_SINGULAR, level, sigma_i
            lam = max_damping
            if damping == DAMPING_VARIABLE:
                lam = damping_kernel(sigma_i, threshold, max_damping)
        step = np.zeros(r)  # V_k diag(σ/(σ² + λ²)) U_kᵀ residual
        for j in range(k):
            total = 0.0
            for a in range(m):
                total += U[a, j] * residual[a]
            gain = sigma[j] / (sigma[j] * sigma[j] + lam * lam) * total
            for t in range(r):
                step[t] += Vt[j, t] * gain
        for c in range(nv):
            total = 0.0
            for t in range(r):
                total += Z[c, t] * step[t]
            u[c] += total
        rank = 0
        for j in range(k):
            if sigma[j] > max(m, r) * _EPS * max(1.0, sigma[0]):
                rank += 1
        left = np.zeros((nv, r - rank))  # Z_i V[:, rank:]
        for c in range(nv):
            for j in range(r - rank):
                total = 0.0
                for t in range(r):
                    total += Z[c, t] * Vt[rank + j, t]
                left[c, j] = total
        Z = left
        sigmas[level], lambdas[level] = sigma_i, lam
    for c in range(nv):  # v = M^(-1/2) u
        v[c] = scales[c] * u[c]
    return LEVELS_OK, -1, 0.0


LEVEL_MET, LEVEL_NOT_MET, LEVEL_STOP, LEVEL_FLAT = 0, 1, 2, 3
"""The outcomes of :func:`qp_level_into`: level i met (as equalities, or by its least squares to
:data:`~dualmm.solvers.priorities.MET_TOLERANCE`), v written; not met, v written (its least
squares); its least squares not solved at a level below 0 (v kept: the levels below are skipped);
not solved at level 0 (the flat qp's recovery: the host's)."""


@compiled
def qp_level_into(
    J: FloatArray,
    b: FloatArray,
    rows: IntArray,
    starts: IntArray,
    level: int,
    box_lower: FloatArray,
    box_upper: FloatArray,
    limit_A: FloatArray,
    limit_lower: FloatArray,
    limit_upper: FloatArray,
    weights: FloatArray,
    epsilon: float,
    tolerance: float,
    secondary: FloatArray,
    has_secondary: bool,
    e: FloatArray,
    eq_H: FloatArray,
    eq_f: FloatArray,
    eq_A: FloatArray,
    eq_lower: FloatArray,
    eq_upper: FloatArray,
    eq_x: FloatArray,
    eq_buffer: npt.NDArray[np.uint8],
    ls_H: FloatArray,
    ls_f: FloatArray,
    ls_A: FloatArray,
    ls_lower: FloatArray,
    ls_upper: FloatArray,
    ls_x: FloatArray,
    ls_buffer: npt.NDArray[np.uint8],
    v: FloatArray,
) -> int:
    """Level ``level`` of :func:`dualmm.solvers.priorities.prioritized_qp` by daqp's C entry point
    (:func:`dualmm.solvers._daqp_kernel.quadprog`): min ½‖v − v0‖²_M (v0 = ``secondary`` if
    ``has_secondary``, else 0) s.t. the box, the limits' rows
    ``limit_A`` (mA, nv), the levels above held at J_held v = e (``e`` (Σ m_i,), their rows first in
    ``rows``) and J_i v = b_i, daqp taking each equality as a row with equal bounds (``eq_*``: its
    DaqpCall's arrays, all written here); where that is not optimal, the least squares
    min ½(‖J_l v − b_l‖² + ε‖v − v0‖²_M), J_l = [J_held; J_i], b_l = [e; b_i], under the box, the rows
    and the levels above held (``ls_*``). Then v (nv,) ← x, e ← J_held∪i v, and the outcome
    (:data:`LEVEL_MET` …), met where daqp was optimal or ‖J_i v − b_i‖ ≤ ``tolerance``·(1 + ‖b_i‖)."""
    nv, mA = J.shape[1], limit_A.shape[0]
    start, stop = starts[level], starts[level + 1]
    for c in range(nv):
        eq_lower[c], eq_upper[c] = box_lower[c], box_upper[c]
        ls_lower[c], ls_upper[c] = box_lower[c], box_upper[c]
        eq_f[c] = -weights[c] * (secondary[c] if has_secondary else 0.0)  # −M v0
        for j in range(nv):
            eq_H[c, j] = weights[c] if c == j else 0.0
    for r in range(mA):
        eq_lower[nv + r], eq_upper[nv + r] = limit_lower[r], limit_upper[r]
        ls_lower[nv + r], ls_upper[nv + r] = limit_lower[r], limit_upper[r]
        for c in range(nv):
            eq_A[r, c] = limit_A[r, c]
            ls_A[r, c] = limit_A[r, c]
    for j in range(stop):  # the levels above at e, this level at b_i
        row = rows[j]
        target = e[j] if j < start else b[row]
        eq_lower[nv + mA + j], eq_upper[nv + mA + j] = target, target
        for c in range(nv):
            eq_A[mA + j, c] = J[row, c]
    flag, _ = quadprog(eq_buffer)
    met = is_optimal(flag)
    x = eq_x
    if not met:  # the least squares of this level, the levels above held
        for j in range(start):
            ls_lower[nv + mA + j], ls_upper[nv + mA + j] = e[j], e[j]
            for c in range(nv):
                ls_A[mA + j, c] = J[rows[j], c]
        for i in range(nv):
            for c in range(i + 1):
                total = 0.0
                for j in range(stop):
                    total += J[rows[j], i] * J[rows[j], c]
                ls_H[i, c] = total
                ls_H[c, i] = total
            ls_H[i, i] += epsilon * weights[i]
            total = 0.0
            for j in range(stop):
                total += J[rows[j], i] * (e[j] if j < start else b[rows[j]])
            ls_f[i] = -total - epsilon * weights[i] * (secondary[i] if has_secondary else 0.0)
        flag, _ = quadprog(ls_buffer)
        if not is_optimal(flag):
            return LEVEL_FLAT if level == 0 else LEVEL_STOP
        x = ls_x
    for c in range(nv):
        v[c] = x[c]
    residual, target = 0.0, 0.0
    for j in range(start, stop):
        row = rows[j]
        total = -b[row]
        for c in range(nv):
            total += J[row, c] * v[c]
        residual += total * total
        target += b[row] * b[row]
    if not met:
        met = math.sqrt(residual) <= tolerance * (1.0 + math.sqrt(target))
    for j in range(stop):  # e = J_held v, the rows of the levels up to this one
        total = 0.0
        for c in range(nv):
            total += J[rows[j], c] * v[c]
        e[j] = total
    return LEVEL_MET if met else LEVEL_NOT_MET


def qp_level_arrays(
    nv: int, limit_rows: int, held: int, stop: int, primal_tol: float, iter_limit: int
) -> tuple[Any, ...]:
    """The arrays of :func:`qp_level_into` after ``e``, for a level whose rows are [held, stop) of
    the levels' rows, under ``limit_rows`` linear rows: the equality problem's H, f, A, lower,
    upper, x and DaqpCall buffer, then the least squares'
    (:class:`dualmm.solvers._daqp_kernel.DaqpCall`, daqp's settings ``primal_tol``, ``iter_limit``)."""
    arrays: list[npt.NDArray[np.float64] | npt.NDArray[np.uint8]] = []
    for count in (limit_rows + stop, limit_rows + held):
        H, f, A, x = np.zeros((nv, nv)), np.zeros(nv), np.zeros((count, nv)), np.zeros(nv)
        lower, upper = np.zeros(nv + count), np.zeros(nv + count)
        call = DaqpCall(H, f, A, lower, upper, x, primal_tol, iter_limit)
        arrays += [H, f, A, lower, upper, x, call.buffer]
    return tuple(arrays)
