"""The refinement (refine=N) as a stage of the composed loop (dualmm/loop/refine_stages.py): the loop
stepped by hand from the per-call API (tests/by_hand.py: Configuration, FormationTask.compute,
controller.step with its refinement, plant.step) to 1e-12, for min_norm, weighted and damped, on the
ideal and the actuated plant; a step whose correction the compiled stage cannot finish is handed to
the seams.

The composed loop's kinematics (compiled) and the per-call API's (Pinocchio) differ at round-off
(≤ 1e-15); each correction divides the prediction's residual by T0 (δ = J⁺ r/T0), so v differs by
up to ≈ 1e-15 / (T0 σ_min) ≈ 5e-14 a step on the paper path (σ_min ≈ 0.37, T0 = 0.05 s), and q by
the sum of those over the run, all N corrections made (no early stop). One step is rougher: at
k = 40 of the paper path ω crosses 0 (ω(40) T0 ≈ −1e-6 rad), where q ⊕ T0 v on SE(2) (Pinocchio's
exponential, which both integrate with; dualmm/control/refinement.py's docstring) loses smoothness
and the law resolved through it gives v to 1.1e-12 (refine 3, actuated), 7e-13 elsewhere: the
refined runs are compared to :data:`REFINED` = 2e-12.

With the early stop (‖r‖ ≤ 1e-13 (1 + ‖hd(k+1)‖), the default), a residual at that round-off level
may stop one run and not the other: v then differs by that one correction,
|δ| ≤ 1e-13 (1 + ‖hd‖) / (T0 σ_min) ≈ 1.3e-11 (‖hd‖ ≈ 1.4 m), and q by T0 |δ| per such step.
"""

from __future__ import annotations

import numpy as np
import pytest
from by_hand import assert_by_hand, by_hand

from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import default_limits
from dualmm.loop import host_stages
from dualmm.loop.compose import composable
from dualmm.loop.simulation import simulate
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.solvers import DampedSolver, MinNormSolver
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import line, paper

PLANTS = {"ideal": IdealPlant, "actuated": ActuatedPlant}

SOLVERS = {
    "min_norm": lambda: "min_norm",
    "weighted": lambda: "weighted",
    "damped": lambda: "damped",
    "damped, damping": lambda: DampedSolver(threshold=0.5, max_damping=0.04),
}


NO_EARLY_STOP = 1e-300
REFINED = 2e-12
"""The tolerance of a refined run (the module docstring: the step where ω crosses 0)."""


def _controller(solver, refine, **options):
    if solver == "weighted":
        options["weights"] = np.r_[100.0, 100.0, 100.0, np.ones(8)]  # the platform 100× dearer
    return NumericalMethodsController(0.05, 0.9, SOLVERS[solver](), refine=refine, **options)


@pytest.mark.parametrize("refine", [1, 2, 3])
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("solver", SOLVERS)
def test_the_composed_refined_loop_is_the_loop_stepped_by_hand(robot, solver, plant, refine):
    trajectory = paper(Formation(robot).coordinates(robot.home))
    duration = 10.0
    options = {"refine_tolerance": NO_EARLY_STOP}
    result = simulate(
        robot, _controller(solver, refine, **options), trajectory, duration=duration, plant=PLANTS[plant]()
    )
    assert result.parameters["kinematics"] == "compiled" and result.status == "completed"
    expected = by_hand(robot, _controller(solver, refine, **options), trajectory, PLANTS[plant](), duration)
    assert_by_hand(result, expected, REFINED)
    if plant == "ideal" and refine == 3:  # the corrections did their work: the law holds at round-off
        assert np.nanmax(result.extras["law_residual"]) <= 1e-11


@pytest.mark.parametrize("plant", PLANTS)
def test_with_the_early_stop_a_run_differs_by_at_most_one_correction_at_round_off(robot, plant):
    trajectory = paper(Formation(robot).coordinates(robot.home))
    result = simulate(robot, _controller("min_norm", 3), trajectory, duration=10.0, plant=PLANTS[plant]())
    expected = by_hand(robot, _controller("min_norm", 3), trajectory, PLANTS[plant](), 10.0)
    assert_by_hand(result, expected, tolerance=2e-11)


@pytest.mark.parametrize("prediction", ["plant", "lie"])
def test_the_euler_plant_and_the_prediction_reach_the_stage(robot, prediction):
    trajectory = line(Formation(robot).coordinates(robot.home), (0.5, 0.3, 0.0), speed=0.2)
    controller = _controller("min_norm", 2, prediction=prediction)
    result = simulate(
        robot, controller, trajectory, duration=5.0, plant=IdealPlant("euler"), integrator="euler"
    )
    assert result.parameters["kinematics"] == "compiled"
    hand = _controller("min_norm", 2, prediction=prediction)
    expected = by_hand(robot, hand, trajectory, IdealPlant("euler"), 5.0, integrator="euler")
    assert_by_hand(result, expected, REFINED)


def test_a_singular_prediction_hands_the_step_to_the_seams(robot, monkeypatch):
    """A threshold between σ_min(J) at home and at the first prediction (lowering the object lowers
    σ_min): step 0's solve passes, its first correction's J(q⁺) does not, so the compiled stage hands
    step 0 to the seams, whose refinement keeps the solve's v (refine_stopped) — the v of the loop by
    hand; step 1, at about that prediction, is singular and stops the run."""
    h0 = Formation(robot).coordinates(robot.home)
    down = line(h0, (0.0, 0.0, -0.4), speed=0.4)
    task = FormationTask(robot)
    v0 = by_hand(robot, _controller("min_norm", 0), down, IdealPlant(), 0.0)[1][0]
    q_plus = robot.integrate(robot.home, v0, 0.05)
    s0, s1 = (
        np.linalg.svd(task.compute(Configuration(robot, q))[1], compute_uv=False)[-1]
        for q in (robot.home, q_plus)
    )
    assert s0 > s1 + 1e-4
    threshold = 0.5 * (s0 + s1)
    taken = []
    seam_step = host_stages.HostStages.__call__

    def counted(self, k):
        taken.append(k)
        return seam_step(self, k)

    monkeypatch.setattr(host_stages.HostStages, "__call__", counted)
    controller = NumericalMethodsController(0.05, 0.9, MinNormSolver(threshold), refine=2)
    result = simulate(robot, controller, down, duration=1.0, plant=IdealPlant())
    assert result.parameters["kinematics"] == "compiled" and taken == [0]
    assert result.status == "stopped" and "(step 1): SingularTaskError" in result.reason
    hand = NumericalMethodsController(0.05, 0.9, MinNormSolver(threshold), refine=2)
    _, V, _, statuses = by_hand(robot, hand, down, IdealPlant(), 0.0)
    np.testing.assert_allclose(result.v[0], V[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.v[0], v0, rtol=0, atol=1e-12)  # the correction was refused
    assert result.solver_status[0] == statuses[0] == "ok"


def test_qp_refinement_stays_on_the_seams(robot):
    qp = NumericalMethodsController(0.05, 0.9, solver="qp", refine=2)
    assert composable(FormationTask(robot), qp, IdealPlant(), default_limits(robot), robot.nv) is None
    refined = _controller("damped", 2)
    assert composable(FormationTask(robot), refined, IdealPlant()) is not None
