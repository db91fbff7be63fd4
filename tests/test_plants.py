"""Plants: the ideal plant is the robot's integrator."""

from __future__ import annotations

import numpy as np
import pytest

from dualmm.errors import InvalidArrayError, InvalidParameterError
from dualmm.plants import ActuatedPlant, IdealPlant


@pytest.mark.parametrize("integrator", ["lie", "euler"])
def test_ideal_plant_applies_the_command_with_the_robots_integrator(robot, integrator):
    rng = np.random.default_rng(0)
    plant = IdealPlant(integrator)
    plant.reset(robot, robot.home, 0.05)
    for _ in range(10):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        q_next, v_applied = plant.step(q, v, 0.05)
        np.testing.assert_array_equal(q_next, robot.integrate(q, v, 0.05, method=integrator))
        assert v_applied is v
    assert plant.records() == {}


def test_unknown_integrator_refused():
    with pytest.raises(InvalidParameterError, match="integrator"):
        IdealPlant("rk4")


@pytest.mark.parametrize("robot_name", ["youbot", "pr2"])
@pytest.mark.parametrize("integrator", ["lie", "euler"])
def test_compiled_integrator_gives_the_bits_of_pinocchio(robot, robot_name, integrator):
    from dualmm.core.lie import integrate_into
    from dualmm.robots.examples import load_example_robot

    robot = robot if robot_name == "youbot" else load_example_robot(robot_name)
    rng = np.random.default_rng(1)
    joints = robot.integration_joints
    out = np.empty(robot.nq)
    for _ in range(500):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        integrate_into(q, v, 0.05, integrator == "euler", joints, out)
        np.testing.assert_array_equal(out, robot.integrate(q, v, 0.05, method=integrator))
    v[2] = 0.0  # no rotation: the exponential's limit
    integrate_into(q, v, 0.05, False, joints, out)
    np.testing.assert_array_equal(out, robot.integrate(q, v, 0.05))


@pytest.mark.parametrize("plant", [IdealPlant(), ActuatedPlant()], ids=["ideal", "actuated"])
def test_a_plant_step_refuses_a_state_or_command_of_another_size(robot, plant):
    """The step's compiled kernel reads q and v without bounds checks: the sizes are checked first."""
    plant.reset(robot, robot.home, 0.05)
    with pytest.raises(
        InvalidArrayError, match=r"q \(12,\) and v_command \(11,\); got shapes \(12,\) and \(10,\)"
    ):
        plant.step(robot.home, np.zeros(10), 0.05)
    with pytest.raises(InvalidArrayError, match=r"got shapes \(11,\) and \(11,\)"):
        plant.step(robot.home[:11], np.zeros(11), 0.05)
    q_next, _ = plant.step(list(robot.home), [0.0] * 11, 0.05)  # lists: converted
    np.testing.assert_array_equal(q_next, robot.home)
