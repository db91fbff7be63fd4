"""The qp solver under the default limits inside the batched engine (dualmm/batch/qp.py,
dualmm/batch/host_runs.py, dualmm/solvers/_daqp_workspace.py): each run of a batch is the same run
through simulate (q, v, h, e to 1e-12; the same composed loop, one daqp workspace and one limit
state per run), on a line too fast for the platform where the bounds are active most steps; a run
the compiled loop hands to the host is run again through simulate and says so."""

from __future__ import annotations

import daqp
import numpy as np
import pytest
from batch_reference import simulate_run

from dualmm.batch import Variations, simulate_batch
from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import InvalidParameterError
from dualmm.solvers import QPSolver, _daqp_kernel
from dualmm.solvers._daqp_kernel import DaqpCall, quadprog
from dualmm.solvers._daqp_workspace import daqp_workspace
from dualmm.tasks.formation import Formation
from dualmm.trajectories import line, paper

pytestmark = pytest.mark.skipif(not _daqp_kernel.available(), reason="daqp's C layout is not known")

FAST = 6.0
"""Seconds of the too-fast line (1 m/s; the wheels allow 0.475 m/s)."""


@pytest.fixture(scope="module")
def fast_line(robot):
    h0 = Formation(robot).coordinates(robot.home)
    return line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0, duration=FAST)


def _variations(robot):
    """Gains per row, two periods, an initial offset, actuator lags and a joint acceleration limit of
    the run's own, and runs with noise (one σ per run: N = dim here), delay and a stuck joint
    together (so that simulate composes two loops, not one per combination)."""
    gains = np.full((6, 6), 0.7)
    gains[1] = [0.5, 0.6, 0.7, 0.8, 0.9, 0.95]
    offset = np.zeros((6, robot.nv))
    offset[2, :3] = [0.02, -0.01, 0.05]
    offset[2, 5] = 0.1
    return Variations.of(
        6, dim=6, nv=robot.nv, gains=gains, period=[0.05, 0.05, 0.04, 0.05, 0.05, 0.04],
        delay_steps=[0, 0, 0, 2, 1, 0], noise=np.outer([0.0, 0.0, 0.0, 1e-3, 2e-3, 0.0], np.ones(6)),
        seed=[0, 0, 0, 5, 8, 0],
        offset=offset, stuck_index=[-1, -1, -1, 7, 4, -1],
        joint_time_constant=[np.nan] * 5 + [0.08], joint_acceleration=[np.nan] * 5 + [4.0],
    )  # fmt: skip


def _assert_equal_runs(batch, singles):
    for r, single in singles.items():
        kept = batch.series[r]
        for name in ("q", "v", "h", "e"):
            np.testing.assert_allclose(kept[name], getattr(single, name), rtol=0, atol=1e-12, err_msg=name)
        assert batch.columns["steps"][r] == len(single.t)
        assert batch.columns["daqp_steps"][r] == np.sum(single.solver_status == "constrained")
        np.testing.assert_allclose(
            batch.columns["max_law_residual"][r], np.nanmax(single.extras["law_residual"]), rtol=0, atol=1e-15
        )


def test_every_qp_run_of_a_batch_on_a_too_fast_line_is_the_same_run_through_simulate(robot, fast_line):
    """The actuated plant, the default limits (speed box, wheel rows, joint and wheel acceleration):
    the bounds active in most steps of every run, and each run equals simulate to 1e-12."""
    variations = _variations(robot)
    controller = NumericalMethodsController(0.05, 0.7, solver="qp")
    batch = simulate_batch(robot, controller, fast_line, variations, duration=FAST, keep=range(6))
    table = batch.columns
    assert np.all(table["status"] == "completed") and np.all(table["host_step"] == -1)
    assert np.all(table["daqp_steps"] > 0.4 * table["steps"])  # the limits bind
    assert np.all(table["limits_respected"])
    singles = {r: simulate_run(robot, fast_line, variations, r, "actuated", "qp", FAST) for r in range(6)}
    assert all(single.parameters["kinematics"] == "compiled" for single in singles.values())
    _assert_equal_runs(batch, singles)
    assert batch.steps == int(table["steps"].sum())


def test_qp_runs_on_the_ideal_plant_along_the_paper_path_are_the_runs_through_simulate(robot):
    h0 = Formation(robot).coordinates(robot.home)
    trajectory = paper(h0, duration=6.0, length=2.0)
    variations = Variations.of(3, dim=6, nv=robot.nv, gains=[0.6, 0.9, 0.75], period=[0.05, 0.05, 0.04])
    controller = NumericalMethodsController(0.05, 0.6, solver="qp")
    batch = simulate_batch(
        robot, controller, trajectory, variations, duration=6.0, plant="ideal", keep=[0, 2]
    )
    assert np.all(batch.columns["status"] == "completed")
    singles = {r: simulate_run(robot, trajectory, variations, r, "ideal", "qp", 6.0) for r in (0, 2)}
    assert all(np.sum(single.solver_status == "constrained") >= 1 for single in singles.values())
    _assert_equal_runs(batch, singles)


