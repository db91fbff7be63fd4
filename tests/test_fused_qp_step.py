"""The compiled qp step (dualmm/loop/_fused_qp_step.py) is the loop of seams: the same Result, bit for bit.

Every run here is made twice, by the compiled step and by the loop of seams (the same controller
with a ``step`` override that changes nothing, which the dispatch must leave to the seams), and the
two Results must be equal in every array, extra, parameter, limit record and summary entry (the
wall time aside), and the limits' state after the run too.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from dualmm.robots.loading import load_robot

from dualmm import _fused_qp_step as fused_qp
from dualmm import simulation
from dualmm.control.controller import NumericalMethodsController
from dualmm.limits import (
    JointAccelerationLimit,
    JointVelocityLimit,
    RobotLimits,
    WheelAccelerationLimit,
    default_limits,
)
from dualmm.loop.simulation import simulate
from dualmm.model.actuators import Actuators
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.results.result import Result
from dualmm.robots.examples import load_example_robot
from dualmm.solvers import QPSolver
from dualmm.tasks import FormationTask, TaskStack
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory, circle, line, paper

pytestmark = pytest.mark.skipif(not fused_qp.available(), reason="daqp's C entry point is not available")


class SeamController(NumericalMethodsController):
    """NumericalMethodsController itself, but with a ``step`` of its own: the loop of seams."""

    def step(self, *arguments: Any) -> Any:
        return super().step(*arguments)


def _summary(result: Result) -> str:
    summary = result.summary()
    for timing in ("wall_time", "steps_per_second"):
        summary.pop(timing)
    return json.dumps(summary, sort_keys=True, default=str)


def _limit_states(limits: list) -> list[np.ndarray]:
    states = []
    for limit in limits:
        if isinstance(limit, JointAccelerationLimit):
            states.append(limit.kernel_data().previous.copy())
        if isinstance(limit, WheelAccelerationLimit):
            states.append(limit.kernel_data().wheels.copy())
    return states


def _both(
    robot, trajectory, solver=None, q0=None, duration=None, integrator="lie", angles="spherical", **run
):
    """(compiled, seams, seam steps the compiled run took): the run made both ways, each with its own
    default limits, checked equal."""
    solver = solver or (lambda: "qp")
    calls = {"count": 0}
    seam_step = simulation._SeamSteps.__call__

    def counted(self, k):
        calls["count"] += 1
        return seam_step(self, k)

    results, states = [], []
    for controller_class in (NumericalMethodsController, SeamController):
        controller = controller_class(0.05, 0.9, solver=solver())
        limits = default_limits(robot)
        task = FormationTask(robot, angles)
        assert (simulation._fused_qp_options(robot, task, controller, IdealPlant(), limits) is not None) == (
            controller_class is NumericalMethodsController
        )
        simulation._SeamSteps.__call__ = counted
        try:
            results.append(
                simulate(
                    robot,
                    controller,
                    trajectory,
                    q0=q0,
                    duration=duration,
                    limits=limits,
                    plant=IdealPlant(integrator),
                    angles=angles,
                    **run,
                )
            )
        finally:
            simulation._SeamSteps.__call__ = seam_step
        states.append(_limit_states(limits))
        if controller_class is NumericalMethodsController:
            compiled_seam_calls = calls["count"]
    compiled, seams = results
    assert compiled.status == seams.status and compiled.reason == seams.reason
    for name in ("t", "q", "v", "h", "hd", "e", "wheels", "joints", "solver_status"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(seams, name), err_msg=name)
    assert compiled.extras.keys() == seams.extras.keys()
    for name, series in compiled.extras.items():
        np.testing.assert_array_equal(series, seams.extras[name], err_msg=name)
    assert compiled.parameters == seams.parameters and compiled.limits == seams.limits
    assert _summary(compiled) == _summary(seams)
    for compiled_state, seams_state in zip(*states, strict=True):
        np.testing.assert_array_equal(compiled_state, seams_state)
    return compiled, seams, compiled_seam_calls


@pytest.fixture(scope="module")
def h0(robot):
    return Formation(robot).coordinates(robot.home)


def test_fast_scenario_is_the_seams_bit_for_bit_with_every_step_compiled(robot, h0):
    """The paper path at 0.4 m/s (the benchmark's fast scenario): the bounds active most steps."""
    fast = paper(h0, duration=30.0, length=12.0)
    compiled, _, seam_steps = _both(robot, fast, duration=30.0)
    statuses = dict(zip(*np.unique(compiled.solver_status, return_counts=True), strict=True))
    assert statuses["constrained"] > 400 and statuses["ok"] > 100 and set(statuses) == {"ok", "constrained"}
    assert seam_steps == 0


def test_paper_scenario_and_a_circle_are_the_seams_bit_for_bit(robot, h0):
    for trajectory in (paper(h0), circle(h0, radius=0.2, period=20.0)):
        compiled, _, seam_steps = _both(robot, trajectory, duration=12.0)
        assert compiled.status == "completed" and seam_steps == 0
        assert "ok" in set(compiled.solver_status)


def test_weights_euler_and_the_paper_angles_are_the_seams_bit_for_bit(robot, h0):
    weights = np.r_[4.0, 4.0, 4.0, np.ones(8)]
    h0_paper = Formation(robot, "paper").coordinates(robot.home)
    fast = paper(h0_paper, duration=10.0, length=4.0)
    compiled, _, seam_steps = _both(
        robot, fast, lambda: QPSolver(weights=weights), duration=10.0, integrator="euler", angles="paper"
    )
    assert "constrained" in set(compiled.solver_status) and seam_steps == 0


def test_clipped_steps_are_taken_by_the_seams_between_compiled_ones(robot, h0):
    """daqp's iteration limit at 3: steps 2 and its retry fail, the solver clips (status "clipped");
    the seams take exactly those steps, the compiled step the others."""
    fast = paper(h0, duration=10.0, length=6.0)
    compiled, _, seam_steps = _both(robot, fast, lambda: QPSolver(iter_limit=3), duration=10.0)
    statuses = set(compiled.solver_status)
    assert {"clipped", "constrained", "ok"} <= statuses
    assert seam_steps == np.sum(compiled.solver_status == "clipped")


def test_recovered_steps_are_taken_by_the_seams_between_compiled_ones(h0):
    """A wheel acceleration limit of 1e-9 rad/s²: the wheel rows a slab of width 1e-10 rad/s that daqp
    reports infeasible, so the solver recovers (status "recovered")."""
    robot = load_robot(actuators=Actuators(joint_acceleration=3.0, wheel_acceleration=1e-9))
    trajectory = line(Formation(robot).coordinates(robot.home), displacement=(0.5, 0.2, -0.1), speed=0.3)
    compiled, _, seam_steps = _both(robot, trajectory, duration=3.0)
    recovered = np.sum(compiled.solver_status == "recovered")
    assert recovered > 10 and "constrained" in set(compiled.solver_status)
    assert seam_steps >= recovered


def test_a_joint_starting_at_its_limit_and_a_robot_without_accelerations_are_the_seams(
    robot, speed_limited_robot, h0
):
    _, upper, _ = robot.joint_limits()
    q0 = robot.home.copy()
    q0[5] = upper[1]  # arm 1's joint 2 at its upper limit: its box [−q̇_max, 0], ties at 0
    down = line(Formation(robot).coordinates(q0), displacement=(0.0, 0.0, -0.1), speed=0.05, duration=6.0)
    for limited in (robot, speed_limited_robot):
        compiled, _, seam_steps = _both(limited, down, q0=q0, duration=6.0)
        assert np.sum(compiled.solver_status == "constrained") >= 20 and seam_steps == 0


def test_a_robot_without_a_mecanum_base_is_the_seams_bit_for_bit():
    pr2 = load_example_robot("pr2")
    h0 = Formation(pr2).coordinates(pr2.home)
    (limits,) = default_limits(pr2)
    assert limits.kernel_data().A.shape == (0, pr2.nv)
    compiled, _, seam_steps = _both(pr2, paper(h0, duration=6.0, length=3.0), duration=6.0)
    assert compiled.status == "completed" and seam_steps == 0


def test_a_run_stopped_by_a_singular_formation_stops_as_the_seams(robot, h0):
    closing = h0.copy()
    closing[3] = 1e-8  # the tools asked to meet
    compiled, _, _ = _both(robot, SampledTrajectory([0.0, 5.0], [h0, closing]), duration=8.0)
    assert compiled.status == "stopped" and "SingularFormationError" in compiled.reason


def test_an_interrupted_run_keeps_what_the_seams_keep(robot, h0):
    def interrupt(k, t, q, v):
        if k == 7:
            raise KeyboardInterrupt

    compiled, _, _ = _both(robot, paper(h0, duration=5.0, length=3.0), duration=5.0, callback=interrupt)
    assert compiled.status == "interrupted" and len(compiled.t) == 8


def test_only_the_paper_loop_with_the_default_limits_and_the_qp_algorithm_is_compiled(robot, h0):
    options = simulation._fused_qp_options
    task, plant = FormationTask(robot), IdealPlant()
    qp = NumericalMethodsController(0.05, 0.9, solver="qp")
    assert options(robot, task, qp, plant, default_limits(robot)) is not None
    robot_limits, joint, wheel = default_limits(robot)
    assert options(robot, task, qp, plant, [robot_limits, wheel]) is not None
    assert options(robot, task, qp, plant, [robot_limits]) is not None

    class OwnRobotLimits(RobotLimits):
        pass

    class OwnQP(QPSolver):
        def solve(self, problem):
            return super().solve(problem)

    refused = [
        (TaskStack([task]), qp, plant, [robot_limits, joint, wheel]),
        (task, qp, ActuatedPlant(), [robot_limits, joint, wheel]),
        (task, qp, plant, [robot_limits, wheel, joint]),  # another order
        (task, qp, plant, [robot_limits, joint, wheel, JointVelocityLimit(robot)]),
        (task, qp, plant, [OwnRobotLimits(robot), joint, wheel]),
        (task, qp, plant, []),
        (task, NumericalMethodsController(0.05, 0.9, solver=OwnQP()), plant, [robot_limits]),
        (task, NumericalMethodsController(0.05, 0.9, solver="qp", refine=1), plant, [robot_limits]),
        (task, NumericalMethodsController(0.05, 0.9, solver="qp", weights=np.ones(5)), plant, [robot_limits]),
        (task, NumericalMethodsController(0.05, 0.9, solver="damped"), plant, [robot_limits]),
    ]
    for arguments in refused:
        assert options(robot, *arguments) is None
    other = load_example_robot("pr2")
    assert options(robot, task, qp, plant, default_limits(other)) is None  # limits of another nv


def test_perturbed_runs_and_an_unavailable_daqp_take_the_seams(robot, h0, monkeypatch):
    trajectory = paper(h0, duration=3.0, length=2.0)
    controller = NumericalMethodsController(0.05, 0.9, solver="qp")
    reference = simulate(
        robot, SeamController(0.05, 0.9, solver="qp"), trajectory, plant=IdealPlant(), noise=1e-4
    )
    noisy = simulate(robot, controller, trajectory, plant=IdealPlant(), noise=1e-4)
    np.testing.assert_array_equal(noisy.q, reference.q)
    monkeypatch.setattr(fused_qp, "available", lambda: False)
    assert (
        simulation._fused_qp_options(
            robot, FormationTask(robot), controller, IdealPlant(), default_limits(robot)
        )
        is None
    )


def test_qp_settings_are_the_solvers_options():
    weights = np.r_[4.0, 4.0, 4.0, np.ones(8)]
    solver = QPSolver(
        weights=weights, regularization=1e-7, primal_tol=1e-9, iter_limit=50, residual_damping=0.01
    )
    settings = solver.qp_settings()
    assert settings is not None
    np.testing.assert_array_equal(settings.weights, weights)
    np.testing.assert_array_equal(settings.weights_inverse, 1.0 / weights)
    assert (settings.regularization, settings.primal_tol, settings.iter_limit) == (1e-7, 1e-9, 50)
    assert settings.residual_damping == 0.01 and settings.singular_threshold == solver.singular_threshold
    from dualmm.solvers import MinNormSolver

    assert MinNormSolver().qp_settings() is None
