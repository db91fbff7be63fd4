"""The compiled kernels, through their typed wrappers, against independent numpy references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.core.angles import angle_rows_array, wrap, wrap_angle, wrapped_difference
from dualmm.core.bounds import VelocityBounds, bounds_violation
from dualmm.core.lie import configuration_error
from dualmm.errors import InvalidArrayError, SingularFormationError, SingularTaskError
from dualmm.solvers import _kernels as kernels
from dualmm.solvers.base import right_inverse
from dualmm.solvers.problem import VelocityProblem
from dualmm.tasks import _formation_kernels as formation


def _random_task(rng: np.random.Generator, m: int = 6, nv: int = 11) -> tuple[np.ndarray, np.ndarray]:
    return rng.standard_normal((m, nv)), rng.standard_normal(m)


def test_gram_equals_weighted_product():
    rng = np.random.default_rng(0)
    J, _ = _random_task(rng)
    inverse = rng.uniform(0.2, 3.0, 11)
    np.testing.assert_allclose(kernels.gram(J=J), J @ J.T, rtol=1e-13, atol=1e-13)
    G = kernels.gram(J=J, weights_inverse=inverse)
    np.testing.assert_allclose(G, J @ np.diag(inverse) @ J.T, rtol=1e-13, atol=1e-13)


def test_right_inverse_cholesky_matches_the_weighted_minimum_norm_closed_form():
    rng = np.random.default_rng(1)
    for _ in range(20):
        J, b = _random_task(rng)
        inverse = rng.uniform(0.2, 3.0, 11)
        v0 = rng.standard_normal(11)
        M_inv = np.diag(inverse)
        G = J @ M_inv @ J.T
        expected = v0 + M_inv @ J.T @ np.linalg.solve(G, b - J @ v0)
        v = kernels.right_inverse(J=J, G=G, b=b, weights_inverse=inverse, secondary=v0)
        np.testing.assert_allclose(v, expected, rtol=1e-10, atol=1e-12)
        v = kernels.right_inverse(J=J, G=J @ J.T, b=b)
        np.testing.assert_allclose(v, np.linalg.pinv(J) @ b, rtol=1e-10, atol=1e-12)


def test_right_inverse_of_an_indefinite_gram_is_refused_as_singular():
    """One right-inverse path: a Gram matrix that is not numerically positive definite has no
    Cholesky factor, and the solvers call the task singular instead of solving it another way."""
    rng = np.random.default_rng(2)
    J, b = _random_task(rng)
    Q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    # eigenvalues 1 … 1e-3 and one of −1e-15: round-off made the Gram matrix indefinite
    G = Q @ np.diag([1.0, 0.5, 0.1, 0.01, 1e-3, -1e-15]) @ Q.T
    G = 0.5 * (G + G.T)
    assert kernels.right_inverse(J=J, G=G, b=b) is None
    with pytest.raises(SingularTaskError, match="positive definite"):
        right_inverse(VelocityProblem(J, b, secondary=rng.standard_normal(11)), G)


def test_smallest_singular_value_matches_the_svd_and_clamps_at_zero():
    rng = np.random.default_rng(3)
    for _ in range(20):
        J, _ = _random_task(rng)
        J[5] = J[4] + 1e-4 * rng.standard_normal(11)  # ill-conditioned
        sigma = np.linalg.svd(J, compute_uv=False)
        # through the Gram matrix σ_min² is resolved to round-off of σ_max² (DEFAULT_SINGULAR_THRESHOLD)
        got = kernels.smallest_singular_value(G=J @ J.T)
        assert got**2 == pytest.approx(sigma[-1] ** 2, abs=1e-14 * sigma[0] ** 2)
    assert kernels.smallest_singular_value(G=-1e-14 * np.eye(6)) == 0.0


def test_minimum_norm_solves_when_regular_and_reports_singular_below_threshold():
    rng = np.random.default_rng(4)
    J, b = _random_task(rng)
    v, sigma = kernels.minimum_norm(J=J, b=b, threshold=1e-6)
    assert sigma == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1], rel=1e-10)
    np.testing.assert_allclose(v, np.linalg.pinv(J) @ b, rtol=1e-10, atol=1e-12)
    J[5] = J[4]  # rank 5
    v, sigma = kernels.minimum_norm(J=J, b=b, threshold=1e-6)
    assert v is None and sigma < 1e-6


def test_least_squares_cost_matches_the_expanded_quadratic():
    rng = np.random.default_rng(5)
    J, b = _random_task(rng)
    weights, v0, epsilon = rng.uniform(0.5, 2.0, 11), rng.standard_normal(11), 1e-3
    H, f = kernels.least_squares_cost(J=J, b=b, epsilon=epsilon, weights=weights, secondary=v0)
    np.testing.assert_allclose(H, J.T @ J + epsilon * np.diag(weights), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(f, -J.T @ b - epsilon * weights * v0, rtol=1e-13, atol=1e-13)
    # ½vᵀHv + fᵀv and ½(‖Jv − b‖² + ε‖v − v0‖²_M) differ by a constant
    v1, v2 = rng.standard_normal(11), rng.standard_normal(11)

    def quadratic(v):
        return 0.5 * v @ H @ v + f @ v

    def cost(v):
        return 0.5 * (np.sum((J @ v - b) ** 2) + epsilon * np.sum(weights * (v - v0) ** 2))

    assert quadratic(v1) - quadratic(v2) == pytest.approx(cost(v1) - cost(v2), rel=1e-12)
    H, f = kernels.least_squares_cost(J=J, b=b, epsilon=epsilon)
    np.testing.assert_allclose(H, J.T @ J + epsilon * np.eye(11), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(f, -J.T @ b, rtol=1e-13, atol=1e-13)


def test_residual_norm_and_stack_bounds_match_numpy():
    rng = np.random.default_rng(6)
    J, b = _random_task(rng)
    v = rng.standard_normal(11)
    assert kernels.residual_norm(J=J, v=v, b=b) == pytest.approx(np.linalg.norm(J @ v - b), rel=1e-13)
    lower, upper, linear_lower, linear_upper = (rng.standard_normal(n) for n in (11, 11, 4, 4))
    stacked_lower, stacked_upper = kernels.stack_bounds(
        lower=lower, upper=upper, linear_lower=linear_lower, linear_upper=linear_upper
    )
    np.testing.assert_array_equal(stacked_lower, np.concatenate((lower, linear_lower)))
    np.testing.assert_array_equal(stacked_upper, np.concatenate((upper, linear_upper)))


def test_bounds_violation_matches_the_numpy_formula():
    rng = np.random.default_rng(7)
    for trial in range(200):
        lower = -rng.uniform(0.1, 1.0, 11)
        upper = rng.uniform(0.1, 1.0, 11)
        A = rng.standard_normal((4, 11))
        linear_lower, linear_upper = -rng.uniform(0.1, 2.0, 4), rng.uniform(0.1, 2.0, 4)
        if trial % 3 == 0:  # one-sided rows
            linear_lower[0], linear_upper[1] = -np.inf, np.inf
        bounds = VelocityBounds(lower, upper, A, linear_lower, linear_upper)
        v = rng.uniform(-1.2, 1.2, 11) * (0.5 if trial % 2 else 1.0)
        Av = A @ v
        expected = max(
            0.0,
            np.max(lower - v),
            np.max(v - upper),
            np.max(linear_lower - Av),
            np.max(Av - linear_upper),
        )
        assert bounds_violation(bounds, v) == pytest.approx(expected, rel=1e-12, abs=1e-14)
    v[3] = np.nan
    assert math.isnan(bounds_violation(bounds, v))


def test_bounds_violation_is_zero_exactly_on_the_boundary():
    linear = np.ones(3)
    bounds = VelocityBounds(-np.ones(3), np.ones(3), np.eye(3), -linear, linear)
    v = np.array([1.0, -1.0, 0.5])
    assert bounds_violation(bounds, v) == 0.0
    v[0] = np.nextafter(1.0, 2.0)
    assert bounds_violation(bounds, v) > 0.0


def test_configuration_error_finds_non_finite_entries_and_broken_unit_pairs():
    pairs = np.array([2, 7], dtype=np.int64)
    q = np.zeros(10)
    q[2], q[3] = math.cos(0.3), math.sin(0.3)
    q[7], q[8] = math.cos(-2.0), math.sin(-2.0)
    assert configuration_error(q, pairs, 1e-6) == (0, 0)
    bad = q.copy()
    bad[7:9] *= 1.0 + 1e-5  # |cos² + sin² − 1| ≈ 2e-5 > 1e-6
    assert configuration_error(bad, pairs, 1e-6) == (2, 7)
    assert configuration_error(bad, pairs, 1e-4) == (0, 0)
    for value in (np.nan, np.inf, -np.inf):
        bad = q.copy()
        bad[5] = value
        assert configuration_error(bad, pairs, 1e-6) == (1, 5)


def test_wrap_matches_the_closed_form_and_the_interval():
    rng = np.random.default_rng(8)
    angles = np.concatenate((rng.uniform(-50.0, 50.0, 1000), [math.pi, -math.pi, 0.0, 3 * math.pi]))
    wrapped = wrap_angle(angles)
    np.testing.assert_array_equal(wrapped, np.pi - np.mod(np.pi - angles, 2.0 * np.pi))
    assert np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)
    turns = (angles - wrapped) / (2.0 * math.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)
    assert wrap(-math.pi) == math.pi
    a, b = rng.uniform(-10.0, 10.0, (5, 7)), rng.uniform(-10.0, 10.0, (5, 7))
    expected = a - b
    expected[:, [1, 4]] = np.pi - np.mod(np.pi - expected[:, [1, 4]], 2.0 * np.pi)
    np.testing.assert_array_equal(wrapped_difference(a, b, angle_rows_array((1, 4))), expected)
    with pytest.raises(InvalidArrayError, match="rows"):
        wrapped_difference(a[:, :4], b[:, :4], angle_rows_array((1, 4)))


def test_task_velocity_matches_eq_10_in_numpy():
    rng = np.random.default_rng(9)
    h, hd_now, hd_next = (rng.uniform(-4.0, 4.0, 6) for _ in range(3))
    period, gains = 0.05, rng.uniform(0.1, 0.9, 6)

    def difference(a, c):
        e = a - c
        e[4:] = np.pi - np.mod(np.pi - e[4:], 2.0 * np.pi)
        return e

    expected = difference(hd_next, h) / period - gains / period * difference(hd_now, h)
    problem = NumericalMethodsController(period, gains).build(
        h, rng.standard_normal((6, 11)), hd_now, hd_next
    )
    np.testing.assert_allclose(problem.b, expected, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("angles", ["spherical", "paper"])
def test_formation_kernels_batched_equal_one_at_a_time_and_numpy(angles):
    rng = np.random.default_rng(10 + (angles == "paper"))
    n, nv = 50, 11
    P1 = rng.uniform(-1.0, 1.0, (n, 3))
    P2 = P1 + rng.uniform(0.2, 1.0, (n, 3)) * rng.choice([-1.0, 1.0], (n, 3))
    J1, J2 = rng.standard_normal((n, 3, nv)), rng.standard_normal((n, 3, nv))
    H, J = formation.formation_task_batch(P1=P1, P2=P2, J1=J1, J2=J2, angles=angles)
    np.testing.assert_array_equal(formation.formation_values(P1=P1, P2=P2, angles=angles), H)
    R = P2 - P1
    grad = formation.shape_gradients(R=R, angles=angles)
    for k in range(n):
        h, Jk = formation.formation_task_one(p1=P1[k], p2=P2[k], J1=J1[k], J2=J2[k], angles=angles)
        np.testing.assert_array_equal(h, H[k])
        np.testing.assert_array_equal(Jk, J[k])
        rx, ry, rz = R[k]
        theta = math.atan2(rz, math.hypot(rx, ry)) if angles == "spherical" else math.atan2(rz, rx)
        expected = [*(0.5 * (P1[k] + P2[k])), np.linalg.norm(R[k]), theta, math.atan2(ry, rx)]
        np.testing.assert_allclose(H[k], expected, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(J[k, :3], 0.5 * (J1[k] + J2[k]), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(J[k, 3:], grad[k] @ (J2[k] - J1[k]), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("angles", ["spherical", "paper"])
def test_shape_gradient_matches_central_differences(angles):
    rng = np.random.default_rng(20 + (angles == "paper"))
    R = rng.uniform(0.2, 1.0, (20, 3)) * rng.choice([-1.0, 1.0], (20, 3))
    grad = formation.shape_gradients(R=R, angles=angles)
    step = 1e-6
    for k in range(20):
        numeric = np.empty((3, 3))
        for j in range(3):
            plus, minus = R[k : k + 1].copy(), R[k : k + 1].copy()
            plus[0, j] += step
            minus[0, j] -= step
            h_plus = formation.formation_values(P1=np.zeros((1, 3)), P2=plus, angles=angles)
            h_minus = formation.formation_values(P1=np.zeros((1, 3)), P2=minus, angles=angles)
            numeric[:, j] = (h_plus[0, 3:] - h_minus[0, 3:]) / (2 * step)
        np.testing.assert_allclose(grad[k], numeric, rtol=1e-6, atol=1e-7)


def test_formation_task_reports_the_first_singularity_of_the_batch():
    P1 = np.zeros((2, 3))
    P2 = np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.5]])  # the second segment vertical
    J1 = J2 = np.zeros((2, 3, 11))
    with pytest.raises(SingularFormationError, match="vertical") as info:
        formation.formation_task_batch(P1=P1, P2=P2, J1=J1, J2=J2, angles="spherical")
    assert "sine to the z axis 0 " in str(info.value)
    P2[1] = [1e-8, 0.0, 0.0]  # too close (checked before vertical)
    with pytest.raises(SingularFormationError, match="1e-08 m apart"):
        formation.formation_task_batch(P1=P1, P2=P2, J1=J1, J2=J2, angles="spherical")


def test_certified_regularity_never_passes_a_singular_gram_and_passes_a_regular_one():
    from dualmm.solvers._kernels import certainly_regular, cholesky

    rng = np.random.default_rng(11)
    L = np.empty((6, 6))
    for _ in range(300):
        Qm, _ = np.linalg.qr(rng.standard_normal((6, 6)))
        eigenvalues = 10.0 ** rng.uniform(-14, 1, 6)
        G = Qm @ np.diag(eigenvalues) @ Qm.T
        G = 0.5 * (G + G.T)
        if not cholesky(G, L):
            continue
        np.testing.assert_allclose(L @ L.T, G, rtol=1e-10, atol=1e-12 * eigenvalues.max())
        for threshold in (1e-6, 1e-3, 1e-1):
            if certainly_regular(L, threshold, np.empty(6)):  # a proof: σ_min = √λ_min ≥ threshold
                assert np.sqrt(eigenvalues.min()) >= threshold * (1 - 1e-9)
            if np.sqrt(eigenvalues.min()) >= 3 * threshold:  # λ_min ≥ 9 thr² ≥ 6 thr² ⇒ trace(G⁻¹) ≤ 1/thr²
                assert certainly_regular(L, threshold, np.empty(6))


def test_the_mean_eigenvalue_floor_is_a_lower_bound_of_lambda_min_and_tight_when_conditioned():
    """det G ((m − 1)/trace G)^(m−1) ≤ λ_min (AM–GM on the others) for every size m and conditioning,
    against LAPACK's eigenvalues; equal to λ_min when the m − 1 others are equal and λ_min ≪ them."""
    from dualmm.solvers._kernels import cholesky, mean_eigenvalue_floor

    rng = np.random.default_rng(12)
    for m in range(1, 7):
        L = np.empty((m, m))
        for _ in range(100):
            Qm, _ = np.linalg.qr(rng.standard_normal((m, m)))
            eigenvalues = 10.0 ** rng.uniform(-10, 2, m)
            G = Qm @ np.diag(eigenvalues) @ Qm.T
            G = 0.5 * (G + G.T)
            if not cholesky(G, L):
                continue
            floor = mean_eigenvalue_floor(L)
            assert 0.0 < floor <= np.linalg.eigvalsh(G)[0] * (1 + 1e-8) + 1e-15 * eigenvalues.max()
    others = np.array([1e-6, 2.0, 2.0, 2.0, 2.0, 2.0])  # λ_min tiny, the others equal: the floor is tight
    L = np.empty((6, 6))
    assert cholesky(np.diag(others), L)
    np.testing.assert_allclose(mean_eigenvalue_floor(L), 1e-6 * (10.0 / (10.0 + 1e-6)) ** 5, rtol=1e-12)
