"""JointTorqueLimit: its rows are the derivative of the quasi-static torques, and MuJoCo agrees at rest."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dualmm.kinematics.configuration import Configuration
from dualmm.limits import JointTorqueLimit
from dualmm.model.actuators import Actuators
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.loading import load_robot

PERIOD = 0.05
ROBOTS = {"youbot": load_robot, "youbot5": lambda: load_robot(YOUBOT5_URDF)}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    return ROBOTS[request.param]()


def test_rows_equal_central_differences_of_the_static_torques_along_v(robot):
    limit = JointTorqueLimit(robot, payload=1.2)
    rng = np.random.default_rng(2024)
    for _ in range(30):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        A, c = limit.torque_rows(q, PERIOD)
        np.testing.assert_allclose(c, limit.static_torques(q), rtol=0, atol=1e-12)
        eps = 1e-6  # along q ⊕ s T0 v, s = ±eps
        plus = limit.static_torques(pin.integrate(robot.model, q, eps * PERIOD * v))
        minus = limit.static_torques(pin.integrate(robot.model, q, -eps * PERIOD * v))
        difference = (plus - minus) / (2 * eps)
        assert np.max(np.abs(difference - A @ v)) <= 1e-6 * np.max(np.abs(A @ v))


def test_the_payload_is_half_the_weight_at_each_tool(robot):
    """τ_s(m) − τ_s(0) = Σ_i J_iᵀ (0, 0, m g / 2), with the tools' Jacobians from Pinocchio."""
    mass = 2.0
    with_payload, bare = JointTorqueLimit(robot, payload=mass), JointTorqueLimit(robot, payload=0.0)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = robot.random_configuration(rng)
        J_tools = Configuration(robot, q).J_tools  # (2, 6, nv) LOCAL_WORLD_ALIGNED
        expected = sum(J[:3].T @ np.array([0.0, 0.0, 0.5 * mass * 9.81]) for J in J_tools)
        np.testing.assert_allclose(
            with_payload.static_torques(q) - bare.static_torques(q), expected[3:], rtol=0, atol=1e-12
        )
        gravity = pin.computeGeneralizedGravity(robot.model, robot.data, q)
        np.testing.assert_allclose(bare.static_torques(q), gravity[3:], rtol=0, atol=1e-12)


def test_the_inertial_reserve_is_each_joints_inertia_times_its_acceleration_limit(robot):
    limit = JointTorqueLimit(robot, payload=0.8)
    rng = np.random.default_rng(9)
    q = robot.random_configuration(rng)
    model = limit.model  # the robot with the payload's point masses: rnea(q, 0, e_j)_j − g_j = M_jj
    gravity = pin.computeGeneralizedGravity(model, model.createData(), q)
    expected = []
    for j in range(3, robot.nv):
        unit = np.zeros(robot.nv)
        unit[j] = 1.0
        expected.append((pin.rnea(model, model.createData(), q, np.zeros(robot.nv), unit) - gravity)[j] * 3.0)
    np.testing.assert_allclose(limit.inertial_reserve(q), expected, rtol=1e-10)  # the youBot's 3 rad/s²
    bounds = limit.compute(Configuration(robot, q), PERIOD)
    room = np.maximum(limit.torque_limit - limit.inertial_reserve(q), 0.0)
    np.testing.assert_allclose(bounds.linear_upper, room - limit.static_torques(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(bounds.linear_lower, -room - limit.static_torques(q), rtol=0, atol=1e-12)


def test_limits_come_from_the_urdf_efforts_or_the_actuators_table():
    robot = load_robot(YOUBOT5_URDF)
    limit = JointTorqueLimit(robot)
    np.testing.assert_array_equal(limit.torque_limit, [9.5, 9.5, 6.0, 2.0, 1.0] * 2)  # youbot_description
    assert limit.payload == 0.0
    robot.actuators = Actuators(joint_torque={"arm1_joint4": 3.0}, payload=0.7)
    limit = JointTorqueLimit(robot)
    np.testing.assert_array_equal(limit.torque_limit, [9.5, 9.5, 6.0, 3.0, 1.0, 9.5, 9.5, 6.0, 2.0, 1.0])
    assert limit.payload == 0.7
    bounds = limit.compute(Configuration(robot, robot.home), PERIOD)
    assert bounds.A.shape == (10, robot.nv)


def test_a_static_hold_on_mujoco_takes_the_predicted_torques_to_1_percent(robot):
    pytest.importorskip("mujoco")
    from dualmm.plants import MujocoPlant

    mass = 0.6
    plant = MujocoPlant(object_mass=mass)
    plant.reset(robot, robot.home, PERIOD)
    q = robot.home.copy()
    for _ in range(40):  # 2 s at rest
        q, _ = plant.step(q, np.zeros(robot.nv), PERIOD)
    measured = plant.records()["actuator_torque"][-1][3:]
    predicted = JointTorqueLimit(robot, payload=mass).static_torques(q)
    np.testing.assert_allclose(measured, predicted, rtol=0.01, atol=1e-3)
    assert np.max(np.abs(predicted)) > 1.0  # a real load, not zeros agreeing
