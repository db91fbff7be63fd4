"""``dualmm sweep``: the grid and its checks, one run's row, and the sweep on Dask clusters.

The cluster tests start real clusters on 127.0.0.1: the embedded LocalCluster, and an external
scheduler with two workers as subprocesses (ended by PID). Runs are short (1–4 s of simulated
time) so the file stays well under a minute and a half on two cores.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import pickle
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import dualmm
from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import InvalidParameterError
from dualmm.loop.simulation import simulate
from dualmm.sweep import add_arguments, convergence_time, grid_from_args, run, run_one
from dualmm.sweep.batches import Calibration, calibrate, fixed_batches, plan_batches, run_batch
from dualmm.sweep.grid import SweepGrid, check_scheduler_address, parse_list
from dualmm.sweep.output import columns, read_csv, write_csv, write_parquet
from dualmm.sweep.task import METRICS, start_configuration, worker_robot
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory, library_trajectory, to_csv

pytestmark = pytest.mark.slow  # Dask clusters

distributed = pytest.importorskip("distributed")

REPO = Path(dualmm.__file__).resolve().parents[1]
NOT_COMPARED = ("wall_time", "worker")  # differ between two executions of the same sweep


# --- helpers ---------------------------------------------------------------------------------


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="dualmm sweep")
    add_arguments(parser)
    return parser.parse_args(list(argv))


def _sweep(out: Path, *argv: str) -> tuple[int, list[dict], dict]:
    """Run ``dualmm sweep`` in this process; its status, table and summary."""
    status = run(_args(*argv, "--out", str(out), "--no-progress"))
    rows = read_csv(out / "sweep.csv") if (out / "sweep.csv").exists() else []
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    return status, rows, summary


def _env() -> dict[str, str]:
    """The environment of a subprocess that imports this checkout of dualmm."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return env


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _children(pid: int) -> set[int]:
    """Live child processes of ``pid`` (from /proc), less multiprocessing's resource tracker,
    which Python keeps for the life of the parent."""
    children = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z" and b"resource_tracker" not in cmdline:
            children.add(int(stat.parent.name))
    return children


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


class ExternalCluster:
    """``dask scheduler`` and ``dask worker`` subprocesses on 127.0.0.1, ended by PID."""

    def __init__(self, log_dir: Path, workers: int = 2) -> None:
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.processes: list[subprocess.Popen] = []
        dask = [sys.executable, "-m", "dask"]
        host = ["--host", "127.0.0.1", "--no-dashboard"]
        self._start(log_dir / "scheduler.log", [*dask, "scheduler", *host, "--port", str(self.port)])
        for i in range(workers):
            worker = [*dask, "worker", self.address, "--nthreads", "1", "--no-nanny", *host]
            self._start(log_dir / f"worker{i}.log", worker)
        with distributed.Client(self.address, timeout=30) as client:
            client.wait_for_workers(workers, timeout=60)
            self.worker_pids: dict[str, int] = client.run(os.getpid)  # address → PID

    def _start(self, log: Path, command: list[str]) -> None:
        with log.open("w") as stream:
            self.processes.append(
                subprocess.Popen(command, stdout=stream, stderr=subprocess.STDOUT, env=_env(), cwd=log.parent)
            )

    def close(self) -> None:
        for process in reversed(self.processes):  # workers first, then the scheduler
            if process.poll() is None:
                os.kill(process.pid, signal.SIGKILL)
            process.wait(timeout=30)


@pytest.fixture
def external_cluster(tmp_path_factory: pytest.TempPathFactory):
    cluster = ExternalCluster(tmp_path_factory.mktemp("cluster"))
    try:
        yield cluster
    finally:
        cluster.close()


def _assert_same_table(rows_a: list[dict], rows_b: list[dict]) -> None:
    assert [row["index"] for row in rows_a] == [row["index"] for row in rows_b]
    assert list(rows_a[0]) == list(rows_b[0])
    for row_a, row_b in zip(rows_a, rows_b):
        for name, value in row_a.items():
            if name in NOT_COMPARED:
                continue
            if isinstance(value, float):
                np.testing.assert_allclose(row_b[name], value, rtol=1e-12, atol=1e-12, err_msg=name)
            else:
                assert row_b[name] == value, name


