"""The limits: joint position, joint and platform speed, wheel-speed rows, and their intersection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmm.errors import InvalidArrayError, InvalidParameterError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import (
    JointAccelerationLimit,
    JointPositionLimit,
    JointVelocityLimit,
    Limit,
    PlatformVelocityLimit,
    VelocityBounds,
    WheelAccelerationLimit,
    WheelSpeedLimit,
    default_limits,
)
from dualmm.model.mecanum import YOUBOT_BASE
from dualmm.robots.examples import load_example_robot


@pytest.fixture(scope="module")
def h0(robot):
    from dualmm.tasks.formation import Formation

    return Formation(robot).coordinates(robot.home)


def combined(robot, q, period):
    configuration = Configuration(robot, q)
    return VelocityBounds.combine([limit.compute(configuration, period) for limit in default_limits(robot)])


def test_default_limits_keep_joints_inside_limits_after_one_period(robot):
    rng = np.random.default_rng(6)
    lower, upper, speed = robot.joint_limits()
    for _ in range(200):
        q = robot.random_configuration(rng)
        bounds = combined(robot, q, 0.05)
        for v in (bounds.lower, bounds.upper):
            angles = robot.joint_positions(robot.integrate(q, v, 0.05))
            assert np.all(angles >= lower - 1e-12) and np.all(angles <= upper + 1e-12)
        assert np.all(bounds.upper[3:] <= speed + 1e-15) and np.all(bounds.lower[3:] >= -speed - 1e-15)
        np.testing.assert_array_equal(bounds.upper[:3], robot.platform_speed_limits)
        np.testing.assert_array_equal(bounds.lower[:3], -robot.platform_speed_limits)


def test_joint_position_limit_lets_a_joint_outside_its_limit_move_back_only(robot):
    q = robot.configuration(arm1=(0.0, -0.2, 0.0, 0.0))  # q2 = -0.2 rad < 0 rad limit
    bounds = JointPositionLimit(robot).compute(Configuration(robot, q), 0.01)
    assert bounds.lower[4] == pytest.approx(math.pi / 2) and bounds.upper[4] == pytest.approx(math.pi / 2)
    np.testing.assert_array_equal(bounds.lower[:3], -np.inf)  # the platform is another limit's
    assert bounds.A.shape == (0, robot.nv)


def test_joint_position_limit_is_the_clipped_rate_to_each_bound(robot):
    rng = np.random.default_rng(3)
    lower, upper, speed = robot.joint_limits()
    q = robot.random_configuration(rng)
    bounds = JointPositionLimit(robot).compute(Configuration(robot, q), 0.05)
    angles = robot.joint_positions(q)
    np.testing.assert_allclose(bounds.lower[3:], np.clip((lower - angles) / 0.05, -speed, speed), rtol=1e-15)
    np.testing.assert_allclose(bounds.upper[3:], np.clip((upper - angles) / 0.05, -speed, speed), rtol=1e-15)


def test_wheel_speed_limit_is_the_mecanum_matrix_as_linear_rows(robot):
    bounds = WheelSpeedLimit(robot).compute(Configuration(robot, robot.home), 0.01)
    np.testing.assert_array_equal(bounds.A[:, :3], YOUBOT_BASE.matrix)
    np.testing.assert_array_equal(bounds.A[:, 3:], 0.0)
    np.testing.assert_array_equal(bounds.linear_upper, 10.0)
    np.testing.assert_array_equal(bounds.linear_lower, -10.0)
    np.testing.assert_array_equal(bounds.lower, -np.inf)
    limits, joint_acceleration, wheel_acceleration = default_limits(robot)
    assert isinstance(joint_acceleration, JointAccelerationLimit)  # the bundled youBot has them
    assert isinstance(wheel_acceleration, WheelAccelerationLimit)
    configuration = Configuration(robot, robot.home)
    combined_bounds = VelocityBounds.combine([limits.compute(configuration, 0.01)])
    wheels = limits.parts[-1]
    assert isinstance(wheels, WheelSpeedLimit)
    np.testing.assert_array_equal(combined_bounds.A, wheels.compute(configuration, 0.01).A)


def test_constant_limits_are_the_same_object_every_period(robot):
    configuration = Configuration(robot, robot.home)
    for limit in (JointVelocityLimit(robot), PlatformVelocityLimit(robot), WheelSpeedLimit(robot)):
        assert limit.compute(configuration, 0.01) is limit.compute(configuration, 0.05)


def test_a_robot_without_wheels_has_no_wheel_limit():
    pr2 = load_example_robot("pr2")
    (limits,) = default_limits(pr2)
    assert not any(isinstance(limit, WheelSpeedLimit) for limit in limits.parts)
    assert limits.compute(Configuration(pr2, pr2.home), 0.01).A.shape == (0, pr2.nv)
    with pytest.raises(InvalidParameterError, match="mecanum"):
        WheelSpeedLimit(pr2)


def test_combine_intersects_boxes_and_stacks_rows():
    rng = np.random.default_rng(0)
    boxes = [VelocityBounds.box(-rng.uniform(1, 2, 4), rng.uniform(1, 2, 4)) for _ in range(3)]
    rows = [
        VelocityBounds(
            np.full(4, -np.inf), np.full(4, np.inf), rng.normal(size=(m, 4)), -np.ones(m), np.ones(m)
        )
        for m in (2, 3)
    ]
    bounds = VelocityBounds.combine([*boxes, *rows])
    np.testing.assert_array_equal(bounds.lower, np.max([b.lower for b in boxes], axis=0))
    np.testing.assert_array_equal(bounds.upper, np.min([b.upper for b in boxes], axis=0))
    np.testing.assert_array_equal(bounds.A, np.vstack([rows[0].A, rows[1].A]))
    assert bounds.linear_lower.shape == (5,)
    v = rng.normal(size=4)
    assert bounds.violation(v) == max(b.violation(v) for b in [*boxes, *rows])


def test_combine_refuses_an_empty_intersection_and_mixed_sizes():
    with pytest.raises(InvalidArrayError, match="upper must be ≥ lower"):
        VelocityBounds.combine([VelocityBounds.box([0.0], [1.0]), VelocityBounds.box([2.0], [3.0])])
    with pytest.raises(InvalidArrayError, match="nv"):
        VelocityBounds.combine([VelocityBounds.box([0.0], [1.0]), VelocityBounds.box([0.0, 0.0], [1.0, 1.0])])
    with pytest.raises(InvalidArrayError, match="at least one"):
        VelocityBounds.combine([])


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ((np.array([np.nan]), [1.0], np.zeros((0, 1)), [], []), "lower must not be NaN"),
        (([0.0], [np.nan], np.zeros((0, 1)), [], []), "upper must not be NaN"),
        (([0.0], [1.0], [[np.inf]], [0.0], [1.0]), "A must be finite"),
        (([0.0], [1.0], [[1.0]], [2.0], [1.0]), "linear_upper must be ≥ linear_lower"),
        (([0.0], [1.0], [[1.0]], [np.nan], [1.0]), "linear_lower must not be NaN"),
        (([0.0], [1.0, 2.0], np.zeros((0, 1)), [], []), "upper must have shape"),
        (([0.0], [1.0], [[1.0, 2.0]], [0.0], [1.0]), "A must have shape"),
        (([0.0], [1.0], [[1.0]], [0.0, 0.0], [1.0]), "linear_lower must have shape"),
    ],
)
def test_velocity_bounds_refuse_what_is_not_a_set_of_bounds(arguments, message):
    with pytest.raises(InvalidArrayError, match=message):
        VelocityBounds(*arguments)


def test_a_stateful_limit_gets_reset_and_every_applied_velocity(robot, h0):
    from dualmm.control.controller import NumericalMethodsController
    from dualmm.loop.simulation import simulate
    from dualmm.trajectories import line

    class Recording(Limit):
        def __init__(self):
            self.started, self.applied = [], []

        def reset(self, v0):
            self.started.append(v0.copy())

        def update(self, v_applied):
            self.applied.append(v_applied.copy())

        def compute(self, configuration, dt):
            return VelocityBounds.box(np.full(robot.nv, -np.inf), np.full(robot.nv, np.inf))

    limit = Recording()
    controller = NumericalMethodsController(0.05, 0.9, solver="qp")
    result = simulate(robot, controller, line(h0, speed=0.05), duration=1.0, limits=[limit])
    assert len(limit.started) == 1 and np.all(limit.started[0] == 0.0)
    np.testing.assert_array_equal(np.array(limit.applied), result.v[:-1])
