"""Gauss–Newton refinement (issue 18): the law e(k+1) = W e(k) of Eq. (8) made exact on the robot."""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.loading import load_robot
from example_tasks import HeadingTask

import dualmm.tasks
from dualmm.control.controller import NumericalMethodsController
from dualmm.control.refinement import Refinement, law_residual
from dualmm.errors import InvalidParameterError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import VelocityBounds, default_limits
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant
from dualmm.results.result import Result
from dualmm.robots.examples import load_example_robot
from dualmm.tasks import FormationTask, Task, TaskStack
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory, circle, line, paper

PERIOD, GAIN = 0.05, 0.9
BOUND_TOLERANCE = 1e-9
# Pinocchio 4.1's SE(2) exponential loses accuracy for a tiny but non-zero ω·T0 (1e-12 … 1e-7): the
# platform position of q ⊕ T0 v moves by up to ~3e-10 m for a 1e-15 change of v along the fast line.
# No correction resolves the law below that noise of the map itself.
MAP_NOISE = 1e-9


def run(robot, trajectory, refine, solver="min_norm", **options):
    """The run on the ideal plant (v applied = v commanded), the plant of the paper's law."""
    controller = NumericalMethodsController(PERIOD, GAIN, solver=solver, refine=refine)
    options.setdefault("plant", IdealPlant(options.get("integrator", "lie")))
    return simulate(robot, controller, trajectory, **options)


