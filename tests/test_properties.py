"""Property-based: every array argument of the public API, given random finite and non-finite
arrays, wrong shapes, other dtypes (int, bool, complex, str, object), strings, None or scalars,
gives a valid result (finite numbers) or a DualmmError, never another exception and never NaN.

Fixed seed (``derandomize``), no deadline, 60 examples a property."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from dualmm.control.controller import NumericalMethodsController
from dualmm.core.angles import wrap_angle
from dualmm.errors import DualmmError
from dualmm.loop.simulation import simulate
from dualmm.results.result import Result
from dualmm.solvers import SOLVERS, VelocityProblem, VelocitySolution, make_solver
from dualmm.tasks.formation import (
    Formation,
    formation_coordinates,
    formation_task,
    shape_gradient,
    task_difference,
)
from dualmm.trajectories import SampledTrajectory, paper

PROPERTY = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
SCALARS = st.one_of(
    ANY_FLOAT,
    st.floats(-10, 10),
    st.integers(-(2**70), 2**70),
    st.complex_numbers(max_magnitude=10),
    st.text(max_size=4),
    st.none(),
    st.booleans(),
)


def _arrays(shape: Any) -> st.SearchStrategy[np.ndarray]:
    return st.one_of(
        hnp.arrays(np.float64, shape, elements=ANY_FLOAT),
        hnp.arrays(np.float64, shape, elements=st.floats(-2.0, 2.0)),  # plausible: reaches the deep paths
        hnp.arrays(np.float64, shape, elements=st.floats(-1e300, 1e300)),  # finite but huge
        hnp.arrays(np.float32, shape, elements=st.floats(-2.0, 2.0, width=32)),
        hnp.arrays(np.int64, shape, elements=st.integers(-3, 3)),
        hnp.arrays(np.complex128, shape, elements=st.complex_numbers(max_magnitude=2)),
        hnp.arrays(np.bool_, shape),
        hnp.arrays("U3", shape),
        hnp.arrays(object, shape, elements=st.one_of(st.none(), st.floats(-1, 1), st.text(max_size=2))),
    )


def hostile(shape: tuple[int, ...]) -> st.SearchStrategy[Any]:
    """Arrays of the expected ``shape`` (often) or of any small shape, of every dtype, and non-arrays."""
    return st.one_of(
        _arrays(st.just(shape)),
        _arrays(st.just(shape)),
        _arrays(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=7)),
        st.lists(ANY_FLOAT, max_size=8),
        SCALARS,
    )


def _assert_finite(value: Any) -> None:
    """Every number in ``value`` (arrays, tuples, solutions, results) is finite."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            assert np.all(np.isfinite(value)), value
    elif isinstance(value, (tuple, list)):
        for item in value:
            _assert_finite(item)
    elif isinstance(value, (float, np.floating)):
        assert math.isfinite(value), value
    elif isinstance(value, VelocitySolution):
        _assert_finite(value.v)
        assert math.isfinite(value.sigma_min) and math.isfinite(value.bounds_violation)
    elif isinstance(value, Result):
        _assert_finite([value.t, value.q, value.v, value.h, value.hd, value.e, value.wheels, value.joints])


def _valid_or_dualmm_error(call: Any, *args: Any, **kwargs: Any) -> Any:
    try:
        value = call(*args, **kwargs)
    except DualmmError:
        return None
    _assert_finite(value)
    return value


@pytest.fixture(scope="module")
def home_task(robot, home_bounds):
    h, J = Formation(robot).task(robot.home)
    return h, J, home_bounds


@PROPERTY
@given(angle=hostile((5,)))
def test_wrap_angle(angle):
    wrapped = _valid_or_dualmm_error(wrap_angle, angle)
    if wrapped is not None:
        assert np.all((wrapped > -math.pi) & (wrapped <= math.pi))


@PROPERTY
@given(h_a=hostile((6,)), h_b=hostile((2, 6)))
def test_task_difference(h_a, h_b):
    _valid_or_dualmm_error(task_difference, h_a, h_b)


@PROPERTY
@given(p1=hostile((3,)), p2=hostile((3,)), angles=st.sampled_from(["spherical", "paper", "x", 3]))
def test_formation_coordinates(p1, p2, angles):
    _valid_or_dualmm_error(formation_coordinates, p1, p2, angles)


@PROPERTY
@given(r=hostile((3,)))
def test_shape_gradient(r):
    _valid_or_dualmm_error(shape_gradient, r)


@PROPERTY
@given(p1=hostile((3,)), p2=hostile((3,)), J1=hostile((3, 11)), J2=hostile((3, 11)))
def test_formation_task(p1, p2, J1, J2):
    _valid_or_dualmm_error(formation_task, p1, p2, J1, J2)


