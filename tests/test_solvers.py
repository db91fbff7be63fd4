"""The four solvers against independent references: pseudo-inverse, KKT systems, an NNLS check of the QP's
optimality conditions, the geometry of the wheel-speed limits, and the qp solver in closed loop on the
youBot (no chatter while saturated, exact while the task is feasible)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import nnls

from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import InvalidArrayError, InvalidParameterError, SingularTaskError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import VelocityBounds, default_limits
from dualmm.loop.simulation import simulate
from dualmm.model.mecanum import YOUBOT_BASE
from dualmm.model.robot import Robot
from dualmm.results.result import Result
from dualmm.solvers import (
    SOLVERS,
    STATUSES,
    DampedSolver,
    MinNormSolver,
    QPSolver,
    VelocityProblem,
    WeightedSolver,
    make_solver,
)
from dualmm.solvers.qp import DEFAULT_RESIDUAL_DAMPING
from dualmm.tasks.formation import Formation, task_difference
from dualmm.trajectories import Trajectory, line

NV = 11
PLATFORM = slice(0, 3)


def _rank_deficient_jacobian(rng: np.random.Generator, rank: int = 5) -> np.ndarray:
    return rng.normal(size=(6, rank)) @ rng.normal(size=(rank, NV))


def _jacobian_with_singular_values(rng: np.random.Generator, sigma: np.ndarray) -> np.ndarray:
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(NV, 6)))
    return U @ np.diag(sigma) @ V.T


def _weighted_kkt(J: np.ndarray, b: np.ndarray, weights: np.ndarray, v0: np.ndarray) -> np.ndarray:
    """min ½(v − v0)ᵀM(v − v0) s.t. Jv = b by its KKT system [[M, Jᵀ], [J, 0]]."""
    kkt = np.block([[np.diag(weights), J.T], [J, np.zeros((6, 6))]])
    return np.linalg.solve(kkt, np.concatenate((weights * v0, b)))[:NV]


# --- min_norm ------------------------------------------------------------------------------------


def test_min_norm_is_eq_11_and_the_pseudo_inverse() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        J, b = rng.normal(size=(6, NV)), rng.normal(size=6)
        solution = MinNormSolver().solve(VelocityProblem(J, b))
        assert solution.status == "ok"
        np.testing.assert_allclose(solution.v, np.linalg.pinv(J) @ b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J @ solution.v, b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(solution.sigma_min, np.linalg.svd(J, compute_uv=False)[-1], rtol=1e-10)


def test_min_norm_with_secondary_projects_it_into_the_null_space() -> None:
    rng = np.random.default_rng(1)
    J, b, v0 = rng.normal(size=(6, NV)), rng.normal(size=6), rng.normal(size=NV)
    v = MinNormSolver().solve(VelocityProblem(J, b, secondary=v0)).v
    pinv = np.linalg.pinv(J)
    np.testing.assert_allclose(v, pinv @ b + (np.eye(NV) - pinv @ J) @ v0, rtol=0, atol=1e-12)


def test_min_norm_raises_on_rank_5_jacobian() -> None:
    rng = np.random.default_rng(2)
    J = _rank_deficient_jacobian(rng)
    with pytest.raises(SingularTaskError, match="damped") as info:
        MinNormSolver().solve(VelocityProblem(J, rng.normal(size=6)))
    assert "1.000e-06" in str(info.value)  # the threshold is in the message


def test_min_norm_threshold_is_the_documented_one() -> None:
    rng = np.random.default_rng(3)
    sigma = np.array([2.0, 1.5, 1.0, 0.8, 0.5, 2e-6])
    J = _jacobian_with_singular_values(rng, sigma)
    assert MinNormSolver().solve(VelocityProblem(J, np.ones(6))).status == "ok"  # 2e-6 ≥ 1e-6
    with pytest.raises(SingularTaskError, match=r"2\.000e-06"):
        MinNormSolver(singular_threshold=1e-5).solve(VelocityProblem(J, np.ones(6)))


def test_min_norm_reports_but_does_not_enforce_bounds() -> None:
    J = np.eye(6, NV)
    bounds = VelocityBounds.box(-0.5 * np.ones(NV), 0.5 * np.ones(NV))
    solution = MinNormSolver().solve(VelocityProblem(J, np.full(6, 2.0), bounds))
    np.testing.assert_allclose(solution.v[:6], 2.0, rtol=0, atol=1e-14)
    assert solution.bounds_violation == pytest.approx(1.5, abs=1e-14)


# --- damped --------------------------------------------------------------------------------------


def test_damped_equals_min_norm_far_from_singularities() -> None:
    rng = np.random.default_rng(4)
    for _ in range(50):
        J, b = rng.normal(size=(6, NV)), rng.normal(size=6)
        problem = VelocityProblem(J, b, secondary=rng.normal(size=NV))
        damped = DampedSolver().solve(problem)
        assert damped.sigma_min > 0.04 and damped.status == "ok" and damped.info["damping"] == 0.0
        np.testing.assert_allclose(damped.v, MinNormSolver().solve(problem).v, rtol=0, atol=1e-9)


def test_damped_is_finite_and_bounded_on_rank_5_jacobian() -> None:
    rng = np.random.default_rng(5)
    solver = DampedSolver()
    gain_bound = max(1.0 / solver.threshold, 1.0 / (2.0 * solver.max_damping))
    for _ in range(50):
        J, b = _rank_deficient_jacobian(rng), rng.normal(size=6)
        solution = solver.solve(VelocityProblem(J, b))
        assert solution.status == "damped"
        assert np.all(np.isfinite(solution.v))
        assert solution.info["damping"] == pytest.approx(solver.max_damping, rel=1e-6)
        assert np.linalg.norm(solution.v) <= gain_bound * np.linalg.norm(b)
        # Independent reference: Jᵀ(JJᵀ + λ²I)⁻¹b by the SVD of J.
        U, sigma, Vt = np.linalg.svd(J, full_matrices=False)
        lam = solution.info["damping"]
        np.testing.assert_allclose(solution.v, Vt.T @ (sigma / (sigma**2 + lam**2) * (U.T @ b)), atol=1e-9)


def test_damped_velocity_stays_bounded_and_continuous_through_a_singularity() -> None:
    """σ_min sweeping 0.2 → 0 → 0.2: ‖v‖ ≤ ‖b‖ max(1/ε, 1/(2λ_max)), no jump at σ_min = ε."""
    rng = np.random.default_rng(6)
    solver = DampedSolver(threshold=0.05, max_damping=0.03)
    sigma_path = np.abs(np.linspace(-0.2, 0.2, 2001))
    base = _jacobian_with_singular_values(rng, np.array([2.0, 1.5, 1.0, 0.8, 0.5, 1.0]))
    U, sigma, Vt = np.linalg.svd(base, full_matrices=False)
    b = U @ np.ones(6)  # asks for motion along the vanishing direction too
    norms = []
    for s in sigma_path:
        J = U @ np.diag(np.concatenate((sigma[:5], [s]))) @ Vt
        norms.append(np.linalg.norm(solver.solve(VelocityProblem(J, b)).v))
    norms = np.array(norms)
    assert np.all(np.isfinite(norms))
    assert norms.max() <= max(1 / 0.05, 1 / 0.06) * np.linalg.norm(b)
    assert np.max(np.abs(np.diff(norms))) < 0.5  # steps of 2e-4 in σ: no jump anywhere


def test_damping_law() -> None:
    solver = DampedSolver(threshold=0.1, max_damping=0.05)
    assert solver.damping(0.0) == pytest.approx(0.05, abs=1e-15)
    assert solver.damping(0.05) == pytest.approx(0.05 * np.sqrt(0.75), abs=1e-15)
    assert solver.damping(0.1) == 0.0 and solver.damping(0.3) == 0.0


# --- weighted ------------------------------------------------------------------------------------


def test_weighted_is_the_kkt_solution() -> None:
    rng = np.random.default_rng(7)
    for _ in range(30):
        J, b, v0 = rng.normal(size=(6, NV)), rng.normal(size=6), rng.normal(size=NV)
        weights = rng.uniform(0.1, 10.0, NV)
        v = WeightedSolver(weights).solve(VelocityProblem(J, b, secondary=v0)).v
        np.testing.assert_allclose(v, _weighted_kkt(J, b, weights, v0), rtol=0, atol=1e-10)


def test_heavy_platform_weight_shifts_motion_to_the_arms() -> None:
    rng = np.random.default_rng(8)
    heavy = WeightedSolver([100.0] * 3 + [1.0] * 8)
    for _ in range(30):
        problem = VelocityProblem(rng.normal(size=(6, NV)), rng.normal(size=6))
        v_uniform = WeightedSolver().solve(problem).v
        v_heavy = heavy.solve(problem).v
        share_uniform = np.linalg.norm(v_uniform[PLATFORM]) / np.linalg.norm(v_uniform)
        share_heavy = np.linalg.norm(v_heavy[PLATFORM]) / np.linalg.norm(v_heavy)
        assert share_heavy < 0.5 * share_uniform
        np.testing.assert_allclose(problem.J @ v_heavy, problem.b, rtol=0, atol=1e-12)


def test_null_space_objective_does_not_change_the_task_velocity() -> None:
    rng = np.random.default_rng(9)
    solver = WeightedSolver(rng.uniform(0.5, 5.0, NV))
    for _ in range(30):
        J, b = rng.normal(size=(6, NV)), rng.normal(size=6)
        v0 = rng.normal(scale=10.0, size=NV)
        v_plain = solver.solve(VelocityProblem(J, b)).v
        v_secondary = solver.solve(VelocityProblem(J, b, secondary=v0)).v
        np.testing.assert_allclose(J @ v_secondary, J @ v_plain, rtol=0, atol=1e-10)
        assert np.linalg.norm(v_secondary - v_plain) > 1.0  # the objective did move the joints


def test_weighted_with_uniform_weights_is_min_norm() -> None:
    rng = np.random.default_rng(10)
    problem = VelocityProblem(rng.normal(size=(6, NV)), rng.normal(size=6))
    np.testing.assert_allclose(
        WeightedSolver(np.full(NV, 3.0)).solve(problem).v, MinNormSolver().solve(problem).v, atol=1e-12
    )


def test_weighted_raises_on_singular_task() -> None:
    rng = np.random.default_rng(11)
    with pytest.raises(SingularTaskError, match="weighted"):
        WeightedSolver(np.ones(NV)).solve(VelocityProblem(_rank_deficient_jacobian(rng), np.ones(6)))


# --- qp ------------------------------------------------------------------------------------------


def _wheel_rows(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The youBot wheel-speed rows (4, nv), two-sided: 8 inequalities, limits around 0."""
    A = np.zeros((4, NV))
    A[:, PLATFORM] = YOUBOT_BASE.matrix
    limit = rng.uniform(2.0, 10.0)
    return A, -limit * rng.uniform(0.5, 1.0, 4), limit * rng.uniform(0.5, 1.0, 4)