def steady_error(result):
    """Largest |e| over the second half of the run, every task row."""
    return np.abs(result.e[len(result.t) // 2 :]).max()


def largest_law_residual(result):
    return np.nanmax(result.extras["law_residual"])


@pytest.fixture(scope="module")
def h0(robot):
    return Formation(robot).coordinates(robot.home)


@pytest.fixture(scope="module")
def paper_runs(robot, h0):
    return {n: run(robot, paper(h0), n) for n in (0, 2, 3)}


def test_refine_zero_reproduces_the_paper_step_bit_for_bit(robot, h0, paper_runs):
    plain = simulate(robot, NumericalMethodsController(PERIOD, GAIN), paper(h0), plant=IdealPlant())
    refined = paper_runs[0]
    for name in ("q", "v", "h", "e"):
        assert np.array_equal(getattr(plain, name), getattr(refined, name)), name
    # and the loop written out by hand, as main ran it before refinement existed
    controller, task, q = NumericalMethodsController(PERIOD, GAIN), FormationTask(robot), robot.home
    hd = paper(h0).sample(np.arange(len(plain.t) + 1) * PERIOD)
    for k in range(len(plain.t) - 1):
        h, J = task.compute(Configuration(robot, q))
        q = robot.integrate(q, controller.command(h, J, hd[k], hd[k + 1]), PERIOD)
        assert np.array_equal(q, plain.q[k + 1]), k


def test_paper_scenario_without_refinement_has_the_second_order_floor(paper_runs):
    result = paper_runs[0]
    assert 5e-6 < largest_law_residual(result) < 2e-5  # 7.6e-6 measured
    assert 5e-6 < steady_error(result) < 5e-5  # 1.7e-5 m


def test_two_corrections_make_the_law_hold_to_1e10_on_the_paper_scenario(paper_runs):
    result = paper_runs[2]
    assert result.completed and set(result.solver_status) == {"ok"}
    assert np.all(result.extras["law_residual"][:-1] <= 1e-10)
    assert steady_error(result) <= 1e-10


def test_three_corrections_make_the_law_hold_to_1e12_on_the_paper_scenario(paper_runs):
    result = paper_runs[3]
    assert np.all(result.extras["law_residual"][:-1] <= 1e-12)
    assert steady_error(result) <= 1e-10


def test_without_the_early_stop_three_corrections_reach_round_off(robot, h0):
    controller = NumericalMethodsController(PERIOD, GAIN, refine=3, refine_tolerance=1e-16)
    result = simulate(robot, controller, paper(h0), plant=IdealPlant())
    assert largest_law_residual(result) <= 1e-13  # 3.2e-14 measured
    assert steady_error(result) <= 1e-13  # 1.0e-14


def test_law_residual_is_the_recorded_contraction_defect(paper_runs):
    result = paper_runs[0]
    e = result.e
    expected = np.abs(e[1:] - GAIN * e[:-1]).max(axis=1)  # no error near ±π here: no wrap needed
    np.testing.assert_allclose(
        result.extras["law_residual"][:-1], expected, rtol=0, atol=1e-15
    )  # the wrap: ulp
    assert np.isnan(result.extras["law_residual"][-1])  # the last step was not taken
    assert result.summary()["max_law_residual"] == pytest.approx(expected.max(), abs=1e-15)


def test_law_residual_wraps_angle_rows():
    e = np.array([[np.pi - 1e-3], [-np.pi + 1e-3]])  # e(k+1) − W e(k) across ±π
    expected = 2e-3 + 1e-6 * (np.pi - 1e-3)  # −2π + that, wrapped
    np.testing.assert_allclose(law_residual(e, 0.999999, (0,))[0], expected, rtol=1e-9)
    assert law_residual(e, 0.999999, ())[0] > 6.0  # the same rows read as lengths


def test_refinement_makes_the_law_exact_on_a_circle_with_the_paper_angles(robot):
    h0 = Formation(robot, "paper").coordinates(robot.home)
    assert abs(abs(h0[4]) - np.pi) < 1e-9  # θ starts on ±π: the wrap is exercised
    trajectory = circle(h0, radius=0.2, period=20.0)
    plain = run(robot, trajectory, 0, angles="paper")
    refined = run(robot, trajectory, 2, angles="paper")
    assert largest_law_residual(plain) > 1e-7
    assert np.all(refined.extras["law_residual"][:-1] <= 1e-10)
    assert steady_error(refined) <= 1e-10
    assert np.all(run(robot, trajectory, 3, angles="paper").extras["law_residual"][:-1] <= 1e-12)


def test_refinement_makes_the_law_exact_on_pr2():
    pr2 = load_example_robot("pr2")
    trajectory = paper(Formation(pr2).coordinates(pr2.home))
    assert largest_law_residual(run(pr2, trajectory, 0)) > 1e-6
    refined = run(pr2, trajectory, 2)
    assert np.all(refined.extras["law_residual"][:-1] <= 1e-10)
    assert steady_error(refined) <= 1e-10
    assert np.all(run(pr2, trajectory, 3).extras["law_residual"][:-1] <= 1e-12)


@pytest.mark.parametrize("solver", ["damped", "weighted", "qp"])
def test_every_solver_refines_the_paper_scenario(robot, h0, solver):
    result = run(robot, paper(h0), 2, solver=solver)
    assert np.all(result.extras["law_residual"][:-1] <= 1e-10)


WEIGHTS = np.r_[100.0, 100.0, 100.0, np.ones(8)]  # the platform 100× dearer than the arms


@pytest.mark.parametrize("solver", ["min_norm", "weighted"])
def test_a_correction_solves_the_linearised_law_at_the_prediction_in_the_solvers_metric(robot, h0, solver):
    # one step by hand: v1 = v0 + M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹ r / T0 with J = J(q⁺), q⁺ = q ⊕ T0 v0 (M = I: J's pinv)
    options = {"weights": WEIGHTS} if solver == "weighted" else {}
    inverse = 1.0 / WEIGHTS if solver == "weighted" else np.ones(robot.nv)
    task, q = FormationTask(robot), robot.home
    hd = paper(h0).sample(np.array([0.0, PERIOD]))
    h, J = task.compute(Configuration(robot, q))
    v0 = NumericalMethodsController(PERIOD, GAIN, solver, **options).command(h, J, hd[0], hd[1])
    h_next, J_next = task.compute(Configuration(robot, robot.integrate(q, v0, PERIOD)))
    r = task.difference(hd[1], h_next) - GAIN * task.difference(hd[0], h)
    MJt = inverse[:, None] * J_next.T
    expected = v0 + MJt @ np.linalg.solve(J_next @ MJt, r / PERIOD)
    refined = NumericalMethodsController(PERIOD, GAIN, solver, refine=1, **options)
    solution = refined.step(Configuration(robot, q), task, h, J, hd[0], hd[1], None)
    np.testing.assert_allclose(solution.v, expected, rtol=0, atol=1e-12)
    assert solution.info["refinements"] == 1
    assert solution.info["refine_residual"] == pytest.approx(np.linalg.norm(r), rel=1e-12)
    if solver == "min_norm":
        np.testing.assert_allclose(expected, v0 + np.linalg.pinv(J_next) @ r / PERIOD, rtol=0, atol=1e-12)


def test_early_stop_spends_no_correction_on_a_solved_step(robot):
    # hd constant at the current value, W e = 0: v = 0 already satisfies the law exactly
    task = FormationTask(robot)
    configuration = Configuration(robot, robot.home)
    h, J = task.compute(configuration)
    controller = NumericalMethodsController(PERIOD, GAIN, refine=5)
    solution = controller.step(configuration, task, h, J, h, h, None)
    assert solution.info["refinements"] == 0
    assert np.all(solution.v == 0.0)


def test_euler_plant_gets_the_matching_prediction_by_default(robot, h0):
    matched = run(robot, paper(h0), 3, integrator="euler")
    assert matched.parameters["refinement"]["prediction"] == "euler"
    assert np.all(matched.extras["law_residual"][:-1] <= 1e-12)
    # a Lie prediction against the Euler plant makes the law exact on a map the robot does not
    # follow: the O(T0²) floor stays where the platform turns
    controller = NumericalMethodsController(PERIOD, GAIN, refine=3, prediction="lie")
    mismatched = simulate(robot, controller, paper(h0), integrator="euler", plant=IdealPlant("euler"))
    assert mismatched.parameters["refinement"]["prediction"] == "lie"
    assert largest_law_residual(mismatched) > 1e-7  # 2.7e-6 measured
    lie = run(robot, paper(h0), 3)
    assert lie.parameters["refinement"]["prediction"] == "lie"  # the same controller follows each plant


def test_qp_refinement_keeps_every_bound_and_never_raises_the_residual(robot, h0):
    fast = line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0)  # twice what the wheels allow
    result = run(robot, fast, 2, solver="qp", duration=8.0)
    assert result.completed and "constrained" in set(result.solver_status)
    task, limits = FormationTask(robot), default_limits(robot)
    for limit in limits:  # the acceleration limits start from rest, as in simulate
        limit.reset(np.zeros(robot.nv))
    plain = NumericalMethodsController(PERIOD, GAIN, solver="qp")
    reduced = 0
    for k in range(len(result.t) - 1):
        configuration = Configuration(robot, result.q[k])
        bounds = VelocityBounds.combine([limit.compute(configuration, PERIOD) for limit in limits])
        for limit in limits:
            limit.update(result.v[k])
        assert bounds.violation(result.v[k]) <= BOUND_TOLERANCE, k
        h, J = task.compute(configuration)
        law = GAIN * task.difference(result.hd[k], h)

        def residual(v, k=k, law=law):
            h_next, _ = task.compute(Configuration(robot, robot.integrate(result.q[k], v, PERIOD)))
            return np.linalg.norm(task.difference(result.hd[k + 1], h_next) - law)

        unrefined = residual(plain.step(configuration, task, h, J, result.hd[k], result.hd[k + 1], bounds).v)
        refined = residual(result.v[k])
        assert refined <= unrefined + MAP_NOISE, (k, refined, unrefined)
        if unrefined > 1e-8:
            assert refined <= unrefined, (k, refined, unrefined)
            reduced += refined < 0.5 * unrefined
    assert reduced > 10  # the feasible steps lose most of their residual


def test_refinement_needs_a_count_and_a_tolerance():
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(InvalidParameterError, match="refine must be an integer"):
            NumericalMethodsController(PERIOD, GAIN, refine=bad)
    with pytest.raises(InvalidParameterError, match="refine_tolerance"):
        NumericalMethodsController(PERIOD, GAIN, refine=1, refine_tolerance=0.0)
    with pytest.raises(InvalidParameterError, match="prediction"):
        Refinement(1, prediction="rk4")


def test_settings_and_repr_record_the_refinement(robot):
    controller = NumericalMethodsController(PERIOD, GAIN, refine=2)
    assert "refine=2" in repr(controller)
    assert "refine" not in repr(NumericalMethodsController(PERIOD, GAIN))
    settings = controller.settings(FormationTask(robot))
    assert settings["refinement"] == {"iterations": 2, "tolerance": 1e-13, "prediction": "lie"}


def test_summary_json_holds_the_largest_law_residual(paper_runs, tmp_path):
    result = paper_runs[2]
    path = result.save(tmp_path / "result.npz")
    loaded = Result.load(path)
    np.testing.assert_array_equal(loaded.extras["law_residual"], result.extras["law_residual"])
    summary = json.loads(loaded.save_summary(tmp_path / "summary.json").read_text())
    assert summary["max_law_residual"] == pytest.approx(largest_law_residual(result), rel=1e-15)
    assert summary["parameters"]["refinement"]["iterations"] == 2


# --- any task gets it: the refinement only calls task.compute and task.difference -------------


def _tasks_built_from_a_robot(robot):
    """Every concrete task class of dualmm.tasks (other than the formation and the stack) whose
    constructor needs only the robot: stacked with the formation below as they land on main."""
    found = []
    for name in dualmm.tasks.__all__:
        cls = getattr(dualmm.tasks, name)
        if not (inspect.isclass(cls) and issubclass(cls, Task)) or inspect.isabstract(cls):
            continue
        if cls in (FormationTask, TaskStack):
            continue
        required = [
            p
            for p in list(inspect.signature(cls).parameters.values())[1:]
            if p.default is inspect.Parameter.empty and p.kind is not p.VAR_KEYWORD
        ]
        if not required:
            found.append(cls(robot))
    return found


def _stacks(robot):
    formation = FormationTask(robot)
    stacks = {
        "formation": TaskStack([formation]),
        "formation+heading": TaskStack([formation, HeadingTask(robot.nv)]),
    }
    for task in _tasks_built_from_a_robot(robot):
        stacks[f"formation+{type(task).__name__}"] = TaskStack([FormationTask(robot), task])
    return stacks


def _regular_start(stack, candidates):
    """The first (robot, q0) of ``candidates`` where the stacked task's Jacobian has full row rank
    (σ_min ≥ 1e-3): a task the 4-DOF youBot cannot hold (the relative orientation, rank 2–3 on it)
    runs on the 5-DOF youBot, away from its home, where d and the relative yaw move together."""
    for robot, q0 in candidates:
        stacked = stack(robot)
        _, J = stacked.compute(Configuration(robot, q0))
        if np.linalg.svd(J, compute_uv=False)[-1] >= 1e-3:
            return robot, q0, stacked
    raise AssertionError(f"no regular start for {stack(candidates[0][0])!r}")


def test_refinement_makes_the_law_exact_on_every_stacked_task(robot):
    youbot5 = load_robot(YOUBOT5_URDF)
    bent = youbot5.configuration(arm2=[-np.pi / 2 + 0.4, 1.1, -1.2, -0.5, 0.3])
    candidates = [(robot, robot.home), (youbot5, youbot5.home), (youbot5, bent)]
    classes = {"formation": None, "formation+heading": "heading"}
    classes.update({f"formation+{type(t).__name__}": type(t) for t in _tasks_built_from_a_robot(robot)})
    times = np.arange(0.0, 10.0 + PERIOD / 2, PERIOD)
    for name, extra in classes.items():

        def stack(r, extra=extra):
            tasks = [FormationTask(r)]
            if extra == "heading":
                tasks.append(HeadingTask(r.nv))
            elif extra is not None:
                tasks.append(extra(r))
            return TaskStack(tasks)

        on, q0, stacked = _regular_start(stack, candidates)
        start, _ = stacked.compute(Configuration(on, q0))
        formation_path = paper(start[:6]).sample(times)
        rest = np.broadcast_to(start[6:], (len(times), stacked.dim - 6))  # the other tasks held
        trajectory = SampledTrajectory(
            times, np.hstack([formation_path, rest]), name="stacked", angle_rows=stacked.angle_rows
        )
        plain, refined = (run(on, trajectory, n, task=stacked, q0=q0) for n in (0, 3))
        assert plain.completed and refined.completed, name
        assert largest_law_residual(plain) > 1e-7, name
        assert np.all(refined.extras["law_residual"][:-1] <= 1e-12), name


# --- the command line, the sweep axis and the figure --------------------------------------------


def test_simulate_refine_option_reaches_the_result_and_the_summary(tmp_path, capsys):
    from dualmm.cli import main

    out = tmp_path / "out"
    argv = ["simulate", "--plant", "ideal", "--duration", "3", "--refine", "2"]
    argv += ["--out", str(out), "--no-html"]
    assert main(argv) == 0  # the ideal plant: the law holds where the command is applied as sent
    result = Result.load(out / "result.npz")
    assert result.parameters["refinement"] == {"iterations": 2, "tolerance": 1e-13, "prediction": "lie"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["max_law_residual"] <= 1e-10
    assert (out / "law_residual.png").read_bytes()[:4] == b"\x89PNG"
    assert "max |e(k+1) - W e(k)|" in capsys.readouterr().out
    for bad in ("-1", "two"):
        assert main(["simulate", "--refine", bad, "--out", str(out)]) == 2
        assert "argument --refine: expected an integer from 0 to 20" in capsys.readouterr().err


def test_sweep_refines_axis_gives_one_row_per_refinement():
    from dualmm.sweep.command import grid_from_args
    from dualmm.sweep.grid import SweepGrid
    from dualmm.sweep.task import run_one

    grid = SweepGrid(gains=(0.9,), periods=(0.05,), refines=(0, 2), duration=2.0, samples=2)
    runs = grid.runs()
    assert grid.size == len(runs) == 4
    assert [(spec.refine, spec.sample) for spec in runs] == [(0, 0), (0, 1), (2, 0), (2, 1)]
    rows = [run_one(spec) for spec in runs[::2]]
    # a sweep runs on the default actuated plant: its acceleration limits saturate the first periods
    # of the paper start (2 cm off), where no command is applied as sent, so the law's worst period
    # is that transient's; the refinement still takes the run's residual down
    assert rows[0]["max_law_residual"] > 1e-7
    assert rows[1]["max_law_residual"] < rows[0]["max_law_residual"]
    with pytest.raises(InvalidParameterError, match="--refines"):
        SweepGrid(gains=(0.9,), periods=(0.05,), refines=(-1,))
    import argparse

    from dualmm.sweep.command import add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert grid_from_args(parser.parse_args(["--refines", "0,1,3"])).refines == (0, 1, 3)


def test_law_residual_figure_draws_the_run_and_an_old_record(tmp_path, paper_runs):
    from dualmm.plots import plot_law_residual

    result = paper_runs[2]
    line_data = plot_law_residual(result).axes[0].lines[0].get_ydata()
    np.testing.assert_array_equal(line_data, result.extras["law_residual"][:-1])
    old = Result(**{**vars(result), "extras": {}})  # a record saved before the series existed
    np.testing.assert_allclose(
        plot_law_residual(old).axes[0].lines[0].get_ydata(), line_data, rtol=0, atol=1e-15
    )
