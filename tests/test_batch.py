"""The batched engine (dualmm/batch): each run of a batch is the same run through simulate (q, v, h, e
to 1e-12; they are the same composed loop, so in practice to the bit), its table row the Result's own
figures, a run that stops inside a batch marked while the others complete, and the table's memory."""

from __future__ import annotations

import numpy as np
import pytest
from batch_reference import simulate_run

from dualmm.batch import Variations, simulate_batch
from dualmm.control.controller import NumericalMethodsController
from dualmm.control.stability import spectral_radius
from dualmm.errors import InvalidParameterError
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory, paper

DURATION = 6.0


@pytest.fixture(scope="module")
def trajectory(robot):
    return paper(Formation(robot).coordinates(robot.home), duration=DURATION, length=2.0)


def _variations(robot):
    """Gains per row, two periods, delays, noise seeds, a stuck joint, offsets, actuator lags."""
    gains = np.full((7, 6), 0.7)
    gains[1] = [0.5, 0.6, 0.7, 0.8, 0.9, 0.95]
    offset = np.zeros((7, robot.nv))
    offset[3, :3] = [0.02, -0.01, 0.05]
    offset[3, 5] = 0.1
    return Variations.of(
        7, dim=6, nv=robot.nv, gains=gains, period=[0.05, 0.05, 0.04, 0.05, 0.05, 0.04, 0.05],
        delay_steps=[0, 0, 2, 1, 3, 0, 2], noise=[0.0, 0.0, 1e-3, 0.0, 2e-3, 0.0, 5e-4],
        seed=[0, 0, 5, 0, 8, 0, 9], offset=offset, stuck_index=[-1, -1, -1, -1, 7, -1, 4],
        joint_time_constant=[np.nan] * 5 + [0.08, np.nan], joint_acceleration=[np.nan] * 5 + [4.0, np.nan],
    )  # fmt: skip


