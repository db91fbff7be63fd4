"""Priority levels: the rows of J v = b solved level after level, each in what the levels above leave.

A problem with ``levels`` (row indices of J, highest priority first, e.g. the grasp rows then the
formation) is solved lexicographically: level 0 as well as it can be, then level 1 as well as it can
be among the velocities that keep level 0 as it is, and so on (the hierarchies of TSID and of
PlaCo's "hard" tasks; Siciliano & Slotine 1991). With M the solver's weights (I for min_norm and
damped), u = M^(1/2) v, J̃ = J M^(-1/2), u0 = M^(1/2) v0 and Z_0 = I (nv, nv):

    A_i   = J̃_i Z_i                                  level i's rows in the null space left to it
    u    ← u + Z_i A_i⁺ (b_i − J̃_i u)                 its least-squares step of least norm
    Z_i+1 = Z_i · null(A_i)                           the directions it leaves to the next levels

starting from u = u0, so that the result is the lexicographic optimum nearest v0 in the M-norm.
A_i⁺ is the pseudo-inverse over A_i's min(m_i, r_i) singular values, r_i the columns of Z_i:
exact where its smallest one σ_i is at least the solver's threshold. Below it the level is
rank-deficient: min_norm and weighted raise :class:`~dualmm.errors.SingularTaskError` naming the
level, damped applies its damping λ(σ_i) to that level alone (A_i⁺ → V diag(σ/(σ² + λ²)) Uᵀ).

Where Σ m_i ≤ nv and every level is regular (each then has full row rank, λ_i = 0), the steps
above are the stack's minimum-norm solution, computed by one compiled kernel
(:func:`dualmm.solvers._priority_kernels.lexicographic_into`: a Householder QR of J̃ᵀ in level
order, σ_i from its diagonal blocks, the same first failing level); where that kernel finds a level
below the threshold (damped) or Σ m_i > nv, the SVD steps above are another compiled kernel
(:func:`dualmm.solvers._priority_kernels.damped_levels_into`). The compiled loop's level stages
call the same two kernels (:mod:`dualmm.loop.priority_stages`).

The qp solver (:func:`prioritized_qp`) keeps the bounds on every level: level i is first asked as
equalities — min ½‖v − v0‖²_M s.t. J_j v = e_j (j < i, the values the levels above reached),
J_i v = b_i and the bounds, daqp taking each equality as a row with equal bounds —, and where
that is infeasible as least squares, min ½(‖J_i v − b_i‖² + Σ_j<i ‖J_j v − e_j‖² + ε‖v − v0‖²_M) s.t.
the same equalities of the levels above and the bounds (the sum is 0 on that set; it only makes
the Hessian positive definite). Level 0 infeasible within the bounds gives the status
:data:`RELAXED` ("relaxed") with ``info["relaxed"]`` = {level, residual}:
the best the bounds allow for level 0, the levels below optimised in what is left. With daqp's C
entry point each level is the compiled loop's kernel
(:func:`dualmm.solvers._priority_kernels.qp_level_into`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.bounds import bounds_violation
from ..errors import SingularTaskError
from . import _daqp_kernel
from ._priority_kernels import (
    DAMPING_CONSTANT,
    DAMPING_NONE,
    DAMPING_VARIABLE,
    LEVEL_FLAT,
    LEVEL_MET,
    LEVEL_STOP,
    LEVELS_SINGULAR,
    damped_levels_into,
    level_arrays,
    lexicographic_into,
    qp_level_arrays,
    qp_level_into,
)
from .problem import Levels, VelocityProblem, VelocitySolution

__all__ = [
    "MET_TOLERANCE",
    "RELAXED",
    "LevelDamping",
    "LevelQP",
    "lexicographic",
    "prioritized_qp",
    "singular_level_error",
]

RELAXED = "relaxed"
"""The status of a step whose level 0 could not be met within the bounds."""

MET_TOLERANCE = 1e-9
"""A level is met when ‖J_i v − b_i‖ ≤ this · (1 + ‖b_i‖)."""


@dataclass(frozen=True)
class LevelDamping:
    """The damping λ_i of a rank-deficient level (σ_i below the threshold) in :func:`lexicographic`.

    Attributes:
        max_damping: λ_max.
        variable: λ_i = λ_max √(1 − (σ_i/ε)²), the damped solver's variable damping
            (:func:`dualmm.solvers._kernels.damping_kernel`); else λ_i = λ_max.
    """

    max_damping: float
    variable: bool = True

    @property
    def code(self) -> int:
        """The kernel's form (:data:`dualmm.solvers._priority_kernels.DAMPING_VARIABLE` …)."""
        return DAMPING_VARIABLE if self.variable else DAMPING_CONSTANT


