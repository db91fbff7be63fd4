"""A real ``dualmm simulate`` signalled (SIGINT, SIGTERM, repeated) at many points of its write phase:
the output folder holds the complete previous run or the complete new one, never a mix, and the
command ends with 130 or 143 and one line, no traceback."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_process import ROOT

pytestmark = pytest.mark.slow

RUN = ("simulate", "--duration", "1.5", "--no-html")


def _start(out: Path, gains: float, **env: str) -> subprocess.Popen[str]:
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, "-m", "dualmm", *RUN, "--gains", f"{gains:g}", "--out", str(out)]
    return subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**environment, **env}
    )


def _files(out: Path) -> dict[str, bytes]:
    return {
        path.name: path.read_bytes()
        for path in out.iterdir()
        if path.is_file() and not path.name.startswith(".")
    }


def _whole_run(out: Path, previous: dict[str, bytes], gains: float) -> str:
    """'previous' or 'new', after checking the folder holds one whole run."""
    files = _files(out)
    manifest = json.loads(files["manifest.json"])
    listed = manifest["files"]
    assert set(files) == {*listed, "manifest.json"}, "the folder and its manifest differ"
    assert all(len(files[name]) == size for name, size in listed.items()), (
        "a file of another size than listed"
    )
    if files == previous:
        return "previous"
    summary = json.loads(files["summary.json"])
    assert summary["parameters"]["gains"][0] == pytest.approx(gains), "summary.json of another run"
    assert set(files) == set(previous), "the new run lacks files the previous one had"
    same = [name for name in files if name != "manifest.json" and files[name] == previous[name]]
    assert not same, f"files of the previous run left beside the new ones: {same}"
    return "new"


def _wait_staged(out: Path, count: int, process: subprocess.Popen[str], timeout: float = 300.0) -> bool:
    """Wait until the staging folder holds ``count`` complete files (False if the run ended first)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if process.poll() is not None:
            return False
        for stage in out.glob(".dualmm-stage-*"):
            try:
                staged = [p for p in stage.iterdir() if not p.name.startswith(".")]
            except FileNotFoundError:
                continue
            if len(staged) >= count:
                return True
        time.sleep(0.005)
    raise AssertionError("the run never staged its files")


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("signals") / "out"
    process = _start(out, 0.9)
    assert process.wait(timeout=600) == 0, process.stderr.read()
    return out


# (files staged before the signal, the signals, the pause between them [s])
POINTS = [
    (0, (signal.SIGINT,), 0.0),
    (1, (signal.SIGINT, signal.SIGINT), 0.05),
    (2, (signal.SIGTERM,), 0.0),
    (4, (signal.SIGINT, signal.SIGINT, signal.SIGINT), 0.02),
    (6, (signal.SIGTERM, signal.SIGINT, signal.SIGTERM), 0.01),
    (8, (signal.SIGINT,), 0.0),
]


def test_signals_while_staging_leave_the_previous_run_or_the_new_one_whole(first_run):
    out, outcomes = first_run, []
    for i, (staged, signals, pause) in enumerate(POINTS):
        previous, gains = _files(out), 0.5 + 0.05 * i
        process = _start(out, gains)
        reached = _wait_staged(out, staged, process)
        for signum in signals:
            process.send_signal(signum)
            time.sleep(pause)
        status = process.wait(timeout=300)
        stderr = process.stderr.read()
        assert "Traceback" not in stderr, stderr
        assert status in (0, 3, 130, 143) or not reached, (status, stderr)
        outcome = _whole_run(out, previous, gains)
        if status in (130, 143):
            assert outcome == "previous", stderr
            assert "nothing was changed" in stderr or "interrupted" in stderr
        outcomes.append(outcome)
    assert "previous" in outcomes  # the signals did arrive while writing


def test_signals_while_swapping_the_folder_are_held_until_it_is_whole(first_run):
    out = first_run
    for i, signals in enumerate(
        [(signal.SIGINT,), (signal.SIGINT, signal.SIGINT), (signal.SIGTERM, signal.SIGINT)]
    ):
        previous, gains = _files(out), 0.6 + 0.05 * i
        process = _start(out, gains, DUALMM_TEST_COMMIT_PAUSE="0.05")
        end = time.monotonic() + 300
        while time.monotonic() < end:  # the manifest is staged last, just before the swap
            if any((stage / "manifest.json").exists() for stage in out.glob(".dualmm-stage-*")):
                break
            assert process.poll() is None, process.stderr.read()
            time.sleep(0.002)
        time.sleep(0.1)  # inside the swap: two files moved, the others paused
        for signum in signals:
            process.send_signal(signum)
            time.sleep(0.02)
        status = process.wait(timeout=300)
        stderr = process.stderr.read()
        assert "Traceback" not in stderr, stderr
        assert status in (130, 143), (status, stderr)
        assert _whole_run(out, previous, gains) == "new"
        assert not list(out.glob(".dualmm-stage-*"))
