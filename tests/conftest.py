"""Shared fixtures: the bundled robot is loaded once per test session."""

from __future__ import annotations

import pytest

from dualmm.robot import Robot, load_robot


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The bundled dual-arm youBot."""
    return load_robot()