def _random_bounded_problem(rng: np.random.Generator) -> VelocityProblem:
    """Random J (1 in 5 rank-deficient), b from small to large, a box (1 in 3 forcing some joint to move:
    an arm joint outside its limits), the wheel rows; always feasible (0 satisfies the wheel rows)."""
    J = _rank_deficient_jacobian(rng) if rng.uniform() < 0.2 else rng.normal(size=(6, NV))
    b = rng.normal(size=6) * 10.0 ** rng.uniform(-2, 2)
    upper = rng.uniform(0.05, 2.0, NV)
    lower = -rng.uniform(0.05, 2.0, NV)
    if rng.uniform() < 1 / 3:
        j = rng.integers(3, NV)
        lower[j], upper[j] = sorted(rng.uniform(0.1, 1.5, 2) * rng.choice([-1.0, 1.0]))
    A, linear_lower, linear_upper = _wheel_rows(rng)
    return VelocityProblem(J, b, VelocityBounds(lower, upper, A, linear_lower, linear_upper))


def _kkt_residual(regularization: float, problem: VelocityProblem, v: np.ndarray, tol: float = 1e-9) -> float:
    """Distance of −∇cost(v) from the cone of the active constraints' normals (0 at the optimum), by NNLS.

    Cost ½‖Jv − b‖² + ½ε‖v‖²; every bound as a row c v ≤ u (upper) or −c v ≤ −l (lower)."""
    bounds = problem.bounds
    gradient = problem.J.T @ (problem.J @ v - problem.b) + regularization * v
    rows = np.vstack((np.eye(NV), bounds.A))
    values = rows @ v
    lower = np.concatenate((bounds.lower, bounds.linear_lower))
    upper = np.concatenate((bounds.upper, bounds.linear_upper))
    normals = [rows[i] for i in np.flatnonzero(values >= upper - tol)]
    normals += [-rows[i] for i in np.flatnonzero(values <= lower + tol)]
    if not normals:
        return float(np.linalg.norm(gradient))
    _, residual = nnls(np.array(normals).T, -gradient)
    return float(residual)


