"""Session 18's hostile inputs: a bag written over its run's folder, outputs over a FIFO or a link,
TOML integers beyond 64 bits, NUL characters in paths, obstacles beyond 10 km, limits of ±1e308,
model errors given as strings, duplicate or empty --q0 entries and list items. Each is refused with
one ``dualmm: error:`` line (exit 2) before anything is written, or handled as a user expects."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from dualmm.cli import main
from dualmm.core.atomic import OutputFolder
from dualmm.errors import OutputError

ROOT = Path(__file__).resolve().parents[1]
YOUBOT_URDF = ROOT / "robots" / "youbot_dual.urdf"
QUIET = ["--no-plots", "--no-html"]


def _one_error(capsys, *argv: str, status: int = 2) -> str:
    """Run ``dualmm ARGV``; assert exit ``status``, exactly one ``dualmm: error:`` line on stderr and no
    traceback; returns that line."""
    code = main(list(argv))
    err = capsys.readouterr().err
    assert code == status, err
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("dualmm: error:")]
    assert len(errors) == 1, err
    return errors[0]


def _empty(folder: Path) -> bool:
    """Nothing written there: no folder, or an empty one (simulate makes --out before its checks)."""
    return not folder.exists() or not any(folder.iterdir())


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir()) if path.is_file()}


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    """A finished short run's folder."""
    folder = tmp_path_factory.mktemp("run") / "out"
    assert main(["simulate", "--duration", "0.5", *QUIET, "--out", str(folder)]) == 0
    return folder


def test_a_bag_in_the_runs_own_folder_is_refused_before_anything_is_written(tmp_path, capsys, run_folder):
    pytest.importorskip("rosbags")
    before = _snapshot(run_folder)
    line = _one_error(
        capsys,
        "simulate",
        "--duration",
        "0.5",
        *QUIET,
        "--out",
        str(run_folder),
        "--rosbag2",
        str(run_folder),
    )
    assert "is the run's folder" in line and "--rosbag2" in line
    line = _one_error(capsys, "export", str(run_folder), "--rosbag2", str(run_folder))
    assert "is the run's folder" in line
    afile = tmp_path / "afile.npz"
    afile.write_bytes(b"keep")
    line = _one_error(capsys, "simulate", *QUIET, "--out", str(tmp_path / "new"), "--rosbag2", str(afile))
    assert "is a file, not a folder" in line and _empty(tmp_path / "new")
    assert afile.read_bytes() == b"keep" and _snapshot(run_folder) == before


def test_a_folder_of_another_command_is_never_replaced(tmp_path, run_folder):
    """The library's own guard (the bag writer through the API, past the command line's check): a
    folder whose manifest names another command keeps its files."""
    before = _snapshot(run_folder)
    with pytest.raises(OutputError, match=r"holds the files of 'dualmm simulate'.*nothing was changed"):
        with OutputFolder(run_folder, ("metadata.yaml",), command="export rosbag2") as stage:
            (stage / "metadata.yaml").write_text("x")
    assert _snapshot(run_folder) == before
    with OutputFolder(run_folder, ("result.npz",), command="simulate") as stage:  # the same command may
        (stage / "result.npz").write_bytes(before["result.npz"])


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_an_output_file_over_a_fifo_or_a_symbolic_link_is_refused_and_left(tmp_path, capsys):
    fifo, target, link = tmp_path / "p.csv", tmp_path / "t.csv", tmp_path / "l.csv"
    os.mkfifo(fifo)
    target.write_text("important\n")
    link.symlink_to(target)
    line = _one_error(capsys, "formation", "--csv-template", str(fifo))
    assert "is not a regular file" in line and fifo.is_fifo()
    line = _one_error(capsys, "formation", "--csv-template", str(link))
    assert "symbolic link" in line and link.is_symlink() and target.read_text() == "important\n"


def _robot_file(folder: Path, extra: str) -> Path:
    (folder / "youbot_dual.urdf").write_bytes(YOUBOT_URDF.read_bytes())
    path = folder / "robot.toml"
    path.write_text(
        'urdf = "youbot_dual.urdf"\ntools = [{ name = "arm1_tool" }, { name = "arm2_tool" }]\n' + extra,
        encoding="utf-8",
    )
    return path


