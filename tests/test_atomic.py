"""Atomic outputs: a file is its old or its new version, a run folder holds one run, a full disk
or a refused write exits 4 naming the file and leaves the previous run loadable."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import uuid
import warnings
from pathlib import Path

import numpy as np
import pytest

import dualmm
from dualmm import atomic
from dualmm.cli import main
from dualmm.core.atomic import MANIFEST, OutputFolder, atomic_open, write_text
from dualmm.errors import OutputError
from dualmm.results.result import Result

ROOT = Path(dualmm.__file__).resolve().parent.parent


def _env():
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def _dualmm(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "dualmm", *args], capture_output=True, text=True, env=_env(), timeout=120
    )


def _visible(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "data.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError, match="writer failed"):
        with atomic_open(target, "w", encoding="utf-8") as stream:
            stream.write("new, half written")
            raise RuntimeError("writer failed")
    assert target.read_text() == "old"
    assert _visible(tmp_path) == ["data.txt"]
    write_text(target, "new")
    assert target.read_text() == "new" and _visible(tmp_path) == ["data.txt"]


def test_write_into_a_missing_folder_is_an_output_error_naming_the_file(tmp_path):
    target = tmp_path / "missing" / "data.txt"
    with pytest.raises(OutputError, match=r"missing/data\.txt") as caught:
        write_text(target, "x")
    assert caught.value.errno == errno.ENOENT and isinstance(caught.value, OSError)


def test_folder_commit_removes_stale_outputs_and_lists_the_run_in_its_manifest(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "replay.html").write_text("an older run's replay")
    (folder / "notes.txt").write_text("the user's own file")
    outputs = ("result.npz", "summary.json", "replay.html")
    run = OutputFolder(folder, outputs, command="test")
    with run as stage:
        write_text(stage / "summary.json", "{}")
        write_text(stage / "result.npz", "r")
    assert _visible(folder) == [MANIFEST, "notes.txt", "result.npz", "summary.json"]
    manifest = json.loads((folder / MANIFEST).read_text())
    assert manifest["command"] == "test" and manifest["files"] == {"result.npz": 1, "summary.json": 2}
    assert [p.name for p in run.written] == ["result.npz", "summary.json", MANIFEST]


def test_folder_is_unchanged_when_the_run_fails_while_writing(tmp_path):
    folder = tmp_path / "run"
    with OutputFolder(folder, ("a.txt", "b.txt"), command="test") as stage:
        write_text(stage / "a.txt", "first run")
        write_text(stage / "b.txt", "first run")
    before = {name: (folder / name).read_bytes() for name in _visible(folder)}
    with pytest.raises(OutputError, match=r"cannot write .*run/b.txt.*nothing was changed"):
        with OutputFolder(folder, ("a.txt", "b.txt"), command="test") as stage:
            write_text(stage / "a.txt", "second run")
            (stage / "b.txt").mkdir()  # b.txt cannot be written: a folder is in the way
            write_text(stage / "b.txt", "second run")
    assert {name: (folder / name).read_bytes() for name in _visible(folder)} == before


def test_interrupted_folder_keeps_the_completed_files_only_when_asked(tmp_path):
    folder = tmp_path / "run"
    with OutputFolder(folder, ("a.txt", "b.txt"), command="test") as stage:
        write_text(stage / "a.txt", "old")
        write_text(stage / "b.txt", "old")
    with pytest.raises(KeyboardInterrupt):
        with OutputFolder(folder, ("a.txt", "b.txt"), command="test") as stage:
            write_text(stage / "a.txt", "new")
            raise KeyboardInterrupt
    assert (folder / "a.txt").read_text() == "old"  # without keep_on_interrupt: untouched
    with pytest.raises(KeyboardInterrupt):
        with OutputFolder(folder, ("a.txt", "b.txt"), command="test", keep_on_interrupt=True) as stage:
            write_text(stage / "a.txt", "new")
            raise KeyboardInterrupt
    assert _visible(folder) == ["a.txt", MANIFEST]  # the old b.txt is of another run: removed
    assert (folder / "a.txt").read_text() == "new"


def test_a_second_writer_of_the_same_folder_is_refused(tmp_path):
    folder = tmp_path / "run"
    with OutputFolder(folder, ("a.txt",), command="test"):
        with pytest.raises(OutputError, match="another dualmm process"):
            with OutputFolder(folder, ("a.txt",), command="test"):
                pass


def test_no_html_run_removes_the_replay_of_the_previous_run(tmp_path):
    out = tmp_path / "out"
    assert main(["simulate", "--duration", "1", "--out", str(out), "--no-plots"]) == 0
    assert (out / "replay.html").is_file()
    assert main(["simulate", "--duration", "2", "--out", str(out), "--no-plots", "--no-html"]) == 0
    assert _visible(out) == [MANIFEST, "result.npz", "summary.json"]
    assert len(Result.load(out / "result.npz").t) == 41


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs mounted for the test (we run as root), or None if it cannot be mounted."""
    mount_point = tmp_path / f"disk-{uuid.uuid4().hex[:6]}"
    mount_point.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount_point)], capture_output=True
    )
    if mounted.returncode != 0:
        yield None
        return
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], check=True)


def _fill(disk: Path, leave: int) -> None:
    """Fill ``disk`` until at most ``leave`` bytes are free."""
    free = os.statvfs(disk).f_bavail * os.statvfs(disk).f_frsize
    with open(disk / "filler", "wb") as stream:
        try:
            stream.write(b"\0" * max(0, free - leave))
            stream.flush()
        except OSError:
            pass


def test_full_disk_exits_4_naming_the_file_and_keeps_the_previous_run(small_disk, tmp_path, monkeypatch):
    """On a real 1 MiB tmpfs (mounted by the test); only where mounting is refused, on a file system
    whose fsync raises ENOSPC (a test double, run in-process)."""
    args = ["simulate", "--no-plots", "--no-html"]
    if small_disk is None:  # the fallback: no tmpfs could be mounted
        warnings.warn(
            "no tmpfs could be mounted: the disk-full test ran on an ENOSPC test double", stacklevel=1
        )
        out = tmp_path / "out"
        assert main([*args, "--duration", "2", "--out", str(out)]) == 0

        def full(descriptor):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr(atomic.os, "fsync", full)
        status = main([*args, "--duration", "3", "--out", str(out)])
        monkeypatch.undo()
        assert status == 4
    else:
        out = small_disk / "out"
        first = _dualmm(*args, "--duration", "2", "--out", str(out))
        assert first.returncode == 0, first.stderr
        before = {name: (out / name).read_bytes() for name in _visible(out)}
        _fill(small_disk, leave=4096)
        second = _dualmm(*args, "--duration", "20", "--out", str(out))
        assert second.returncode == 4, second.stderr
        lines = second.stderr.splitlines()
        assert (
            len(lines) == 1
            and lines[0].startswith("dualmm: error: cannot write ")
            and "Traceback" not in second.stderr
        )
        assert "No space left on device" in lines[0] and str(out / "result.npz") in lines[0]
        assert {name: (out / name).read_bytes() for name in _visible(out)} == before  # untouched
    result = Result.load(out / "result.npz")
    assert len(result.t) == 41  # the first run's, whole
    assert json.loads((out / "summary.json").read_text()) == json.loads(json.dumps(result.summary()))
    assert json.loads((out / MANIFEST).read_text())["files"].keys() == {"result.npz", "summary.json"}
    np.testing.assert_array_equal(result.t, np.arange(41) * 0.05)