# --- the grid --------------------------------------------------------------------------------


def test_grid_expands_every_combination_with_the_sample_varying_fastest():
    grid = SweepGrid(
        gains=(0.5, 0.9),
        periods=(0.01, 0.02, 0.04),
        solvers=("min_norm", "qp"),
        trajectories=("paper",),
        delays=(0, 2),
        samples=3,
    )
    runs = grid.runs()
    assert grid.size == len(runs) == 2 * 3 * 2 * 2 * 3
    assert [spec.index for spec in runs] == list(range(len(runs)))
    assert [spec.sample for spec in runs[:4]] == [0, 1, 2, 0]
    assert (runs[3].delay, runs[6].gain) == (2, 0.9)
    combinations = {(s.solver, s.period, s.gain, s.delay, s.sample) for s in runs}
    assert len(combinations) == len(runs)
    assert len(pickle.dumps(runs[0])) < 600  # a task carries numbers and names, no robot


def test_parse_list_reads_numbers_names_and_rejects_empty_items():
    assert parse_list("--gains", "0.5, 0.7,0.9") == (0.5, 0.7, 0.9)
    assert parse_list("--delay", "0,3", int) == (0, 3)
    assert parse_list("--solvers", "min_norm,qp", str) == ("min_norm", "qp")
    for text in ("", " ", "0.5,,0.7", "0.5,abc", "nan"):
        with pytest.raises(InvalidParameterError, match="--gains"):
            parse_list("--gains", text)