def lexicographic(
    problem: VelocityProblem,
    levels: Levels,
    inverse: npt.NDArray[np.float64] | None,
    threshold: float,
    damping: LevelDamping | None,
    solver: str,
) -> VelocitySolution:
    """The lexicographic velocity of the module docstring (no bounds enforced; measured): by
    :func:`~dualmm.solvers._priority_kernels.lexicographic_into` where Σ m_i ≤ nv, every σ_i
    computed for the record; where that kernel finds a level below the threshold and ``damping`` is
    given, or Σ m_i > nv, by :func:`~dualmm.solvers._priority_kernels.damped_levels_into`.

    Args:
        problem: J, b, bounds (only measured), v0.
        levels: the rows of each level, highest first (:func:`~dualmm.solvers.problem.check_levels`).
        inverse: diagonal of M⁻¹, None for M = I.
        threshold: σ below which a level counts as rank-deficient.
        damping: λ_i of a rank-deficient level (damped; the qp without bounds), or None to raise
            (min_norm, weighted).
        solver: the solver's name, for the error.

    Returns:
        status "ok" ("damped" where a level was damped), σ_min the smallest σ_i, ``info``:
        ``level_sigma_min``, ``level_residual`` (‖J_i v − b_i‖ per level), ``damping`` (the largest λ_i).

    Raises:
        SingularTaskError: a rank-deficient level and no damping.
        LinAlgError: (from LAPACK) the SVD of a level not converging.
    """
    J, b = problem.J, problem.b
    m, nv = J.shape
    rows, starts = level_arrays(levels)
    weights = np.ones(nv) if inverse is None else inverse
    secondary = np.zeros(nv) if problem.secondary is None else problem.secondary
    has_secondary = problem.secondary is not None
    sigmas, lambdas, v = np.empty(len(levels)), np.zeros(len(levels)), np.empty(nv)
    code, level, sigma = LEVELS_SINGULAR, 0, 0.0
    if m <= nv:  # the stack's minimum-norm solution, where every level is regular
        code, level, sigma = lexicographic_into(
            J, b, rows, starts, weights, inverse is not None, secondary, has_secondary, threshold,
            True, np.empty((nv, m)), np.empty((m, m)), np.empty((m, m)), np.empty(3 * nv + m),
            sigmas, v,
        )  # fmt: skip
    if code == LEVELS_SINGULAR and (damping is not None or m > nv):  # level by level, by the SVD
        code, level, sigma = damped_levels_into(
            J, b, rows, starts, weights, inverse is not None, secondary, has_secondary, threshold,
            DAMPING_NONE if damping is None else damping.code,
            0.0 if damping is None else damping.max_damping, sigmas, lambdas, v,
        )  # fmt: skip
    if code == LEVELS_SINGULAR:
        raise singular_level_error(level, sigma, threshold, solver)
    largest = float(lambdas.max())
    info = {
        "level_sigma_min": sigmas.tolist(),
        "level_residual": level_residuals(J, b, v, levels),
        "damping": largest,
    }
    violation = 0.0 if problem.bounds is None else bounds_violation(problem.bounds, v)
    return VelocitySolution(v, "damped" if largest > 0.0 else "ok", float(sigmas.min()), violation, info)


def singular_level_error(level: int, sigma: float, threshold: float, solver: str) -> SingularTaskError:
    """The error of a rank-deficient ``level`` (σ_i = ``sigma`` < ``threshold``) for ``solver``."""
    return SingularTaskError(
        f"priority level {level} of the task is singular for the {solver} solver in the null space "
        f"of the levels above: smallest singular value {sigma:.3e} < threshold "
        f"{threshold:.3e}; use solver='damped' (or 'qp'), or change the levels"
    )


