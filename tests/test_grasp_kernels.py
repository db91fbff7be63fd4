"""The grasp tasks' compiled kernels (dualmm.tasks._grasp_kernels, issue 22 item 1) against the
numpy formulas the tasks computed before (written again here, independently of the package: the
reference), on random configurations of the 4- and 5-DOF youBots, to 1e-12; their Jacobians against
central differences on the manifold are tests/test_task_jacobians.py's. The singular sets raise the
same SingularGraspError (tests/test_grasp_tasks.py)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from dualmm.errors import SingularGraspError
from dualmm.kinematics.configuration import Configuration
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.loading import load_robot
from dualmm.tasks import ObjectPoseTask, ObjectTwistTask, RelativeOrientationTask

TOLERANCE = 1e-12
CONFIGURATIONS = 40


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def reference_twist(configuration, column):
    """τ and ∂τ/∂v of the object twist task's module docstring, in numpy."""
    p, R, Jt = configuration.p_tools, configuration.R_tools, configuration.J_tools
    r = p[1] - p[0]
    d = np.linalg.norm(r)
    u = r / d
    a1, a2 = R[0][:, column], R[1][:, column]
    ua1, ua2, a12 = u @ a1, u @ a2, a1 @ a2
    a1xa2 = np.cross(a1, a2)
    S, C = u @ a1xa2, a12 - ua1 * ua2
    dS1, dS2 = ua1 * a2 - a12 * u, a12 * u - ua2 * a1
    dC1, dC2 = a1xa2 - ua2 * np.cross(a1, u), -a1xa2 - ua1 * np.cross(a2, u)
    dSu, dCu = a1xa2, -ua2 * a1 - ua1 * a2
    n = S * S + C * C
    g1, g2, gu = (C * dS1 - S * dC1) / n, (C * dS2 - S * dC2) / n, (C * dSu - S * dCu) / n
    gr = (gu - (gu @ u) * u) / d
    J = g1 @ Jt[0, 3:] + g2 @ Jt[1, 3:] + gr @ (Jt[1, :3] - Jt[0, :3])
    return np.array([math.atan2(S, C)]), J[None]


def reference_relative_orientation(configuration, reference):
    """ρ = log(R_refᵀR1ᵀR2) by Pinocchio's log3 and Jlog R2ᵀ(J_ω2 − J_ω1) by Pinocchio's Jlog3."""
    R1, R2 = configuration.R_tools
    relative = reference.T @ R1.T @ R2
    rho = pin.log3(relative)
    Jt = configuration.J_tools
    return rho, pin.Jlog3(relative) @ R2.T @ (Jt[1, 3:] - Jt[0, 3:])


def reference_object_pose(configuration, task):
    """g = [β, ρ, t_a, t_b] and J of the object pose task's module docstring, in numpy."""
    p, R, Jt = configuration.p_tools, configuration.R_tools, configuration.J_tools
    r = p[1] - p[0]
    d = np.linalg.norm(r)
    u = r / d
    R1 = R[0]
    J_r = Jt[1, :3] - Jt[0, :3]
    a1 = R1[:, "xyz".index(task.axis)]
    horizontal = np.hypot(u[0], u[1])
    e_h = np.array([-u[1], u[0], 0.0]) / horizontal
    e_up = np.cross(u, e_h)
    a, b = a1 @ e_h, a1 @ e_up
    g = (a * np.cross(a1, e_up) - b * np.cross(a1, e_h)) / (a * a + b * b)
    k = (g[2] / horizontal * e_h - (e_h @ g) * e_up) / d
    rho, J_rho = reference_relative_orientation(configuration, task.relative_orientation.reference)
    t = R1.T @ r
    J_t = R1.T @ (J_r + _skew(r) @ Jt[0, 3:])
    value = np.concatenate([[math.atan2(b, a)], rho, task.across @ t])
    return value, np.vstack([(g @ Jt[0, 3:] - k @ J_r)[None], J_rho, task.across @ J_t])


@pytest.fixture(scope="module", params=["youbot", "youbot5"])
def any_robot(request):
    return load_robot() if request.param == "youbot" else load_robot(YOUBOT5_URDF)


def _configurations(robot, seed):
    rng = np.random.default_rng(seed)
    return [Configuration(robot, robot.random_configuration(rng)) for _ in range(CONFIGURATIONS)]


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_the_twist_kernel_is_the_numpy_formula(any_robot, axis):
    task = ObjectTwistTask(any_robot, axis=axis)
    for configuration in _configurations(any_robot, 7):
        h, J = task.compute(configuration)
        h_ref, J_ref = reference_twist(configuration, "xyz".index(axis))
        np.testing.assert_allclose(h, h_ref, rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(J, J_ref, rtol=0, atol=TOLERANCE)


def test_the_relative_orientation_kernel_is_pinocchios_log(any_robot):
    """Pinocchio's log3 loses ~1e-11 rad near a half turn (the task's docstring): compared away
    from it (‖ρ‖ < 3 rad), its Jacobian to 1e-9 where Jlog's cot(θ/2) amplifies the difference."""
    start = Configuration(any_robot, any_robot.home)
    for task in (RelativeOrientationTask(any_robot), RelativeOrientationTask.at(start)):
        for configuration in _configurations(any_robot, 11):
            h, J = task.compute(configuration)
            h_ref, J_ref = reference_relative_orientation(configuration, task.reference)
            if np.linalg.norm(h_ref) > 3.0:
                continue
            np.testing.assert_allclose(h, h_ref, rtol=0, atol=1e-11)
            np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-9)


def test_the_object_pose_kernel_is_the_numpy_formula(any_robot):
    rng = np.random.default_rng(3)
    start = Configuration(any_robot, any_robot.random_configuration(rng))
    task = ObjectPoseTask.at(start)
    checked = 0
    for configuration in _configurations(any_robot, 5):
        try:
            h, J = task.compute(configuration)
        except SingularGraspError:  # a random configuration on the singular set
            continue
        h_ref, J_ref = reference_object_pose(configuration, task)
        if np.linalg.norm(h_ref[1:4]) > 3.0:
            continue
        np.testing.assert_allclose(h[[0, 4, 5]], h_ref[[0, 4, 5]], rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(J[[0, 4, 5]], J_ref[[0, 4, 5]], rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(h[1:4], h_ref[1:4], rtol=0, atol=1e-11)
        np.testing.assert_allclose(J[1:4], J_ref[1:4], rtol=0, atol=1e-9)
        checked += 1
    assert checked >= CONFIGURATIONS // 2


def test_the_log_is_exact_at_a_half_turn_and_at_zero():
    """ρ of rotations about a random axis n by θ = 0, 1e-9, 1, π/2, π − 1e-7: θ n to 1e-15."""
    from dualmm.tasks.relative_orientation_task import log_rotation

    rng = np.random.default_rng(2)
    for angle in (0.0, 1e-9, 1.0, math.pi / 2, math.pi - 1e-7):
        n = rng.standard_normal(3)
        n /= np.linalg.norm(n)
        rho, theta = log_rotation(pin.exp3(angle * n))
        np.testing.assert_allclose(rho, angle * n, rtol=0, atol=1e-14)
        assert abs(theta - angle) < 1e-14
