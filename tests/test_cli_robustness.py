"""The command line on hostile options: exit 2 with one `dualmm: error:` line and no traceback
before anything runs; exit statuses documented in every --help; Ctrl-C keeps the steps done."""

from __future__ import annotations

import json
import os
import pty
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import dualmm
from dualmm.cli import EXIT_STATUSES, SIMULATE_OUTPUTS, build_parser
from dualmm.results.result import Result

ROOT = Path(dualmm.__file__).resolve().parent.parent
FAST = ["--no-plots", "--no-html"]


def _env():
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def _csv(folder: Path, name: str, text: str) -> str:
    (folder / name).write_bytes(text.encode("utf-8"))
    return str(folder / name)


HOME = "0,0.3667,0.2741,0.294,0,3.14159"

BAD_OPTIONS = [
    (["simulate", "--seed", "-1"], "--seed"),
    (["simulate", "--seed", str(2**63)], "--seed"),
    (["simulate", "--delay-steps", "1e20"], "--delay-steps"),
    (["simulate", "--delay-steps", str(10**20)], "--delay-steps"),
    (["simulate", "--duration", "1e300", *FAST], "would need"),
    (["simulate", "--duration", "1e12", *FAST], "shorten the duration or lengthen the period"),
    (["simulate", "--duration", "1e5", "--period", "1e-6", *FAST], "shorten"),
    (["simulate", "--period", "1e-12"], "--period"),
    (["simulate", "--period", "1e-320"], "--period"),
    (["simulate", "--noise", "1e300"], "--noise"),
    (["simulate", "--trajectory", "{far}", *FAST], "shorten"),
    (["sweep", "--samples", "100000000", "--duration", "1"], "--samples"),
    (
        [
            "sweep",
            "--samples",
            "50000",
            "--gains",
            "0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9",
            "--periods",
            "0.01,0.02,0.03",
        ],
        "at most 1,000,000",
    ),
    (["sweep", "--delay", "1e20"], "--delay"),
    (["sweep", "--delay", str(10**20)], "--delay"),
    (["sweep", "--seed", "-1"], "--seed"),
    (["sweep", "--noise", "1e300"], "--noise"),
    (["sweep", "--periods", "1e-320"], "--periods"),
    (["sweep", "--duration", "1e300"], "would need"),
    (["sweep", "--workers", "100000000"], "--workers"),
]