def level_residuals(
    J: npt.NDArray[np.float64], b: npt.NDArray[np.float64], v: npt.NDArray[np.float64], levels: Levels
) -> list[float]:
    """‖J_i v − b_i‖ of each level."""
    return [float(np.linalg.norm(J[rows] @ v - b[rows])) for rows in levels]


def _met(residual: float, b: npt.NDArray[np.float64]) -> bool:
    return residual <= MET_TOLERANCE * (1.0 + float(np.linalg.norm(b)))


Daqp = Callable[..., tuple[npt.NDArray[np.float64], int, int]]
"""daqp on ½xᵀHx + fᵀx: (H, f, A, bounds, linear_lower, linear_upper) → (x, exit flag, iterations)."""


@dataclass(frozen=True)
class LevelQP:
    """What :func:`prioritized_qp` takes from the qp solver (:class:`~dualmm.solvers.QPSolver`).

    Attributes:
        name: the solver's name, for errors.
        weights: (nv,) diagonal of M, or None for M = I.
        inverse: (nv,) diagonal of M⁻¹, or None.
        regularization: ε of the least-squares levels.
        singular_threshold: σ below which a level counts as rank-deficient.
        daqp: the solver's daqp call.
        flat: the solver's own solve of a problem without levels (level 0's recovery).
        primal_tol, iter_limit: daqp's settings (its C entry point's, :func:`_daqp_levels`).
    """

    name: str
    weights: npt.NDArray[np.float64] | None
    inverse: npt.NDArray[np.float64] | None
    regularization: float
    singular_threshold: float
    daqp: Daqp
    flat: Callable[[VelocityProblem], VelocitySolution]
    primal_tol: float = 1e-10
    iter_limit: int = 1000


def prioritized_qp(solver: LevelQP, problem: VelocityProblem, levels: Levels) -> VelocitySolution:
    """The qp solver's velocity for a problem with levels (module docstring).

    First the lexicographic velocity without bounds (:func:`lexicographic`, min_norm's rules): if
    it keeps every bound it is the answer (status "ok"). Otherwise each level by daqp with the
    levels above as equalities; status "constrained", or "relaxed" when level 0 could not be met.
    A lower level daqp does not solve keeps the velocity of the levels above.
    """
    bounds = problem.bounds
    try:
        free = lexicographic(problem, levels, solver.inverse, solver.singular_threshold, None, solver.name)
    except SingularTaskError:
        free = None
    if free is not None and (bounds is None or bounds_violation(bounds, free.v) == 0.0):
        free.info["qp"] = False
        return free
    if bounds is None:  # singular without bounds: the damped lexicographic velocity
        damping = LevelDamping(math.sqrt(solver.regularization), variable=False)  # the flat qp's ε, per level
        return lexicographic(problem, levels, solver.inverse, solver.singular_threshold, damping, solver.name)
    if _daqp_kernel.available():  # the compiled loop's levels, daqp's C entry point
        return _daqp_levels(solver, problem, levels, free)
    J, b, nv = problem.J, problem.b, problem.nv
    weights = np.ones(nv) if solver.weights is None else solver.weights
    v0 = np.zeros(nv) if problem.secondary is None else problem.secondary
    held = np.zeros(0, dtype=np.int64)  # rows of the levels above, held at J_held v = e
    e = np.zeros(0)
    v: npt.NDArray[np.float64] | None = None
    info: dict[str, Any] = {"qp": True, "levels_met": []}
    for i, rows in enumerate(levels):
        A = np.vstack([bounds.A, J[held], J[rows]])
        lower = np.concatenate([bounds.linear_lower, e, b[rows]])
        upper = np.concatenate([bounds.linear_upper, e, b[rows]])
        x, flag, _ = solver.daqp(np.diag(weights), -weights * v0, A, bounds, lower, upper)
        met = _daqp_kernel.is_optimal_flag(flag)
        if not met:  # least squares for this level, the levels above held
            Jl = np.vstack([J[held], J[rows]])
            bl = np.concatenate([e, b[rows]])
            eps = solver.regularization
            H = Jl.T @ Jl + eps * np.diag(weights)
            f = -(Jl.T @ bl) - eps * weights * v0
            A = np.vstack([bounds.A, J[held]])
            lower = np.concatenate([bounds.linear_lower, e])
            upper = np.concatenate([bounds.linear_upper, e])
            x, flag, _ = solver.daqp(H, f, A, bounds, lower, upper)
            if not _daqp_kernel.is_optimal_flag(flag):
                if v is None:  # level 0 itself: the flat qp's recovery on its rows
                    x = solver.flat(VelocityProblem(J[rows], b[rows], bounds, problem.secondary)).v
                else:
                    break
        v = np.asarray(x[:nv], dtype=np.float64)
        residual = float(np.linalg.norm(J[rows] @ v - b[rows]))
        met = met or _met(residual, b[rows])
        info["levels_met"].append(met)
        if i == 0 and not met:
            info["relaxed"] = {"level": 0, "residual": residual}
        held = np.concatenate([held, rows])
        e = J[held] @ v
    assert v is not None
    info["level_residual"] = level_residuals(J, b, v, levels)
    status = RELAXED if "relaxed" in info else "constrained"
    sigma = 0.0 if free is None else free.sigma_min
    return VelocitySolution(v, status, sigma, bounds_violation(bounds, v), info)