def test_qp_never_breaks_bounds_and_is_optimal_over_random_problems() -> None:
    rng = np.random.default_rng(12)
    solver = QPSolver()
    statuses = set()
    for _ in range(300):
        problem = _random_bounded_problem(rng)
        solution = solver.solve(problem)
        statuses.add(solution.status)
        assert np.all(np.isfinite(solution.v))
        assert problem.bounds.violation(solution.v) <= 1e-8
        assert solution.bounds_violation <= 1e-8
        assert solution.status in ("ok", "constrained")
        gradient_scale = np.linalg.norm(problem.J.T @ problem.b) + 1.0
        # optimal for the ε it reports: 1e-8, or κ r* when the bounds leave a residual r* (step 3)
        regularization = solution.info.get("regularization", solver.regularization)
        assert _kkt_residual(regularization, problem, solution.v) <= 1e-7 * gradient_scale
    assert statuses == {"ok", "constrained"}  # both paths were exercised


def test_qp_equals_min_norm_when_bounds_are_inactive() -> None:
    rng = np.random.default_rng(13)
    for _ in range(50):
        J, b = rng.normal(size=(6, NV)), rng.normal(size=6)
        v_min_norm = MinNormSolver().solve(VelocityProblem(J, b)).v
        A, linear_lower, linear_upper = _wheel_rows(rng)
        margin = np.abs(v_min_norm) + rng.uniform(0.01, 1.0, NV)
        scale = np.max(np.abs(A @ v_min_norm)) + 1.0
        bounds = VelocityBounds(-margin, margin, A, linear_lower * scale, linear_upper * scale)
        for problem in (VelocityProblem(J, b), VelocityProblem(J, b, bounds)):
            solution = QPSolver().solve(problem)
            assert solution.status == "ok"
            np.testing.assert_allclose(solution.v, v_min_norm, rtol=0, atol=1e-6)


