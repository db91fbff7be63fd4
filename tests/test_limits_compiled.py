"""The default limits as one compiled kernel (dualmm/limits/compiled_limits.py) give the bits of the
limits computed one by one and combined, and update the limits' own state as their ``update`` does."""

from __future__ import annotations

import numpy as np
import pytest

from dualmm.core.bounds import intersect_into
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import (
    JointAccelerationLimit,
    JointPositionLimit,
    RobotLimits,
    VelocityBounds,
    WheelAccelerationLimit,
    default_limits,
)
from dualmm.limits.compiled_limits import CompiledLimits, bounds_into, update_into
from dualmm.limits.wheel_acceleration import wheel_speeds_into
from dualmm.robots.examples import load_example_robot


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b)))


def _lists(robot):
    """Every list CompiledLimits accepts, built afresh: RobotLimits, then each acceleration limit or not."""
    return [
        [RobotLimits(robot)],
        [RobotLimits(robot), JointAccelerationLimit(robot)],
        [RobotLimits(robot), WheelAccelerationLimit(robot)],
        [RobotLimits(robot), JointAccelerationLimit(robot), WheelAccelerationLimit(robot)],
    ]


@pytest.mark.parametrize("which", range(4))
def test_compiled_bounds_are_the_limits_combined_bit_for_bit(robot, which):
    """Random configurations (some on or past a joint limit: ties at ±0) and random previous
    velocities, updated alternately by the limits' ``update`` and by :func:`update_into`."""
    limits = _lists(robot)[which]
    compiled = CompiledLimits.of(limits)
    assert compiled is not None and compiled.nv == robot.nv
    nv, m = robot.nv, compiled.rows
    lower, upper, _ = robot.joint_limits()
    rng = np.random.default_rng(5)
    for limit in limits:
        limit.reset(np.zeros(nv))
    for trial in range(300):
        q = robot.random_configuration(rng)
        if trial % 3 == 0:  # a joint exactly on a limit, or past it
            j = rng.integers(0, nv - 3)
            if np.isfinite(lower[j]):
                q[robot.joint_q_indices[j]] = [lower[j], upper[j], lower[j] - 0.1][trial % 9 // 3]
        period = rng.choice([0.01, 0.05])
        seams = VelocityBounds.combine([limit.compute(Configuration(robot, q), period) for limit in limits])
        out = np.empty(nv), np.empty(nv), np.empty((m, nv)), np.empty(m), np.empty(m)
        assert bounds_into(q, period, *compiled.arguments, np.empty(5 * nv), *out)
        expected = (seams.lower, seams.upper, seams.A, seams.linear_lower, seams.linear_upper)
        for name, got, want in zip(
            ("lower", "upper", "A", "linear_lower", "linear_upper"), out, expected, strict=True
        ):
            assert _same_bits(got, want), name
        v = rng.normal(scale=0.5, size=nv)
        if trial % 2:
            for limit in limits:
                limit.update(v)
        else:
            update_into(v, *compiled.arguments)


def test_update_into_writes_the_states_the_limits_update_writes(robot):
    rng = np.random.default_rng(8)
    by_hand = default_limits(robot)
    compiled_ones = default_limits(robot)
    compiled = CompiledLimits.of(compiled_ones)
    assert compiled is not None
    for _ in range(50):
        v = rng.normal(size=robot.nv)
        for limit in by_hand:
            limit.update(v)
        update_into(v, *compiled.arguments)
    joint, wheel = by_hand[1].kernel_data(), by_hand[2].kernel_data()
    np.testing.assert_array_equal(compiled_ones[1].kernel_data().previous, joint.previous)
    np.testing.assert_array_equal(compiled_ones[2].kernel_data().wheels, wheel.wheels)
    np.testing.assert_array_equal(joint.previous, v)
    np.testing.assert_allclose(wheel.wheels, robot.base.matrix @ v[:3], rtol=1e-15, atol=0)


def test_a_robot_without_a_base_compiles_with_no_rows():
    pr2 = load_example_robot("pr2")
    limits = default_limits(pr2)
    compiled = CompiledLimits.of(limits)
    assert compiled is not None and compiled.rows == 0
    q = pr2.random_configuration(np.random.default_rng(2))
    seams = VelocityBounds.combine([limit.compute(Configuration(pr2, q), 0.05) for limit in limits])
    lower, upper = np.empty(pr2.nv), np.empty(pr2.nv)
    assert bounds_into(
        q,
        0.05,
        *compiled.arguments,
        np.empty(5 * pr2.nv),
        lower,
        upper,
        np.empty((0, pr2.nv)),
        np.empty(0),
        np.empty(0),
    )
    assert _same_bits(lower, seams.lower) and _same_bits(upper, seams.upper)


def test_other_lists_of_limits_do_not_compile(robot):
    robot_limits, joint, wheel = default_limits(robot)

    class OwnJointAcceleration(JointAccelerationLimit):
        pass

    for limits in (
        [],
        [joint, robot_limits],
        [robot_limits, wheel, joint],
        [robot_limits, joint, joint],
        [robot_limits, OwnJointAcceleration(robot)],
        [robot_limits, JointPositionLimit(robot)],
    ):
        assert CompiledLimits.of(limits) is None


def test_bounds_the_seams_refuse_are_refused(robot):
    """A wheel acceleration of NaN makes the wheel rows NaN: the seams' VelocityBounds raise, the
    kernel says False."""
    wheel = WheelAccelerationLimit(robot)
    wheel.acceleration = float("nan")
    compiled = CompiledLimits.of([RobotLimits(robot), wheel])
    assert compiled is not None
    nv, m = robot.nv, compiled.rows
    out = np.empty(nv), np.empty(nv), np.empty((m, nv)), np.empty(m), np.empty(m)
    assert not bounds_into(robot.home, 0.05, *compiled.arguments, np.empty(5 * nv), *out)


def test_intersection_is_numpys_maximum_and_minimum_ties_included():
    rng = np.random.default_rng(4)
    values = np.array([-0.0, 0.0, 1.0, -1.0, np.inf, -np.inf, 0.5])
    for n in (1, 4, 11, 17):
        for _ in range(200):
            lower, other_lower, upper, other_upper = (rng.choice(values, n) for _ in range(4))
            expected_lower, expected_upper = np.maximum(lower, other_lower), np.minimum(upper, other_upper)
            intersect_into(lower, upper, other_lower, other_upper)
            assert _same_bits(lower, expected_lower) and _same_bits(upper, expected_upper)


def test_wheel_speeds_are_the_mecanum_matrix_times_the_twist(robot):
    rng = np.random.default_rng(9)
    matrix = np.ascontiguousarray(robot.base.matrix)
    wheels = np.empty(4)
    for _ in range(100):
        v = rng.normal(size=robot.nv)
        wheel_speeds_into(matrix, v, wheels)
        np.testing.assert_allclose(wheels, matrix @ v[:3], rtol=1e-15, atol=1e-15)