def _daqp_levels(
    solver: LevelQP, problem: VelocityProblem, levels: Levels, free: VelocitySolution | None
) -> VelocitySolution:
    """:func:`prioritized_qp`'s levels with daqp's C entry point: each level by the kernel the
    compiled loop runs (:func:`dualmm.solvers._priority_kernels.qp_level_into`), the flat qp's
    recovery of level 0 by ``solver.flat``."""
    bounds = problem.bounds
    assert bounds is not None
    J, b, nv = problem.J, problem.b, problem.nv
    rows, starts = level_arrays(levels)
    weights = np.ones(nv) if solver.weights is None else solver.weights
    secondary = np.zeros(nv) if problem.secondary is None else problem.secondary
    limit_A = np.ascontiguousarray(bounds.A, dtype=np.float64)
    e, v = np.zeros(rows.shape[0]), np.zeros(nv)
    info: dict[str, Any] = {"qp": True, "levels_met": []}
    for i, level in enumerate(levels):
        start, stop = int(starts[i]), int(starts[i + 1])
        eq_H, eq_f, eq_A, eq_lower, eq_upper, eq_x, eq_buffer, *least_squares = qp_level_arrays(
            nv, limit_A.shape[0], start, stop, solver.primal_tol, solver.iter_limit
        )
        ls_H, ls_f, ls_A, ls_lower, ls_upper, ls_x, ls_buffer = least_squares
        outcome = qp_level_into(
            J, b, rows, starts, i, bounds.lower, bounds.upper, limit_A, bounds.linear_lower,
            bounds.linear_upper, weights, solver.regularization, MET_TOLERANCE, secondary,
            problem.secondary is not None, e, eq_H, eq_f, eq_A, eq_lower, eq_upper, eq_x, eq_buffer,
            ls_H, ls_f, ls_A, ls_lower, ls_upper, ls_x, ls_buffer, v,
        )  # fmt: skip
        if outcome == LEVEL_STOP:
            break
        residual = float(np.linalg.norm(J[level] @ v - b[level]))
        met = outcome == LEVEL_MET
        if outcome == LEVEL_FLAT:  # level 0 itself: the flat qp's recovery on its rows
            v = solver.flat(VelocityProblem(J[level], b[level], bounds, problem.secondary)).v
            residual = float(np.linalg.norm(J[level] @ v - b[level]))
            met = _met(residual, b[level])
            e[:stop] = J[rows[:stop]] @ v
        info["levels_met"].append(met)
        if i == 0 and not met:
            info["relaxed"] = {"level": 0, "residual": residual}
    info["level_residual"] = level_residuals(J, b, v, levels)
    status = RELAXED if "relaxed" in info else "constrained"
    sigma = 0.0 if free is None else free.sigma_min
    return VelocitySolution(v, status, sigma, bounds_violation(bounds, v), info)
