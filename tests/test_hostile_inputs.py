"""The public API on hostile inputs: a DualmmError naming the argument (or a valid result), never a
raw numpy/LAPACK exception, a silent truncation or NaN out."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.core.angles import wrap_angle
from dualmm.core.run_limits import MIN_PERIOD
from dualmm.errors import DualmmError, InvalidArrayError, InvalidParameterError
from dualmm.loop.simulation import simulate
from dualmm.solvers import SOLVERS, VelocityProblem, make_solver
from dualmm.tasks.formation import Formation, formation_coordinates, formation_task, task_difference
from dualmm.trajectories import SampledTrajectory, paper


@pytest.fixture(scope="module")
def task(robot, home_bounds):
    """(h, J, bounds) at the home configuration."""
    h, J = Formation(robot).task(robot.home)
    return h, J, home_bounds


@pytest.fixture(scope="module")
def trajectory(robot):
    return paper(Formation(robot).coordinates(robot.home))


@pytest.fixture(autouse=True)
def no_complex_truncation():
    """numpy's ComplexWarning (a complex value cast to float) fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        yield


@pytest.mark.parametrize("solver", list(SOLVERS))
@pytest.mark.parametrize("with_bounds", [False, True])
def test_huge_jacobian_is_an_invalid_array_error_for_every_solver(task, solver, with_bounds):
    h, J, bounds = task
    controller = NumericalMethodsController(0.05, 0.9, solver=solver)
    with pytest.raises(InvalidArrayError, match="overflows float64"):
        controller.command(h, J * 1e200, h, h + 0.01, bounds=bounds if with_bounds else None)


@pytest.mark.parametrize("solver", list(SOLVERS))
def test_a_solve_that_overflows_gives_an_error_not_an_infinite_velocity(task, solver):
    _, J, bounds = task
    problem = VelocityProblem(J, np.full(6, 1e308), bounds=bounds if solver == "qp" else None)
    try:
        v = make_solver(solver).solve(problem).v
    except DualmmError:
        return
    assert np.all(np.isfinite(v))


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: wrap_angle("abc"), "angle"),
        (lambda: wrap_angle(np.array([1.0, None], dtype=object)), "angle"),
        (lambda: wrap_angle(1 + 2j), "angle"),
        (lambda: wrap_angle(np.nan), "angle"),
        (lambda: task_difference(np.zeros((3, 6)), np.zeros((2, 6))), "broadcast"),
        (lambda: task_difference(np.zeros(6), "abcdef"), "h_b"),
        (lambda: formation_coordinates([np.nan, 0, 0], [1, 0, 0]), "p1 must be finite"),
        (lambda: formation_coordinates([0, 0, 0], [np.inf, 0, 0]), "p2 must be finite"),
        (lambda: formation_task([0, 0, 0], [1, 0, 0], np.zeros((3, 11)), np.full((3, 11), np.nan)), "J2"),
        (lambda: formation_task([0, 0, 0], [1 + 1j, 0, 0], np.zeros((3, 11)), np.zeros((3, 11))), "p2"),
        (lambda: SampledTrajectory([0, 1], [[0, 0, 0, 0.0, 0, 0], [0, 0, 0, 0.3, 0, 0]]), "d must be > 0"),
        (lambda: SampledTrajectory([0, 1], [[0, 0, 0, -1, 0, 0]] * 2), "d must be > 0"),
        (lambda: SampledTrajectory(["0", "1"], [[0, 0, 0, 1, 0, 0]] * 2), "times"),
    ],
)
def test_bad_numbers_are_refused_naming_the_argument(call, name):
    with pytest.raises(DualmmError, match=name):
        call()


def test_strings_and_complex_numbers_are_refused_not_converted(robot, task, trajectory):
    h, J, _ = task
    controller = NumericalMethodsController(0.05, 0.9)
    cases = {
        "t": lambda: trajectory.sample("abc"),
        "t'": lambda: trajectory.sample("1.0"),  # a numeric string is still a string
        "psi": lambda: robot.configuration(psi="0.5"),
        "x": lambda: robot.configuration(x=1j),
        "q": lambda: Formation(robot).task(robot.home + 0j),
        "q'": lambda: robot.joint_positions(robot.home.astype(complex)),
        "h": lambda: controller.command(h + 1j, J, h, h),
        "J": lambda: controller.command(h, J + 0j, h, h),
        "hd_next": lambda: controller.command(h, J, h, [str(x) for x in h]),
        "gains": lambda: NumericalMethodsController(0.05, np.full(6, 0.9 + 0j)),
    }
    for name, call in cases.items():
        with pytest.raises(DualmmError, match=name.rstrip("'")):
            call()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"solver": np.array(["qp"])}, "solver must be one of"),
        ({"solver": "qp", "iter_limit": 0.5}, "iter_limit must be an integer"),
        ({"solver": "qp", "iter_limit": True}, "iter_limit must be an integer"),
        ({"solver": "qp", "residual_damping": "0"}, "residual_damping"),
        ({"solver": "damped", "threshold": "0.1"}, "threshold"),
    ],
)
def test_solver_options_of_the_wrong_type_are_refused(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        NumericalMethodsController(0.05, 0.9, **kwargs)


@pytest.mark.parametrize("period", [1e-320, 5e-324, MIN_PERIOD / 2, "0.05"])
def test_a_period_below_the_minimum_or_not_a_number_is_refused(period):
    with pytest.raises(InvalidParameterError, match="period"):
        NumericalMethodsController(period, 0.9)


def test_the_minimum_period_still_gives_a_finite_command(task):
    h, J, _ = task
    v = NumericalMethodsController(MIN_PERIOD, 0.9).command(h, J, h, h + 1e-9)
    assert np.all(np.isfinite(v))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seed": -1}, "seed must be an integer ≥ 0"),
        ({"seed": 2**63}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"delay_steps": 10**20}, "delay_steps"),
        ({"noise": 1e300}, "noise must be a standard deviation in"),
        ({"duration": 1e300}, "would need .* of memory"),
        ({"duration": 1e12}, "shorten the duration or lengthen the period"),
    ],
)
def test_simulate_refuses_unbounded_options_before_running(robot, trajectory, kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        simulate(robot, NumericalMethodsController(0.05, 0.9), trajectory, **{"duration": 0.2, **kwargs})