def test_scheduler_address_must_be_tcp_host_port():
    assert check_scheduler_address("tcp://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert check_scheduler_address("tcp://scheduler.example.org:1") == "tcp://scheduler.example.org:1"
    for address in ("127.0.0.1:8786", "tcp://127.0.0.1", "http://h:8786", "tcp://h:0", "tcp://h:70000", ""):
        with pytest.raises(InvalidParameterError, match="tcp://HOST:PORT"):
            check_scheduler_address(address)


BAD_OPTIONS = [
    (("--gains", ""), "--gains is empty"),
    (("--gains", "0.5,1.0"), "strictly between 0 and 1; got 1.0"),
    (("--gains", "0,0.5"), "strictly between 0 and 1; got 0.0"),
    (("--gains", "0.5,0.5"), "--gains repeats 0.5"),
    (("--periods", "0.02,-0.01"), "--periods must be a finite number > 0"),
    (("--solvers", "min_norm,fastest"), "unknown solver 'fastest'"),
    (("--trajectories", "paper,spiral"), "unknown trajectory 'spiral'"),
    (("--trajectories", "missing.csv"), "missing.csv"),
    (("--scheduler", "localhost:8786"), "tcp://HOST:PORT"),
    (("--scheduler", "tcp://localhost"), "tcp://HOST:PORT"),
    (("--samples", "0"), "--samples must be an integer ≥ 1"),
    (("--delay", "1.5"), "--delay: '1.5' is not an integer"),
    (("--noise=-1e-3",), "--noise must be a finite number ≥ 0"),
    (("--metric", "speed"), "--metric must be one of"),
    (("--workers", "0"), "--workers must be an integer ≥ 1"),
    (("--batch-size", "0"), "--batch-size must be an integer ≥ 1; got '0'"),
    (("--batch-size", "2.5"), "--batch-size: '2.5' is not an integer"),
    (("--angles", "euler"), "--angles must be one of 'spherical', 'paper'; got 'euler'"),
]


@pytest.mark.parametrize(("options", "message"), BAD_OPTIONS, ids=[" ".join(o) for o, _ in BAD_OPTIONS])
def test_bad_grid_exits_2_with_one_line_before_any_cluster_starts(
    options, message, tmp_path, capsys, monkeypatch
):
    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started for a bad grid")

    monkeypatch.setattr("dualmm.sweep.execute.dask_client", no_cluster)
    out = tmp_path / "out"
    status = run(_args(*options, "--out", str(out)))
    captured = capsys.readouterr()
    assert status == 2
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualmm: error: ")
    assert message in lines[0]
    assert captured.out == ""
    assert not out.exists()


def test_dualmm_sweep_command_fails_fast_on_a_bad_grid_and_runs_a_good_one(tmp_path):
    dualmm_sweep = [sys.executable, "-m", "dualmm", "sweep"]
    start = time.monotonic()
    bad = subprocess.run(
        [*dualmm_sweep, "--gains", "0.5,1.5", "--out", str(tmp_path / "bad")],
        capture_output=True, text=True, env=_env(), timeout=60,
    )  # fmt: skip
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.splitlines() == [
        "dualmm: error: --gains must be numbers strictly between 0 and 1; got 1.5"
    ]
    assert time.monotonic() - start < 30  # no cluster: nothing to wait for (a generous bound)
    assert not (tmp_path / "bad").exists()

    out = tmp_path / "good"
    good = subprocess.run(
        [*dualmm_sweep, "--gains", "0.6,0.8", "--periods", "0.02", "--duration", "0.5", "--workers", "2",
         "--out", str(out)],
        capture_output=True, text=True, env=_env(), timeout=120,
    )  # fmt: skip
    assert good.returncode == 0, good.stderr
    assert good.stdout.splitlines()[0].startswith("2 runs on 2 worker(s) (local)")
    assert sorted(path.name for path in out.iterdir()) == sorted(
        ["sweep.csv", "heatmap.png", "summary.json", "manifest.json"]
        + (["sweep.parquet"] if _has("pyarrow") else [])
    )
    assert [(row["index"], row["gain"]) for row in read_csv(out / "sweep.csv")] == [(0, 0.6), (1, 0.8)]


def _has(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


# --- one run ---------------------------------------------------------------------------------


def test_convergence_time_is_the_first_time_after_which_errors_stay_inside():
    t = np.arange(6) * 0.1
    e = np.zeros((6, 6))
    e[:, 0] = [0.01, 0.0005, 0.002, 0.0009, 0.0001, 0.0]  # x: leaves the 1 mm band at t = 0.2
    assert convergence_time(t, e, 1e-3, 1e-3) == pytest.approx(0.3)
    e[4, 5] = 0.002  # φ out of the 1 mrad band at t = 0.4
    assert convergence_time(t, e, 1e-3, 1e-3) == pytest.approx(0.5)
    assert convergence_time(t, e, 1e-3, 3e-3) == pytest.approx(0.3)  # the angle threshold applies to φ
    assert math.isnan(convergence_time(t, e, 1e-3, 1e-3, completed=False))  # a stopped run never converged
    e[-1, 1] = 0.01  # y out at the end: never converged
    assert math.isnan(convergence_time(t, e, 1e-3, 1e-3))
    assert convergence_time(t, np.zeros((6, 6)), 1e-3, 1e-3) == 0.0


def test_start_offsets_depend_on_seed_and_sample_only_with_the_stated_spread():
    robot = worker_robot()
    spec = SweepGrid(gains=(0.5,), periods=(0.02,), samples=1, q0_noise=0.05, platform_noise=0.02).runs()[0]
    same_draw = dataclasses.replace(spec, gain=0.9, period=0.01, solver="qp", trajectory="circle", index=7)
    np.testing.assert_array_equal(start_configuration(robot, spec), start_configuration(robot, same_draw))
    other = start_configuration(robot, dataclasses.replace(spec, sample=1))
    assert not np.allclose(other, start_configuration(robot, spec))
    np.testing.assert_array_equal(
        start_configuration(robot, dataclasses.replace(spec, q0_noise=0.0, platform_noise=0.0)), robot.home
    )
    x0, y0, psi0, arm1_home, arm2_home = robot.split(robot.home)
    draws = [robot.split(start_configuration(robot, dataclasses.replace(spec, sample=s))) for s in range(400)]
    arm_offsets = np.array([np.r_[a1 - arm1_home, a2 - arm2_home] for _, _, _, a1, a2 in draws])  # (400, 8)
    platform_offsets = np.array([(x - x0, y - y0, psi - psi0) for x, y, psi, _, _ in draws])  # (400, 3)
    np.testing.assert_allclose(arm_offsets.std(axis=0), 0.05, rtol=0.15)
    np.testing.assert_allclose(platform_offsets.std(axis=0), 0.02, rtol=0.15)
    np.testing.assert_allclose(arm_offsets.mean(axis=0), 0.0, atol=0.05 * 4 / math.sqrt(400))


@pytest.mark.parametrize(("angles", "integrator"), [("spherical", "lie"), ("paper", "euler")])
def test_row_of_a_run_matches_a_direct_simulation(angles, integrator):
    spec = SweepGrid(
        gains=(0.7,), periods=(0.02,), solvers=("damped",), trajectories=("circle",), noises=(1e-4,),
        delays=(1,), q0_noise=0.03, platform_noise=0.01, duration=1.0, angles=angles, integrator=integrator,
    ).runs()[0]  # fmt: skip
    row = run_one(spec)
    robot = worker_robot()
    h0 = Formation(robot, angles).coordinates(robot.home)
    result = simulate(
        robot,
        NumericalMethodsController(0.02, 0.7, solver="damped"),
        library_trajectory("circle", h0),
        q0=start_configuration(robot, spec),
        duration=1.0,
        integrator=integrator,
        angles=angles,
        noise=1e-4,
        delay_steps=1,
        seed=row_seed(spec),
    )
    assert row["status"] == "completed" and row["reason"] == "" and row["worker"] == ""
    assert row["steps"] == result.steps == 50
    for i, label in enumerate(("x", "y", "z", "d", "theta", "phi")):
        assert row[f"final_error_{label}"] == abs(result.e[-1, i])
        assert row[f"max_error_{label}"] == np.abs(result.e[:, i]).max()
    assert row["max_speed_wheel"] == np.abs(result.wheels).max()
    assert row["max_joint_speed"] == np.abs(result.v[:, 3:]).max()
    lower, upper, max_speed = robot.joint_limits()
    position_margin = np.minimum(result.joints - lower, upper - result.joints).min()
    assert row["margin_joint_position"] == pytest.approx(position_margin, abs=1e-15)
    assert row["margin_joint_speed"] == pytest.approx((max_speed - np.abs(result.v[:, 3:]).max(axis=0)).min())
    assert row["convergence_time"] == convergence_time(result.t, result.e, 1e-3, 1e-3)
    assert row["converged"] == (not math.isnan(row["convergence_time"]))
    assert set(METRICS) <= set(row)


def row_seed(spec):
    """The noise seed of a run: the documented SeedSequence([seed, sample, 1]) draw."""
    return int(np.random.SeedSequence([spec.seed, spec.sample, 1]).generate_state(1)[0])


def test_failing_runs_are_rows_with_their_reason(tmp_path):
    robot = worker_robot()
    h_closed = Formation(robot).coordinates(robot.home)
    h_closed[3] = 1e-8  # the tools brought together: the object's angles undefined
    h_start = Formation(robot).coordinates(robot.home)
    closing = to_csv(SampledTrajectory([0.0, 5.0], [h_start, h_closed]), tmp_path / "closing.csv")
    spec = SweepGrid(gains=(0.5,), periods=(0.02,), trajectories=(str(closing),), duration=8.0).runs()[0]
    stopped = run_one(spec)
    assert stopped["status"] == "stopped" and "SingularFormationError" in stopped["reason"]
    assert 0 < stopped["steps"] < 400 and not stopped["converged"]
    error = run_one(dataclasses.replace(spec, trajectory="spiral"))  # past the grid's checks
    assert error["status"] == "error" and "unknown trajectory 'spiral'" in error["reason"]
    assert error["steps"] == 0 and math.isnan(error["convergence_time"])


def _same(a, b) -> bool:
    """Equal, with None and NaN both standing for a missing value."""
    missing = [x is None or (isinstance(x, float) and math.isnan(x)) for x in (a, b)]
    return all(missing) if any(missing) else a == b and type(a) is type(b)


def test_table_round_trips_through_csv_and_parquet(tmp_path):
    # 1 s: long enough for some runs to converge under the youBot's acceleration limits
    specs = SweepGrid(gains=(0.5, 0.9), periods=(0.02,), q0_noise=0.05, duration=1.0, samples=2).runs()
    rows = [run_one(spec) for spec in specs[:3]]
    rows.append(run_one(dataclasses.replace(specs[3], trajectory="spiral")))  # an error row: no errors
    names = columns(rows)
    assert names[:3] == ["index", "trajectory", "solver"] and names[-2:] == ["wall_time", "worker"]
    table = read_csv(write_csv(rows, tmp_path / "sweep.csv"))
    assert [list(row) for row in table] == [names] * len(rows)
    for row, read in zip(rows, table):
        for name in names:
            assert _same(row.get(name), read[name]), (name, row.get(name), read[name])  # exact: repr
    assert table[3]["status"] == "error" and math.isnan(table[3]["max_error_x"])
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    parquet = pq.read_table(write_parquet(rows, tmp_path / "sweep.parquet")).to_pylist()
    assert [list(row) for row in parquet] == [names] * len(rows)
    for row, read in zip(rows, parquet):
        for name in names:
            assert _same(row.get(name), read[name]), (name, row.get(name), read[name])


# --- batches of runs ------------------------------------------------------------------------


@pytest.mark.parametrize("workers", [1, 2, 5])
def test_planned_batches_hold_every_run_once_in_order_and_shrink_towards_the_end(workers):
    specs = SweepGrid(gains=(0.5, 0.7, 0.9), periods=(0.005, 0.01, 0.02, 0.04), samples=30).runs()  # 360
    seconds = [0.002 + 1e-5 * round(30.0 / spec.period) for spec in specs]  # 0.0095 … 0.062 s
    cost = {spec.index: c for spec, c in zip(specs, seconds)}
    total, dearest = sum(seconds), max(seconds)
    for target, smallest in ((0.05, 0.02), (0.5, 0.1), (100.0, 0.1)):
        batches = plan_batches(specs, seconds, workers, target=target, smallest=smallest)
        assert [spec for batch in batches for spec in batch] == specs  # each run once, in index order
        cap = min(target, total / (4 * workers))
        held = [sum(cost[spec.index] for spec in batch) for batch in batches]
        assert all(h <= cap + dearest / 2 for h in held)  # about the goal, at most
        assert all(h > min(cap, smallest) - dearest / 2 for h in held[:-1])  # and at least the smallest
        assert len(batches) >= 4 * workers
        assert held[-1] <= held[0]
    uniform = plan_batches(specs, [0.01] * len(specs), workers=2)  # 3.6 s: total / 8 each, then less
    sizes = [len(batch) for batch in uniform]
    assert sizes == [45, 45, 45, 45, 45, 34, 25, 19, 14, 11, 10, 10, 10, 2]  # goal: remaining / 4, ≥ 0.1 s
    assert plan_batches(specs[:3], seconds[:3], workers=2) == [(spec,) for spec in specs[:3]]  # few runs
    equal = plan_batches(specs[:108], [0.0] * 108, workers=2)  # no cost estimate: 8 equal batches
    assert [len(batch) for batch in equal] == [14, 13, 14, 13, 14, 13, 14, 13]
    assert plan_batches([], [], workers=2) == []


def test_fixed_batches_are_consecutive_runs_of_the_given_size():
    specs = SweepGrid(gains=(0.5, 0.7), periods=(0.02,), samples=5).runs()  # 10
    assert [[spec.index for spec in batch] for batch in fixed_batches(specs, 4)] == [
        [0, 1, 2, 3], [4, 5, 6, 7], [8, 9]
    ]  # fmt: skip
    assert fixed_batches(specs, 10) == [tuple(specs)] and len(fixed_batches(specs, 1)) == 10
    for size in (0, -1, 2.0, True):
        with pytest.raises(InvalidParameterError, match="--batch-size must be an integer ≥ 1"):
            fixed_batches(specs, size)


def test_calibration_counts_the_steps_each_run_simulates():
    specs = SweepGrid(
        gains=(0.5,), periods=(0.02, 0.05), trajectories=("paper", "circle", "line"), duration=None
    ).runs()  # fmt: skip
    calibration = calibrate([specs[0], specs[2], specs[4]])  # one per trajectory
    assert calibration.fixed >= 0.0 and calibration.per_step > 0.0
    for spec in specs:
        short = dataclasses.replace(spec, duration=0.4)
        for probe in (spec, short):
            assert calibration.steps(probe) == run_one(probe)["steps"]
        assert calibration.seconds(spec) > calibration.seconds(short)
    unknown = Calibration(fixed=1e-3, per_step=1e-5, durations={"paper": 30.0, "spiral": math.nan})
    assert unknown.steps(dataclasses.replace(specs[0], trajectory="spiral")) == 0
    assert unknown.seconds(specs[0]) == pytest.approx(1e-3 + 1e-5 * 1500)


def test_a_batch_gives_the_rows_of_its_runs_one_by_one_and_keeps_going_past_a_bug():
    specs = SweepGrid(gains=(0.5, 0.9), periods=(0.02,), noises=(0.0, 1e-4), q0_noise=0.05, duration=0.5,
                      samples=2).runs()  # fmt: skip
    broken = dataclasses.replace(specs[2], q0_noise="0.1")  # a bug in the run: not a DualmmError
    batch = run_batch([*specs[:2], broken, *specs[3:]])
    assert [row["index"] for row in batch.rows] == [spec.index for spec in specs]
    assert batch.failed == [2] and batch.seconds > 0.0
    assert batch.rows[2]["status"] == "error" and batch.rows[2]["reason"].startswith(
        "task failed on the cluster: UFuncTypeError: "
    )
    serial = [run_one(spec) for spec in specs]
    kept = [i for i in range(len(specs)) if i != 2]
    _assert_same_table([batch.rows[i] for i in kept], [serial[i] for i in kept])
    assert batch.seconds >= sum(batch.rows[i]["wall_time"] for i in kept)


# --- on clusters -----------------------------------------------------------------------------

SAME_TABLE_GRID = (
    "--gains", "0.5,0.9", "--periods", "0.02", "--solvers", "min_norm,qp", "--trajectories", "paper,circle",
    "--noise", "0,1e-4", "--samples", "2", "--seed", "3", "--q0-noise", "0.05", "--platform-noise", "0.01",
    "--duration", "1",
)  # fmt: skip


def test_local_and_external_clusters_give_the_same_table(tmp_path, external_cluster):
    before = _children(os.getpid())
    status, local_rows, local_summary = _sweep(tmp_path / "local", *SAME_TABLE_GRID, "--workers", "2")
    assert status == 0
    assert _children(os.getpid()) <= before  # the local cluster's processes are gone
    assert local_summary["cluster"] == "local"
    assert local_summary["scheduler"].startswith("tcp://127.0.0.1:")
    assert all(row["worker"].startswith("tcp://127.0.0.1:") for row in local_rows)

    status, external_rows, external_summary = _sweep(
        tmp_path / "external", *SAME_TABLE_GRID, "--scheduler", external_cluster.address
    )
    assert status == 0
    assert external_summary["scheduler"] == external_cluster.address
    assert len(local_rows) == len(external_rows) == 32
    assert [row["index"] for row in local_rows] == list(range(32))
    _assert_same_table(local_rows, external_rows)
    serial_rows = [run_one(spec) for spec in grid_from_args(_args(*SAME_TABLE_GRID)).runs()]
    _assert_same_table(local_rows, serial_rows)  # grouped into tasks: the same numbers as one by one
    assert 8 <= external_summary["batching"]["tasks"] < 32  # ≥ 4 tasks per worker, several runs each
    for rows in (local_rows, external_rows):
        assert {row["status"] for row in rows} == {"completed"}
        assert len({row["worker"] for row in rows}) >= 2  # the runs were shared
    assert set(row["worker"] for row in external_rows) <= set(external_cluster.worker_pids)
    assert (tmp_path / "external" / "heatmap.png").stat().st_size > 0

    # summary.json: counts, and each heat-map cell the median of its runs' values
    assert external_summary["runs"] == 32 and external_summary["status"] == {"completed": 32}
    assert sum(external_summary["rows_per_worker"].values()) == 32
    for cell in external_summary["metric"]["cells"]:
        values = [
            row["convergence_time"]
            for row in external_rows
            if (row["solver"], row["period"], row["gain"]) == (cell["solver"], cell["period"], cell["gain"])
        ]
        assert cell["runs"] == len(values) == 8
        assert cell["value"] == pytest.approx(np.median([v for v in values if not math.isnan(v)]))

    # the robot was loaded once per worker process, not once per task
    with distributed.Client(external_cluster.address, timeout=30) as client:
        loads = client.run(worker_robot.cache_info)
    assert {tuple(info)[1] for info in loads.values()} == {1}  # misses: one load each


def test_a_task_that_raises_is_an_error_row_and_the_other_runs_complete():
    from dualmm.sweep.execute import execute

    specs = SweepGrid(gains=(0.5, 0.7, 0.9), periods=(0.02,), duration=0.5).runs()
    broken = dataclasses.replace(specs[1], q0_noise="0.1")  # a bug in the task: not a DualmmError
    with (
        distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        outcome = execute(client, [specs[0], broken, specs[2]], progress=False)
    assert [row["index"] for row in outcome.rows] == [0, 1, 2]
    assert outcome.task_failures == [1]
    assert [row["status"] for row in outcome.rows] == ["completed", "error", "completed"]
    assert outcome.rows[1]["reason"].startswith("task failed on the cluster: ")
    assert outcome.rows[1]["gain"] == 0.7 and outcome.rows[1]["worker"] == ""


def test_an_unreachable_scheduler_is_one_line_and_status_1(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("dualmm.sweep.execute.CONNECT_TIMEOUT", 0.5)
    address = f"tcp://127.0.0.1:{_free_port()}"  # nobody listens there
    status = run(_args("--gains", "0.5", "--periods", "0.02", "--scheduler", address, "--out", str(tmp_path)))
    lines = capsys.readouterr().err.splitlines()
    assert status == 1
    assert len(lines) == 1 and lines[0].startswith(
        f"dualmm: error: cannot reach the Dask scheduler at {address}"
    )
    assert not (tmp_path / "sweep.csv").exists()


def test_a_worker_killed_mid_sweep_loses_no_row(tmp_path, external_cluster):
    from dualmm.sweep.execute import execute

    grid = SweepGrid(
        gains=(0.5, 0.6, 0.7, 0.8, 0.9), periods=(0.01,), solvers=("min_norm", "damped"),
        trajectories=("paper", "circle"), samples=3, q0_noise=0.02, duration=20.0,
    )  # fmt: skip  # 60 runs of 2000 steps, in 20 batches of 3
    batches = 20
    victim_address, victim_pid = sorted(external_cluster.worker_pids.items())[0]
    seen: dict[str, object] = {}

    def kill_while_the_victim_computes():
        with distributed.Client(external_cluster.address, timeout=30) as observer:
            deadline = time.monotonic() + 300  # a cold numba cache: the first batches compile
            on_victim: set[str] = set()  # batches seen processing on the victim
            while time.monotonic() < deadline:
                found = observer.run_on_scheduler(
                    lambda dask_scheduler: [
                        (str(key), ts.state, ts.processing_on.address if ts.processing_on else None)
                        for key, ts in dask_scheduler.tasks.items()
                        if str(key).startswith("dualmm-batch-")
                    ]
                )
                tasks = [(state, on) for _, state, on in found]
                processing_now = {
                    key for key, state, on in found if state == "processing" and on == victim_address
                }
                # a batch the victim computed and the scheduler has forgotten: its result reached
                # the client, which released it (a result still held in the victim's memory would
                # be lost with it and computed again elsewhere)
                victim_done = bool(on_victim - {key for key, _, _ in found})
                on_victim |= processing_now
                victim_busy = bool(processing_now)
                if (
                    victim_busy and victim_done and 0 < len(tasks) <= batches - 2
                ):  # one batch done on the victim
                    seen["states"] = Counter(state for state, _ in tasks)
                    os.kill(victim_pid, signal.SIGKILL)
                    return
                time.sleep(0.01)

    killer = threading.Thread(target=kill_while_the_victim_computes)
    with distributed.Client(external_cluster.address, timeout=30) as client:
        killer.start()
        outcome = execute(client, grid.runs(), progress=False, cluster=external_cluster.address, batch_size=3)
    killer.join()

    assert "states" in seen, "the worker was not killed while it computed a batch"
    assert seen["states"]["processing"] + seen["states"]["queued"] >= 5  # batches were pending
    assert not _alive(victim_pid)
    assert outcome.batching["tasks"] == batches
    assert [row["index"] for row in outcome.rows] == list(range(grid.size))  # every run exactly once
    assert outcome.task_failures == []
    assert {row["status"] for row in outcome.rows} == {"completed"}
    workers = Counter(row["worker"] for row in outcome.rows)
    assert len(workers) == 2 and 0 < workers[victim_address] < grid.size
    assert all(count % 3 == 0 for count in workers.values())  # whole batches: a lost one was rerun whole
    for spec in grid.runs()[::15]:  # the rerun rows are the same numbers as an in-process run
        expected, got = run_one(spec), outcome.rows[spec.index]
        for name in ("final_error_x", "max_error_phi", "max_speed_wheel", "margin_joint_position"):
            assert got[name] == pytest.approx(expected[name], rel=1e-12, abs=1e-12)


def _ignores_sigint(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigIgn:")), 16)
    return bool(mask & (1 << (signal.SIGINT - 1)))


def test_ctrl_c_cancels_the_sweep_and_closes_the_local_cluster(tmp_path):
    out, progress = tmp_path / "out", tmp_path / "progress.jsonl"
    argv = ["--gains", "0.5,0.6,0.7,0.8,0.9", "--periods", "0.005", "--samples", "40", "--duration", "20"]
    sweep = [sys.executable, "-m", "dualmm", "sweep", *argv, "--workers", "2", "--out", str(out)]
    process = subprocess.Popen(
        [*sweep, "--progress-file", str(progress)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    try:
        deadline = time.monotonic() + 60
        workers: set[int] = set()
        while len(workers) < 2 and time.monotonic() < deadline:  # workers set up (they ignore SIGINT)
            workers = {pid for pid in _children(process.pid) if _ignores_sigint(pid)}
            time.sleep(0.1)
        assert len(workers) == 2, "the local cluster's workers did not start"
        done = 0
        while done == 0 and process.poll() is None and time.monotonic() < deadline:
            text = progress.read_text() if progress.exists() else ""
            lines = text[: text.rfind("\n") + 1].splitlines()  # the lines written in full
            done = json.loads(lines[-1])["done"] if lines else 0  # a task finished: its runs are in
            time.sleep(0.02)
        assert done > 0, "no task finished"
        os.killpg(process.pid, signal.SIGINT)  # Ctrl-C: the whole group gets SIGINT
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 130, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr  # one line: no worker's compile notice, log or traceback
    (line,) = lines
    assert re.fullmatch(
        r"dualmm: interrupted: the (\d+) of 200 runs finished were written to .*sweep\.csv; "
        r"the rest were cancelled and the cluster closed",
        line,
    ), line
    assert stdout == ""
    finished = int(re.search(r"the (\d+) of", line).group(1))
    assert done <= finished < 200  # what was computed is kept, and the sweep did stop
    with open(out / "sweep.csv", newline="") as table:
        rows = list(csv.DictReader(table))
    assert len(rows) == finished and len({row["index"] for row in rows}) == finished
    assert all(row["status"] == "completed" for row in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["runs"] == finished and summary["runs_planned"] == 200
    deadline = time.monotonic() + 10
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(map(_alive, workers)), "worker processes outlived the interrupted sweep"
