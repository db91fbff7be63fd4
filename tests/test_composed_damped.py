"""The damped solver (dualmm/solvers/damped.py) as one kernel: the per-call API against an independent
damped least squares (numpy's lstsq on the stacked system), and the composed loop's damped stage
against the loop stepped by hand from the per-call API (tests/by_hand.py) to 1e-12, damping or not,
on the ideal and the actuated plant."""

from __future__ import annotations

import numpy as np
import pytest
from by_hand import assert_by_hand, by_hand

from dualmm.control.controller import NumericalMethodsController
from dualmm.loop.compose import composable
from dualmm.loop.simulation import simulate
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.solvers import DampedSolver, VelocityProblem
from dualmm.solvers.problem import DampedSettings
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import line, paper

PLANTS = {"ideal": IdealPlant, "actuated": ActuatedPlant}


def _reference(J, b, secondary, threshold, max_damping):
    """(v, σ_min, λ): σ_min by numpy's SVD, λ = λ_max √(1 − (σ/ε)²) below ε, and
    v = v0 + argmin ‖J δ − (b − J v0)‖² + λ²‖δ‖² by lstsq on [J; λI] δ = [b − J v0; 0]."""
    sigma_min = np.linalg.svd(J, compute_uv=False)[-1]
    damping = max_damping * np.sqrt(1.0 - (sigma_min / threshold) ** 2) if sigma_min < threshold else 0.0
    nv = J.shape[1]
    v0 = np.zeros(nv) if secondary is None else secondary
    stacked = np.vstack([J, damping * np.eye(nv)])
    target = np.concatenate([b - J @ v0, np.zeros(nv)])
    return v0 + np.linalg.lstsq(stacked, target, rcond=None)[0], sigma_min, damping


@pytest.mark.parametrize("scale", [1.0, 0.03, 1e-3, 0.0])
def test_damped_solve_is_the_damped_least_squares_of_numpys_lstsq(scale):
    """Random J (6, 11) whose smallest singular value is scaled (regular, damped, nearly and exactly
    singular), with and without a secondary velocity: v to 1e-10 · ‖v‖, σ_min² to 4e-14 (the
    eigenvalue of J Jᵀ it is computed from), λ to 1e-12."""
    rng = np.random.default_rng(22)
    solver = DampedSolver(threshold=0.05, max_damping=0.03)
    for trial in range(20):
        U, _, Vt = np.linalg.svd(rng.normal(size=(6, 11)), full_matrices=False)
        sigma = np.concatenate([rng.uniform(0.5, 2.0, 5), [scale * rng.uniform(0.5, 1.0)]])
        J, b = U @ np.diag(sigma) @ Vt, rng.normal(size=6)
        secondary = rng.normal(size=11) if trial % 2 else None
        solution = solver.solve(VelocityProblem(J, b, secondary=secondary))
        v, sigma_min, damping = _reference(J, b, secondary, solver.threshold, solver.max_damping)
        np.testing.assert_allclose(solution.v, v, rtol=0, atol=1e-10 * max(1.0, np.linalg.norm(v)))
        # σ_min² is the Gram matrix's smallest eigenvalue, resolved to ≈ 10 ulp of σ_max² (≤ 4)
        assert solution.sigma_min**2 == pytest.approx(sigma_min**2, abs=1e-14 * 4.0)
        assert solution.info["damping"] == pytest.approx(damping, abs=1e-12)
        assert solution.status == ("damped" if damping > 0.0 else "ok")
        np.testing.assert_array_equal(solver.velocity(VelocityProblem(J, b, secondary=secondary)), solution.v)


def test_only_the_damped_solvers_own_kernel_is_composed(robot):
    task, plant = FormationTask(robot), IdealPlant()
    damped = NumericalMethodsController(0.05, 0.9, solver=DampedSolver(0.1, 0.02))
    assert composable(task, damped, plant) == DampedSettings(0.1, 0.02)

    class OwnDamped(DampedSolver):
        def damping(self, sigma_min):
            return 2.0 * super().damping(sigma_min)

    own = NumericalMethodsController(0.05, 0.9, solver=OwnDamped())
    assert own.solver.compiled_stage() is None and composable(task, own, plant) is None


def _h0(robot):
    return Formation(robot).coordinates(robot.home)


CASES = {
    # name: (solver, trajectory, duration, the statuses it reports): σ_min(J) ≈ 0.372 at home,
    # falling as the arms stretch up
    "never damped (the paper scenario)": (DampedSolver(), lambda h0: paper(h0), 30.0, {"ok"}),
    "damped at every step": (
        DampedSolver(threshold=0.5, max_damping=0.04),
        lambda h0: paper(h0),
        10.0,
        {"damped"},
    ),
    "from undamped into damping": (
        DampedSolver(threshold=0.371, max_damping=0.04),
        lambda h0: line(h0, (0.0, 0.0, 0.3), speed=0.1),
        3.0,
        {"ok", "damped"},
    ),
}


@pytest.mark.parametrize("integrator", ["lie", "euler"])
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("case", CASES)
def test_the_composed_damped_loop_is_the_loop_stepped_by_hand(robot, case, plant, integrator):
    solver, trajectory_of, duration, statuses = CASES[case]
    trajectory = trajectory_of(_h0(robot))
    controller = NumericalMethodsController(0.05, 0.9, solver=solver)
    result = simulate(
        robot, controller, trajectory, duration=duration, plant=PLANTS[plant](integrator),
        integrator=integrator,
    )  # fmt: skip
    assert result.parameters["kinematics"] == "compiled" and result.status == "completed"
    plant_by_hand = PLANTS[plant](integrator)
    expected = by_hand(robot, controller, trajectory, plant_by_hand, duration, integrator=integrator)
    assert_by_hand(result, expected)
    assert set(result.solver_status) == statuses


def test_each_loop_imports_only_the_kernels_of_its_stages(robot):
    """The generated module of a run imports the damped kernel only when the run is damped, the
    refinement's only when it refines: a stage compiles only in the runs that use it."""
    from dualmm.loop import generated

    trajectory = paper(_h0(robot))
    for solver, refine in (("min_norm", 0), ("damped", 0), ("damped", 2)):
        controller = NumericalMethodsController(0.05, 0.9, solver=solver, refine=refine)
        simulate(robot, controller, trajectory, duration=0.2, plant=IdealPlant())
    sources = {}
    for loop in generated._LOADED.values():
        if "Stages: " not in (loop.module.__doc__ or ""):
            continue  # a batch of composed loops (dualmm.batch.engine) loaded by another test
        stages = loop.module.__doc__.split("Stages: ")[1]
        if "ideal plant" in stages:
            solve = "damped" if "damped least squares" in stages else "minimum-norm"
            sources[(solve, "refinement" in stages)] = loop.path.read_text(encoding="utf-8")
    damped_import = "from dualmm.solvers.damped import damped_least_squares_into"
    refine_import = "from dualmm.control._refinement_kernels import"
    assert damped_import not in sources[("minimum-norm", False)]
    assert refine_import not in sources[("minimum-norm", False)]
    assert damped_import in sources[("damped", False)] and refine_import not in sources[("damped", False)]
    assert damped_import in sources[("damped", True)] and refine_import in sources[("damped", True)]