@PROPERTY
@given(
    solver=st.sampled_from(list(SOLVERS)),
    which=st.sampled_from(["h", "J", "hd_now", "hd_next", "secondary"]),
    data=st.data(),
    with_bounds=st.booleans(),
)
def test_controller_command(home_task, solver, which, data, with_bounds):
    h, J, bounds = home_task
    arguments = {"h": h, "J": J, "hd_now": h, "hd_next": h + 0.01, "secondary": None}
    shape = {"J": (6, 11), "secondary": (11,)}.get(which, (6,))
    arguments[which] = data.draw(hostile(shape), label=which)
    controller = NumericalMethodsController(0.05, 0.9, solver=solver)
    _valid_or_dualmm_error(controller.command, bounds=bounds if with_bounds else None, **arguments)


@PROPERTY
@given(solver=st.sampled_from(list(SOLVERS)), J=hostile((6, 11)), b=hostile((6,)), with_bounds=st.booleans())
def test_solvers(home_task, solver, J, b, with_bounds):
    bounds = home_task[2] if with_bounds else None
    try:
        problem = VelocityProblem(J, b, bounds=bounds)
    except DualmmError:
        return
    _valid_or_dualmm_error(make_solver(solver).solve, problem)


@PROPERTY
@given(period=SCALARS, gains=hostile((6,)), solver=st.one_of(st.sampled_from(list(SOLVERS)), SCALARS))
def test_controller_construction(home_task, period, gains, solver):
    h, J, _ = home_task
    try:
        controller = NumericalMethodsController(period, gains, solver=solver)
    except DualmmError:
        return
    _valid_or_dualmm_error(controller.command, h, J, h, h + 1e-3)


@PROPERTY
@given(x=SCALARS, y=SCALARS, psi=SCALARS, arm1=hostile((4,)), arm2=st.one_of(st.none(), hostile((4,))))
def test_robot_configuration(robot, x, y, psi, arm1, arm2):
    q = _valid_or_dualmm_error(robot.configuration, x, y, psi, arm1, arm2)
    if q is not None:
        _valid_or_dualmm_error(Formation(robot).task, q)


@pytest.mark.filterwarnings("ignore:Robot.velocity_bounds is deprecated:DeprecationWarning")
@PROPERTY
@given(q=hostile((12,)), v=hostile((11,)), dt=SCALARS, method=st.sampled_from(["lie", "euler", "rk4"]))
def test_robot_kinematics(robot, q, v, dt, method):
    _valid_or_dualmm_error(Formation(robot).task, q)
    _valid_or_dualmm_error(robot.integrate, q, v, dt, method)
    _valid_or_dualmm_error(robot.velocity_bounds, q, dt)
    _valid_or_dualmm_error(robot.joint_positions, q)


@PROPERTY
@given(t=hostile((7,)))
def test_trajectory_sample(robot, t):
    trajectory = paper(Formation(robot).coordinates(robot.home))
    _valid_or_dualmm_error(trajectory.sample, t)


@PROPERTY
@given(times=hostile((4,)), samples=hostile((4, 6)), t=st.floats(-10, 10))
def test_sampled_trajectory(times, samples, t):
    try:
        trajectory = SampledTrajectory(times, samples)
    except DualmmError:
        return
    _valid_or_dualmm_error(trajectory.sample, t)


@PROPERTY
@given(
    q0=st.one_of(st.none(), hostile((12,))),
    noise=hostile((6,)),
    duration=st.sampled_from([0.1, 0.0, -1.0, math.nan, math.inf, 1e300, "1", 1j, None]),
    seed=st.one_of(st.integers(-5, 5), st.sampled_from([2**64, 1.5, "0", None])),
)
def test_simulate(robot, q0, noise, duration, seed):
    trajectory = paper(Formation(robot).coordinates(robot.home))
    controller = NumericalMethodsController(0.05, 0.9, solver="damped")
    _valid_or_dualmm_error(
        simulate, robot, controller, trajectory, q0=q0, duration=duration, noise=noise, seed=seed
    )


@PROPERTY
@given(data=st.binary(max_size=4000), flips=st.lists(st.integers(0, 10**6), max_size=8))
def test_result_load_of_random_or_damaged_bytes(tmp_path_factory, saved_result_bytes, data, flips):
    folder = tmp_path_factory.mktemp("damaged")
    damaged = bytearray(saved_result_bytes)
    for position in flips:  # bit flips in a real result file
        damaged[position % len(damaged)] ^= 0xFF
    for name, content in (("random.npz", data), ("flipped.npz", bytes(damaged))):
        (folder / name).write_bytes(content)
        result = _valid_or_dualmm_error(Result.load, folder / name)
        if result is not None:  # a flip that missed everything checked (e.g. in a zip comment)
            assert result.status in ("completed", "stopped", "interrupted")


@pytest.fixture(scope="module")
def saved_result_bytes(robot, tmp_path_factory):
    trajectory = paper(Formation(robot).coordinates(robot.home))
    result = simulate(robot, NumericalMethodsController(0.05, 0.9), trajectory, duration=0.5)
    return result.save(tmp_path_factory.mktemp("saved") / "result.npz").read_bytes()