@pytest.fixture(scope="module")
def bad_option_runs(tmp_path_factory):
    """Every BAD_OPTIONS case run by ``python -m dualmm`` at once: {args: (status, stdout, stderr)}."""
    cwd = tmp_path_factory.mktemp("bad_options")
    far = _csv(cwd, "far.csv", f"t,x,y,z,d,theta,phi\n0,{HOME}\n1e9,{HOME}\n")
    processes = {}
    for args, _ in BAD_OPTIONS:
        argv = [a.format(far=far) for a in args] + ["--out", str(cwd / "out")]
        processes[tuple(args)] = subprocess.Popen(
            [sys.executable, "-m", "dualmm", *argv],
            cwd=cwd,
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
    runs = {}
    for args, process in processes.items():
        try:
            stdout, stderr = process.communicate(timeout=120)
        finally:
            process.kill()  # a case that started a run by mistake must not outlive the test
        runs[args] = (process.returncode, stdout, stderr)
    runs["files written"] = sorted(str(p) for p in (cwd / "out").rglob("*")) if (cwd / "out").exists() else []
    return runs


@pytest.mark.parametrize(("args", "expected"), BAD_OPTIONS, ids=[" ".join(a) for a, _ in BAD_OPTIONS])
def test_unbounded_option_exits_2_with_one_line_before_running(bad_option_runs, args, expected):
    status, stdout, stderr = bad_option_runs[tuple(args)]
    assert status == 2, stderr
    assert "Traceback" not in stderr and stdout == ""
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualmm: error: ") and expected in lines[0], stderr


def test_refused_runs_write_nothing(bad_option_runs):
    assert bad_option_runs["files written"] == []  # the output folder may have been made, empty


def test_every_help_documents_every_exit_status():
    parser = build_parser()
    subcommands = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    for text in [parser.format_help()] + [sub.format_help() for sub in subcommands.values()]:
        flat = " ".join(text.split())
        for code, meaning in EXIT_STATUSES.items():
            assert f"{code} {' '.join(meaning.split())}" in flat
    readme = (ROOT / "README.md").read_text()
    for code in EXIT_STATUSES:
        assert f"| {code} |" in readme


def test_a_reader_that_goes_away_ends_the_command_with_141_and_no_traceback(tmp_path):
    """``dualmm formation | head`` with the reader gone before anything is printed: the write fails with
    EPIPE, the command exits 141 (128 + SIGPIPE, EXIT_STATUSES) and writes nothing on stderr."""
    from dualmm.cli import EXIT_BROKEN_PIPE

    process = subprocess.Popen(
        [sys.executable, "-m", "dualmm", "formation"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
        env=_env(),
    )
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()
    stderr = process.stderr.read()
    assert process.wait(timeout=120) == EXIT_BROKEN_PIPE == 141
    assert stderr == b""
    assert 141 in EXIT_STATUSES


def test_simulate_outputs_name_every_figure():
    from dualmm.plots import FIGURES, GENERIC_FIGURES, PLANT_FIGURES

    figures = [*FIGURES, *GENERIC_FIGURES, *PLANT_FIGURES, "grasp_stress"]  # every run records the pose
    assert {f"{name}.png" for name in figures} <= set(SIMULATE_OUTPUTS)


def test_csv_with_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + f"t,x,y,z,d,theta,phi\n0,{HOME}\n1,{HOME}\n".encode())
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "dualmm",
            "simulate",
            "--trajectory",
            str(path),
            *FAST,
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert len(Result.load(tmp_path / "out" / "result.npz").t) == 21


@pytest.mark.slow
def test_ctrl_c_writes_the_steps_done_marked_interrupted_and_view_replays_them(tmp_path):
    """SIGINT mid-run: exit 130, result.npz and summary.json written and marked interrupted, and
    `dualmm view` replays them (simulate returns its Result with status "interrupted")."""
    out = tmp_path / "long"
    # the MuJoCo plant: host stages whatever compiles (about 0.6 ms a period here), so the signal
    # below lands in a running loop long before the 4e5 periods of --duration 20000 end
    run = [sys.executable, "-m", "dualmm", "simulate", "--plant", "mujoco", *FAST]
    # its kernels compiled first (a cold cache compiles for many seconds), so that the signal
    # below reaches a loop that is running
    warm = [*run, "--duration", "0.5", "--out", str(tmp_path / "warm")]
    # (the runs start in tmp_path: MuJoCo writes its warnings to MUJOCO_LOG.TXT in the current folder)
    warmed = subprocess.run(warm, env=_env(), capture_output=True, timeout=900, cwd=tmp_path)
    assert warmed.returncode in (0, 3)  # 3: 0.5 s is too short to track
    assert (tmp_path / "warm" / "result.npz").is_file()
    for wait in (6.0, 20.0, 60.0):  # a loaded machine may still be setting up the run (its 4e5
        process, stderr = _interrupted([*run, "--duration", "20000", "--out", str(out)], wait, tmp_path)
        if "interrupted before the run recorded a step" not in stderr:  # trajectory samples) at 6 s
            break
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    result = Result.load(out / "result.npz")
    assert result.status == "interrupted" and 10 < result.steps < 400_000
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == result.steps
    replay = subprocess.run(
        [sys.executable, "-m", "dualmm", "view", str(out), "--html", str(tmp_path / "replay.html")],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=120,
    )
    assert replay.returncode == 0, replay.stderr
    assert (tmp_path / "replay.html").stat().st_size > 100_000


def _interrupted(run: list[str], wait: float, cwd: Path) -> tuple[subprocess.Popen, str]:
    """``run`` started in ``cwd`` with stderr on a terminal (the run says when its loop starts),
    SIGINT sent ``wait`` s after that line: the ended process and what it wrote to the terminal."""
    terminal, stderr_end = pty.openpty()
    process = subprocess.Popen(
        run,
        cwd=cwd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=stderr_end,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    os.close(stderr_end)
    try:
        printed = _read_terminal_until(terminal, b"running the closed loop", process, timeout=300)
        time.sleep(wait)  # the run set up (its host stages, the cached kernels loaded) and some steps done
        assert process.poll() is None, process.communicate()
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=120)
        rest = _read_terminal_until(terminal, None, process, timeout=10)
        return process, (printed + rest).decode(errors="replace")
    finally:
        os.close(terminal)
        if process.poll() is None:
            process.kill()


def _read_terminal_until(terminal: int, text: bytes | None, process, timeout: float) -> bytes:
    """What the process wrote to the terminal ``terminal`` until ``text`` appears (None: until it
    closes); fails if ``timeout`` s pass first or if the process ends before ``text``."""
    read, end = b"", time.monotonic() + timeout
    while time.monotonic() < end:
        if text is not None and text in read:
            return read
        ready, _, _ = select.select([terminal], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(terminal, 65536)
            except OSError:  # the other end closed (Linux: EIO)
                chunk = b""
            if not chunk and text is None:
                return read
            read += chunk
        elif text is not None and process.poll() is not None:
            raise AssertionError(f"the run ended (status {process.returncode}) before {text!r}: {read!r}")
        elif text is None and process.poll() is not None:
            return read
    if text is None:
        return read
    raise AssertionError(f"{text!r} did not appear on the terminal within {timeout} s: {read!r}")
