"""The default run (the actuated plant) in the compiled paper step: the Result of the loop of seams,
bit for bit, on the runs that saturate, lag, stop a joint on its limit, or stop the run."""

from __future__ import annotations

import numpy as np
import pytest
from dualmm.robots.loading import load_robot

from dualmm import simulation
from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.model.actuators import NO_ACTUATOR_LIMITS, Actuators
from dualmm.plants import ActuatedPlant
from dualmm.robots.examples import load_example_robot
from dualmm.solvers import MinNormSolver
from dualmm.tasks.formation import Formation
from dualmm.trajectories import FunctionTrajectory, SampledTrajectory, line, paper


class SeamActuatedPlant(ActuatedPlant):
    """The actuated plant itself, under another type: simulate runs it through the loop of seams
    (the compiled step takes the plant types it compiles, never a subclass)."""


@pytest.fixture
def loops(monkeypatch):
    """The names of the step classes simulate ran, in order."""
    ran: list[str] = []
    for name in ("_FusedSteps", "_SeamSteps"):
        original = getattr(simulation, name)

        def spy(*args, original=original, name=name, **kwargs):
            ran.append(name)
            return original(*args, **kwargs)

        monkeypatch.setattr(simulation, name, spy)
    return ran


def _home_formation(robot):
    return Formation(robot).coordinates(robot.home)


def _far(robot):
    """The tools asked 3 m apart in 10 s (tests/test_honest_runs.py's impossible CSV): joints
    clipped and stopped on their limits, the wheels saturated."""
    h0 = _home_formation(robot)
    far = h0.copy()
    far[3] = 3.0
    return SampledTrajectory(np.array([0.0, 10.0]), np.array([h0, far]), name="far")


def _meeting(robot):
    """The tools brought together in 5 s: the formation turns singular (d → 1e-9 m, below its
    singular distance; hd with d = 0 is refused before a run) and the run stops."""
    h0 = _home_formation(robot)

    def towards_zero_distance(t):
        h = np.tile(h0, (np.size(t), 1))
        h[:, 3] = np.maximum(h0[3] * (1.0 - np.asarray(t) / 5.0), 1e-9)
        return h

    return FunctionTrajectory("meeting", towards_zero_distance, 8.0, {})


LAGGED = Actuators(
    joint_acceleration=3.0, wheel_acceleration=20.0, joint_time_constant=0.08, wheel_time_constant=0.05
)

RUNS = {
    # name: (robot, trajectory, duration, controller options, integrator)
    "default paper (CLI)": (load_robot, lambda r: paper(_home_formation(r)), None, {}, "lie"),
    "no acceleration limits": (
        lambda: load_robot(actuators=NO_ACTUATOR_LIMITS),
        lambda r: paper(_home_formation(r)),
        None,
        {},
        "lie",
    ),
    "too fast line, speed limits only": (
        lambda: load_robot(actuators=NO_ACTUATOR_LIMITS),
        lambda r: line(_home_formation(r), displacement=(1.5, 0.5, 0.0), speed=1.0),
        8.0,
        {},
        "lie",
    ),
    "too fast line, euler": (
        load_robot,
        lambda r: line(_home_formation(r), displacement=(3.0, 0.0, 0.0), speed=1.0),
        8.0,
        {},
        "euler",
    ),
    "impossible distance": (load_robot, _far, None, {}, "lie"),
    "downward onto a joint limit": (
        load_robot,
        lambda r: line(_home_formation(r), displacement=(0.0, 0.0, -0.4), speed=0.3),
        6.0,
        {},
        "lie",
    ),
    "lagged actuators, weighted": (
        lambda: load_robot(actuators=LAGGED),
        lambda r: paper(_home_formation(r)),
        10.0,
        {"solver": "weighted", "weights": [4.0] * 3 + [1.0] * 8},
        "lie",
    ),
    "pr2 (no mecanum base)": (
        lambda: load_example_robot("pr2"),
        lambda r: paper(_home_formation(r)),
        10.0,
        {},
        "euler",
    ),
    "singular formation stop": (load_robot, _meeting, None, {}, "lie"),
    "singular jacobian stop": (
        load_robot,
        lambda r: line(_home_formation(r), (0.0, 0.0, 0.3), speed=0.1),
        2.0,
        {"solver": MinNormSolver(singular_threshold=0.371)},
        "lie",
    ),
}


def simulate_with(robot, controller, trajectory, duration, plant):
    return simulation.simulate(robot, controller, trajectory, duration=duration, plant=plant)


def assert_same_result(compiled, seams):
    for name in ("t", "q", "v", "h", "hd", "e", "wheels", "joints", "solver_status"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(seams, name), err_msg=name)
    assert (compiled.status, compiled.reason) == (seams.status, seams.reason)
    assert compiled.extras.keys() == seams.extras.keys()
    for name, series in compiled.extras.items():
        np.testing.assert_array_equal(series, seams.extras[name], err_msg=name)
    assert compiled.parameters == seams.parameters and compiled.limits == seams.limits
    summary, expected = compiled.summary(), seams.summary()
    assert summary["limits"] == expected["limits"] and summary["verdict"] == expected["verdict"]


@pytest.mark.parametrize("case", list(RUNS))
def test_compiled_actuated_step_gives_the_result_of_the_loop_of_seams_bit_for_bit(case, loops):
    make_robot, make_trajectory, duration, options, integrator = RUNS[case]
    robot = make_robot()
    controller = NumericalMethodsController(0.05, 0.9, **options)
    trajectory = make_trajectory(robot)
    compiled, seams = (
        simulate_with(robot, controller, trajectory, duration, plant(integrator))
        for plant in (ActuatedPlant, SeamActuatedPlant)
    )
    assert loops == ["_FusedSteps", "_SeamSteps"]
    assert_same_result(compiled, seams)
    assert "v_command" in compiled.extras and compiled.v_command.shape == compiled.v.shape


def test_the_cases_reach_what_they_are_named_for():
    """The saturations, the stops on a limit and the two kinds of stopped run are exercised."""
    results = {}
    cases = (
        "impossible distance",
        "lagged actuators, weighted",
        "singular formation stop",
        "singular jacobian stop",
    )
    for case in cases:
        make_robot, make_trajectory, duration, options, integrator = RUNS[case]
        robot = make_robot()
        controller = NumericalMethodsController(0.05, 0.9, **options)
        plant = ActuatedPlant(integrator)
        results[case] = (robot, simulate_with(robot, controller, make_trajectory(robot), duration, plant))
    robot, far = results["impossible distance"]
    lower, upper, _ = robot.joint_limits()
    assert np.any((far.joints == upper) | (far.joints == lower))  # a joint stopped exactly on a limit
    saturated = far.v_command[:-1] != far.v[:-1]
    assert saturated[:, :3].any() and saturated[:, 3:].any()  # the twist scaled, joints clipped
    _, lagged = results["lagged actuators, weighted"]
    assert np.all(lagged.v_command[:-1, 3:] != lagged.v[:-1, 3:])  # every period lags
    _, meeting = results["singular formation stop"]
    assert meeting.status == "stopped" and "SingularFormationError" in meeting.reason
    _, upward = results["singular jacobian stop"]
    assert upward.status == "stopped" and "SingularTaskError" in upward.reason


def test_the_default_run_of_the_command_line_takes_the_compiled_step(tmp_path, loops):
    assert main(["simulate", "--out", str(tmp_path / "run"), "--no-plots", "--no-html"]) == 0
    assert loops == ["_FusedSteps"]
