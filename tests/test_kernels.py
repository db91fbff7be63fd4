"""The compiled kernels of dualmm._kernels against independent numpy references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmm import _kernels
from dualmm.solvers.base import right_inverse
from dualmm.solvers.problem import VelocityProblem

NONE = np.ones(0)  # the kernels' placeholder for "no weights" / "no secondary"


def _random_task(rng: np.random.Generator, m: int = 6, nv: int = 11) -> tuple[np.ndarray, np.ndarray]:
    return rng.standard_normal((m, nv)), rng.standard_normal(m)


def test_gram_equals_weighted_product():
    rng = np.random.default_rng(0)
    J, _ = _random_task(rng)
    inverse = rng.uniform(0.2, 3.0, 11)
    G = np.empty((6, 6))
    _kernels.gram(J, NONE, False, G)
    np.testing.assert_allclose(G, J @ J.T, rtol=1e-13, atol=1e-13)
    _kernels.gram(J, inverse, True, G)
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
        v = np.empty(11)
        assert _kernels.right_inverse(J, G, b, inverse, True, v0, True, v)
        np.testing.assert_allclose(v, expected, rtol=1e-10, atol=1e-12)
        assert _kernels.right_inverse(J, J @ J.T, b, NONE, False, NONE, False, v)
        np.testing.assert_allclose(v, np.linalg.pinv(J) @ b, rtol=1e-10, atol=1e-12)


def test_right_inverse_reports_an_indefinite_gram_and_the_solver_falls_back_to_lu():
    rng = np.random.default_rng(2)
    J, b = _random_task(rng)
    Q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    # eigenvalues 1 … 1e-3 and one of −1e-15: round-off made the Gram matrix indefinite
    G = Q @ np.diag([1.0, 0.5, 0.1, 0.01, 1e-3, -1e-15]) @ Q.T
    G = 0.5 * (G + G.T)
    v = np.full(11, 7.0)
    assert not _kernels.right_inverse(J, G, b, NONE, False, NONE, False, v)
    np.testing.assert_array_equal(v, np.full(11, 7.0))  # untouched
    v0 = rng.standard_normal(11)
    problem = VelocityProblem(J, b, secondary=v0)
    expected = v0 + J.T @ np.linalg.solve(G, b - J @ v0)  # numpy's LU solve
    np.testing.assert_allclose(right_inverse(problem, G), expected, rtol=1e-9, atol=1e-9)


def test_smallest_singular_value_matches_the_svd_and_clamps_at_zero():
    rng = np.random.default_rng(3)
    for _ in range(20):
        J, _ = _random_task(rng)
        J[5] = J[4] + 1e-4 * rng.standard_normal(11)  # ill-conditioned
        sigma = np.linalg.svd(J, compute_uv=False)
        # through the Gram matrix σ_min² is resolved to round-off of σ_max² (DEFAULT_SINGULAR_THRESHOLD)
        got = _kernels.smallest_singular_value(J @ J.T)
        assert got**2 == pytest.approx(sigma[-1] ** 2, abs=1e-14 * sigma[0] ** 2)
    negative = -1e-14 * np.eye(6)
    assert _kernels.smallest_singular_value(negative) == 0.0


def test_minimum_norm_solves_when_regular_and_reports_singular_below_threshold():
    rng = np.random.default_rng(4)
    J, b = _random_task(rng)
    G, v = np.empty((6, 6)), np.empty(11)
    sigma, code = _kernels.minimum_norm(J, b, NONE, False, NONE, False, 1e-6, G, v)
    assert code == _kernels.SOLVED
    assert sigma == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1], rel=1e-10)
    np.testing.assert_allclose(v, np.linalg.pinv(J) @ b, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(G, J @ J.T, rtol=1e-13, atol=1e-13)
    J[5] = J[4]  # rank 5
    v[:] = 7.0
    sigma, code = _kernels.minimum_norm(J, b, NONE, False, NONE, False, 1e-6, G, v)
    assert code == _kernels.SINGULAR
    assert sigma < 1e-6
    np.testing.assert_array_equal(v, np.full(11, 7.0))


def test_least_squares_cost_matches_the_expanded_quadratic():
    rng = np.random.default_rng(5)
    J, b = _random_task(rng)
    weights, v0, epsilon = rng.uniform(0.5, 2.0, 11), rng.standard_normal(11), 1e-3
    H, f = np.empty((11, 11)), np.empty(11)
    _kernels.least_squares_cost(J, b, epsilon, weights, True, v0, True, H, f)
    np.testing.assert_allclose(H, J.T @ J + epsilon * np.diag(weights), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(f, -J.T @ b - epsilon * weights * v0, rtol=1e-13, atol=1e-13)
    # ½vᵀHv + fᵀv and ½(‖Jv − b‖² + ε‖v − v0‖²_M) differ by a constant
    v1, v2 = rng.standard_normal(11), rng.standard_normal(11)

    def quadratic(v):
        return 0.5 * v @ H @ v + f @ v

    def cost(v):
        return 0.5 * (np.sum((J @ v - b) ** 2) + epsilon * np.sum(weights * (v - v0) ** 2))

    assert quadratic(v1) - quadratic(v2) == pytest.approx(cost(v1) - cost(v2), rel=1e-12)
    _kernels.least_squares_cost(J, b, epsilon, NONE, False, NONE, False, H, f)
    np.testing.assert_allclose(H, J.T @ J + epsilon * np.eye(11), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(f, -J.T @ b, rtol=1e-13, atol=1e-13)


def test_residual_norm_and_stack_bounds_match_numpy():
    rng = np.random.default_rng(6)
    J, b = _random_task(rng)
    v = rng.standard_normal(11)
    assert _kernels.residual_norm(J, v, b) == pytest.approx(np.linalg.norm(J @ v - b), rel=1e-13)
    lower, upper, linear_lower, linear_upper = (rng.standard_normal(n) for n in (11, 11, 4, 4))
    stacked_lower, stacked_upper = np.empty(15), np.empty(15)
    _kernels.stack_bounds(lower, upper, linear_lower, linear_upper, stacked_lower, stacked_upper)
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
        v = rng.uniform(-1.2, 1.2, 11) * (0.5 if trial % 2 else 1.0)
        Av = A @ v
        expected = max(
            0.0,
            np.max(lower - v),
            np.max(v - upper),
            np.max(linear_lower - Av),
            np.max(Av - linear_upper),
        )
        got = _kernels.bounds_violation(v, lower, upper, A, linear_lower, linear_upper)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-14)
    v[3] = np.nan
    assert math.isnan(_kernels.bounds_violation(v, lower, upper, A, linear_lower, linear_upper))


def test_bounds_violation_is_zero_exactly_on_the_boundary():
    lower, upper = -np.ones(3), np.ones(3)
    A, linear = np.eye(3), np.ones(3)
    v = np.array([1.0, -1.0, 0.5])
    assert _kernels.bounds_violation(v, lower, upper, A, -linear, linear) == 0.0
    v[0] = np.nextafter(1.0, 2.0)
    assert _kernels.bounds_violation(v, lower, upper, A, -linear, linear) > 0.0


def test_configuration_error_finds_non_finite_entries_and_broken_unit_pairs():
    pairs = np.array([2, 7], dtype=np.int64)
    q = np.zeros(10)
    q[2], q[3] = math.cos(0.3), math.sin(0.3)
    q[7], q[8] = math.cos(-2.0), math.sin(-2.0)
    assert _kernels.configuration_error(q, pairs, 1e-6) == -1
    bad = q.copy()
    bad[7:9] *= 1.0 + 1e-5  # |cos² + sin² − 1| ≈ 2e-5 > 1e-6
    assert _kernels.configuration_error(bad, pairs, 1e-6) == 1
    assert _kernels.configuration_error(bad, pairs, 1e-4) == -1
    for value in (np.nan, np.inf, -np.inf):
        bad = q.copy()
        bad[5] = value
        assert _kernels.configuration_error(bad, pairs, 1e-6) == -2


def test_wrap_matches_the_closed_form_and_the_interval():
    rng = np.random.default_rng(8)
    angles = np.concatenate((rng.uniform(-50.0, 50.0, 1000), [math.pi, -math.pi, 0.0, 3 * math.pi]))
    wrapped = np.empty_like(angles)
    _kernels.wrap_all(angles, wrapped)
    np.testing.assert_array_equal(wrapped, np.pi - np.mod(np.pi - angles, 2.0 * np.pi))
    assert np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)
    turns = (angles - wrapped) / (2.0 * math.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)
    assert _kernels.wrap(-math.pi) == math.pi
    rows = rng.uniform(-10.0, 10.0, (5, 6))
    expected = rows.copy()
    expected[:, 4:6] = np.pi - np.mod(np.pi - rows[:, 4:6], 2.0 * np.pi)
    _kernels.wrap_columns(rows, 4, 6)
    np.testing.assert_array_equal(rows, expected)


def test_task_velocity_matches_eq_10_in_numpy():
    rng = np.random.default_rng(9)
    h, hd_now, hd_next = (rng.uniform(-4.0, 4.0, 6) for _ in range(3))
    period, gains = 0.05, rng.uniform(0.1, 0.9, 6)

    def difference(a, c):
        e = a - c
        e[4:] = np.pi - np.mod(np.pi - e[4:], 2.0 * np.pi)
        return e

    expected = difference(hd_next, h) / period - gains / period * difference(hd_now, h)
    b, J = np.empty(6), rng.standard_normal((6, 11))
    assert _kernels.task_velocity(J, h, hd_now, hd_next, 4, 6, period, gains / period, b)
    np.testing.assert_allclose(b, expected, rtol=1e-13, atol=1e-12)
    J[3, 7] = np.inf
    assert not _kernels.task_velocity(J, h, hd_now, hd_next, 4, 6, period, gains / period, b)
    J[3, 7] = 0.0
    h[2] = np.nan
    assert not _kernels.task_velocity(J, h, hd_now, hd_next, 4, 6, period, gains / period, b)


@pytest.mark.parametrize("convention", [_kernels.SPHERICAL, _kernels.PAPER])
def test_formation_kernels_batched_equal_one_at_a_time_and_numpy(convention):
    rng = np.random.default_rng(10 + convention)
    n, nv = 50, 11
    P1 = rng.uniform(-1.0, 1.0, (n, 3))
    P2 = P1 + rng.uniform(0.2, 1.0, (n, 3)) * rng.choice([-1.0, 1.0], (n, 3))
    J1, J2 = rng.standard_normal((n, 3, nv)), rng.standard_normal((n, 3, nv))
    H, J = np.empty((n, 6)), np.empty((n, 6, nv))
    code, _ = _kernels.formation_task(P1, P2, J1, J2, convention, 1e-3, 1e-3, H, J)
    assert code == _kernels.REGULAR
    coordinates = np.empty((n, 6))
    _kernels.formation_coordinates(P1, P2, convention, coordinates)
    np.testing.assert_array_equal(coordinates, H)
    R = P2 - P1
    grad = np.empty((n, 3, 3))
    _kernels.shape_gradient(R, convention, 1e-3, 1e-3, grad)
    h, Jk = np.empty(6), np.empty((6, nv))
    for k in range(n):
        _kernels.formation_task_one(P1[k], P2[k], J1[k], J2[k], convention, 1e-3, 1e-3, h, Jk)
        np.testing.assert_array_equal(h, H[k])
        np.testing.assert_array_equal(Jk, J[k])
        rx, ry, rz = R[k]
        theta = math.atan2(rz, math.hypot(rx, ry)) if convention == _kernels.SPHERICAL else math.atan2(rz, rx)
        expected = [*(0.5 * (P1[k] + P2[k])), np.linalg.norm(R[k]), theta, math.atan2(ry, rx)]
        np.testing.assert_allclose(H[k], expected, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(J[k, :3], 0.5 * (J1[k] + J2[k]), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(J[k, 3:], grad[k] @ (J2[k] - J1[k]), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("convention", [_kernels.SPHERICAL, _kernels.PAPER])
def test_shape_gradient_matches_central_differences(convention):
    rng = np.random.default_rng(20 + convention)
    R = rng.uniform(0.2, 1.0, (20, 3)) * rng.choice([-1.0, 1.0], (20, 3))
    grad = np.empty((20, 3, 3))
    _kernels.shape_gradient(R, convention, 1e-3, 1e-3, grad)
    step = 1e-6
    for k in range(20):
        numeric = np.empty((3, 3))
        for j in range(3):
            plus, minus = R[k : k + 1].copy(), R[k : k + 1].copy()
            plus[0, j] += step
            minus[0, j] -= step
            h_plus, h_minus = np.empty((1, 6)), np.empty((1, 6))
            _kernels.formation_coordinates(np.zeros((1, 3)), plus, convention, h_plus)
            _kernels.formation_coordinates(np.zeros((1, 3)), minus, convention, h_minus)
            numeric[:, j] = (h_plus[0, 3:] - h_minus[0, 3:]) / (2 * step)
        np.testing.assert_allclose(grad[k], numeric, rtol=1e-6, atol=1e-7)


def test_formation_task_reports_the_first_singularity_code():
    P1 = np.zeros((2, 3))
    P2 = np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.5]])  # the second segment vertical
    J1 = J2 = np.zeros((2, 3, 11))
    H, J = np.empty((2, 6)), np.empty((2, 6, 11))
    code, value = _kernels.formation_task(P1, P2, J1, J2, _kernels.SPHERICAL, 1e-3, 1e-3, H, J)
    assert code == _kernels.VERTICAL
    assert value == 0.0
    P2[1] = [1e-4, 0.0, 0.0]  # too close (checked before vertical)
    code, value = _kernels.formation_task(P1, P2, J1, J2, _kernels.SPHERICAL, 1e-3, 1e-3, H, J)
    assert code == _kernels.TOO_CLOSE
    assert value == pytest.approx(1e-4)
