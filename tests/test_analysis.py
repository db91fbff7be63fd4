"""The notebooks' analysis (dualmm.analysis): its numbers against independent references."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

import dualmm.analysis as analysis
from dualmm.analysis.analytic import AnalyticModel
from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import InvalidArrayError, InvalidParameterError
from dualmm.kinematics.configuration import Configuration
from dualmm.loop.simulation import simulate
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import circle, paper

CONVENTIONS = ("spherical", "paper")


# --- Jacobians -------------------------------------------------------------------------------------


@pytest.mark.parametrize("angles", CONVENTIONS)
def test_finite_difference_jacobian_matches_the_hand_derived_model(robot, configurations, angles):
    task = FormationTask(robot, angles)
    _, J_analytic = AnalyticModel.from_urdf().task_batch(configurations, angles)
    for q, J_ref in zip(configurations[:15], J_analytic):
        J_fd = analysis.finite_difference_jacobian(task, Configuration(robot, q))
        np.testing.assert_allclose(J_fd, J_ref, rtol=0, atol=1e-7)


def test_finite_difference_jacobian_error_shrinks_as_the_step_squared(robot, configurations):
    """Central differences: J_fd − J = O(ε²) until round-off (~1e-16/ε) takes over."""
    task, configuration = FormationTask(robot), Configuration(robot, configurations[0])
    _, J = task.compute(configuration)
    errors = [
        np.abs(analysis.finite_difference_jacobian(task, configuration, step) - J).max()
        for step in (1e-2, 1e-3)
    ]
    assert errors[1] < errors[0] / 50.0  # ratio 100 for a pure ε² term


def test_finite_difference_jacobian_rejects_a_bad_step(robot):
    with pytest.raises(InvalidParameterError, match="step"):
        analysis.finite_difference_jacobian(FormationTask(robot), Configuration(robot, robot.home), step=0.0)


@pytest.mark.parametrize("angles", CONVENTIONS)
def test_jacobian_comparison_reports_round_off_for_pinocchio_and_fd_error_for_differences(
    robot, configurations, angles
):
    comparison = analysis.compare_task_jacobians(robot, configurations, angles)
    assert comparison.pinocchio_vs_analytic.shape == (len(configurations),)
    assert np.all(comparison.pinocchio_vs_analytic <= 1e-12 * np.maximum(1.0, comparison.jacobian_scale))
    # central differences with ε = 1e-6: error well above round-off, well below 1e-6
    assert np.all(comparison.pinocchio_vs_finite_difference < 1e-6)
    assert np.median(comparison.pinocchio_vs_finite_difference) > 1e-13
    table = comparison.table()
    assert table["Pinocchio vs analytic"]["max"] == pytest.approx(comparison.pinocchio_vs_analytic.max())


def test_jacobian_comparison_detects_a_wrong_analytic_model(robot, configurations):
    model = AnalyticModel.from_urdf()
    longer = dataclasses.replace(model, lengths=model.lengths + np.array([0.0, 0.0, 0.0, 0.01]))
    comparison = analysis.compare_task_jacobians(robot, configurations[:10], analytic=longer)
    assert np.all(comparison.pinocchio_vs_analytic > 1e-4)


def test_literal_centroid_formula_has_rank_four_and_matches_its_finite_differences(robot, configurations):
    def literal(q):  # Eq. (3) as printed: θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) of the centroid
        p1, p2 = robot.tool_positions(q)
        c = 0.5 * (p1 + p2)
        return np.array([*c, np.linalg.norm(p2 - p1), np.arctan(c[2] / c[0]), np.arctan(c[1] / c[0])])

    for q in configurations[:15]:
        h, J = analysis.literal_centroid_task(robot, q)
        np.testing.assert_allclose(np.tan(h[4:]), np.tan(literal(q)[4:]), rtol=1e-12)
        J_fd = analysis.finite_difference_jacobian(
            analysis.LiteralCentroidTask(robot), Configuration(robot, q)
        )
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-6)
        sigma = np.linalg.svd(J, compute_uv=False)
        assert sigma[3] > 1e-3 * sigma[0]
        assert sigma[4] < 1e-12 * sigma[0]


def test_task_singular_values_match_numpy_and_separate_the_conventions(robot, configurations):
    values = analysis.task_singular_values(robot, configurations[:10])
    assert set(values) == {"spherical", "paper", analysis.LITERAL}
    for convention in CONVENTIONS:
        for q, sigma in zip(configurations[:10], values[convention]):
            expected = np.linalg.svd(Formation(robot, convention).task(q)[1], compute_uv=False)
            np.testing.assert_allclose(sigma, expected, rtol=1e-12)
    assert np.all(values[analysis.LITERAL][:, 4:] < 1e-12)


def test_task_sigma_min_is_nan_where_the_formation_is_refused(robot):
    across = robot.configuration(psi=math.pi / 2)  # home arms: r along the world Y axis
    sigma = analysis.task_sigma_min(robot, [robot.home, across], "paper")
    assert math.isnan(sigma[1])
    expected = np.linalg.svd(Formation(robot, "paper").task(robot.home)[1], compute_uv=False)[-1]
    assert sigma[0] == pytest.approx(expected, rel=1e-12)
    assert np.all(np.isfinite(analysis.task_sigma_min(robot, [robot.home, across], "spherical")))


# --- singular sets of the angle conventions ---------------------------------------------------------


def test_spherical_conditioning_is_the_cosine_of_the_elevation():
    rng = np.random.default_rng(32)
    r = rng.normal(size=(200, 3)) * rng.uniform(0.1, 3.0, size=(200, 1))
    cos_elevation = np.hypot(r[:, 0], r[:, 1]) / np.linalg.norm(r, axis=1)
    np.testing.assert_allclose(analysis.shape_conditioning(r, "spherical"), cos_elevation, rtol=1e-10)


def test_paper_conditioning_vanishes_on_the_circle_rx_zero_and_is_one_along_x():
    rng = np.random.default_rng(33)
    on_circle = np.column_stack([np.zeros(50), rng.normal(size=(50, 2))])
    np.testing.assert_allclose(analysis.shape_conditioning(on_circle, "paper"), 0.0, atol=1e-12)
    assert analysis.shape_conditioning([0.7, 0.0, 0.0], "paper") == pytest.approx(1.0, rel=1e-12)
    generic = rng.normal(size=(20, 3))
    np.testing.assert_allclose(  # depends on the direction only
        analysis.shape_conditioning(generic, "paper"), analysis.shape_conditioning(5.0 * generic, "paper")
    )


def test_shape_conditioning_is_zero_where_the_formation_refuses_the_direction():
    assert analysis.shape_conditioning([0.0, 0.0, 1.0], "spherical") == 0.0
    assert analysis.shape_conditioning([0.0, 1.0, 0.0], "paper") == 0.0
    with pytest.raises(InvalidArrayError):
        analysis.shape_conditioning([1.0, 0.0], "paper")


def test_conditioning_map_samples_cell_centres_of_the_sphere():
    azimuth, elevation, values = analysis.shape_conditioning_map("spherical", n_azimuth=36, n_elevation=18)
    assert values.shape == (18, 36)
    np.testing.assert_allclose(azimuth[[0, -1]], [-175.0, 175.0])
    np.testing.assert_allclose(elevation[[0, -1]], [-85.0, 85.0])
    np.testing.assert_allclose(values, np.cos(np.radians(elevation))[:, None] * np.ones(36), rtol=1e-10)
    with pytest.raises(InvalidParameterError, match="n_azimuth"):
        analysis.shape_conditioning_map("paper", n_azimuth=1)


# --- the contraction e(k+1) = W e(k) --------------------------------------------------------------------


def test_linear_plant_error_is_exactly_the_geometric_sequence_of_eq_14(robot):
    h0 = Formation(robot).coordinates(robot.home)
    gains = np.array([0.9, 0.8, 0.85, 0.7, 0.95, 0.6])
    controller = NumericalMethodsController(0.05, gains)
    t, e = analysis.linear_plant_errors(robot, controller, paper(h0), duration=2.0)
    assert t.shape == (41,) and e.shape == (41, 6)
    np.testing.assert_allclose(e, gains ** np.arange(41)[:, None] * e[0], rtol=0, atol=1e-12)
    assert np.all(analysis.contraction_residual(e, gains) < 1e-13)


def test_real_kinematics_break_the_contraction_by_a_small_amount(robot, paper_run):
    residual = analysis.contraction_residual(paper_run.e, 0.9)
    assert 1e-9 < residual.max() < 1e-4


def test_contraction_residual_wraps_the_angle_rows():
    e = np.zeros((3, 6))
    e[:, 5] = [math.pi - 0.01, 0.9 * (math.pi - 0.01) - 2 * math.pi, 0.0]
    residual = analysis.contraction_residual(e, 0.9)
    assert residual[0] == pytest.approx(0.0, abs=1e-12)  # e(1) − 0.9 e(0) = −2π in φ: 0 once wrapped
    assert residual[1] == pytest.approx(0.9 * abs(e[1, 5]), rel=1e-12)  # e(2) − 0.9 e(1), |·| < π


# --- solver comparisons ------------------------------------------------------------------------------


def test_limit_ratios_against_hand_computed_values():
    result = SimpleNamespace(
        v=np.array([[0.0, 0.0, 0.0, 1.0, -0.5], [0.0, 0.0, 0.0, -3.0, 0.25]]),
        joints=np.array([[0.5, 1.9], [-1.2, 0.0]]),
        wheels=np.array([[1.0, -2.0, 0.0, 0.0], [0.0, 0.0, 15.0, 0.0]]),
        limits={
            "lower": [-1.0, None],
            "upper": [1.0, None],
            "max_speed": [2.0, 1.0],
            "max_wheel_speed": 10.0,
        },
    )
    ratios = analysis.limit_ratios(result)
    np.testing.assert_allclose(ratios["joint_speed"], [0.5, 1.5])
    np.testing.assert_allclose(ratios["wheel_speed"], [0.2, 1.5])
    np.testing.assert_allclose(ratios["joint_position_margin"], [0.5, -0.2])
    result.limits["max_wheel_speed"] = None
    assert np.all(np.isnan(analysis.limit_ratios(result)["wheel_speed"]))


def test_motion_split_adds_up_to_the_centroid_velocity(robot, paper_run):
    from_platform, from_arms = analysis.motion_split(robot, paper_run)
    formation = Formation(robot)
    for k in range(0, len(paper_run.t), 10):
        J = formation.task(paper_run.q[k])[1]
        np.testing.assert_allclose(from_platform[k] + from_arms[k], J[:3] @ paper_run.v[k], atol=1e-12)
        np.testing.assert_allclose(from_platform[k], J[:3, :3] @ paper_run.v[k, :3], atol=1e-12)


def test_heavier_platform_weight_moves_the_work_to_the_arms(robot):
    h0 = Formation(robot).coordinates(robot.home)
    shares = []
    for weight in (0.1, 100.0):
        controller = NumericalMethodsController(
            0.05, 0.9, solver="weighted", weights=[weight] * 3 + [1.0] * 8
        )
        run = simulate(robot, controller, circle(h0, radius=0.2, period=10.0), duration=2.0)
        from_platform, from_arms = analysis.motion_split(robot, run)
        platform, arms = np.linalg.norm(from_platform, axis=1).sum(), np.linalg.norm(from_arms, axis=1).sum()
        shares.append(platform / (platform + arms))
    assert shares[0] > 0.9 > 0.5 > shares[1]


def test_path_split_integrates_the_applied_contributions(robot, paper_run):
    from_platform, from_arms = analysis.motion_split(robot, paper_run)
    platform, arms = analysis.path_split(robot, paper_run)
    period = paper_run.parameters["period"]
    assert platform == pytest.approx(np.linalg.norm(from_platform[:-1], axis=1).sum() * period, rel=1e-12)
    assert arms == pytest.approx(np.linalg.norm(from_arms[:-1], axis=1).sum() * period, rel=1e-12)