@pytest.mark.parametrize("digits", [400, 5000])
def test_a_toml_integer_beyond_64_bits_is_refused_by_name(tmp_path, capsys, digits):
    huge = "1" + "0" * digits
    path = _robot_file(tmp_path, f"[home]\narm1_joint1 = {huge}\n")
    line = _one_error(capsys, "formation", "--robot", str(path))
    assert "is not valid TOML" in line and str(path) in line and len(line) < 400
    if digits < 4300:
        assert "home.arm1_joint1 is outside 64 bits" in line
    scene = tmp_path / "scene.toml"
    scene.write_text(f'[[obstacle]]\nname = "p"\nshape = "sphere"\nradius = {huge}\nposition = [1, 0, 0]\n')
    assert "is not valid TOML" in _one_error(
        capsys, "simulate", *QUIET, "--scene", str(scene), "--solver", "qp"
    )
    error = tmp_path / "error.toml"
    error.write_text(f"[model_error]\nwheel_radius = {huge}\n")
    assert "is not valid TOML" in _one_error(capsys, "simulate", *QUIET, "--model-error", str(error))


def test_a_nul_character_in_a_robot_files_path_is_refused(tmp_path, capsys):
    path = _robot_file(tmp_path, 'package_dirs = ["a\\u0000b"]\n')
    line = _one_error(capsys, "formation", "--robot", str(path))
    assert "package_dirs[0]" in line and "NUL" in line and "\x00" not in line


@pytest.mark.parametrize(
    ("obstacle", "expected"),
    [
        ('shape = "sphere"\nradius = 0.1\nposition = [1e200, 0, 0.5]', "centre must stay within 10000 m"),
        ('shape = "box"\nsize = [1e308, 1e308, 1e308]\nposition = [1, 0, 0.5]', "dimensions must be at most"),
    ],
)
def test_an_obstacle_beyond_ten_kilometres_is_refused_before_the_run(tmp_path, capsys, obstacle, expected):
    scene, out = tmp_path / "far.toml", tmp_path / "out"
    scene.write_text(f'[[obstacle]]\nname = "p"\n{obstacle}\n')
    line = _one_error(capsys, "simulate", *QUIET, "--scene", str(scene), "--solver", "qp", "--out", str(out))
    assert expected in line and _empty(out)


def test_joint_limits_of_1e308_mean_none_to_the_home_search(tmp_path, capsys):
    text = YOUBOT_URDF.read_text()
    wide, count = re.subn(r'lower="[^"]*" upper="[^"]*"', 'lower="-1e308" upper="1e308"', text)
    assert count >= 8
    path = tmp_path / "wide.urdf"
    path.write_text(wide)
    assert main(["formation", "--robot", str(path)]) == 0
    captured = capsys.readouterr()
    assert "sigma_min(J)" in captured.out and "Traceback" not in captured.err


@pytest.mark.parametrize("value", ['"1.0"', "[true, true, true]", '["1", 1, 1]'])
def test_a_model_error_given_as_strings_or_booleans_is_refused(tmp_path, capsys, value):
    error = tmp_path / "error.toml"
    error.write_text(f"[model_error]\nslip = {value}\n")
    assert "slip must be numbers" in _one_error(capsys, "simulate", *QUIET, "--model-error", str(error))


@pytest.mark.parametrize(
    ("q0", "expected"),
    [
        ("x=1,x=2", "gives x twice"),
        ("", "none empty"),
        ("x=1,,y=2", "none empty"),
        ("x=1e300", "within ±10000"),
        ("x=nan", "within ±10000"),
    ],
)
def test_q0_duplicates_empty_entries_and_far_values_are_refused_by_name(tmp_path, capsys, q0, expected):
    line = _one_error(capsys, "simulate", *QUIET, "--q0", q0, "--out", str(tmp_path / "out"))
    assert expected in line and "--q0" in line and _empty(tmp_path / "out")


def test_list_options_refuse_empty_items_and_unbounded_noise(tmp_path, capsys):
    line = _one_error(
        capsys, "stability", "--gains", "0.3,,0.9", "--periods", "0.05", "--out", str(tmp_path / "s")
    )
    assert "empty item" in line
    pytest.importorskip("dask")
    line = _one_error(
        capsys, "sweep", "--gains", "0.9", "--periods", "0.05", "--monte-carlo", "10", "--q0-noise", "1e300",
        "--out", str(tmp_path / "m"),
    )  # fmt: skip
    assert "--q0-noise" in line and "≤ 10" in line
    assert _empty(tmp_path / "s") and _empty(tmp_path / "m")


