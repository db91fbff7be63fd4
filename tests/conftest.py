"""Shared fixtures: the bundled robot is loaded once per test session."""

from __future__ import annotations

import pytest

from dualmm.configuration import Configuration
from dualmm.limits import VelocityBounds, default_limits
from dualmm.robot import Robot, load_robot


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The bundled dual-arm youBot."""
    return load_robot()


@pytest.fixture(scope="session")
def home_bounds(robot: Robot) -> VelocityBounds:
    """The default limits of the bundled youBot at its home configuration, for T0 = 0.05 s."""
    configuration = Configuration(robot, robot.home)
    return VelocityBounds.combine([limit.compute(configuration, 0.05) for limit in default_limits(robot)])
