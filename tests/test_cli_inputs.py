"""Command-line inputs of issue 12: saved runs of any robot replay; bad inputs get one clear line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cli_process import run_dualmm

from dualmm import Formation, Result, load_robot
from dualmm.trajectories import from_csv

ROOT = Path(__file__).resolve().parents[1]


def test_pr2_run_with_locked_joints_replays_with_dualmm_view(tmp_path):
    out = tmp_path / "out"
    args = "simulate --robot pr2 --trajectory line --duration 1 --no-plots --no-html --out".split()
    run = run_dualmm(*args, str(out), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    result = Result.load(out / "result.npz")
    assert result.q.shape[1] == 22 and result.parameters["robot"]["source"] == "pr2"
    assert len(result.parameters["robot"]["locks"]) == 16
    view = run_dualmm("view", str(out), "--html", str(tmp_path / "x.html"), cwd=tmp_path)
    assert view.returncode == 0 and view.stderr == "", view.stderr
    assert (tmp_path / "x.html").stat().st_size > 100_000


def test_formation_prints_h0_and_writes_a_csv_that_starts_there(tmp_path):
    run = run_dualmm("formation", "--csv-template", "my.csv", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    robot = load_robot()
    h0 = Formation(robot).coordinates(robot.home)
    printed = next(line for line in run.stdout.splitlines() if line.startswith("h0 = "))
    np.testing.assert_allclose([float(x) for x in printed[5:].split(",")], h0, atol=1e-8)
    assert "phi     3.141593 rad" in run.stdout and "sigma_min(J) 0.3711" in run.stdout
    np.testing.assert_allclose(from_csv(tmp_path / "my.csv").sample([0.0])[0], h0, atol=1e-12)


def test_formation_at_q0_given_by_joint_names(tmp_path):
    run = run_dualmm("formation", "--q0", "x=1,arm1_joint1=1.0", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    robot = load_robot()
    h0 = Formation(robot).coordinates(robot.configuration(x=1.0, joints={"arm1_joint1": 1.0}))
    printed = next(line for line in run.stdout.splitlines() if line.startswith("h0 = "))
    np.testing.assert_allclose([float(x) for x in printed[5:].split(",")], h0, atol=1e-8)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("view", "t.csv"), "t.csv is not a dualmm result"),
        (("simulate", "--trajectory", "."), "is a folder"),
        (("simulate", "--period", "40"), "--period 40 s is longer than the run (30 s)"),
        (("simulate", "--period", "0.5", "--duration", "0.2"), "longer than the run"),
        (("formation", "--q0", "1,2"), "all 12 numbers"),
        (("formation", "--q0", "arm9_joint1=1"), "unknown joint 'arm9_joint1'"),
        (("formation", "--robot", "robot.yaml"), "a .toml robot file, a .urdf or a .xacro file"),
    ],
)
def test_bad_inputs_get_one_error_line(tmp_path, args, message):
    (tmp_path / "t.csv").write_text("t,x,y,z,d,theta,phi\n0,0,0,0,1,0,0\n1,0,0,0,1,0,0\n")
    run = (
        run_dualmm(*args, "--out", str(tmp_path / "o"), cwd=tmp_path)
        if args[0] == "simulate"
        else run_dualmm(*args, cwd=tmp_path)
    )
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualmm: error:") and message in lines[0], run.stderr
    assert "pickle" not in run.stderr


def test_sweep_help_has_no_rest_markup(tmp_path):
    run = run_dualmm("sweep", "--help", cwd=tmp_path)
    assert run.returncode == 0 and "``" not in run.stdout