def test_qp_with_weights_and_secondary_matches_weighted_when_unconstrained() -> None:
    rng = np.random.default_rng(14)
    weights = rng.uniform(0.5, 5.0, NV)
    problem = VelocityProblem(rng.normal(size=(6, NV)), rng.normal(size=6), secondary=rng.normal(size=NV))
    np.testing.assert_allclose(
        QPSolver(weights).solve(problem).v, WeightedSolver(weights).solve(problem).v, rtol=0, atol=1e-12
    )


def test_qp_regularised_solution_approaches_min_norm_when_constraints_barely_bind() -> None:
    """The QP path itself (not the shortcut) agrees with min_norm to 1e-6 when a bound just touches."""
    rng = np.random.default_rng(15)
    for _ in range(20):
        J, b = rng.normal(size=(6, NV)), rng.normal(size=6)
        v_min_norm = MinNormSolver().solve(VelocityProblem(J, b)).v
        upper = np.abs(v_min_norm) + 1.0
        i = int(np.argmax(np.abs(v_min_norm)))
        upper[i] = abs(v_min_norm[i]) * (1.0 - 1e-9)  # the shortcut fails by a hair
        bounds = VelocityBounds.box(-upper, upper)
        solution = QPSolver().solve(VelocityProblem(J, b, bounds))
        assert solution.status == "constrained" and solution.info["qp"]
        np.testing.assert_allclose(solution.v, v_min_norm, rtol=0, atol=1e-6)


