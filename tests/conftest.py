"""Shared fixtures: the bundled robot is loaded once per test session. ``DUALMM_COMPILE_REPORT=FILE``
writes what each test compiles (tests/compile_report.py)."""

from __future__ import annotations

import numpy as np
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import VelocityBounds, default_limits
from dualmm.loop.simulation import simulate
from dualmm.model.actuators import NO_ACTUATOR_LIMITS
from dualmm.model.robot import Robot
from dualmm.plants import IdealPlant
from dualmm.results.result import Result
from dualmm.robots.loading import load_robot
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper

pytest_plugins = ("compile_report",)


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The bundled dual-arm youBot."""
    return load_robot()


@pytest.fixture(scope="module")
def configurations(robot: Robot) -> np.ndarray:
    """40 random configurations of the bundled youBot (seeded), for the analysis tests."""
    rng = np.random.default_rng(31)
    return np.array([robot.random_configuration(rng) for _ in range(40)])


@pytest.fixture(scope="module")
def paper_run(robot: Robot) -> Result:
    """3 s of the paper scenario, min_norm, T0 = 0.05 s, W = 0.9, the ideal plant (the paper's
    v_ref = v; the analysis tests)."""
    h0 = Formation(robot).coordinates(robot.home)
    controller = NumericalMethodsController(0.05, 0.9)
    return simulate(robot, controller, paper(h0), duration=3.0, plant=IdealPlant())


@pytest.fixture(scope="session")
def speed_limited_robot() -> Robot:
    """The bundled youBot with its position and speed limits only: no acceleration limit."""
    return load_robot(actuators=NO_ACTUATOR_LIMITS)


@pytest.fixture(scope="session")
def home_bounds(robot: Robot) -> VelocityBounds:
    """The default limits of the bundled youBot at its home configuration, for T0 = 0.05 s."""
    configuration = Configuration(robot, robot.home)
    return VelocityBounds.combine([limit.compute(configuration, 0.05) for limit in default_limits(robot)])


LONGEST = ("test_install.py", "test_benchmarks.py", "test_notebooks.py")
"""The modules whose tests take the longest (a fresh venv, the benchmark suite, the notebooks)."""


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config, items: list) -> None:
    """The modules with ``slow`` tests first, the longest of them first, each module's tests kept
    together and in order (its module fixtures set up once): pytest-xdist's workers start on the
    long tests and end on short ones, so that neither waits alone at the end."""
    modules: dict[str, list] = {}
    for item in items:
        modules.setdefault(item.nodeid.split("::")[0], []).append(item)

    def rank(name: str) -> tuple[int, int]:
        base = name.rsplit("/", 1)[-1]
        if base in LONGEST:
            return 0, LONGEST.index(base)
        return (1 if any(item.get_closest_marker("slow") for item in modules[name]) else 2), 0

    items[:] = [item for name in sorted(modules, key=rank) for item in modules[name]]
