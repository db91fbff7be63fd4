"""A batch in blocks (dualmm/batch/blocks.py): in this process or on a real Dask cluster (two worker
processes on 127.0.0.1), the table is the one of a single simulate_batch call to the bit, a diverging
run inside a block marks only its row, the worst k runs' series are the ones a full keep gives, and
the progress bar counts the runs on stderr."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from dualmm.batch import Variations, simulate_batch
from dualmm.batch.blocks import parse_keep, simulate_blocks, take, worst_runs
from dualmm.control.controller import NumericalMethodsController
from dualmm.control.stability import spectral_radius
from dualmm.errors import InvalidParameterError
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory, load_trajectory

DURATION = 20.0


def _held_step(h0):
    target = h0 + np.array([0.02, 0.0, 0.01, 0.0, 0.01, 0.0])
    return SampledTrajectory([0.0, 1e3], [target, target])


def _variations(robot, n=11):
    """Gains, delays (run 4: w = 0.2, d = 5, unstable), noise with seeds, offsets."""
    rng = np.random.default_rng(7)
    gains = np.full(n, 0.7)
    delays = np.zeros(n, dtype=np.int64)
    gains[4], delays[4] = 0.2, 5
    delays[[1, 7]] = 2
    noise = np.where(np.arange(n) % 3 == 0, 1e-3, 0.0)
    offset = np.zeros((n, robot.nv))
    offset[:, 3:] = 0.02 * rng.standard_normal((n, robot.nv - 3))
    return Variations.of(
        n, dim=6, nv=robot.nv, gains=gains, period=0.05, delay_steps=delays, noise=noise,
        seed=100 + np.arange(n), offset=offset,
    )  # fmt: skip


def _assert_same_table(a, b):
    assert list(a.columns) == list(b.columns)
    for name, column in a.columns.items():
        other = b.columns[name]
        if column.dtype.kind == "f":
            assert np.array_equal(column, other, equal_nan=True), name
        else:
            assert np.array_equal(column, other), name
    assert a.steps == b.steps


def test_blocks_in_this_process_give_the_single_calls_table_to_the_bit(robot):
    trajectory = _held_step(Formation(robot).coordinates(robot.home))
    variations = _variations(robot)
    controller = NumericalMethodsController(0.05, 0.7)
    whole = simulate_batch(robot, controller, trajectory, variations, duration=DURATION, plant="ideal",
                           keep=[2, 9])  # fmt: skip
    blocks = simulate_blocks(robot, controller, trajectory, variations, duration=DURATION, plant="ideal",
                             keep=[2, 9], block_runs=3)  # fmt: skip
    _assert_same_table(whole, blocks)
    assert sorted(blocks.series) == [2, 9]
    for run in (2, 9):
        for name in ("q", "v", "h", "e"):
            assert np.array_equal(whole.series[run][name], blocks.series[run][name]), (run, name)


def test_the_worst_runs_series_are_kept_by_running_them_again(robot):
    """keep="worst:3": the table's three largest final errors (the unstable run first), their series
    equal to those a full keep of every run gives, and no other series kept."""
    trajectory = _held_step(Formation(robot).coordinates(robot.home))
    variations = _variations(robot)
    controller = NumericalMethodsController(0.05, 0.7)
    everything = simulate_batch(robot, controller, trajectory, variations, duration=DURATION, plant="ideal",
                                keep=range(variations.runs))  # fmt: skip
    worst = simulate_blocks(robot, controller, trajectory, variations, duration=DURATION, plant="ideal",
                            keep="worst:3", block_runs=4)  # fmt: skip
    final = np.max([np.abs(everything.series[r]["e"][-1]) for r in range(variations.runs)], axis=1)
    expected = np.argsort(-final, kind="stable")[:3]
    assert expected[0] == 4 and sorted(worst.series) == sorted(expected.tolist())
    for run in expected.tolist():
        for name in ("t", "q", "v", "h", "hd", "e"):
            assert np.array_equal(worst.series[run][name], everything.series[run][name]), (run, name)
    by_max = worst_runs(everything.columns, 2, "max")
    peak = np.max([np.abs(everything.series[r]["e"]).max(axis=0) for r in range(variations.runs)], axis=1)
    assert by_max.tolist() == np.argsort(-peak, kind="stable")[:2].tolist()


def test_the_progress_bar_counts_runs_on_stderr_and_is_off_when_not_a_terminal(robot, capsys):
    trajectory = _held_step(Formation(robot).coordinates(robot.home))
    variations = Variations.of(6, dim=6, nv=robot.nv, gains=0.7, period=0.05)
    controller = NumericalMethodsController(0.05, 0.7)
    simulate_blocks(robot, controller, trajectory, variations, duration=1.0, block_runs=2, progress=True)
    err = capsys.readouterr().err
    assert "batch" in err and "6/6" in err and "2/6" in err
    simulate_blocks(robot, controller, trajectory, variations, duration=1.0, block_runs=2)
    assert capsys.readouterr().err == ""  # pytest's stderr is not a terminal


def test_bad_keep_and_blocks_say_what_was_expected(robot):
    assert parse_keep("worst-max:4", 10) == ([], 4, "max") and parse_keep([3, 1], 10) == ([3, 1], 0, "final")
    with pytest.raises(InvalidParameterError, match="worst:K"):
        parse_keep("worst:0", 10)
    with pytest.raises(InvalidParameterError, match="distinct run indices"):
        parse_keep([10], 10)
    variations = Variations.of(3, dim=6, nv=robot.nv, gains=0.7, period=0.05)
    assert take(variations, [2]).seed.tolist() == [2]
    trajectory = _held_step(Formation(robot).coordinates(robot.home))
    with pytest.raises(InvalidParameterError, match="block_runs"):
        simulate_blocks(robot, NumericalMethodsController(0.05, 0.7), trajectory, variations, block_runs=0)


@pytest.mark.slow
def test_the_dask_path_gives_the_local_table_to_the_bit_and_marks_only_the_diverging_row(robot):
    """Two worker processes, blocks of 2 runs (6 tasks), the trajectory built on the workers from a
    picklable recipe: every column equals the local single call's; run 4 (spectral radius > 1) is
    the only one not converged; the kept series come back from the workers. A library trajectory
    (a closure) is refused with what to pass instead."""
    from dualmm.sweep.execute import dask_client

    h0 = Formation(robot).coordinates(robot.home)
    target = h0 + np.array([0.02, 0.0, 0.01, 0.0, 0.01, 0.0])
    recipe = functools.partial(SampledTrajectory, [0.0, 1e3], [target, target])
    variations = _variations(robot)
    controller = NumericalMethodsController(0.05, 0.7)
    assert spectral_radius(0.2, 5) > 1.0 > spectral_radius(0.7, 2)
    local = simulate_batch(
        robot, controller, recipe(), variations, duration=DURATION, plant="ideal", keep=[5]
    )
    with dask_client(None, 2) as client:
        remote = simulate_blocks(robot, controller, recipe, variations, duration=DURATION, plant="ideal",
                                 keep=[5], block_runs=2, client=client, threads=1)  # fmt: skip
        with pytest.raises(InvalidParameterError, match="must pickle"):
            simulate_blocks(robot, controller, load_trajectory("paper", h0), variations, client=client)
    _assert_same_table(local, remote)
    assert remote.columns["converged"].tolist() == [i != 4 for i in range(variations.runs)]
    assert np.all(remote.columns["status"] == "completed") and remote.threads == 2
    for name in ("q", "v", "h", "e"):
        assert np.array_equal(local.series[5][name], remote.series[5][name]), name
