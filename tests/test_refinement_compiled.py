"""The refinement's compiled corrections (dualmm/control/_refinement_kernels.py) against the seams they
replace.

The compiled path serves the formation task with a minimum-(M-)norm solver (min_norm, weighted) or
the damped solver;
it runs the seams' arithmetic, so every corrected v, σ_min, status and reported residual must be
the seams' bits. The seams are forced by a formation task that computes through ``compute``
only (a subclass: it declares no compiled formation) — the same h and J, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

import dualmm.control.refinement
from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.configuration import Configuration
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.examples import load_example_robot
from dualmm.robots.loading import load_robot
from dualmm.solvers import MinNormSolver
from dualmm.tasks import FormationTask, TaskStack
from dualmm.tasks.formation import Formation
from dualmm.tasks.formation_task import formation_angles
from dualmm.trajectories import circle, paper

PERIOD, GAIN = 0.05, 0.9
NO_EARLY_STOP = 1e-300


class SeamFormationTask(FormationTask):
    """The formation task evaluated through ``compute`` only: the refinement's seams."""

    def compute(self, configuration):
        return super().compute(configuration)


@pytest.fixture(scope="module")
def robots(robot):
    return {"youbot": robot, "youbot5": load_robot(YOUBOT5_URDF), "pr2": load_example_robot("pr2")}


def controller(solver, robot, refine, tolerance, prediction="plant", **options):
    if solver == "weighted":  # the platform 100× dearer than the arms
        options["weights"] = np.r_[100.0, 100.0, 100.0, np.ones(robot.nv - 3)]
    if solver == "damped":  # damping every correction: σ_min(J) ≈ 0.37 < ε along the paper path
        options.update(threshold=0.5, max_damping=0.04)
    return NumericalMethodsController(
        PERIOD, GAIN, solver, refine=refine, refine_tolerance=tolerance, prediction=prediction, **options
    )


def assert_same_solutions(compiled, seams):
    np.testing.assert_array_equal(compiled.v, seams.v)
    assert compiled.status == seams.status
    np.testing.assert_array_equal(compiled.sigma_min, seams.sigma_min)
    assert compiled.bounds_violation == seams.bounds_violation
    assert list(compiled.info) == list(seams.info)
    for key, value in seams.info.items():
        np.testing.assert_array_equal(compiled.info[key], value, err_msg=key)


def trajectory_of(robot, angles):
    h0 = Formation(robot, angles).coordinates(robot.home)
    return paper(h0) if angles == "spherical" else circle(h0, radius=0.2, period=20.0)


CASES = [("youbot", "spherical"), ("youbot", "paper"), ("youbot5", "spherical"), ("pr2", "spherical")]


@pytest.mark.parametrize(("robot_name", "angles"), CASES)
@pytest.mark.parametrize("solver", ["min_norm", "weighted"])
@pytest.mark.parametrize("integrator", ["lie", "euler"])
def test_compiled_corrections_give_the_seams_bits_on_the_paper_runs(
    robots, robot_name, angles, solver, integrator
):
    robot = robots[robot_name]
    trajectory = trajectory_of(robot, angles)
    for refine in (1, 2, 3):
        for tolerance in (dualmm.control.refinement.DEFAULT_REFINE_TOLERANCE, NO_EARLY_STOP):
            runs = [
                simulate(
                    robot,
                    controller(solver, robot, refine, tolerance),
                    trajectory,
                    duration=3.0,
                    plant=IdealPlant(integrator),
                    task=task_class(robot, angles),
                    kinematics="pinocchio",  # the per-call refinement (composed: test_composed_refine.py)
                )
                for task_class in (FormationTask, SeamFormationTask)
            ]
            compiled, seams = runs
            assert compiled.completed and len(compiled.t) == 61
            for name in ("q", "v", "h", "e"):
                np.testing.assert_array_equal(getattr(compiled, name), getattr(seams, name), err_msg=name)
            np.testing.assert_array_equal(compiled.extras["law_residual"], seams.extras["law_residual"])
            if refine == 3 and tolerance == NO_EARLY_STOP:
                assert np.nanmax(compiled.extras["law_residual"]) <= 1e-12  # the refinement did its work


@pytest.mark.parametrize("prediction", ["lie", "euler"])
@pytest.mark.parametrize("solver", ["min_norm", "weighted", "damped"])
def test_each_refined_step_reports_the_seams_residuals(robot, solver, prediction):
    # along the visited states of a run, each step's v, status, σ_min and info, key by key
    trajectory = trajectory_of(robot, "spherical")
    visited = simulate(robot, controller(solver, robot, 3, NO_EARLY_STOP), trajectory, duration=3.0)
    hd = trajectory.sample(PERIOD * np.arange(len(visited.t) + 1))
    compiled_task, seam_task = FormationTask(robot), SeamFormationTask(robot)
    for refine in (1, 2, 3):
        for tolerance in (dualmm.control.refinement.DEFAULT_REFINE_TOLERANCE, NO_EARLY_STOP):
            command = controller(solver, robot, refine, tolerance, prediction)
            for k, q in enumerate(visited.q):
                configuration = Configuration(robot, q)
                h, J = compiled_task.compute(configuration)
                solutions = [
                    command.step(configuration, task, h, J, hd[k], hd[k + 1], None)
                    for task in (compiled_task, seam_task)
                ]
                assert_same_solutions(*solutions)
                assert solutions[0].info["refinements"] >= 1


