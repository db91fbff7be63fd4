"""The actuated plant, the acceleration limits and the robot's actuators, each against a closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dualmm.robots.loading import load_robot

from dualmm.errors import InvalidParameterError, UnknownFrameError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import JointAccelerationLimit, JointPositionLimit, WheelAccelerationLimit
from dualmm.limits.joint_acceleration import braking_speed
from dualmm.model.actuators import NO_ACTUATOR_LIMITS, YOUBOT_ACTUATORS, Actuators
from dualmm.plants import ActuatedPlant, IdealPlant

PERIOD = 0.05


def _plant(robot, q0):
    plant = ActuatedPlant()
    plant.reset(robot, q0, PERIOD)
    return plant


def _braking_distance(speed, acceleration, period):
    """Held one period at ``speed``, then slowed by a·T0 a period to rest: the distance covered."""
    distance = 0.0
    while speed > 0.0:
        distance += speed * period
        speed -= acceleration * period
    return distance


@pytest.mark.parametrize("room", [0.0, 1e-5, 0.003, 0.00375, 0.0123, 0.4, 2.5])
def test_braking_speed_is_the_largest_speed_that_stops_within_the_room(room):
    a = 3.0
    speed = braking_speed(room, a, PERIOD)
    assert _braking_distance(speed, a, PERIOD) == pytest.approx(room, abs=1e-12)
    assert _braking_distance(speed + 1e-6, a, PERIOD) > room  # the largest
    assert speed <= room / PERIOD + 1e-15  # never above the position limit's rate
    if room > 0.1:
        assert speed == pytest.approx(math.sqrt(2 * a * room) - a * PERIOD / 2, abs=a * PERIOD / 8)


def test_braking_speed_of_no_or_infinite_room():
    assert braking_speed(-0.1, 3.0, PERIOD) == 0.0
    assert braking_speed(math.inf, 3.0, PERIOD) == math.inf


def test_joint_acceleration_box_is_recursively_feasible_while_braking_onto_a_limit(robot):
    """A joint run at full braking speed towards its upper limit: at every period the box holds
    v(k−1) − a·T0, the joint rests before the limit, and the box always meets the position box."""
    limit, position = JointAccelerationLimit(robot), JointPositionLimit(robot)
    _, upper, _ = robot.joint_limits()
    q = robot.home.copy()
    j = 1  # arm 1 joint 2, q index 5, v index 4
    v = np.zeros(robot.nv)
    limit.reset(v)
    for _ in range(200):
        configuration = Configuration(robot, q)
        box = limit.compute(configuration, PERIOD)
        rate = position.compute(configuration, PERIOD)
        assert box.lower[4] <= v[4] - 3.0 * PERIOD + 1e-12 or box.lower[4] <= rate.upper[4]
        assert max(box.lower[4], rate.lower[4]) <= min(box.upper[4], rate.upper[4])
        v = v.copy()
        v[4] = min(box.upper[4], rate.upper[4])  # as fast as allowed, towards the limit
        q[5] += PERIOD * v[4]
        limit.update(v)
        assert q[5] <= upper[j] + 1e-12
    assert q[5] == pytest.approx(upper[j], abs=1e-9) and abs(v[4]) < 1e-9  # at rest on the limit
    np.testing.assert_array_equal(box.lower[:3], -np.inf)  # the platform is not its business


def test_wheel_acceleration_rows_bound_the_change_of_each_wheel(robot):
    limit = WheelAccelerationLimit(robot)
    v_before = np.zeros(robot.nv)
    v_before[:3] = [0.1, -0.05, 0.2]
    limit.reset(v_before)
    bounds = limit.compute(Configuration(robot, robot.home), PERIOD)
    wheels = robot.base.wheel_speeds(v_before[:3])
    np.testing.assert_allclose(bounds.linear_lower, wheels - 20.0 * PERIOD, atol=1e-15)
    np.testing.assert_allclose(bounds.linear_upper, wheels + 20.0 * PERIOD, atol=1e-15)
    assert bounds.violation(v_before) == 0.0


def test_acceleration_limits_need_a_robot_that_has_them():
    bare = load_robot(actuators=NO_ACTUATOR_LIMITS)
    with pytest.raises(InvalidParameterError, match="no wheel acceleration limit"):
        WheelAccelerationLimit(bare)
    assert np.all(np.isinf(JointAccelerationLimit(bare).acceleration))


def test_plant_scales_the_twist_to_the_wheel_limit_keeping_its_direction(speed_limited_robot):
    robot = speed_limited_robot
    plant = _plant(robot, robot.home)
    command = np.zeros(robot.nv)
    command[:3] = [0.3, 0.4, 0.5]  # wheels up to 16.8 rad/s, limit 10
    _, applied = plant.step(robot.home, command, PERIOD)
    assert np.abs(robot.base.wheel_speeds(applied[:3])).max() == pytest.approx(10.0, rel=1e-12)
    np.testing.assert_allclose(np.cross(applied[:3], command[:3]), 0.0, atol=1e-15)  # same direction
    assert applied[:3] @ command[:3] > 0


def test_plant_clips_joint_speeds_and_stops_a_joint_exactly_at_its_limit(speed_limited_robot):
    robot = speed_limited_robot
    _, upper, max_speed = robot.joint_limits()
    q = robot.home.copy()
    q[5] = upper[1] - 0.01  # arm 1 joint 2, 0.01 rad below its limit
    plant = _plant(robot, q)
    command = np.zeros(robot.nv)
    command[4], command[3] = 1.0, -5.0  # 0.05 rad past the limit in one period; joint 1 too fast
    q_next, applied = plant.step(q, command, PERIOD)
    assert applied[4] == pytest.approx(0.01 / PERIOD) and q_next[5] == upper[1]  # exactly on it
    assert applied[3] == -max_speed[0]
    q_next, applied = plant.step(q_next, command, PERIOD)
    assert applied[4] == 0.0 and q_next[5] == upper[1]  # into the stop: zero
    command[4] = -0.2
    _, applied = plant.step(q_next, command, PERIOD)
    assert applied[4] == -0.2  # away from it: free


def test_plant_saturates_the_change_of_speed_and_lags_by_its_time_constant():
    actuators = Actuators(
        joint_acceleration=3.0, wheel_acceleration=20.0, joint_time_constant={"arm1_joint1": 0.1}
    )
    robot = load_robot(actuators=actuators)
    plant = _plant(robot, robot.home)
    command = np.zeros(robot.nv)
    command[:3] = [0.3, 0.0, 0.0]  # wheels 0 → 6.3 rad/s: 126 rad/s² asked
    command[3], command[5] = 1.0, 1.0  # arm 1 joints 1 (lagged) and 3
    _, applied = plant.step(robot.home, command, PERIOD)
    alpha = 1.0 - math.exp(-PERIOD / 0.1)
    assert applied[3] == pytest.approx(min(alpha * 1.0, 3.0 * PERIOD))  # lag, then the acceleration limit
    assert applied[5] == pytest.approx(3.0 * PERIOD)
    assert np.abs(robot.base.wheel_speeds(applied[:3])).max() == pytest.approx(20.0 * PERIOD)
    np.testing.assert_allclose(applied[1:3], 0.0, atol=1e-15)  # the twist's direction kept
    lagged = _plant(load_robot(actuators=Actuators(joint_time_constant=0.1)), robot.home)
    speeds = []
    for _ in range(3):
        _, applied = lagged.step(robot.home, command, PERIOD)
        speeds.append(applied[5])
    np.testing.assert_allclose(speeds, 1.0 - (1.0 - alpha) ** np.arange(1, 4), rtol=1e-12)
    assert plant.records()["v_command"].shape == (2, robot.nv)


def test_plant_applies_a_command_within_every_limit_exactly_as_the_ideal_plant(robot):
    rng = np.random.default_rng(3)
    actuated, ideal = _plant(robot, robot.home), IdealPlant()
    ideal.reset(robot, robot.home, PERIOD)
    q = robot.home
    for _ in range(20):
        command = 0.003 * rng.standard_normal(robot.nv)  # small changes: nothing saturates
        q_actuated, applied = actuated.step(q, command, PERIOD)
        q_ideal, _ = ideal.step(q, command, PERIOD)
        np.testing.assert_array_equal(applied, command)
        np.testing.assert_array_equal(q_actuated, q_ideal)
        q = q_actuated


def test_actuators_are_checked_and_read_from_a_robot_file_table(robot):
    assert robot.actuators == YOUBOT_ACTUATORS  # the bundled youBot's assumed figures
    np.testing.assert_array_equal(robot.actuators.joint_accelerations(robot.joint_names), 3.0)
    table = {
        "joint_acceleration": {"arm1_joint1": 2.0},
        "wheel_acceleration": 15.0,
        "wheel_time_constant": 0.02,
    }
    actuators = Actuators.from_mapping(table)
    assert Actuators.from_mapping(actuators.to_json()) == actuators
    accelerations = actuators.joint_accelerations(robot.joint_names)
    assert accelerations[0] == 2.0 and np.all(np.isinf(accelerations[1:]))
    with pytest.raises(InvalidParameterError, match="unknown actuators keys"):
        Actuators.from_mapping({"joint_accel": 1.0})
    with pytest.raises(InvalidParameterError, match="wheel_acceleration must be finite and > 0"):
        Actuators(wheel_acceleration=-1.0)
    with pytest.raises(InvalidParameterError, match="joint_time_constant must be finite and ≥ 0"):
        Actuators(joint_time_constant=math.nan)
    with pytest.raises(UnknownFrameError, match="arm9_joint1"):
        load_robot(actuators=Actuators(joint_acceleration={"arm9_joint1": 1.0}))
    assert not robot.actuators.without_acceleration_limits().has_acceleration_limits