def test_a_run_the_compiled_loop_hands_to_the_host_is_simulate_again_and_marked(robot, fast_line):
    """daqp's iteration limit at 3: step 2 and its retry fail and the solver clips, which only the
    seams do. Those runs stop in the batch at their first such step (``host_step``) and run again
    through simulate: the same series, the statuses "clipped" there."""
    variations = Variations.of(2, dim=6, nv=robot.nv, gains=[0.7, 0.9], period=0.05)
    controller = NumericalMethodsController(0.05, 0.7, solver=QPSolver(iter_limit=3))
    batch = simulate_batch(robot, controller, fast_line, variations, duration=FAST, keep=[0, 1])
    table = batch.columns
    assert np.all(table["status"] == "completed") and np.all(table["host_step"] >= 0)
    singles = {  # a fresh solver a run, as each batched run has its own
        r: simulate_run(robot, fast_line, variations, r, "actuated", QPSolver(iter_limit=3), FAST)
        for r in (0, 1)
    }
    for r, single in singles.items():
        assert single.solver_status[table["host_step"][r]] == "clipped"
        assert "clipped" not in set(single.solver_status[: table["host_step"][r]])
    _assert_equal_runs(batch, singles)


def test_damped_runs_of_a_batch_are_the_runs_through_simulate(robot):
    """The damped solver's composed loop writes per-step codes like the qp's (its state per run)
    and hands its rare steps to the host like the qp's: a batch of it is simulate's runs too."""
    h0 = Formation(robot).coordinates(robot.home)
    trajectory = paper(h0, duration=4.0, length=2.0)
    variations = Variations.of(2, dim=6, nv=robot.nv, gains=[0.6, 0.9], period=0.05)
    controller = NumericalMethodsController(0.05, 0.6, solver="damped")
    batch = simulate_batch(
        robot, controller, trajectory, variations, duration=4.0, plant="ideal", keep=[0, 1]
    )
    assert np.all(batch.columns["host_step"] == -1) and np.all(batch.columns["daqp_steps"] == 0)
    for r in (0, 1):
        single = simulate_run(robot, trajectory, variations, r, "ideal", "damped", 4.0)
        for name in ("q", "v", "h", "e"):
            np.testing.assert_allclose(
                batch.series[r][name], getattr(single, name), rtol=0, atol=1e-12, err_msg=name
            )


def test_qp_runs_without_a_joint_acceleration_limit_beside_runs_with_one_are_refused(robot, fast_line):
    variations = Variations.of(
        2, dim=6, nv=robot.nv, gains=0.7, period=0.05, joint_acceleration=[np.nan, np.inf]
    )
    controller = NumericalMethodsController(0.05, 0.7, solver="qp")
    with pytest.raises(InvalidParameterError, match="joint acceleration inf"):
        simulate_batch(robot, controller, fast_line, variations, duration=1.0)


@pytest.mark.parametrize("rows", [8, 0])
def test_a_daqp_workspace_over_other_arrays_is_daqp_solve_bit_for_bit(rows):
    """The structs of a DaqpCall over template arrays, pointed at other arrays of the same shapes:
    quadprog on them is daqp.solve on those arrays (x, exit flag, iterations), twice in a row, and
    the template's arrays are untouched."""
    rng = np.random.default_rng(rows)
    n = 11
    template_arrays = [
        np.zeros((n, n)),
        np.zeros(n),
        np.zeros((rows, n)),
        np.zeros(n + rows),
        np.zeros(n + rows),
    ]
    template = DaqpCall(*template_arrays, np.zeros(n), 1e-10, 1000).buffer
    flags = set()
    for _ in range(30):
        J = rng.normal(size=(6, n))
        H, f = J.T @ J + 1e-8 * np.eye(n), -J.T @ rng.normal(scale=rng.uniform(0.1, 10.0), size=6)
        A = rng.normal(size=(rows, n))
        lower = np.concatenate([-rng.uniform(0.05, 1.0, n), -rng.uniform(0.1, 2.0, rows)])
        upper = -lower
        x = np.empty(n)
        buffer = daqp_workspace(template, H, f, A, lower, upper, x)
        flag, iterations = quadprog(buffer)
        reference, _, reference_flag, info = daqp.solve(
            H, f, A, upper, lower, np.zeros(n + rows, dtype=np.int32), primal_tol=1e-10, iter_limit=1000
        )
        assert (flag, iterations) == (reference_flag, info["iterations"])
        np.testing.assert_array_equal(x, reference)
        assert quadprog(buffer) == (flag, iterations)
        flags.add(flag)
    assert flags <= {1, 2}
    assert all(not np.any(array) for array in template_arrays)