@pytest.mark.parametrize(("plant", "solver"), [("actuated", "min_norm"), ("ideal", "weighted")])
def test_every_run_of_a_batch_is_the_same_run_through_simulate(robot, trajectory, plant, solver):
    variations = _variations(robot)
    controller = NumericalMethodsController(0.05, 0.7, solver=solver)
    batch = simulate_batch(
        robot, controller, trajectory, variations, duration=DURATION, plant=plant, keep=range(7)
    )
    table = batch.columns
    assert np.all(table["status"] == "completed")
    for r in range(7):
        single = simulate_run(robot, trajectory, variations, r, plant, solver, DURATION)
        assert single.parameters["kinematics"] == "compiled"
        kept = batch.series[r]
        for name in ("q", "v", "h", "e"):
            np.testing.assert_allclose(kept[name], getattr(single, name), rtol=0, atol=1e-12, err_msg=name)
        assert table["steps"][r] == len(single.t)
        np.testing.assert_allclose(table["final_error_x"][r], abs(single.e[-1, 0]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            table["max_error_phi"][r], np.abs(single.e[:, 5]).max(), rtol=0, atol=1e-15
        )
        np.testing.assert_allclose(
            table["max_law_residual"][r], np.nanmax(single.extras["law_residual"]), rtol=0, atol=1e-15
        )
        speeds = np.abs(single.v[:, 3:]) / robot.joint_limits()[2]
        np.testing.assert_allclose(table["max_joint_speed_ratio"][r], speeds.max(), rtol=0, atol=1e-15)
        wheels = np.abs(single.wheels).max() / robot.base.max_wheel_speed
        np.testing.assert_allclose(table["max_wheel_speed_ratio"][r], wheels, rtol=1e-12)
    assert batch.steps == int(table["steps"].sum())


def test_a_diverging_run_inside_a_batch_is_marked_and_the_others_complete(robot):
    """A constant target, the ideal plant: w = 0.2 with d = 5 periods of delay is unstable (spectral
    radius > 1): its error grows by orders of magnitude and the run is marked not converged; the
    stable runs beside it converge and are what they are alone."""
    h0 = Formation(robot).coordinates(robot.home)
    target = h0 + np.array([0.02, 0.0, 0.01, 0.0, 0.0, 0.0])
    trajectory = SampledTrajectory([0.0, 1e3], [target, target])
    assert spectral_radius(0.2, 5) > 1.05 and spectral_radius(0.8, 5) < 1.0
    variations = Variations.of(
        3, dim=6, nv=robot.nv, gains=[0.8, 0.2, 0.8], period=0.05, delay_steps=[5, 5, 0]
    )
    controller = NumericalMethodsController(0.05, 0.8)
    batch = simulate_batch(robot, controller, trajectory, variations, duration=60.0, plant="ideal", keep=[2])
    table = batch.columns
    assert list(table["status"]) == ["completed"] * 3 and np.all(table["steps"] == 1201)
    assert list(table["converged"]) == [True, False, True]
    assert table["max_error_x"][1] > 100.0 > 1e-9 > table["final_error_x"][0]
    alone = simulate(robot, controller, trajectory, duration=60.0, plant=IdealPlant())
    np.testing.assert_allclose(batch.series[2]["q"], alone.q, rtol=0, atol=1e-12)


def test_the_runs_spread_over_two_host_threads_are_the_runs_on_one(robot):
    """Seven runs (interleaved over the threads: 0, 2, 4, 6 on one, 1, 3, 5 on the other) on two host
    threads give the table and the kept series of one thread to the bit; threads out of range are
    refused with the range."""
    h0 = Formation(robot).coordinates(robot.home)
    target = h0 + np.array([0.02, 0.0, 0.01, 0.0, 0.0, 0.0])
    trajectory = SampledTrajectory([0.0, 1e3], [target, target])
    variations = Variations.of(
        7, dim=6, nv=robot.nv, gains=[0.8, 0.2, 0.8, 0.5, 0.6, 0.9, 0.3], period=0.05,
        delay_steps=[5, 5, 0, 1, 2, 3, 0],
    )  # fmt: skip
    controller = NumericalMethodsController(0.05, 0.8)
    options = {"duration": 5.0, "plant": "ideal", "keep": [1, 6]}
    batches = [
        simulate_batch(robot, controller, trajectory, variations, threads=threads, **options)
        for threads in (1, 2)
    ]
    assert [batch.threads for batch in batches] == [1, 2]
    one, two = batches
    for name, column in one.columns.items():
        assert np.array_equal(column, two.columns[name], equal_nan=column.dtype.kind == "f"), name
    for run in (1, 6):
        for name in ("q", "v", "h", "e"):
            assert np.array_equal(one.series[run][name], two.series[run][name]), (run, name)
    with pytest.raises(InvalidParameterError, match=r"threads must be an integer in \[1, "):
        simulate_batch(robot, controller, trajectory, variations, duration=5.0, plant="ideal", threads=0)


def test_the_table_of_many_short_runs_stays_o_of_n(robot):
    """10⁵ runs of 10 steps: the table's columns and nothing of size N × K."""
    import tracemalloc

    h0 = Formation(robot).coordinates(robot.home)
    trajectory = SampledTrajectory([0.0, 1.0], [h0, h0 + 0.01])
    n = 100_000
    variations = Variations.of(n, dim=6, nv=robot.nv, gains=0.7, period=0.05)
    controller = NumericalMethodsController(0.05, 0.7)
    simulate_batch(
        robot,
        controller,
        trajectory,
        Variations.of(2, dim=6, nv=robot.nv, gains=0.7, period=0.05),
        duration=0.45,
    )
    tracemalloc.start()
    batch = simulate_batch(robot, controller, trajectory, variations, duration=0.45)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(batch) == n and np.all(batch.columns["steps"] == 10)
    table_bytes = sum(column.nbytes for column in batch.columns.values())
    assert peak < 3 * table_bytes + 50e6, (peak, table_bytes)


def test_bad_variations_and_runs_the_batch_does_not_cover_say_what_was_expected(robot, trajectory):
    with pytest.raises(InvalidParameterError, match="gains in"):
        Variations.of(2, dim=6, nv=robot.nv, gains=[0.5, 1.5], period=0.05)
    with pytest.raises(InvalidParameterError, match="shape"):
        Variations.of(2, dim=6, nv=robot.nv, gains=0.5, period=[0.05, 0.05, 0.05])
    with pytest.raises(InvalidParameterError, match="minimum-norm"):
        simulate_batch(robot, NumericalMethodsController(0.05, 0.7, refine=1), trajectory, {}, runs=2)
    with pytest.raises(InvalidParameterError, match="keep"):
        simulate_batch(robot, NumericalMethodsController(0.05, 0.7), trajectory, {}, runs=2, keep=[2])


def test_the_steady_error_std_over_ten_thousand_noisy_runs_is_the_closed_form(robot):
    """10⁴ seeded runs holding h0 on the ideal plant with white noise of σ = 1e-5 on h and d = 0, 2:
    the robot moves by ~σ, so the loop is the linear one of docs/DESIGN.md §4b and the ensemble RMS
    of e_i at the last step (e has zero mean) is the closed form within 5 %."""
    from dualmm.control.stability import steady_error_std

    h0 = Formation(robot).coordinates(robot.home)
    trajectory = SampledTrajectory([0.0, 1e3], [h0, h0])
    n, sigma = 10_000, 1e-5
    for delay in (0, 2):
        variations = Variations.of(
            n, dim=6, nv=robot.nv, gains=0.6, period=0.05, noise=sigma, delay_steps=delay
        )
        batch = simulate_batch(
            robot, NumericalMethodsController(0.05, 0.6), trajectory, variations, duration=5.0, plant="ideal"
        )
        expected = steady_error_std(0.6, delay, sigma)
        for label in ("x", "y", "z", "d"):
            rms = np.sqrt(np.mean(batch.columns[f"final_error_{label}"] ** 2))
            assert rms == pytest.approx(expected, rel=0.05), (delay, label)
