"""Priority levels on the task seam (issue 23, item 1): every solver's v against an independent
lexicographic reference computed here — scipy's least squares on the null space (no bounds), an
exhaustive active-set enumeration of the bounded QP (qp) — to 1e-9, for random full-rank J1, J2."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from dualmm.core.bounds import VelocityBounds
from dualmm.errors import InvalidParameterError, SingularTaskError
from dualmm.solvers import DampedSolver, MinNormSolver, QPSolver, VelocityProblem, WeightedSolver

SEEDS = range(8)


def _random(seed, m1, m2, nv):
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((m1 + m2, nv))
    b = rng.standard_normal(m1 + m2)
    levels = (np.arange(m1), np.arange(m1, m1 + m2))
    return J, b, levels


def reference_lexicographic(J1, b1, J2, b2, weights=None, v0=None):
    """min ‖J2 v − b2‖ among the minimisers of ‖J1 v − b1‖, nearest v0 in the M-norm: scipy's
    lstsq in the coordinates u = M^(1/2) v, level 1 on the null space of level 0."""
    nv = J1.shape[1]
    s = np.ones(nv) if weights is None else 1.0 / np.sqrt(weights)
    u0 = np.zeros(nv) if v0 is None else v0 / s
    A1, A2 = J1 * s, J2 * s
    u1 = u0 + scipy.linalg.lstsq(A1, b1 - A1 @ u0)[0]
    Z = scipy.linalg.null_space(A1)
    z = scipy.linalg.lstsq(A2 @ Z, b2 - A2 @ u1)[0]
    return s * (u1 + Z @ z)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("shape", [(3, 5, 7), (4, 3, 9), (6, 6, 12)])
def test_min_norm_weighted_and_damped_are_the_lexicographic_optimum(seed, shape):
    J, b, levels = _random(seed, *shape)
    m1 = shape[0]
    J1, b1, J2, b2 = J[:m1], b[:m1], J[m1:], b[m1:]
    expected = reference_lexicographic(J1, b1, J2, b2)
    for solver in (MinNormSolver(), DampedSolver(threshold=1e-3), WeightedSolver()):
        solution = solver.solve(VelocityProblem(J, b, levels=levels))
        np.testing.assert_allclose(solution.v, expected, rtol=0, atol=1e-9)
        assert solution.status == "ok"
        np.testing.assert_allclose(solver.velocity(VelocityProblem(J, b, levels=levels)), solution.v, atol=0)
    rng = np.random.default_rng(100 + seed)
    weights, v0 = rng.uniform(0.5, 3.0, shape[2]), rng.standard_normal(shape[2])
    solution = WeightedSolver(weights).solve(VelocityProblem(J, b, secondary=v0, levels=levels))
    np.testing.assert_allclose(solution.v, reference_lexicographic(J1, b1, J2, b2, weights, v0), atol=1e-9)
    np.testing.assert_allclose(J1 @ solution.v, b1, atol=1e-10)  # level 0 met exactly


def test_with_room_for_both_levels_priorities_change_nothing():
    """m1 + m2 ≤ nv, full rank: both levels met, the stacked minimum-norm velocity itself."""
    J, b, levels = _random(3, 4, 5, 11)
    flat = MinNormSolver().solve(VelocityProblem(J, b)).v
    np.testing.assert_allclose(
        MinNormSolver().solve(VelocityProblem(J, b, levels=levels)).v, flat, atol=1e-12
    )


def test_a_rank_deficient_level_is_damped_alone_and_raises_for_min_norm():
    J, b, levels = _random(5, 3, 4, 8)
    J[4] = J[3] + 1e-9 * J[5]  # level 1 nearly rank-deficient (two rows almost equal)
    with pytest.raises(SingularTaskError, match="priority level 1"):
        MinNormSolver().solve(VelocityProblem(J, b, levels=levels))
    solution = DampedSolver().solve(VelocityProblem(J, b, levels=levels))
    assert solution.status == "damped" and np.all(np.isfinite(solution.v))
    np.testing.assert_allclose(J[:3] @ solution.v, b[:3], atol=1e-12)  # level 0 undamped, exact
    assert np.linalg.norm(solution.v) < 1e3


def reference_damped_levels(J, b, levels, threshold, max_damping, v0=None):
    """(v, λ per level) of the damped lexicographic velocity, by scipy: level i's step is the
    Tikhonov least squares argmin ‖A_i x − r_i‖² + λ_i²‖x‖² (lstsq on [A_i; λ_i I]) on
    A_i = J_i Z_i, r_i = b_i − J_i v, λ_i = λ_max √(1 − (σ_i/ε)²) below ε (σ_i by svdvals),
    Z_i+1 = Z_i · null_space(A_i)."""
    nv = J.shape[1]
    v = np.zeros(nv) if v0 is None else v0.copy()
    Z, lambdas = np.eye(nv), []
    for rows in levels:
        A = J[rows] @ Z
        sigma = scipy.linalg.svdvals(A)[-1]
        lam = max_damping * np.sqrt(1.0 - (sigma / threshold) ** 2) if sigma < threshold else 0.0
        stacked = np.vstack([A, lam * np.eye(A.shape[1])])
        target = np.concatenate([b[rows] - J[rows] @ v, np.zeros(A.shape[1])])
        v = v + Z @ scipy.linalg.lstsq(stacked, target)[0]
        Z = Z @ scipy.linalg.null_space(A)
        lambdas.append(lam)
    return v, lambdas


@pytest.mark.parametrize("seed", SEEDS)
def test_damped_levels_are_the_tikhonov_steps_in_the_null_spaces(seed):
    """Three levels of random J (11 columns), level 1 nearly rank-deficient (two rows 1e-6 apart),
    with and without v0: DampedSolver damps level 1 alone (σ_1 < ε), v to 1e-9 · (1 + ‖v‖) of
    scipy's Tikhonov steps, λ_i to 1e-12; level 0 is met exactly."""
    rng = np.random.default_rng(200 + seed)
    J, b = rng.standard_normal((9, 11)), rng.standard_normal(9)
    J[4] = J[3] + 1e-6 * rng.standard_normal(11)
    levels = (np.arange(3), np.arange(3, 6), np.arange(6, 9))
    v0 = rng.standard_normal(11) if seed % 2 else None
    solver = DampedSolver(threshold=0.05, max_damping=0.04)
    solution = solver.solve(VelocityProblem(J, b, secondary=v0, levels=levels))
    expected, lambdas = reference_damped_levels(J, b, levels, solver.threshold, solver.max_damping, v0)
    np.testing.assert_allclose(solution.v, expected, rtol=0, atol=1e-9 * (1.0 + np.linalg.norm(expected)))
    assert lambdas[0] == lambdas[2] == 0.0 and lambdas[1] > 0.03
    assert solution.status == "damped" and solution.info["damping"] == pytest.approx(lambdas[1], abs=1e-12)
    np.testing.assert_allclose(J[:3] @ solution.v, b[:3], atol=1e-12)
    np.testing.assert_array_equal(
        solver.velocity(VelocityProblem(J, b, secondary=v0, levels=levels)), solution.v
    )


