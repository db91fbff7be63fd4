"""Result.load and `dualmm view` on crafted files: refused with one clear error, never a hang, a
raw exception or a large allocation; ±inf limits round-trip."""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
import threading
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

import dualmm
from dualmm.errors import ResultFileError
from dualmm.results.result import ARRAYS, Result

ROOT = Path(dualmm.__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A small real result file: (path, Result)."""
    from dualmm.robots.loading import load_robot

    from dualmm.control.controller import NumericalMethodsController
    from dualmm.loop.simulation import simulate
    from dualmm.tasks.formation import Formation
    from dualmm.trajectories import paper

    robot = load_robot()
    result = simulate(
        robot,
        NumericalMethodsController(0.05, 0.9),
        paper(Formation(robot).coordinates(robot.home)),
        duration=1.0,
    )
    path = tmp_path_factory.mktemp("saved") / "result.npz"
    result.save(path)
    return path, result


def _members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist()}


def _zip(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return path


def _npy(array: np.ndarray) -> bytes:
    stream = io.BytesIO()
    np.lib.format.write_array(stream, array, allow_pickle=True)
    return stream.getvalue()


def _with_metadata(saved_path: Path, target: Path, edit) -> Path:
    """A copy of the saved result whose metadata JSON is changed by ``edit(dict)``."""
    members = _members(saved_path)
    metadata = json.loads(str(np.load(io.BytesIO(members["metadata.npy"]))))
    edit(metadata)
    members["metadata.npy"] = _npy(np.array(json.dumps(metadata)))
    return _zip(target, members)


def _crafted(saved_path: Path, folder: Path) -> dict[str, tuple[Path, str]]:
    """Every crafted file: {case: (path, text the error must contain)}."""
    good = saved_path.read_bytes()
    cases: dict[str, tuple[Path, str]] = {}

    def add(name: str, path: Path, expected: str) -> None:
        cases[name] = (path, expected)

    (folder / "empty.npz").write_bytes(b"")
    add("empty", folder / "empty.npz", "not a readable .npz archive")
    np.save(folder / "array.npy", np.zeros(3))
    os.replace(folder / "array.npy", folder / "renamed.npz")
    add("npy renamed npz", folder / "renamed.npz", "not a readable .npz archive")
    (folder / "truncated.npz").write_bytes(good[: len(good) // 2])
    add("truncated zip", folder / "truncated.npz", "not a readable .npz archive")
    os.mkfifo(folder / "fifo.npz")
    add("fifo", folder / "fifo.npz", "not a regular file (a FIFO)")
    add("folder", folder, "not a regular file (a folder)")

    members = _members(saved_path)
    header = io.BytesIO()  # an .npy header claiming 80 GB, followed by 8 bytes
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**10,)})
    add(
        "header claims 80 GB",
        _zip(folder / "huge_header.npz", {**members, "t.npy": header.getvalue() + bytes(8)}),
        "claims shape (10000000000,)",
    )
    bomb = folder / "declared_bomb.npz"  # a central directory declaring 2.4 GB for a few bytes
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
        archive.filelist[0].file_size = 2_400_000_000
    add("zip bomb (declared)", bomb, "over the cap")
    add(
        "object array",
        _zip(folder / "pickle.npz", {**members, "v.npy": _npy(np.array([object()] * 3))}),
        "not numbers or text",
    )
    add(
        "missing member",
        _zip(folder / "missing.npz", {k: v for k, v in members.items() if k != "q.npy"}),
        "no q",
    )
    add("rows differ", _zip(folder / "rows.npz", {**members, "h.npy": _npy(np.zeros((3, 6)))}), "field 'h'")
    add(
        "nan in series",
        _zip(folder / "nan.npz", {**members, "t.npy": _npy(np.full(21, np.nan))}),
        "field 't'",
    )
    add(
        "text series",
        _zip(folder / "text.npz", {**members, "q.npy": _npy(np.array(["a"] * 21))}),
        "field 'q'",
    )

    def edit(name: str, expected: str, change) -> None:
        add(name, _with_metadata(saved_path, folder / f"{name.replace(' ', '_')}.npz", change), expected)

    edit("tools 5", "parameters.robot.tools", lambda m: m["parameters"]["robot"].update(tools=5))
    edit("parameters a string", "field 'parameters'", lambda m: m.update(parameters="x"))
    edit("period a string", "parameters.period", lambda m: m["parameters"].update(period="0.05"))
    edit("urdf a number", "parameters.robot.urdf", lambda m: m["parameters"]["robot"].update(urdf=3))
    edit("unknown status", "field 'status'", lambda m: m.update(status="exploded"))
    edit("wall time negative", "field 'wall_time'", lambda m: m.update(wall_time=-1))
    edit("limits lower short", "limits.lower", lambda m: m["limits"].update(lower=[0.0]))
    edit(
        "joint names numbers", "limits.joint_names", lambda m: m["limits"].update(joint_names=list(range(8)))
    )
    edit("format", "unknown result format", lambda m: m.update(format="other/1"))
    members_deep = dict(members)
    members_deep["metadata.npy"] = _npy(np.array("[" * 100_000 + "]" * 100_000))
    add("metadata nested 1e5 deep", _zip(folder / "deep.npz", members_deep), "not valid JSON")
    return cases


@pytest.fixture(scope="module")
def crafted(saved, tmp_path_factory):
    return _crafted(saved[0], tmp_path_factory.mktemp("crafted"))


CASES = [
    "empty",
    "npy renamed npz",
    "truncated zip",
    "fifo",
    "folder",
    "header claims 80 GB",
    "zip bomb (declared)",
    "object array",
    "missing member",
    "rows differ",
    "nan in series",
    "text series",
    "tools 5",
    "parameters a string",
    "period a string",
    "urdf a number",
    "unknown status",
    "wall time negative",
    "limits lower short",
    "joint names numbers",
    "format",
    "metadata nested 1e5 deep",
]


@pytest.mark.parametrize("case", CASES)
def test_crafted_result_file_is_refused_with_a_simulation_error(crafted, case):
    path, expected = crafted[case]
    outcome: list[BaseException] = []

    def load() -> None:
        try:
            Result.load(path)
        except BaseException as exc:
            outcome.append(exc)

    worker = threading.Thread(target=load, daemon=True)  # a FIFO must not hang the suite
    worker.start()
    worker.join(timeout=30)
    assert not worker.is_alive(), f"Result.load hung on {case}"
    assert len(outcome) == 1 and isinstance(outcome[0], ResultFileError), outcome
    assert expected in str(outcome[0]) and str(path) in str(outcome[0])


def test_a_real_zip_bomb_is_refused_before_it_is_decompressed(saved, tmp_path):
    members = _members(saved[0])
    members["v.npy"] = _npy(np.zeros((5_000_000, 11)))  # 440 MB of zeros, 430 kB deflated
    bomb = _zip(tmp_path / "bomb.npz", members)
    assert bomb.stat().st_size < 1_000_000
    tracemalloc.start()
    with pytest.raises(ResultFileError, match="over the cap of 100,000,000 bytes"):
        Result.load(bomb, max_bytes=100_000_000)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 5_000_000  # [bytes]: nothing was decompressed


def test_infinite_limits_round_trip_as_infinities(saved, tmp_path):
    result = saved[1]
    result.limits = {**result.limits, "lower": [-math.inf] * 8, "upper": [math.inf] * 8}
    result.limits["max_speed"] = [math.inf, *result.limits["max_speed"][1:]]
    back = Result.load(result.save(tmp_path / "inf.npz"))
    assert back.limits["lower"] == [-math.inf] * 8 and back.limits["upper"] == [math.inf] * 8
    assert back.limits["max_speed"][0] == math.inf
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    assert back.summary() == result.summary()


def test_view_refuses_each_crafted_file_with_one_line_and_exit_2(crafted, tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    cases = ["empty", "truncated zip", "fifo", "header claims 80 GB", "zip bomb (declared)", "tools 5"]
    processes = {
        case: subprocess.Popen(
            [
                sys.executable,
                "-m",
                "dualmm",
                "view",
                str(crafted[case][0]),
                "--html",
                str(tmp_path / "x.html"),
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for case in cases
    }
    for case, process in processes.items():
        try:
            _, stderr = process.communicate(timeout=120)
        finally:
            process.kill()
        assert process.returncode == 2, (case, stderr)
        lines = stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("dualmm: error: ") and "Traceback" not in stderr, case
        assert crafted[case][1] in lines[0]
    assert not (tmp_path / "x.html").exists()
