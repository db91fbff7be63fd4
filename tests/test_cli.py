"""The `dualmm` command: the default run writes its files; bad input exits 2 with one line, no traceback."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import dualmm
from dualmm.cli import build_parser, main
from dualmm.results.result import Result
from dualmm.trajectories import line, to_csv

ROOT = Path(dualmm.__file__).resolve().parent.parent
FIGURE_NAMES = {
    "fig3_stroboscope.png",
    "fig4_paths.png",
    "fig5_position_errors.png",
    "fig6_shape_errors.png",
    "fig7_platform_speeds.png",
    "fig8_arm_speeds.png",
    "wheel_speeds.png",
    "grasp_stress.png",
    "law_residual.png",
}


def run_dualmm(*args, cwd):
    """``python -m dualmm ARGS`` in a fresh interpreter: (exit status, stdout, stderr)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    process = subprocess.run(
        [sys.executable, "-m", "dualmm", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )
    return process.returncode, process.stdout, process.stderr


def test_simulate_writes_the_result_the_summary_and_the_figures(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["simulate", "--duration", "3", "--out", str(out), "--no-html"])
    assert status == 0
    names = {p.name for p in out.iterdir()}
    assert {"result.npz", "summary.json"} | FIGURE_NAMES <= names
    assert "replay.html" not in names
    result = Result.load(out / "result.npz")
    assert result.parameters["trajectory"]["name"] == "paper" and len(result.t) == 61
    summary = json.loads((out / "summary.json").read_text())
    assert summary == json.loads(json.dumps(result.summary()))
    printed = capsys.readouterr().out
    assert "status: completed" in printed and "final |e|" in printed and "result.npz" in printed
    assert f"x {abs(result.e[-1, 0]):.2e} m" in printed


def test_simulate_takes_every_experiment_option(tmp_path):
    out = tmp_path / "custom"
    args = ["simulate", "--trajectory", "circle", "--duration", "1", "--period", "0.02"]
    args += ["--gains", "0.8,0.8,0.8,0.7,0.7,0.7", "--solver", "qp", "--angles", "paper"]
    args += ["--integrator", "euler", "--noise", "1e-4", "--delay-steps", "1", "--stuck-joint", "arm2_joint3"]
    args += ["--seed", "5", "--out", str(out), "--no-plots", "--no-html"]
    assert main(args) == 0
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "result.npz", "summary.json"]
    p = Result.load(out / "result.npz").parameters
    assert (p["trajectory"]["name"], p["period"], p["solver"], p["angles"], p["integrator"]) == (
        "circle",
        0.02,
        "qp",
        "paper",
        "euler",
    )
    assert p["gains"] == [0.8, 0.8, 0.8, 0.7, 0.7, 0.7]
    assert p["perturbations"] == {
        "noise": [1e-4] * 6,
        "delay_steps": 1,
        "stuck_joint": "arm2_joint3",
        "seed": 5,
    }


def test_simulate_reads_a_csv_trajectory(tmp_path):
    from dualmm.robots.loading import load_robot

    from dualmm.tasks.formation import Formation

    robot = load_robot()
    csv = to_csv(line(Formation(robot).coordinates(robot.home), (0.2, 0.0, 0.0), 0.1), tmp_path / "mine.csv")
    out = tmp_path / "csv_run"
    assert main(["simulate", "--trajectory", str(csv), "--out", str(out), "--no-plots", "--no-html"]) == 0
    result = Result.load(out / "result.npz")
    assert result.parameters["trajectory"]["name"] == "mine"
    np.testing.assert_allclose(result.t[-1], 4.0)
    assert np.abs(result.e[-1]).max() < 1e-3


def test_stopped_run_exits_1_and_still_writes_its_results(tmp_path, capsys):
    csv = tmp_path / "closing.csv"
    csv.write_text(
        "t,x,y,z,d,theta,phi\n0,0,0.3667,0.2741,0.294,0,3.14159\n5,0,0.3667,0.2741,1e-8,0,3.14159\n"
    )
    out = tmp_path / "stopped"
    assert (
        main(
            [
                "simulate",
                "--trajectory",
                str(csv),
                "--duration",
                "8",
                "--out",
                str(out),
                "--no-plots",
                "--no-html",
            ]
        )
        == 1
    )
    assert "the run stopped at" in capsys.readouterr().err
    assert Result.load(out / "result.npz").status == "stopped"


def test_help_explains_every_option():
    parser = build_parser()
    top = parser.format_help()
    assert "simulate" in top and "view" in top and "Exit status" in top
    simulate_help = parser._subparsers._group_actions[0].choices["simulate"].format_help()
    simulate_help = " ".join(simulate_help.split())
    for option in (
        "--trajectory",
        "--duration",
        "--period",
        "--gains",
        "--solver",
        "--angles",
        "--integrator",
    ):
        assert option in simulate_help
    for option in (
        "--out",
        "--no-plots",
        "--no-html",
        "--meshcat",
        "--noise",
        "--delay-steps",
        "--stuck-joint",
    ):
        assert option in simulate_help
    for detail in ("[s]", "default: 0.05", "default: 0.9", "t,x,y,z,d,theta,phi", "default: out", "min_norm"):
        assert detail in simulate_help, detail