def test_qp_moves_a_joint_back_inside_its_limits() -> None:
    """q beyond a joint limit: the box forces q̇ ≥ 0.3 rad/s on that joint whatever the task asks."""
    rng = np.random.default_rng(16)
    J, b = rng.normal(size=(6, NV)), np.zeros(6)  # task: stand still
    lower, upper = -np.ones(NV), np.ones(NV)
    lower[5], upper[5] = 0.3, 1.0
    A, linear_lower, linear_upper = _wheel_rows(rng)
    bounds = VelocityBounds(lower, upper, A, linear_lower, linear_upper)
    solution = QPSolver().solve(VelocityProblem(J, b, bounds))
    assert solution.status == "constrained" and np.all(np.isfinite(solution.v))
    assert solution.v[5] == pytest.approx(0.3, abs=1e-9)
    assert bounds.violation(solution.v) <= 1e-10


def test_qp_recovers_when_box_and_wheel_limits_contradict() -> None:
    """u_l forced ≥ 2 m/s but every wheel limited to 10 rad/s (u_l ≤ 0.475 m/s): no feasible v.
    The box holds; the wheels are relaxed by the least amount, 2/R − 10 rad/s (u_m = ω = 0)."""
    rng = np.random.default_rng(17)
    J, b = rng.normal(size=(6, NV)), rng.normal(size=6)
    lower, upper = -np.ones(NV), np.ones(NV)
    lower[0], upper[0] = 2.0, 3.0
    A = np.zeros((4, NV))
    A[:, PLATFORM] = YOUBOT_BASE.matrix
    bounds = VelocityBounds(lower, upper, A, -10.0 * np.ones(4), 10.0 * np.ones(4))
    solution = QPSolver().solve(VelocityProblem(J, b, bounds))
    assert solution.status == "recovered" and np.all(np.isfinite(solution.v))
    assert np.all(solution.v >= lower - 1e-10) and np.all(solution.v <= upper + 1e-10)
    least = 2.0 / YOUBOT_BASE.wheel_radius - 10.0
    assert solution.info["linear_violation"] == pytest.approx(least, abs=1e-4)
    assert solution.bounds_violation == pytest.approx(least, abs=1e-4)


def test_qp_recovery_keeps_the_box_over_random_contradictory_bounds() -> None:
    """A platform speed forced into [0.5, 3] m/s against wheel limits of 1–10 rad/s, 300 times: v finite,
    the box holds, and the wheel rows are broken no more than by the box-only solution."""
    rng = np.random.default_rng(21)
    statuses = set()
    for _ in range(300):
        problem = _random_bounded_problem(rng)
        lower, upper = problem.bounds.lower.copy(), problem.bounds.upper.copy()
        j = rng.integers(0, 3)
        lower[j], upper[j] = sorted(rng.uniform(0.5, 3.0, 2))
        A, linear_lower, linear_upper = _wheel_rows(rng)
        scale = rng.uniform(0.1, 1.0)
        bounds = VelocityBounds(lower, upper, A, scale * linear_lower, scale * linear_upper)
        solution = QPSolver().solve(VelocityProblem(problem.J, problem.b, bounds))
        statuses.add(solution.status)
        assert solution.status in ("recovered", "constrained")
        assert np.all(np.isfinite(solution.v))
        assert np.all(solution.v >= lower - 1e-9) and np.all(solution.v <= upper + 1e-9)
        box_only = QPSolver().solve(VelocityProblem(problem.J, problem.b, VelocityBounds.box(lower, upper)))
        assert solution.bounds_violation <= bounds.violation(box_only.v) + 1e-9
    assert "recovered" in statuses


def test_qp_clips_when_the_solver_fails() -> None:
    rng = np.random.default_rng(18)
    problem = _random_bounded_problem(rng)
    problem = VelocityProblem(problem.J, 100.0 * np.ones(6), problem.bounds)
    solution = QPSolver(iter_limit=1).solve(problem)
    assert solution.status == "clipped" and np.all(np.isfinite(solution.v))
    assert np.all(solution.v >= problem.bounds.lower) and np.all(solution.v <= problem.bounds.upper)


