"""The formation layer: h and the 6 × nv task Jacobian against Eq. (1)–(3) and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmm.analysis import finite_difference_jacobian
from dualmm.analysis.analytic import AnalyticModel
from dualmm.errors import InvalidParameterError, SingularFormationError
from dualmm.kinematics.configuration import Configuration
from dualmm.robots.examples import load_example_robot
from dualmm.tasks import FORMATION_ANGLE_ROWS, FORMATION_LABELS, FORMATION_UNITS, FormationTask, Task
from dualmm.tasks.formation import Formation, formation_coordinates, formation_gradients, task_difference

CONVENTIONS = ("spherical", "paper")


@pytest.mark.parametrize("angles", CONVENTIONS)
def test_task_jacobian_matches_the_analytic_model_to_1e12(robot, angles):
    rng = np.random.default_rng(11)
    analytic = AnalyticModel.from_urdf()
    formation = Formation(robot, angles)
    Q = np.array([robot.random_configuration(rng, position_range=3.0) for _ in range(500)])
    H, JJ = analytic.task_batch(Q, angles)
    for q, h_ref, J_ref in zip(Q, H, JJ):
        h, J = formation.task(q)
        # 1e-12 absolute, and relative where an entry is large (near a singular direction
        # the angle rows grow like 1/(d·sine): the paper convention reaches |J| ≈ 20 here)
        np.testing.assert_allclose(J, J_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(task_difference(h, h_ref), 0.0, atol=1e-12)


@pytest.mark.parametrize("angles", CONVENTIONS)
def test_task_jacobian_matches_finite_differences_on_the_manifold(robot, angles):
    rng = np.random.default_rng(12)
    formation, task = Formation(robot, angles), FormationTask(robot, angles)
    for _ in range(100):
        q = robot.random_configuration(rng)
        _, J = formation.task(q)  # the per-call API
        J_fd = finite_difference_jacobian(task, Configuration(robot, q))
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-6)


@pytest.mark.parametrize("angles", CONVENTIONS)
def test_formation_gradients_match_finite_differences_in_p(angles):
    rng = np.random.default_rng(13)
    for _ in range(100):
        p1, p2 = rng.normal(size=3), rng.normal(size=3)
        dh_dp1, dh_dp2 = formation_gradients(p1, p2, angles)
        for grad, which in ((dh_dp1, 0), (dh_dp2, 1)):
            numeric = np.empty((6, 3))
            for k in range(3):
                step = np.zeros(3)
                step[k] = 1e-6
                args_plus = (p1 + step, p2) if which == 0 else (p1, p2 + step)
                args_minus = (p1 - step, p2) if which == 0 else (p1, p2 - step)
                numeric[:, k] = (
                    task_difference(
                        formation_coordinates(*args_plus, angles), formation_coordinates(*args_minus, angles)
                    )
                    / 2e-6
                )
            np.testing.assert_allclose(grad, numeric, rtol=0, atol=1e-7)


def test_formation_coordinates_follow_their_definitions():
    p1, p2 = np.array([1.0, 2.0, 0.5]), np.array([0.0, 3.0, 1.5])
    r = p2 - p1
    h = formation_coordinates(p1, p2, "spherical")
    np.testing.assert_allclose(h[:3], [0.5, 2.5, 1.0], atol=1e-15)
    assert h[3] == pytest.approx(math.sqrt(3.0), abs=1e-15)
    assert h[4] == pytest.approx(math.atan2(1.0, math.sqrt(2.0)), abs=1e-15)
    assert h[5] == pytest.approx(3 * math.pi / 4, abs=1e-15)
    h_paper = formation_coordinates(p1, p2, "paper")
    assert h_paper[4] == pytest.approx(math.atan2(r[2], r[0]), abs=1e-15)


def test_literal_paper_angles_on_the_centroid_make_the_task_jacobian_rank_deficient(robot):
    """θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) on the centroid: rows 5–6 depend on rows 1–3.

    This is why DESIGN.md §3 reads θ and φ on the segment r = p2 − p1.
    """
    rng = np.random.default_rng(14)

    class Literal(Task):
        """Eq. (3) as printed; only its value is used: the differences give its Jacobian."""

        def __init__(self):
            super().__init__(FORMATION_LABELS, FORMATION_UNITS, FORMATION_ANGLE_ROWS)

        def compute(self, configuration):
            p1, p2 = configuration.p_tools
            c, d = (p1 + p2) / 2, np.linalg.norm(p2 - p1)
            h = np.array([*c, d, math.atan(c[2] / c[0]), math.atan(c[1] / c[0])])
            return h, np.full((6, robot.nv), np.nan)

    formation = Formation(robot)
    for _ in range(20):
        q = robot.random_configuration(rng)
        J_literal = finite_difference_jacobian(Literal(), Configuration(robot, q))
        singular_values = np.linalg.svd(J_literal, compute_uv=False)
        assert singular_values[4] < 1e-6 * singular_values[0]  # rank ≤ 4
        assert np.linalg.matrix_rank(formation.task(q)[1], tol=1e-6) == 6


def test_paper_convention_is_singular_along_world_y_and_spherical_is_not(robot):
    # psi = -90° turns the platform so that the object (along the platform's x axis) lies along world Y
    q = robot.configuration(psi=-math.pi / 2)
    with pytest.raises(SingularFormationError, match="world Y"):
        Formation(robot, "paper").task(q)
    h, J = Formation(robot, "spherical").task(q)
    assert np.linalg.svd(J, compute_uv=False)[-1] > 1e-3
    assert h[5] == pytest.approx(math.pi / 2, abs=1e-12)


def test_paper_convention_is_singular_on_the_whole_plane_rx_zero_and_spherical_is_not():
    """At r_x = 0, ∂θ/∂r and ∂φ/∂r of the paper convention are parallel: rank 2, not only on world Y."""
    r = np.array([0.0, 0.3, 0.2])
    with pytest.raises(SingularFormationError, match="perpendicular to the world X axis"):
        formation_gradients(np.zeros(3), r, "paper")
    near = np.array([1e-4, 0.3, 0.2])  # just off the plane: regular, but the shape rows nearly parallel
    grad = formation_gradients(np.zeros(3), near, "paper")[1][3:]
    singular_values = np.linalg.svd(grad, compute_uv=False)
    assert singular_values[-1] < 1e-3 * singular_values[0]
    spherical = formation_gradients(np.zeros(3), r, "spherical")[1][3:]
    assert np.linalg.svd(spherical, compute_uv=False)[-1] > 0.5  # the d row: σ = 1


def test_coincident_tools_are_a_singular_formation():
    for angles in CONVENTIONS:
        with pytest.raises(SingularFormationError, match="apart"):
            formation_gradients([0.1, 0.2, 0.3], [0.1, 0.2, 0.3 + 1e-8], angles)


def test_vertical_object_is_singular_in_both_conventions():
    for angles in CONVENTIONS:
        with pytest.raises(SingularFormationError, match="vertical"):
            formation_gradients([0.0, 0.0, 0.0], [0.0, 0.0, 0.3], angles)


def test_unknown_angle_convention_is_refused(robot):
    with pytest.raises(InvalidParameterError, match="'spherical', 'paper'; got 'centroid'"):
        Formation(robot, "centroid")


def test_analytic_batch_equals_single_evaluations(robot):
    rng = np.random.default_rng(15)
    analytic = AnalyticModel.from_urdf()
    Q = np.array([robot.random_configuration(rng) for _ in range(20)])
    H, JJ = analytic.task_batch(Q)
    for q, h, J in zip(Q, H, JJ):
        h1, J1 = analytic.task(q)
        np.testing.assert_array_equal(h1, h)
        np.testing.assert_array_equal(J1, J)
    np.testing.assert_allclose(
        analytic.tool_positions_batch(Q)[:, 0], [robot.tool_positions(q)[0] for q in Q], atol=1e-12
    )


@pytest.mark.parametrize("name", ["pr2", "baxter"])
def test_example_robots_task_jacobian_matches_finite_differences(name):
    robot = load_example_robot(name)
    formation, task = Formation(robot), FormationTask(robot)
    rng = np.random.default_rng(16)
    assert len(robot.arm_joints[0]) == len(robot.arm_joints[1]) == 7
    for _ in range(10):
        q = robot.random_configuration(rng)
        _, J = formation.task(q)
        assert J.shape == (6, robot.nv)
        np.testing.assert_allclose(
            J, finite_difference_jacobian(task, Configuration(robot, q)), rtol=0, atol=1e-6
        )