def _xacro(folder: Path, body: str) -> Path:
    path = folder / "robot.urdf.xacro"
    path.write_text(
        f'<?xml version="1.0"?>\n<robot name="t" xmlns:xacro="http://www.ros.org/wiki/xacro">\n{body}\n</robot>\n'
    )
    return path


def test_a_xacro_property_that_repeats_itself_level_after_level_is_stopped_early(tmp_path, capsys):
    """Twenty levels of a property three times the one before (10 · 3²⁰ characters unbounded, under
    2 KB of file): refused once one expression passes the URDF's 20 MB, the memory bounded."""
    levels = ['<xacro:property name="a0" value="xxxxxxxxxx"/>']
    levels += [
        f'<xacro:property name="a{k}" value="${{a{k - 1}}}${{a{k - 1}}}${{a{k - 1}}}"/>' for k in range(1, 21)
    ]
    path = _xacro(tmp_path, "".join(levels) + '<link name="${a20}"/>')
    assert path.stat().st_size < 2000
    line = _one_error(capsys, "formation", "--robot", str(path))
    assert "characters, over 20000000" in line and str(path) in line


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_xacro_include_of_a_fifo_is_refused_instead_of_waiting_forever(tmp_path):
    import subprocess
    import sys

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    path = _xacro(tmp_path, f'<xacro:include filename="{fifo}"/>')
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run(
        [sys.executable, "-m", "dualmm", "formation", "--robot", str(path)],
        capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path,
    )  # fmt: skip
    assert run.returncode == 2, run.stderr
    assert (
        run.stderr.count("dualmm: error:") == 1
        and "not a regular file" in run.stderr
        and "Traceback" not in run.stderr
    )


def test_a_xacro_whose_expansion_pinocchio_refuses_is_named_with_its_arguments(tmp_path, capsys):
    text = YOUBOT_URDF.read_text()
    text = text.replace("<robot ", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" ', 1)
    head, sep, rest = text.partition("\n")
    declared = '<xacro:arg name="offset" default="0.1"/>'
    first = re.search(r'xyz="[^"]*"', rest)
    assert first is not None
    rest = rest[: first.start()] + 'xyz="$(arg offset) 0 0"' + rest[first.end() :]
    body = re.sub(r"(<robot[^>]*>)", r"\1" + declared, rest, count=1)
    path = tmp_path / "youbot.urdf.xacro"
    path.write_text(head + sep + body)
    assert main(["formation", "--robot", str(path), "--no-visuals"]) == 0
    capsys.readouterr()
    line = _one_error(capsys, "formation", "--robot", str(path), "--no-visuals", "--xacro-arg", "offset:=abc")
    assert line.startswith(f"dualmm: error: {path} (offset:=abc) expands to a URDF that cannot be used")


def test_a_tool_fixed_to_the_world_is_refused_at_load(tmp_path, capsys):
    from dualmm.errors import InvalidParameterError
    from dualmm.robots.loading import load_robot

    with pytest.raises(InvalidParameterError, match="'world' is fixed to the world"):
        load_robot(tools=["world", "arm2_tool"], visuals=False)
    path = _robot_file(tmp_path, "").with_name("world.toml")
    path.write_text('urdf = "youbot_dual.urdf"\ntools = [{ name = "world" }, { name = "arm2_tool" }]\n')
    assert "fixed to the world" in _one_error(capsys, "formation", "--robot", str(path))


@pytest.mark.parametrize(
    ("pattern", "replacement", "expected"),
    [
        (r'<mass value="[^"]*"', '<mass value="nan"', "mass value='nan'; expected finite numbers"),
        (r'<mass value="[^"]*"', '<mass value="-1"', "expected a mass ≥ 0"),
        (r'ixx="[^"]*"', 'ixx="inf"', "inertia ixx='inf'"),
    ],
)
def test_a_link_with_a_non_finite_or_negative_inertial_is_refused(
    tmp_path, capsys, pattern, replacement, expected
):
    path = tmp_path / "robot.urdf"
    text, count = re.subn(pattern, replacement, YOUBOT_URDF.read_text(), count=1)
    assert count == 1
    path.write_text(text)
    line = _one_error(capsys, "formation", "--robot", str(path), "--no-visuals")
    assert expected in line and "link 'base_link'" in line