def test_qp_without_bounds_on_a_singular_jacobian_is_regularised_least_squares() -> None:
    rng = np.random.default_rng(19)
    J, b = _rank_deficient_jacobian(rng), rng.normal(size=6)
    solver = QPSolver(regularization=1e-6)
    solution = solver.solve(VelocityProblem(J, b))
    assert solution.status == "regularized" and np.all(np.isfinite(solution.v))
    reference = np.linalg.solve(J.T @ J + 1e-6 * np.eye(NV), J.T @ b)
    np.testing.assert_allclose(solution.v, reference, rtol=1e-8, atol=1e-8)
    # its residual is the least-squares one (b off the range of J cannot be reached)
    least = np.linalg.norm(J @ np.linalg.lstsq(J, b, rcond=None)[0] - b)
    assert np.linalg.norm(J @ solution.v - b) == pytest.approx(least, abs=1e-5)


def test_qp_takes_read_only_and_fortran_ordered_constraint_matrices() -> None:
    rng = np.random.default_rng(20)
    problem = _random_bounded_problem(rng)
    bounds = problem.bounds
    A = np.asfortranarray(bounds.A)
    A.setflags(write=False)
    frozen = VelocityBounds(bounds.lower, bounds.upper, A, bounds.linear_lower, bounds.linear_upper)
    v = QPSolver().solve(VelocityProblem(problem.J, problem.b, frozen)).v
    np.testing.assert_allclose(v, QPSolver().solve(problem).v, rtol=0, atol=1e-14)


def test_qp_damps_only_infeasible_steps_by_kappa_times_the_residual() -> None:
    """Step 3: a box the task cannot be met in gets ε₂ = κ r*, r* the least residual under the box
    (an independent daqp solve at ε = 1e-8), and v is that QP's optimum; a feasible one keeps ε."""
    rng = np.random.default_rng(22)
    solver = QPSolver()
    shortened = 0
    for _ in range(50):
        J = rng.normal(size=(6, NV))
        box = VelocityBounds.box(-0.3 * np.ones(NV), 0.3 * np.ones(NV))
        infeasible = VelocityProblem(J, 10.0 * rng.normal(size=6), box)  # ‖J v‖ ≲ 4 inside the box
        solution = solver.solve(infeasible)
        least = QPSolver(residual_damping=0.0).solve(infeasible)
        assert solution.status == least.status == "constrained"
        residual = np.linalg.norm(J @ least.v - infeasible.b)
        assert residual > 1.0
        assert solution.info["residual"] == pytest.approx(residual, rel=1e-9)
        assert solution.info["regularization"] == pytest.approx(solver.residual_damping * residual, rel=1e-9)
        scale = np.linalg.norm(J.T @ infeasible.b) + 1.0
        assert _kkt_residual(solution.info["regularization"], infeasible, solution.v) <= 1e-7 * scale
        assert box.violation(solution.v) <= 1e-10
        # the damping trades only a little residual for the smaller velocity
        assert residual - 1e-9 <= np.linalg.norm(J @ solution.v - infeasible.b) <= 1.01 * residual
        assert np.linalg.norm(solution.v) <= np.linalg.norm(least.v) + 1e-12
        shortened += np.linalg.norm(solution.v) < np.linalg.norm(least.v) - 1e-3
        # feasible: a bound active, the task met exactly through redundancy, ε unchanged
        v_min_norm = np.linalg.pinv(J) @ (b := rng.normal(size=6) * 0.05)
        i = int(np.argmax(np.abs(v_min_norm)))
        upper = np.full(NV, 1.0)
        upper[i] = 0.5 * abs(v_min_norm[i])
        feasible = VelocityProblem(J, b, VelocityBounds.box(-upper, upper))  # v_min_norm breaks it
        solution = solver.solve(feasible)
        assert solution.status == "constrained" and solution.info["regularization"] == solver.regularization
        np.testing.assert_allclose(J @ solution.v, feasible.b, rtol=0, atol=1e-6)
    assert shortened >= 5  # the damping did change v (7 of 50), not only vertices the box pins


