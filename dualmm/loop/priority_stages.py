"""The priority levels' stages of a composed loop: a stack's levels solved as the per-call solvers
solve them (:mod:`dualmm.solvers.priorities`).

- :func:`priority_levels` (min_norm, weighted): the lexicographic minimum-(M-)norm velocity of the
  regular levels (Σ m_i ≤ nv), :func:`dualmm.solvers._priority_kernels.lexicographic_into`;
  SINGULAR_LEVEL on a rank-deficient level.
- :func:`damped_levels` (damped, Σ m_i ≤ nv): that velocity where every level is regular, else the
  levels by the SVD, a rank-deficient level damped alone
  (:func:`dualmm.solvers._priority_kernels.damped_levels_into`), as ``DampedSolver.solve`` does.
- :func:`prioritized_qp` (qp, after the limits' stage of :mod:`dualmm.loop.qp_stages`): the
  lexicographic velocity kept when it holds every bound exactly ("ok"), else each level by daqp with
  the levels above as equality rows, asked exactly and as least squares where infeasible
  (:func:`dualmm.solvers._priority_kernels.qp_level_into`; "constrained", "relaxed" when level 0
  was not met). A step only the per-call solver finishes (level 0's least squares not solved: the
  flat qp's recovery; a non-finite J, b or v; daqp's C entry point unavailable) is HOST, before it
  changes V[k].
"""

from __future__ import annotations

import textwrap

import numpy as np
import numpy.typing as npt

from ..solvers import _daqp_kernel
from ..solvers._priority_kernels import (
    DAMPING_VARIABLE,
    LEVEL_FLAT,
    LEVEL_NOT_MET,
    LEVEL_STOP,
    level_arrays,
    qp_level_arrays,
)
from ..solvers.priorities import MET_TOLERANCE
from ..solvers.problem import DampedSettings, QPSettings
from ..tasks import Task
from .stages import CONSTRAINED, DAMPED, RELAXED, SOLVED, Stage

__all__ = ["damped_levels", "prioritized_qp", "priority_levels"]

_LEVEL_WORKSPACE = """
        level_W = np.empty((nv, H.shape[1]))
        level_L = np.empty((H.shape[1], H.shape[1]))
        level_G = np.empty((H.shape[1], H.shape[1]))
        level_work = np.empty(3 * nv + H.shape[1])
        level_sigmas = np.empty(level_starts.shape[0] - 1)"""
"""The setup both level stages share: the workspaces of
:func:`dualmm.solvers._priority_kernels.lexicographic_into` (the qp's levels call it too)."""

FloatArray = npt.NDArray[np.float64]

_LEVEL_ARRAYS = ("H", "f", "A", "lower", "upper", "x", "buffer")
"""The names of a level problem's arrays (:func:`dualmm.solvers._priority_kernels.qp_level_arrays`)."""


def priority_levels(task: Task, weights_inverse: FloatArray | None, threshold: float, nv: int) -> Stage:
    """v = V[k], the lexicographic minimum-(M-)norm velocity of J_task v = b on ``task.levels``
    (M⁻¹ = diag(weights_inverse) or I; :func:`dualmm.solvers.priorities.lexicographic`'s regular
    levels, Σ m_i ≤ nv, by its kernel); stops with SINGULAR_LEVEL (the level, σ_i) on a
    rank-deficient level and on a non-finite v, V[k] left 0 as the host stages leave it."""
    assert task.levels is not None  # composable sends a stack with levels here
    rows, starts = level_arrays(task.levels)
    return Stage(
        "priority levels (lexicographic)",
        (
            ("dualmm.core.compile", ("all_finite",)),
            ("dualmm.solvers._priority_kernels", ("lexicographic_into",)),
        ),
        {
            # a writable copy either way: one type of argument, one compiled signature
            "weights_inverse": np.zeros(nv)
            if weights_inverse is None
            else np.array(weights_inverse, dtype=np.float64),
            "weighted": weights_inverse is not None,
            "threshold": threshold,
            "level_rows": rows,
            "level_starts": starts,
        },
        setup=_LEVEL_WORKSPACE
        + """
        """,
        body="""
        v = V[k]
        code, level, sigma = lexicographic_into(
            J_task, b, level_rows, level_starts, weights_inverse, weighted, weights_inverse, False,
            threshold, False, level_W, level_L, level_G, level_work, level_sigmas, v,
        )
        if code != 0:
            v[:] = 0.0
            return k, SINGULAR_LEVEL, level, sigma
        if not all_finite(v):
            return k, NOT_FINITE_COMMAND, 0, 0.0
        """,
    )


