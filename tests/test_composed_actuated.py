"""The default run (the actuated plant) in the composed loop (compiled kinematics): the Result of the
loop of seams (Pinocchio's kinematics) to 1e-12, on the runs that saturate, lag, stop a joint on
its limit, or stop the run."""

from __future__ import annotations

import numpy as np
import pytest
from seam_comparison import assert_close, assert_tree_close

from dualmm.control.controller import NumericalMethodsController
from dualmm.loop import simulation
from dualmm.model.actuators import NO_ACTUATOR_LIMITS, Actuators
from dualmm.plants import ActuatedPlant
from dualmm.robots.examples import load_example_robot
from dualmm.robots.loading import load_robot
from dualmm.solvers import MinNormSolver
from dualmm.tasks.formation import Formation
from dualmm.trajectories import FunctionTrajectory, SampledTrajectory, line, paper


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


def simulate_with(robot, controller, trajectory, duration, plant, kinematics="auto"):
    return simulation.simulate(
        robot, controller, trajectory, duration=duration, plant=plant, kinematics=kinematics
    )


ILL_CONDITIONED_FROM = {"impossible distance": 78}
"""Runs whose J turns ill-conditioned, from that step on: "impossible distance" stretches both arms
(σ_min of J from 0.371 at home to 0.041 at step 78, 0.018 at step 150, the error |e| growing to
2.2), where the minimum-norm solve amplifies the kinematics' round-off (≤ 1e-15) about 3× a step:
Δq 4e-15 at step 80, 8e-11 at 90, 3e-6 at 150, 0.056 at 200 (the loop of seams against itself with
another kinematics would do the same). Compared to 1e-12 before that step; after it, both runs
only reach what the case is named for (test_the_cases_reach_what_they_are_named_for)."""


def assert_same_result(compiled, seams, case=""):
    """The same rows, statuses and stop, the series to 1e-12 (:func:`seam_comparison.assert_close`),
    the same parameters but the kinematics and the stages, the same limits' summary and verdict."""
    rows = ILL_CONDITIONED_FROM.get(case)
    assert_close(compiled, seams, rows)
    assert compiled.status == seams.status
    assert compiled.reason.split(":")[:2] == seams.reason.split(":")[:2]  # when and which error
    assert compiled.parameters.pop("kinematics") == "compiled"
    assert seams.parameters.pop("kinematics") == "pinocchio"
    assert compiled.parameters.pop("stages")["compiled"] and seams.parameters.pop("stages")["compiled"] == []
    assert compiled.parameters == seams.parameters and compiled.limits == seams.limits
    if rows is not None:
        return
    summary, expected = compiled.summary(), seams.summary()
    assert_tree_close(summary["limits"], expected["limits"])
    assert_tree_close(summary["verdict"], expected["verdict"])


@pytest.mark.parametrize("case", list(RUNS))
def test_the_composed_actuated_loop_gives_the_result_of_the_loop_of_seams(case):
    make_robot, make_trajectory, duration, options, integrator = RUNS[case]
    robot = make_robot()
    controller = NumericalMethodsController(0.05, 0.9, **options)
    trajectory = make_trajectory(robot)
    compiled, seams = (
        simulate_with(robot, controller, trajectory, duration, ActuatedPlant(integrator), kinematics)
        for kinematics in ("auto", "pinocchio")
    )
    assert_same_result(compiled, seams, case)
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