class _NoConfiguration:
    def __init__(self, *args, **kwargs):
        raise AssertionError("the refinement built a Configuration")


@pytest.mark.parametrize(
    ("solver", "compiled"), [("min_norm", True), ("weighted", True), ("damped", True), ("qp", False)]
)
def test_only_minimum_norm_and_damped_solvers_on_the_formation_take_the_compiled_corrections(
    robot, home_bounds, monkeypatch, solver, compiled
):
    task = FormationTask(robot)
    configuration = Configuration(robot, robot.home)
    h, J = task.compute(configuration)
    hd = trajectory_of(robot, "spherical").sample(np.array([0.0, PERIOD]))
    command = controller(solver, robot, 2, NO_EARLY_STOP)
    bounds = home_bounds if solver == "qp" else None  # qp refines inside the period's bounds
    expected = command.step(configuration, task, h, J, hd[0], hd[1], bounds)
    monkeypatch.setattr(dualmm.control.refinement, "Configuration", _NoConfiguration)
    if compiled:
        assert_same_solutions(command.step(configuration, task, h, J, hd[0], hd[1], bounds), expected)
    else:
        with pytest.raises(AssertionError, match="built a Configuration"):
            command.step(configuration, task, h, J, hd[0], hd[1], bounds)


def test_other_tasks_and_stacks_keep_the_seams(robot):
    assert formation_angles(TaskStack([FormationTask(robot)])) is None
    assert formation_angles(FormationTask(robot)) == "spherical"
    assert formation_angles(FormationTask(robot, "paper")) == "paper"
    assert formation_angles(SeamFormationTask(robot)) is None  # a subclass may compute something else


def test_a_singular_prediction_hands_the_refinement_to_the_seams(robot):
    # lowering the object from home lowers σ_min(J) along q → q⁺₁ → q⁺₂: a threshold between
    # σ(q⁺₁) and σ(q⁺₂) lets the first solve and the compiled first correction through and makes the
    # second prediction singular, so the compiled path stops there and the seams report why
    # (refine_stopped), as they do alone
    task, seam_task = FormationTask(robot), SeamFormationTask(robot)
    configuration = Configuration(robot, robot.home)
    h, J = task.compute(configuration)
    hd_next = h - np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.0])  # 2 cm down in one period, e(k) = 0

    def corrected(refine):
        command = controller("min_norm", robot, refine, NO_EARLY_STOP)
        return command.step(configuration, seam_task, h, J, h, hd_next, None).v

    def sigma(v):
        q_next = robot.integrate(robot.home, v, PERIOD)
        return np.linalg.svd(task.compute(Configuration(robot, q_next))[1], compute_uv=False)[-1]

    s0 = np.linalg.svd(J, compute_uv=False)[-1]
    s1, s2 = sigma(corrected(0)), sigma(corrected(1))
    assert s0 > s1 > s2 + 1e-6  # 0.371, 0.363, 0.363 − 7.6e-5
    command = NumericalMethodsController(
        PERIOD,
        GAIN,
        MinNormSolver(singular_threshold=0.5 * (s1 + s2)),
        refine=3,
        refine_tolerance=NO_EARLY_STOP,
    )
    solutions = [command.step(configuration, t, h, J, h, hd_next, None) for t in (task, seam_task)]
    assert_same_solutions(*solutions)
    assert solutions[0].info["refinements"] == 1
    assert solutions[0].info["refine_stopped"].startswith("SingularTaskError: the task Jacobian is singular")


def test_corrections_on_two_robots_keep_their_own_kinematics(robots):
    # the compiled corrections hold one workspace per robot: alternating robots changes nothing
    steps = []
    for name in ("youbot", "pr2", "youbot", "pr2"):
        robot = robots[name]
        task = FormationTask(robot)
        configuration = Configuration(robot, robot.home)
        h, J = task.compute(configuration)
        hd = trajectory_of(robot, "spherical").sample(np.array([0.0, PERIOD]))
        command = controller("min_norm", robot, 2, NO_EARLY_STOP)
        steps.append(command.step(configuration, task, h, J, hd[0], hd[1], None))
        seams = command.step(configuration, SeamFormationTask(robot), h, J, hd[0], hd[1], None)
        assert_same_solutions(steps[-1], seams)
    assert_same_solutions(steps[0], steps[2])
    assert_same_solutions(steps[1], steps[3])
