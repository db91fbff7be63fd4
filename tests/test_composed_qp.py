"""The qp solver under the default limits in the composed loop (dualmm/loop/qp_stages.py), on the ideal
and the actuated plant: the Result of the loop of seams to 1e-12, its statuses, every bound held, and
the rare steps (daqp not optimal: clipping, recovery) taken by the seams inside the same driver.

The composed loop computes the tools with the compiled kinematics, the seams with Pinocchio: the two
differ at round-off (≤ 1e-15), which a constrained QP amplifies as its conditioning says —
δv ≈ ‖H⁻¹‖ δJᵀr with H = JᵀJ + εM, ‖H⁻¹‖ up to 1/ε = 1e8 along J's null space — to about 1e-9 in v
at a step from rest (tests/test_composed_qp.py::test_pinocchios_seams_differ_by_the_qps_own_round_off).
So the equality is checked against the loop of seams fed the compiled kinematics (``seams_on_the_
compiled_kinematics``: the same tool placements and Jacobians, every other seam — task, limits,
solver, plant — its own): what is compared is the stages, not two computations of the same frames.
"""

from __future__ import annotations

import numpy as np
import pytest
from seam_comparison import assert_close, seams_on_the_compiled_kinematics

from dualmm.control.controller import NumericalMethodsController
from dualmm.limits import JointVelocityLimit, RobotLimits, default_limits
from dualmm.loop import host_stages
from dualmm.loop.compose import QPPlan, composable
from dualmm.loop.simulation import simulate
from dualmm.model.actuators import Actuators
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.results.limits_report import limits_report
from dualmm.robots.examples import load_example_robot
from dualmm.robots.loading import load_robot
from dualmm.solvers import MinNormSolver, QPSolver
from dualmm.solvers._daqp_kernel import available
from dualmm.solvers.problem import QPSettings
from dualmm.tasks import FormationTask, TaskStack
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory, line, paper

PLANTS = {"ideal": IdealPlant, "actuated": ActuatedPlant}


def _both(robot, trajectory, monkeypatch, *, plant="actuated", solver=QPSolver, **run):
    """(composed, seams, steps the composed run handed to the seams): the same run twice, each with
    its own controller, limits and plant, every Configuration (the seams', and those of the steps
    the composed run hands over) on the compiled kinematics."""
    calls = {"count": 0}
    seam_step = host_stages.HostStages.__call__

    def counted(self, k):
        calls["count"] += 1
        return seam_step(self, k)

    results = []
    for kinematics in ("auto", "pinocchio"):
        with monkeypatch.context() as patch:
            seams_on_the_compiled_kinematics(robot, patch)  # the composed run's host steps too
            patch.setattr(host_stages.HostStages, "__call__", counted)
            calls["count"] = 0
            controller = NumericalMethodsController(0.05, 0.9, solver=solver())
            results.append(
                simulate(
                    robot, controller, trajectory, limits=default_limits(robot),
                    plant=PLANTS[plant](run.get("integrator", "lie")), kinematics=kinematics, **run,
                )
            )  # fmt: skip
            if kinematics == "auto":
                handed = calls["count"]
    composed, seams = results
    assert composed.parameters["kinematics"] == "compiled"
    assert seams.parameters["kinematics"] == "pinocchio"
    assert composed.status == seams.status and composed.reason == seams.reason
    assert_close(composed, seams)
    if not {"clipped", "recovered"} & set(composed.solver_status):  # those may break the linear rows
        assert limits_report(composed)["respected"]
    return composed, seams, handed


@pytest.fixture(scope="module")
def h0(robot):
    return Formation(robot).coordinates(robot.home)


@pytest.mark.parametrize("plant", PLANTS)
def test_the_paper_scenario_is_the_loop_of_seams(robot, h0, plant, monkeypatch):
    composed, _, handed = _both(robot, paper(h0), monkeypatch, plant=plant)
    assert handed == 0 and composed.status == "completed"
    assert {"ok", "constrained"} <= set(composed.solver_status)


@pytest.mark.parametrize("plant", PLANTS)
def test_a_fast_line_with_daqp_in_most_steps_is_the_loop_of_seams(robot, h0, plant, monkeypatch):
    """The paper path at 0.4 m/s (the benchmark's fast scenario): the bounds active most steps."""
    fast = paper(h0, duration=15.0, length=6.0)
    composed, _, handed = _both(robot, fast, monkeypatch, plant=plant, duration=15.0)
    assert handed == 0
    assert np.mean(composed.solver_status == "constrained") > 0.5