def damped_levels(task: Task, settings: DampedSettings, nv: int, solver_codes: npt.NDArray[np.int8]) -> Stage:
    """v = V[k] by :meth:`dualmm.solvers.DampedSolver.solve` on ``task.levels`` (Σ m_i ≤ nv; ε, λ_max
    of ``settings``): the lexicographic velocity of the regular levels (certified, as
    :func:`priority_levels`), and where a level is below ε the levels by the SVD, that level damped
    alone (:func:`dualmm.solvers._priority_kernels.damped_levels_into`); its code (SOLVED, DAMPED)
    into solver_codes[k]; HOST (V[k] left 0) where the per-call solver raises: J or b not finite
    (LAPACK's refusal), a non-finite v."""
    assert task.levels is not None  # composable sends a stack with levels here
    rows, starts = level_arrays(task.levels)
    return Stage(
        "priority levels (damped lexicographic)",
        (
            ("dualmm.core.compile", ("all_finite",)),
            ("dualmm.solvers._priority_kernels", ("damped_levels_into", "lexicographic_into")),
        ),
        {
            "damped_threshold": settings.threshold,
            "damped_max_damping": settings.max_damping,
            "damped_unit": np.ones(nv),  # M = I, no v0: the kernels' unread weights and v0
            "level_rows": rows,
            "level_starts": starts,
            "solver_codes": solver_codes,
        },
        setup=_LEVEL_WORKSPACE
        + """
        level_lambdas = np.empty(level_starts.shape[0] - 1)
        """,
        body=f"""
        v = V[k]
        if not (all_finite(J_task.ravel()) and all_finite(b)):  # LAPACK's refusal, the host's
            v[:] = 0.0
            return k, HOST, 0, 0.0
        code, level, sigma = lexicographic_into(
            J_task, b, level_rows, level_starts, damped_unit, False, damped_unit, False, damped_threshold,
            False, level_W, level_L, level_G, level_work, level_sigmas, v,
        )
        damping = 0.0
        if code != 0:  # a level below ε: the levels by the SVD, that one damped
            damped_levels_into(
                J_task, b, level_rows, level_starts, damped_unit, False, damped_unit, False,
                damped_threshold, {DAMPING_VARIABLE}, damped_max_damping, level_sigmas, level_lambdas, v,
            )
            damping = level_lambdas.max()
        if not all_finite(v):
            v[:] = 0.0
            return k, HOST, 0, 0.0
        solver_codes[k] = {DAMPED} if damping > 0.0 else {SOLVED}
        """,
    )


def prioritized_qp(
    task: Task, settings: QPSettings, nv: int, limit_rows: int, solver_codes: npt.NDArray[np.int8]
) -> Stage:
    """v = V[k] by :func:`dualmm.solvers.priorities.prioritized_qp` on ``task.levels`` under the
    limits' bounds (box_lower, box_upper, qp_A, rows_lower, rows_upper of the limits' stage), its
    code (SOLVED, CONSTRAINED, RELAXED) into solver_codes[k]; HOST for a step only the per-call
    solver finishes (the module docstring)."""
    assert task.levels is not None  # composable sends a stack with levels here
    rows, starts = level_arrays(task.levels)
    weights = np.ones(nv) if settings.weights is None else np.array(settings.weights, dtype=np.float64)
    arguments: dict[str, object] = {
        "weights_inverse": np.zeros(nv)
        if settings.weights_inverse is None
        else np.array(settings.weights_inverse, dtype=np.float64),
        "weighted": settings.weights is not None,
        "threshold": settings.singular_threshold,
        "level_rows": rows,
        "level_starts": starts,
        "pq_weights": weights,
        "pq_epsilon": settings.regularization,
        "pq_tolerance": MET_TOLERANCE,
        "pq_e": np.zeros(rows.shape[0]),
        "solver_codes": solver_codes,
    }
    daqp = _daqp_kernel.available()
    levels = []
    for level in range(len(task.levels)):
        names = [f"pq_{kind}_{name}_{level}" for kind in ("eq", "ls") for name in _LEVEL_ARRAYS]
        if daqp:
            values = qp_level_arrays(
                nv, limit_rows, int(starts[level]), int(starts[level + 1]), settings.primal_tol,
                settings.iter_limit,
            )  # fmt: skip
            arguments.update(zip(names, values))
        listed = ", ".join(names)
        levels.append(
            f"""
            if pq_going:
                outcome = qp_level_into(
                    J_task, b, level_rows, level_starts, np.int64({level}), box_lower, box_upper, qp_A,
                    rows_lower, rows_upper, pq_weights, pq_epsilon, pq_tolerance, pq_weights, False, pq_e,
                    {listed}, pq_v,
                )
                if outcome == {LEVEL_FLAT}:  # level 0's least squares: the flat qp's recovery
                    return k, HOST, 0, 0.0
                if outcome == {LEVEL_STOP}:
                    pq_going = False
                elif {level} == 0 and outcome == {LEVEL_NOT_MET}:
                    pq_relaxed = True
            """
        )
    constrained = (
        "".join(textwrap.dedent(level).strip("\n") + "\n" for level in levels)
        + textwrap.dedent(
            f"""
            if not all_finite(pq_v):
                return k, HOST, 0, 0.0
            v = V[k]
            v[:] = pq_v
            solver_codes[k] = {RELAXED} if pq_relaxed else {CONSTRAINED}
            """
        ).strip("\n")
        + "\n"
        if daqp
        else "return k, HOST, 0, 0.0\n"
    )
    imports = [
        ("dualmm.core.bounds", ("_violation",)),
        ("dualmm.core.compile", ("all_finite",)),
        ("dualmm.solvers._priority_kernels", ("lexicographic_into", "qp_level_into")),
    ]
    return Stage(
        "prioritized qp (levels as equality rows)",
        tuple(imports),
        arguments,
        setup=_LEVEL_WORKSPACE
        + """
        pq_v = np.empty(nv)
        """,
        body=f"""
        if not (all_finite(J_task.ravel()) and all_finite(b)):  # the problem's check
            return k, HOST, 0, 0.0
        code, level, sigma = lexicographic_into(
            J_task, b, level_rows, level_starts, weights_inverse, weighted, weights_inverse, False,
            threshold, False, level_W, level_L, level_G, level_work, level_sigmas, pq_v,
        )
        if code == 0 and not all_finite(pq_v):
            return k, HOST, 0, 0.0
        if code == 0 and _violation(pq_v, box_lower, box_upper, qp_A, rows_lower, rows_upper) == 0.0:
            v = V[k]
            v[:] = pq_v
            solver_codes[k] = {SOLVED}
        else:
            pq_going, pq_relaxed = True, False
"""
        + textwrap.indent(constrained, " " * 12),
    )