def _box_qp_reference(J1, b1, J2, b2, lower, upper):
    """The lexicographic optimum under a box by brute force: level 0 by scipy's bounded least
    squares (BVLS), e = J1 v*; level 1 by every active set of the box (each velocity free, at its
    lower or at its upper bound): the KKT solution of min ‖J2 v − b2‖² s.t. J1 v = e, v_S = bound,
    the feasible one of least cost (the problem is strictly convex: it is the optimum)."""
    nv = J1.shape[1]
    level0 = scipy.optimize.lsq_linear(J1, b1, bounds=(lower, upper), method="bvls", tol=1e-15)
    e = J1 @ level0.x
    best, best_cost = None, np.inf
    for choice in itertools.product((0, 1, 2), repeat=nv):
        fixed = [i for i in range(nv) if choice[i]]
        values = np.array([lower[i] if choice[i] == 1 else upper[i] for i in fixed])
        E = np.vstack([J1, np.eye(nv)[fixed]]) if fixed else J1
        rhs = np.concatenate([e, values])
        k = E.shape[0]
        if k > nv:
            continue
        K = np.block([[2 * J2.T @ J2, E.T], [E, np.zeros((k, k))]])
        try:
            x = np.linalg.solve(K, np.concatenate([2 * J2.T @ b2, rhs]))
        except np.linalg.LinAlgError:
            continue
        v = x[:nv]
        if np.any(v < lower - 1e-12) or np.any(v > upper + 1e-12) or np.abs(J1 @ v - e).max() > 1e-9:
            continue
        cost = float(np.sum((J2 @ v - b2) ** 2))
        if cost < best_cost - 1e-14:
            best, best_cost = v, cost
    return best, level0