@pytest.mark.parametrize("plant", PLANTS)
def test_weights_euler_and_the_paper_angles_are_the_loop_of_seams(plant, monkeypatch):
    robot = load_robot()
    h0_paper = Formation(robot, "paper").coordinates(robot.home)
    weights = np.linspace(1.0, 3.0, robot.nv)
    composed, _, handed = _both(
        robot, paper(h0_paper, duration=8.0, length=4.0), monkeypatch, plant=plant,
        solver=lambda: QPSolver(weights=weights), duration=8.0, integrator="euler", angles="paper",
    )  # fmt: skip
    assert handed == 0 and "constrained" in set(composed.solver_status)


@pytest.mark.parametrize("plant", PLANTS)
def test_a_joint_starting_at_its_limit_and_no_acceleration_limits_are_the_loop_of_seams(
    robot, speed_limited_robot, plant, monkeypatch
):
    _, upper, _ = robot.joint_limits()
    q0 = robot.home.copy()
    q0[5] = upper[1]  # arm 1's joint 2 at its upper limit: its box [−q̇_max, 0], ties at 0
    down = line(Formation(robot).coordinates(q0), displacement=(0.0, 0.0, -0.1), speed=0.05, duration=6.0)
    for limited in (robot, speed_limited_robot):
        composed, _, handed = _both(limited, down, monkeypatch, plant=plant, q0=q0, duration=6.0)
        assert handed == 0 and np.sum(composed.solver_status == "constrained") >= 20


@pytest.mark.parametrize("plant", PLANTS)
def test_pr2_without_a_mecanum_base_is_the_loop_of_seams(plant, monkeypatch):
    pr2 = load_example_robot("pr2")
    h0 = Formation(pr2).coordinates(pr2.home)
    (limits,) = default_limits(pr2)
    assert limits.bounds.A.shape == (0, pr2.nv)
    composed, _, handed = _both(
        pr2, paper(h0, duration=6.0, length=3.0), monkeypatch, plant=plant, duration=6.0
    )
    assert composed.status == "completed" and handed == 0


@pytest.mark.skipif(not available(), reason="daqp's C entry point is not available")
@pytest.mark.parametrize("plant", PLANTS)
def test_clipped_steps_are_handed_to_the_seams_between_compiled_ones(robot, h0, plant, monkeypatch):
    """daqp's iteration limit at 3: step 2 and its retry fail, the solver clips (status "clipped"):
    the seams take exactly those steps inside the composed run, the compiled stages the others."""
    fast = paper(h0, duration=10.0, length=6.0)
    composed, _, handed = _both(
        robot, fast, monkeypatch, plant=plant, solver=lambda: QPSolver(iter_limit=3), duration=10.0
    )
    assert {"clipped", "constrained", "ok"} <= set(composed.solver_status)
    assert handed == np.sum(composed.solver_status == "clipped")


@pytest.mark.skipif(not available(), reason="daqp's C entry point is not available")
@pytest.mark.parametrize("plant", PLANTS)
def test_recovered_steps_are_handed_to_the_seams_between_compiled_ones(plant, monkeypatch):
    """A wheel acceleration limit of 1e-9 rad/s²: the wheel rows a slab of width 1e-10 rad/s that daqp
    reports infeasible, so the solver recovers (status "recovered")."""
    robot = load_robot(actuators=Actuators(joint_acceleration=3.0, wheel_acceleration=1e-9))
    trajectory = line(Formation(robot).coordinates(robot.home), displacement=(0.5, 0.2, -0.1), speed=0.3)
    composed, _, handed = _both(robot, trajectory, monkeypatch, plant=plant, duration=3.0)
    recovered = np.sum(composed.solver_status == "recovered")
    assert recovered > 10 and "constrained" in set(composed.solver_status)
    assert handed >= recovered


def test_without_daqps_c_entry_point_every_daqp_step_is_handed_to_the_seams(robot, h0, monkeypatch):
    from dualmm.solvers import _daqp_kernel

    monkeypatch.setattr(_daqp_kernel, "available", lambda: False)
    composed, _, handed = _both(robot, paper(h0, duration=4.0, length=2.0), monkeypatch, duration=4.0)
    assert handed == np.sum(composed.solver_status == "constrained") > 0


def test_pinocchios_seams_differ_by_the_qps_own_round_off(robot, h0):
    """Against the seams on Pinocchio's kinematics the composed qp run differs by what the QP makes of
    a round-off of J: at most about 1e-9 in v on the paper scenario (measured 6e-10 at the first
    constrained step after rest), never a different status."""
    runs = [
        simulate(robot, NumericalMethodsController(0.05, 0.9, solver="qp"), paper(h0), kinematics=kinematics)
        for kinematics in ("auto", "pinocchio")
    ]
    composed, seams = runs
    np.testing.assert_array_equal(composed.solver_status, seams.solver_status)
    for name in ("q", "v"):
        np.testing.assert_allclose(
            getattr(composed, name), getattr(seams, name), rtol=0, atol=1e-8, err_msg=name
        )