def test_help_exits_0_in_a_fresh_interpreter(tmp_path):
    for args in (["--help"], ["simulate", "--help"], ["view", "--help"]):
        status, stdout, stderr = run_dualmm(*args, cwd=tmp_path)
        assert status == 0 and "usage: dualmm" in stdout and stderr == ""


BAD_ARGUMENTS = [
    ([], "required: COMMAND"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["simulate", "--period", "0"], "--period"),
    (["simulate", "--period", "fast"], "--period"),
    (["simulate", "--duration", "-1"], "--duration"),
    (["simulate", "--duration", "nan"], "--duration"),
    (["simulate", "--gains", "1"], "--gains"),
    (["simulate", "--gains", "0.5,0.5"], "--gains"),
    (["simulate", "--gains", "0.5,x,0.5,0.5,0.5,0.5"], "--gains"),
    (["simulate", "--solver", "lsq"], "--solver"),
    (["simulate", "--angles", "euler"], "--angles"),
    (["simulate", "--integrator", "rk4"], "--integrator"),
    (["simulate", "--noise", "-0.1"], "--noise"),
    (["simulate", "--delay-steps", "2.5"], "--delay-steps"),
    (["simulate", "--unknown-option"], "unrecognized arguments"),
    (["simulate", "--trajectory", "spiral"], "unknown trajectory 'spiral'"),
    (["simulate", "--trajectory", "missing.csv"], "no such trajectory file"),
    (["simulate", "--robot", "r2d2"], "--robot"),
    (["simulate", "--robot", "missing.urdf"], "URDF file not found"),
    (["simulate", "--stuck-joint", "knee", "--no-plots", "--no-html"], "unknown joint 'knee'"),
    (["view", "missing.npz"], "no result file"),
]


@pytest.fixture(scope="module")
def bad_argument_runs(tmp_path_factory):
    """Every BAD_ARGUMENTS case run by ``python -m dualmm``, all at once: {args: (status, stderr)}."""
    cwd = tmp_path_factory.mktemp("bad_arguments")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    processes = {
        tuple(args): subprocess.Popen(
            [sys.executable, "-m", "dualmm", *args],
            cwd=cwd,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for args, _ in BAD_ARGUMENTS
    }
    runs = {}
    for args, process in processes.items():
        _, stderr = process.communicate(timeout=120)
        runs[args] = (process.returncode, stderr)
    return runs


@pytest.mark.parametrize(
    ("args", "expected"), BAD_ARGUMENTS, ids=[" ".join(a) or "none" for a, _ in BAD_ARGUMENTS]
)
def test_bad_argument_exits_2_with_one_line_and_no_traceback(bad_argument_runs, args, expected):
    status, stderr = bad_argument_runs[tuple(args)]
    assert status == 2
    assert "Traceback" not in stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("dualmm: error: ") and expected in lines[0]


def test_bad_csv_file_exits_2_naming_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z,d,theta,phi\n0,0,0,0.3,0.3,0,0\n1,0,0,0.3,oops,0,0\n")
    status, _, stderr = run_dualmm("simulate", "--trajectory", str(bad), cwd=tmp_path)
    assert status == 2 and "Traceback" not in stderr and len(stderr.splitlines()) == 1
    assert str(bad) in stderr and "line 3" in stderr and "'oops'" in stderr


def test_unusable_output_folder_exits_4_before_running(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    status, stdout, stderr = run_dualmm("simulate", "--out", str(blocker / "out"), cwd=tmp_path)
    assert status == 4 and stdout == "" and "Traceback" not in stderr  # 4: an output cannot be written
    assert stderr.startswith("dualmm: error: ") and len(stderr.splitlines()) == 1
    assert str(blocker / "out") in stderr


def test_simulate_writes_a_replay_that_view_can_rewrite(tmp_path):
    out = tmp_path / "replay"
    assert main(["simulate", "--duration", "2", "--out", str(out), "--no-plots"]) == 0
    page = (out / "replay.html").read_text(encoding="utf-8")
    assert page.lstrip().lower().startswith("<!doctype html") or "<html" in page[:2000].lower()
    assert len(page) > 100_000  # meshcat's bundle and the scene are inlined
    again = tmp_path / "again.html"
    assert main(["view", str(out), "--html", str(again)]) == 0  # a folder holding result.npz
    assert again.stat().st_size > 100_000


def test_meshcat_option_serves_the_run_until_interrupted(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    args = [
        "simulate",
        "--duration",
        "1",
        "--out",
        str(tmp_path / "live"),
        "--no-plots",
        "--no-html",
        "--meshcat",
    ]
    process = subprocess.Popen(
        [sys.executable, "-m", "dualmm", *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # not ignored in the child
    )
    try:
        lines = []
        for text in process.stdout:
            lines.append(text)
            if "Ctrl-C" in text:
                break
        time.sleep(1.0)
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    printed = "".join(lines) + stdout
    assert process.returncode == 0, stderr
    assert printed.count("http://127.0.0.1:") == 2  # the live view, then the replay
    assert (tmp_path / "live" / "result.npz").is_file()
