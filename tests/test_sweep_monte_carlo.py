"""``dualmm sweep --monte-carlo N`` (dualmm/sweep/monte_carlo.py): the grid's cells × N draws on the batched
engine, runs.parquet and summary.json, each row the same run through simulate."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.core.lie import integrate
from dualmm.loop.simulation import simulate
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper


def test_the_monte_carlo_sweep_writes_one_row_per_run_each_the_simulate_run(robot, tmp_path, capsys):
    out = tmp_path / "mc"
    code = main(
        ["sweep", "--monte-carlo", "3", "--gains", "0.6,0.9", "--periods", "0.05", "--delay", "0,2",
         "--noise", "1e-3", "--q0-noise", "0.02", "--platform-noise", "0.01", "--seed", "4",
         "--duration", "2", "--out", str(out)]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    table = pq.read_table(out / "runs.parquet").to_pydict()
    assert len(table["run"]) == 12 and table["sample"] == [0, 1, 2] * 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 12 and summary["steps"] == 12 * 41 == sum(table["steps"])
    assert summary["steps_per_second"] == summary["steps"] / summary["wall_time"]
    # run 10: gain 0.9, delay 2, draw 1 (cells gains × noises × delays, draws fastest)
    i = 10
    assert (table["gain_x"][i], table["delay_steps"][i], table["sample"][i]) == (0.9, 2, 1)
    rng = np.random.default_rng(4)
    platform, arms = 0.01 * rng.standard_normal((12, 3)), 0.02 * rng.standard_normal((12, robot.nv - 3))
    offset = np.concatenate([platform[i], arms[i]])
    single = simulate(
        robot, NumericalMethodsController(0.05, 0.9), paper(Formation(robot).coordinates(robot.home)),
        duration=2.0, q0=integrate(robot.model, robot.home, offset, 1.0, "lie"), noise=1e-3,
        seed=4_000_000 + i, delay_steps=2,
    )  # fmt: skip
    assert table["final_error_theta"][i] == abs(single.e[-1, 4])
    assert table["max_error_x"][i] == np.abs(single.e[:, 0]).max()


def test_a_run_the_batch_does_not_compose_exits_2(tmp_path, capsys):
    assert main(["sweep", "--monte-carlo", "2", "--refines", "1", "--out", str(tmp_path / "q")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--monte-carlo" in err[0]


def test_the_monte_carlo_sweep_runs_qp_under_the_default_limits(robot, tmp_path, capsys):
    """``--solver qp`` (argparse's prefix of --solvers) beside min_norm: one table, the qp rows the runs
    through simulate with the qp solver and the default limits, the steps daqp solved counted."""
    out = tmp_path / "qp"
    code = main(
        ["sweep", "--monte-carlo", "2", "--solver", "min_norm,qp", "--gains", "0.6", "--periods", "0.05",
         "--q0-noise", "0.02", "--seed", "3", "--duration", "2", "--out", str(out)]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    table = pq.read_table(out / "runs.parquet").to_pydict()
    assert table["solver"] == ["min_norm"] * 2 + ["qp"] * 2
    assert table["daqp_steps"][:2] == [0, 0] and table["host_step"] == [-1] * 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 4 and summary["host_reruns"] == 0
    rng = np.random.default_rng(3)
    rng.standard_normal((2, 3))  # the platform's offsets (0 here)
    arms = 0.02 * rng.standard_normal((2, robot.nv - 3))
    offset = np.concatenate([np.zeros(3), arms[1]])
    single = simulate(
        robot, NumericalMethodsController(0.05, 0.6, solver="qp"),
        paper(Formation(robot).coordinates(robot.home)), duration=2.0,
        q0=integrate(robot.model, robot.home, offset, 1.0, "lie"),
    )  # fmt: skip
    assert table["daqp_steps"][3] == np.sum(single.solver_status == "constrained")
    assert table["final_error_theta"][3] == abs(single.e[-1, 4])
    assert table["max_error_x"][3] == np.abs(single.e[:, 0]).max()


def test_the_worst_runs_series_are_written_and_are_the_runs_of_the_table(robot, tmp_path, capsys):
    """--keep-worst 2 on a grid with an unstable cell (w = 0.3, d = 5): worst.npz holds the two rows of
    runs.parquet with the largest final error, each series ending at that row's final error."""
    out = tmp_path / "worst"
    code = main(
        ["sweep", "--monte-carlo", "3", "--gains", "0.3,0.9", "--periods", "0.05", "--delay", "0,5",
         "--duration", "3", "--batch-size", "2", "--keep-worst", "2", "--out", str(out), "--no-progress"]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    table = pq.read_table(out / "runs.parquet").to_pydict()
    labels = ("x", "y", "z", "d", "theta", "phi")
    final = np.max([table[f"final_error_{label}"] for label in labels], axis=0)
    worst = np.load(out / "worst.npz")
    assert worst["runs"].tolist() == np.argsort(-final, kind="stable")[:2].tolist()
    assert all(table["delay_steps"][row] == 5 and table["gain_x"][row] == 0.3 for row in worst["runs"])
    for row in worst["runs"].tolist():
        assert np.max(np.abs(worst[f"run{row}_e"][-1])) == final[row]
        assert worst[f"run{row}_q"].shape == (61, robot.nq)
    assert json.loads((out / "summary.json").read_text())["worst_runs"] == worst["runs"].tolist()


def test_keep_worst_without_monte_carlo_exits_2(tmp_path, capsys):
    assert main(["sweep", "--keep-worst", "2", "--out", str(tmp_path / "k")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--monte-carlo" in err[0]


@pytest.mark.slow
def test_the_monte_carlo_sweep_on_two_dask_workers_writes_the_local_table(tmp_path, capsys):
    """--workers 2 --batch-size 3: five tasks on a local cluster of two processes; runs.parquet equals
    the in-process sweep's column by column (NaN where NaN), and the summary names the cluster."""
    argv = ["sweep", "--monte-carlo", "4", "--gains", "0.3,0.9", "--periods", "0.05", "--delay", "0,5",
            "--noise", "1e-3", "--q0-noise", "0.02", "--duration", "2", "--no-progress"]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path / "here")]) == 0, capsys.readouterr().err
    code = main([*argv, "--workers", "2", "--batch-size", "3", "--out", str(tmp_path / "dask")])
    assert code == 0, capsys.readouterr().err
    here = pq.read_table(tmp_path / "here" / "runs.parquet").to_pydict()
    there = pq.read_table(tmp_path / "dask" / "runs.parquet").to_pydict()
    assert list(here) == list(there) and len(here["run"]) == 16
    for name, column in here.items():
        a, b = np.asarray(column), np.asarray(there[name])
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name
    summary = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert summary["cluster"] == "local" and summary["engine"].endswith("on Dask") and summary["runs"] == 16