def test_a_run_stopped_by_a_singular_formation_stops_as_the_seams(robot, h0, monkeypatch):
    closing = h0.copy()
    closing[3] = 1e-8  # the tools asked to meet
    composed, _, _ = _both(robot, SampledTrajectory([0.0, 5.0], [h0, closing]), monkeypatch, duration=8.0)
    assert composed.status == "stopped" and "SingularFormationError" in composed.reason


def test_an_interrupted_run_keeps_what_the_seams_keep(robot, h0, monkeypatch):
    def interrupt(k, t, q, v):
        if k == 7:
            raise KeyboardInterrupt

    trajectory = paper(h0, duration=5.0, length=3.0)
    composed, _, _ = _both(robot, trajectory, monkeypatch, duration=5.0, callback=interrupt)
    assert composed.status == "interrupted" and len(composed.t) == 8


def test_the_paper_loop_with_limits_that_declare_kernels_and_the_qp_algorithm_is_composed(robot):
    """Any list of limits with kernels composes (any subset, any order, a class repeated); a limit
    without kernels, a solver that overrides the qp's algorithm, another task, refinement or another
    solver does not."""
    task, plans = FormationTask(robot), []
    qp = NumericalMethodsController(0.05, 0.9, solver="qp")
    robot_limits, joint, wheel = default_limits(robot)
    lists = (
        [robot_limits, joint, wheel], [robot_limits, wheel], [robot_limits], [robot_limits, wheel, joint],
        [robot_limits, joint, wheel, JointVelocityLimit(robot)], [JointVelocityLimit(robot)],
    )  # fmt: skip
    for plant in (IdealPlant(), ActuatedPlant("euler")):
        for limits in lists:
            plans.append(composable(task, qp, plant, limits, robot.nv))
    assert all(isinstance(plan, QPPlan) for plan in plans)
    assert [plan.limits.rows for plan in plans[:6]] == [8, 8, 4, 8, 8, 0]
    # a stack of compiled tasks composes too (issue 22: dualmm.loop.task_stages)
    assert isinstance(
        composable(TaskStack([task]), qp, IdealPlant(), [robot_limits, joint, wheel], robot.nv), QPPlan
    )

    class OwnRobotLimits(RobotLimits):
        def compute(self, configuration, dt):
            return super().compute(configuration, dt)

    class OwnQP(QPSolver):
        def solve(self, problem):
            return super().solve(problem)

    plant = IdealPlant()
    refused = [
        (task, qp, plant, [OwnRobotLimits(robot), joint, wheel]),
        (task, qp, plant, []),
        (task, NumericalMethodsController(0.05, 0.9, solver=OwnQP()), plant, [robot_limits]),
        (task, NumericalMethodsController(0.05, 0.9, solver="qp", refine=1), plant, [robot_limits]),
        (task, NumericalMethodsController(0.05, 0.9, solver="qp", weights=np.ones(5)), plant, [robot_limits]),
        (task, NumericalMethodsController(0.05, 0.9, solver="damped"), plant, [robot_limits]),
    ]
    for arguments in refused:
        assert composable(*arguments, robot.nv) is None
    assert composable(task, qp, plant, default_limits(load_example_robot("pr2")), robot.nv) is None


def test_perturbed_qp_runs_are_composed(robot, h0):
    """Noise on a qp run composes (dualmm/loop/perturbation.py; tests/test_composed_perturbations.py
    compares the perturbed runs stage by stage); against the seams on Pinocchio's kinematics, the qp's
    own round-off amplification as in test_pinocchios_seams_differ_by_the_qps_own_round_off."""
    trajectory = paper(h0, duration=3.0, length=2.0)
    runs = [
        simulate(
            robot,
            NumericalMethodsController(0.05, 0.9, solver="qp"),
            trajectory,
            noise=1e-4,
            kinematics=kinematics,
        )
        for kinematics in ("auto", "pinocchio")
    ]
    assert [run.parameters["kinematics"] for run in runs] == ["compiled", "pinocchio"]
    np.testing.assert_array_equal(runs[0].solver_status, runs[1].solver_status)
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-8)


def test_the_qp_solvers_compiled_stage_is_its_options():
    weights = np.r_[4.0, 4.0, 4.0, np.ones(8)]
    solver = QPSolver(
        weights=weights, regularization=1e-7, primal_tol=1e-9, iter_limit=50, residual_damping=0.01
    )
    settings = solver.compiled_stage()
    assert settings is not None
    np.testing.assert_array_equal(settings.weights, weights)
    np.testing.assert_array_equal(settings.weights_inverse, 1.0 / weights)
    assert (settings.regularization, settings.primal_tol, settings.iter_limit) == (1e-7, 1e-9, 50)
    assert settings.residual_damping == 0.01 and settings.singular_threshold == solver.singular_threshold
    assert isinstance(settings, QPSettings)
    assert not isinstance(MinNormSolver().compiled_stage(), QPSettings)