def test_qp_residual_damping_option_checked() -> None:
    assert QPSolver(residual_damping=0).residual_damping == 0.0
    for bad in (-0.01, math.nan, "x"):
        with pytest.raises(InvalidParameterError, match="residual_damping"):
            QPSolver(residual_damping=bad)


def test_qp_error_contracts_by_W_on_linear_plant_with_a_joint_held_at_its_limit() -> None:
    """Linear plant h(k+1) = h(k) + T0 J v, one joint's speed forced to 0 (at its limit): 10 DOF are
    left for 6 rows, so J v = b still holds and e(k+1) = W e(k) to round-off, on every step."""
    rng = np.random.default_rng(23)
    period, gains = 0.05, rng.uniform(0.5, 0.95, 6)
    controller = NumericalMethodsController(period, gains, solver="qp")
    J = rng.normal(size=(6, NV))
    lower, upper = -10.0 * np.ones(NV), 10.0 * np.ones(NV)
    lower[5] = upper[5] = 0.0  # joint at a limit it may not leave this period
    bounds = VelocityBounds.box(lower, upper)
    t = np.arange(61) * period
    hd = np.column_stack([0.2 * t, -0.1 * t, 0.5 + 0.05 * t, np.full_like(t, 0.4), 0.1 * t, 0.2 * np.sin(t)])
    h = hd[0] + rng.normal(scale=0.05, size=6)
    undamped = 0
    for k in range(60):
        solution = controller.solve(controller.build(h, J, hd[k], hd[k + 1], bounds))
        assert solution.status == "constrained" and bounds.violation(solution.v) <= 1e-12
        undamped += solution.info["regularization"] == controller.solver.regularization
        error_now = task_difference(hd[k], h)
        h = h + period * J @ solution.v
        np.testing.assert_allclose(task_difference(hd[k + 1], h), gains * error_now, rtol=0, atol=1e-9)
    assert undamped == 60  # step 3 never ran: the task was feasible throughout


# --- qp in closed loop on the youBot ---------------------------------------------------------------

LOOP_PERIOD = 0.05  # [s], the default control period


def _run(
    robot: Robot,
    solver: QPSolver,
    trajectory: Trajectory,
    q0: np.ndarray | None = None,
    duration: float = 8.0,
) -> tuple[Result, np.ndarray, np.ndarray]:
    """simulate() plus every step's problem (rebuilt from the recorded state) and bound violation."""
    controller = NumericalMethodsController(LOOP_PERIOD, 0.9, solver=solver)
    result = simulate(robot, controller, trajectory, q0=q0, duration=duration)
    assert result.status == "completed"
    formation = Formation(robot)
    hd_next = trajectory.sample((np.arange(len(result.t)) + 1) * LOOP_PERIOD)
    residuals, violations = [], []
    limits = default_limits(robot)
    for limit in limits:
        limit.reset(np.zeros(robot.nv))
    for k in range(len(result.t) - 1):
        h, J = formation.task(result.q[k])
        problem = controller.build(h, J, result.hd[k], hd_next[k])
        residuals.append(np.linalg.norm(J @ result.v[k] - problem.b))
        configuration = Configuration(robot, result.q[k])
        bounds = VelocityBounds.combine([limit.compute(configuration, LOOP_PERIOD) for limit in limits])
        violations.append(bounds.violation(result.v[k]))
        for limit in limits:
            limit.update(result.v[k])
    return result, np.array(residuals), np.array(violations)