@pytest.mark.parametrize("seed", SEEDS)
def test_qp_is_the_bounded_lexicographic_optimum(seed):
    nv, m1, m2 = 6, 3, 4  # level 1 overdetermined in level 0's null space: a unique optimum
    J, b, levels = _random(seed, m1, m2, nv)
    rng = np.random.default_rng(50 + seed)
    free = MinNormSolver().solve(VelocityProblem(J[:m1], b[:m1])).v  # level 0 alone, least norm
    lower = -np.abs(free) - rng.uniform(0.05, 0.6, nv)  # level 0 feasible, level 1's optimum bound
    upper = np.abs(free) + rng.uniform(0.05, 0.6, nv)
    bounds = VelocityBounds.box(lower, upper)
    expected, _ = _box_qp_reference(J[:m1], b[:m1], J[m1:], b[m1:], lower, upper)
    solution = QPSolver(regularization=1e-13).solve(VelocityProblem(J, b, bounds, levels=levels))
    np.testing.assert_allclose(solution.v, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(J[:m1] @ solution.v, b[:m1], atol=1e-9)  # level 0: an equality
    assert solution.status == "constrained" and solution.bounds_violation <= 1e-10


def test_qp_relaxes_level_0_that_the_bounds_cannot_meet():
    nv, m1, m2 = 6, 3, 4
    J, b, levels = _random(11, m1, m2, nv)
    lower, upper = np.full(nv, -0.05), np.full(nv, 0.05)  # far too tight for level 0
    expected, level0 = _box_qp_reference(J[:m1], b[:m1], J[m1:], b[m1:], lower, upper)
    solution = QPSolver(regularization=1e-13).solve(
        VelocityProblem(J, b, VelocityBounds.box(lower, upper), levels=levels)
    )
    assert solution.status == "relaxed" and solution.info["relaxed"]["level"] == 0
    best = float(np.linalg.norm(J[:m1] @ level0.x - b[:m1]))  # the least residual the box allows
    assert solution.info["relaxed"]["residual"] == pytest.approx(best, rel=1e-9)
    np.testing.assert_allclose(J[:m1] @ solution.v, J[:m1] @ level0.x, atol=1e-8)
    assert solution.bounds_violation <= 1e-10
    if expected is not None:  # level 1 in what level 0's best leaves
        np.testing.assert_allclose(solution.v, expected, atol=1e-7)


def test_levels_must_split_the_rows():
    J, b, _ = _random(0, 2, 2, 5)
    for levels in ([[0, 1], [1, 2, 3]], [[0], [1, 2]], [[0, 1, 2, 3], []]):
        with pytest.raises(InvalidParameterError, match="levels must split the 4 task rows"):
            VelocityProblem(J, b, levels=levels)
    assert VelocityProblem(J, b, levels=[[0, 1, 2, 3]]).levels is None  # one level: the flat problem


def test_the_per_call_api_and_the_loop_solve_the_same_levels():
    """controller.command(..., levels=) is the step's solve: the same v for the same levels."""
    from dualmm.control.controller import NumericalMethodsController

    J, b, levels = _random(2, 3, 5, 7)
    h, hd_next = np.zeros(8), 0.05 * b  # from h = hd(k) = 0: b of Eq. (10) is hd(k+1)/T0 = b
    controller = NumericalMethodsController(0.05, 0.9)
    v = controller.command(h, J, h, hd_next, angle_rows=(), levels=[lv.tolist() for lv in levels])
    problem = controller.build(h, J, h, hd_next, angle_rows=(), levels=[lv.tolist() for lv in levels])
    np.testing.assert_array_equal(v, MinNormSolver().solve(problem).v)
    np.testing.assert_allclose(problem.b, b, atol=1e-12)
    np.testing.assert_allclose(J[:3] @ v, b[:3], atol=1e-12)  # level 0 met