def test_qp_does_not_chatter_while_saturated_and_still_converges(speed_limited_robot: Robot) -> None:
    """The line at 1 m/s, twice what the wheels allow: until t ≈ 5.1 s the task is infeasible. Without
    step 3 the arm joints flip between ±π/2 rad/s every period (step-to-step change 3.14 rad/s); with it
    the change is small (measured max 0.32, median 0.0025 rad/s for t ≥ 1 s), every bound holds at every
    step and the error is below 1 mm again by t = 8 s (4.4e-4 m; 7.65 s with or without step 3).
    Without acceleration limits (they would hide the flips: test_acceleration_limits.py)."""
    robot = speed_limited_robot
    h0 = Formation(robot).coordinates(robot.home)
    fast = line(h0, displacement=(3.0, 0.0, 0.0), speed=1.0)
    speed_changes = {}
    for kappa in (0.0, DEFAULT_RESIDUAL_DAMPING):
        result, residuals, violations = _run(robot, QPSolver(residual_damping=kappa), fast)
        assert violations.max() <= 1e-9
        assert residuals[(result.t[:-1] >= 1.0) & (result.t[:-1] <= 4.0)].min() > 0.5  # infeasible then
        assert np.linalg.norm(result.e[-1]) < 1e-3
        dv = np.abs(np.diff(result.v[:, 3:], axis=0)).max(axis=1)  # (K − 1,) [rad/s]
        speed_changes[kappa] = dv[result.t[1:] >= 1.0]
    assert np.median(speed_changes[0.0]) > 3.0  # the defect: ±π/2 flips
    assert np.median(speed_changes[DEFAULT_RESIDUAL_DAMPING]) < 0.05
    assert speed_changes[DEFAULT_RESIDUAL_DAMPING].max() < 0.5


def test_qp_stays_exact_when_a_joint_limit_binds_and_redundancy_does_the_task(
    speed_limited_robot: Robot,
) -> None:
    """Arm 1's joint 2 at its upper limit, the formation lowered 0.1 m at 0.05 m/s (min_norm would push
    the joint past the limit): the joint holds at the limit, the other 10 DOF meet J v = b at every
    step to 1e-6 (measured 3.7e-8), and 4 s after the line ends the error is below 1e-6 (5.5e-8 m).
    A fixed ε = 1e-2, the other way to stop the chatter, misses J v = b by 2.3e-2. (Without
    acceleration limits: the joint starts at rest on its limit, and the step is about J v = b.)"""
    robot = speed_limited_robot
    formation = Formation(robot)
    _, upper, _ = robot.joint_limits()
    q0 = robot.home.copy()
    q0[5] = upper[1]  # q index 5 = arm 1 joint 2
    down = line(formation.coordinates(q0), displacement=(0.0, 0.0, -0.1), speed=0.05, duration=6.0)
    result, residuals, violations = _run(robot, QPSolver(), down, q0=q0, duration=6.0)
    assert violations.max() <= 1e-9
    assert np.all(result.joints[:, 1] <= upper[1] + 1e-9)
    assert np.sum(result.solver_status == "constrained") >= 20  # the limit did bind
    assert residuals.max() < 1e-6
    assert np.abs(result.e[-1]).max() < 1e-6
    _, biased, _ = _run(robot, QPSolver(regularization=1e-2), down, q0=q0, duration=6.0)
    assert biased.max() > 1e-3


def test_qp_weights_of_another_nv_refused() -> None:
    with pytest.raises(InvalidArrayError, match="weights"):
        QPSolver(np.ones(NV + 1)).solve(VelocityProblem(np.eye(6, NV), np.ones(6)))


# --- registry and records ------------------------------------------------------------------------


def test_registry_names_every_solver() -> None:
    assert set(SOLVERS) == {"min_norm", "damped", "weighted", "qp"}
    for name, cls in SOLVERS.items():
        solver = make_solver(name)
        assert isinstance(solver, cls) and solver.name == name
        assert repr(solver).startswith(cls.__name__)
    assert SOLVERS["qp"].enforces_bounds and not SOLVERS["min_norm"].enforces_bounds


def test_every_status_reported_is_documented() -> None:
    assert {"ok", "damped", "constrained", "regularized", "recovered", "clipped", "relaxed"} == set(STATUSES)


@pytest.mark.parametrize(
    ("J", "b", "match"),
    [
        (np.zeros((6, NV)), np.zeros(5), "b"),
        (np.zeros(NV), np.zeros(6), "J"),
        (np.full((6, NV), np.nan), np.zeros(6), "J"),
        (np.zeros((6, NV)), [0, 0, 0, 0, 0, np.inf], "b"),
    ],
)
def test_problem_record_refuses_bad_arrays(J: object, b: object, match: str) -> None:
    with pytest.raises(InvalidArrayError, match=match):
        VelocityProblem(J, b)
