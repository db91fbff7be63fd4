"""Issue 27's hostile inputs: each is refused with one ``dualmm: error:`` line (exit 2), or handled as
a user expects, by the command line and the API alike (dualmm.core.user_files, dualmm.loop.run_checks)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.core.user_files import MAX_NESTING, parse_number, read_user_toml
from dualmm.errors import DualmmError, InvalidParameterError, SceneFileError, TrajectoryFileError
from dualmm.loop.run_checks import MIN_PERIODS, check_run
from dualmm.loop.simulation import simulate
from dualmm.robots.robot_file import RobotFileError, load_robot_file
from dualmm.scene.obstacles import MAX_BODIES, Obstacle, Scene, load_scene
from dualmm.tasks.formation import Formation
from dualmm.trajectories import FunctionTrajectory, from_csv, paper

ROOT = Path(__file__).resolve().parents[1]
YOUBOT_URDF = ROOT / "robots" / "youbot_dual.urdf"
SPECIAL = r"not a regular file|a device|a folder|named pipe|socket"


def _one_error(capsys, *argv: str, status: int = 2) -> str:
    """Run ``dualmm ARGV``; assert exit ``status`` and exactly one ``dualmm: error:`` line on
    stderr, no traceback; returns that line."""
    code = main(list(argv))
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == status, err
    assert "Traceback" not in err
    errors = [line for line in lines if line.startswith("dualmm: error:")]
    assert len(errors) == 1, err
    return errors[0]


def _scene_with_motion(folder: Path, motion: str, radius: float = 0.1) -> Path:
    path = folder / "scene.toml"
    path.write_text(
        f'[[obstacle]]\nname = "ball"\nshape = "sphere"\nradius = {radius}\nmotion = "{motion}"\n'
    )
    return path


# --- one helper opens every user-given file ------------------------------------------------------


def test_motion_from_dev_zero_is_refused_as_a_device_without_reading_it(tmp_path, capsys):
    scene = _scene_with_motion(tmp_path, "/dev/zero")
    line = _one_error(
        capsys, "simulate", "--scene", str(scene), "--solver", "qp", "--out", str(tmp_path / "o")
    )
    assert "/dev/zero: cannot read the motion file" in line and "it is a device" in line
    assert not (tmp_path / "o" / "result.npz").exists()


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/null", "/dev/stdin", "FOLDER"])
def test_every_reader_refuses_special_files(tmp_path, special):
    path = tmp_path if special == "FOLDER" else Path(special)
    if not path.exists():
        pytest.skip(f"{special} does not exist here")
    with pytest.raises(SceneFileError, match=SPECIAL):
        load_scene(_scene_with_motion(tmp_path, str(path)))
    with pytest.raises(TrajectoryFileError, match=SPECIAL):
        from_csv(path)
    with pytest.raises(RobotFileError, match=SPECIAL):
        read_user_toml(path, what="robot file (TOML)", error=RobotFileError)


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "motion.csv"
    os.mkfifo(fifo)
    with pytest.raises(SceneFileError, match="named pipe"):
        load_scene(_scene_with_motion(tmp_path, str(fifo)))


def test_an_oversized_table_is_refused_by_its_size(tmp_path, monkeypatch):
    import dualmm.trajectories.files as trajectories

    monkeypatch.setattr(trajectories, "MAX_TABLE_BYTES", 100)
    big = tmp_path / "big.csv"
    big.write_text("t,x,y,z,d,theta,phi\n" + "0,0,0,0,1,0,0\n" * 20)
    with pytest.raises(TrajectoryFileError, match="MiB"):
        from_csv(big)


@pytest.mark.parametrize("kind", ["robot", "scene"])
def test_deep_nesting_in_a_toml_file_is_one_error_line(tmp_path, capsys, kind):
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 20000 + "]" * 20000 + "\n")
    option = ["--robot", str(deep)] if kind == "robot" else ["--scene", str(deep), "--solver", "qp"]
    line = _one_error(capsys, "simulate", *option, "--out", str(tmp_path / "o"))
    assert f"nested 20000 deep, at most {MAX_NESTING} levels" in line


def test_nesting_inside_strings_and_comments_is_not_counted(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text('a = "' + "[" * 100 + '"\n# ' + "{" * 100 + "\nb = [[1, 2], [3]]\n")
    assert read_user_toml(path, what="scene file") == {"a": "[" * 100, "b": [[1, 2], [3]]}


def test_a_non_utf8_file_names_the_byte(tmp_path):
    path = tmp_path / "latin1.csv"
    path.write_bytes("t,x,y,z,d,theta,phi\n0,0,0,0,1,0,0 # caf\xe9\n".encode("latin-1"))
    with pytest.raises(TrajectoryFileError, match="is not UTF-8 text"):
        from_csv(path)


@pytest.mark.parametrize("text", ["1_0", "0x10", "１", "1,5", "1e", "--1", "0b1", ""])
def test_csv_numbers_follow_the_documented_decimal_form(text):
    with pytest.raises(ValueError):
        parse_number(text)


@pytest.mark.parametrize(("text", "value"), [("1", 1.0), (" -0.5 ", -0.5), ("2.5e-3", 2.5e-3), (".5", 0.5)])
def test_decimal_numbers_are_read(text, value):
    assert parse_number(text) == value


def test_a_csv_value_with_an_underscore_is_refused_not_read_as_ten(tmp_path):
    csv = tmp_path / "u.csv"
    csv.write_text("t,x,y,z,d,theta,phi\n0,0,0,0.3,0.3,0,0\n1_0,0,0,0.3,0.3,0,0\n")
    with pytest.raises(TrajectoryFileError, match="'t' is not a number: '1_0'"):
        from_csv(csv)
    motion = tmp_path / "m.csv"
    motion.write_text("t,x,y,z\n0,1_0,0,0\n1,1,0,0\n")
    with pytest.raises(SceneFileError, match="line 2"):
        load_scene(_scene_with_motion(tmp_path, str(motion)))


# --- one place checks the physics of a run ------------------------------------------------------


def test_q0_outside_the_joint_limits_is_refused_naming_the_joint_and_the_margin(robot, capsys, tmp_path):
    q0 = robot.home.copy()
    joint = robot.joint_names[1]
    _, upper, _ = robot.joint_limits()
    q0[robot.joint_q_indices[1]] = upper[1] + 7.0
    h0 = Formation(robot).coordinates(robot.home)
    with pytest.raises(InvalidParameterError, match=rf"joint '{joint}' starts at .*7 above its upper limit"):
        simulate(robot, NumericalMethodsController(0.05, 0.9), paper(h0), q0=q0, duration=1.0)
    line = _one_error(capsys, "simulate", "--q0", f"{joint}={upper[1] + 7.0}", "--out", str(tmp_path / "o"))
    assert joint in line and "above its upper limit" in line


def test_hd_with_d_zero_is_refused_before_the_run(robot):
    h0 = Formation(robot).coordinates(robot.home)

    def meeting_tools(times):  # a user's own trajectory: the tools meet from t = 1 s
        h = np.tile(h0, (len(times), 1))
        h[:, 3] = np.where(times >= 1.0, 0.0, h0[3])
        return h

    trajectory = FunctionTrajectory("meet", meeting_tools, duration=2.0)
    with pytest.raises(InvalidParameterError, match=r"distance d between the tools is 0 m at t = 1 s"):
        simulate(robot, NumericalMethodsController(0.05, 0.9), trajectory, duration=2.0)


@pytest.mark.parametrize("meeting", [0.0, 2.05])  # the first hd(0) and the last, hd(K + 1) = hd(2.05 s)
def test_d_zero_is_refused_the_same_from_simulates_samples_and_by_check_run_alone(robot, meeting):
    h0 = Formation(robot).coordinates(robot.home)

    def meeting_tools(times):
        h = np.tile(h0, (len(times), 1))
        h[:, 3] = np.where(np.isclose(times, meeting), 0.0, h0[3])
        return h

    trajectory = FunctionTrajectory("meet", meeting_tools, duration=2.0)
    expected = rf"distance d between the tools is 0 m at t = {meeting:g} s"
    with pytest.raises(InvalidParameterError, match=expected):
        simulate(robot, NumericalMethodsController(0.05, 0.9), trajectory, duration=2.0)
    with pytest.raises(InvalidParameterError, match=expected):
        check_run(robot, trajectory, robot.home, period=0.05, duration=2.0)


@pytest.mark.parametrize("count", [5, 7])
def test_gains_of_another_length_than_the_task_are_refused_before_the_run(robot, count):
    h0 = Formation(robot).coordinates(robot.home)
    controller = NumericalMethodsController(0.05, [0.9] * count)
    with pytest.raises(InvalidParameterError, match=f"gains has {count} values but the task has 6 rows"):
        simulate(robot, controller, paper(h0), duration=1.0)


def test_noise_of_another_length_than_the_task_is_refused(robot):
    h0 = Formation(robot).coordinates(robot.home)
    with pytest.raises(DualmmError, match="noise"):
        simulate(robot, NumericalMethodsController(0.05, 0.9), paper(h0), duration=1.0, noise=[1e-3] * 5)


@pytest.mark.parametrize("solver", [np.array(["qp", "qp"]), ["qp"], 3, None])
def test_a_solver_that_is_neither_a_name_nor_a_solver_is_an_invalid_parameter(solver):
    with pytest.raises(InvalidParameterError, match="solver must be one of"):
        NumericalMethodsController(0.05, 0.9, solver=solver)


def test_a_period_leaving_too_few_steps_is_one_error_line(capsys, tmp_path, robot):
    line = _one_error(capsys, "simulate", "--period", "10", "--out", str(tmp_path / "o"))
    assert "has 3 control periods" in line and f"at least {MIN_PERIODS}" in line
    h0 = Formation(robot).coordinates(robot.home)
    with pytest.raises(InvalidParameterError, match="control periods"):
        simulate(robot, NumericalMethodsController(10.0, 0.9), paper(h0))


def _fast_scene(tmp_path: Path) -> Path:
    motion = tmp_path / "fast.csv"
    motion.write_text("t,x,y,z\n0,5,0,0.5\n1,5,0,0.5\n1.001,-9,0,0.5\n2,-9,0,0.5\n")  # 14 m in 1 ms
    return _scene_with_motion(tmp_path, str(motion))


def test_an_obstacle_faster_than_the_distance_checks_is_refused(capsys, tmp_path, robot):
    scene = _fast_scene(tmp_path)
    line = _one_error(
        capsys, "simulate", "--scene", str(scene), "--solver", "qp", "--out", str(tmp_path / "o")
    )
    assert "obstacle 'ball' moves at 1.4e+04 m/s" in line
    line = _one_error(
        capsys, "simulate", "--scene", str(scene), "--no-collision-avoidance", "--out", str(tmp_path / "o")
    )
    assert "moves at" in line
    h0 = Formation(robot).coordinates(robot.home)
    with pytest.raises(InvalidParameterError, match="moves at"):
        check_run(robot, paper(h0), robot.home, period=0.05, duration=30.0, scene=load_scene(scene))


def test_a_slow_obstacle_passes_the_check(tmp_path, robot):
    motion = tmp_path / "slow.csv"
    motion.write_text("t,x,y,z\n0,5,0,0.5\n30,4,0,0.5\n")
    h0 = Formation(robot).coordinates(robot.home)
    scene = load_scene(_scene_with_motion(tmp_path, str(motion)))
    check_run(robot, paper(h0), robot.home, period=0.05, duration=30.0, scene=scene)


def test_more_obstacles_than_a_scene_holds_are_refused(tmp_path):
    spheres = [
        Obstacle(f"s{i}", "sphere", position=[100.0 + i, 0, 0], radius=0.1) for i in range(MAX_BODIES + 1)
    ]
    with pytest.raises(InvalidParameterError, match=f"at most {MAX_BODIES}"):
        Scene(spheres)
    path = tmp_path / "many.toml"
    path.write_text(
        "".join(
            f'[[obstacle]]\nname = "s{i}"\nshape = "sphere"\nradius = 0.1\nposition = [{100 + i}, 0, 0]\n'
            for i in range(3000)
        )
    )
    with pytest.raises(SceneFileError, match="3000 obstacles"):
        load_scene(path)


def test_two_tool_frames_at_one_point_are_refused(tmp_path, capsys):
    robot_file = tmp_path / "two.toml"
    robot_file.write_text(
        f'urdf = "{YOUBOT_URDF}"\n'
        'tools = [{name="ta", parent="base_link", offset=[0.1,0,0.5]}, '
        '{name="tb", parent="base_link", offset=[0.1,0,0.5]}]\n'
    )
    with pytest.raises(DualmmError, match="same point"):
        load_robot_file(robot_file)
    assert "same point" in _one_error(capsys, "formation", "--robot", str(robot_file))


def test_object_radius_without_a_scene_is_refused(capsys, tmp_path):
    line = _one_error(capsys, "simulate", "--object-radius", "0.1", "--out", str(tmp_path / "o"))
    assert "--object-radius" in line and "--scene" in line


# --- output paths --------------------------------------------------------------------------------


def test_view_html_into_a_missing_folder_is_refused_not_created(capsys, tmp_path):
    missing = tmp_path / "typo" / "dir" / "replay.html"
    line = _one_error(capsys, "view", str(tmp_path), "--html", str(missing))
    assert "does not exist" in line
    assert not (tmp_path / "typo").exists()


def test_csv_template_into_a_folder_is_a_usage_error_without_a_temporary_name(capsys, tmp_path):
    line = _one_error(capsys, "formation", "--csv-template", str(tmp_path))
    assert "is a folder" in line and "dualmm-tmp" not in line


def test_out_naming_a_file_says_so(capsys, tmp_path):
    a_file = tmp_path / "afile"
    a_file.write_text("keep me")
    line = _one_error(capsys, "simulate", "--no-plots", "--no-html", "--out", str(a_file), status=4)
    assert "is a file, not a folder" in line
    assert a_file.read_text() == "keep me"


# --- the verdict says why --------------------------------------------------------------------------


def test_a_run_that_did_not_track_warns_on_stderr_with_the_row(capsys, tmp_path):
    status = main(
        ["simulate", "--period", "2", "--duration", "10", "--no-plots", "--no-html", "--out", str(tmp_path)]
    )
    captured = capsys.readouterr()
    assert status == 3
    warnings = [
        line for line in captured.err.splitlines() if line.startswith("dualmm: warning: did not track")
    ]
    assert len(warnings) == 1 and "> 0.01" in warnings[0]


def test_the_verdict_never_reads_a_value_equal_to_its_tolerance():
    from dualmm.results.verdict import format_verdict

    outcome = {
        "completed": True,
        "tracked": False,
        "respected": True,
        "exit_status": 3,
        "untracked": {"z": 0.0100004},
        "broken": [],
        "tolerance": {"z": 0.01},
    }
    line = format_verdict(outcome)
    assert "z 0.0100004 > 0.01" in line


# --- figures and replays of every documented run ---------------------------------------------------


def test_a_formation_twist_run_replays(tmp_path, capsys):
    out = tmp_path / "twist"
    args = [
        "simulate",
        "--task",
        "formation+twist",
        "--duration",
        "1",
        "--no-plots",
        "--no-html",
        "--out",
        str(out),
    ]
    assert main(args) == 0, capsys.readouterr().err
    html = tmp_path / "replay.html"
    assert main(["view", str(out), "--html", str(html)]) == 0, capsys.readouterr().err
    assert html.stat().st_size > 100_000


def test_an_unstable_mujoco_step_stops_the_run_with_its_reason(robot, tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT here
    from dualmm.plants.mujoco import MujocoPlant

    h0 = Formation(robot).coordinates(robot.home)
    result = simulate(
        robot,
        NumericalMethodsController(0.05, 0.9),
        paper(h0),
        duration=2.0,
        plant=MujocoPlant(object_mass=1e9),
    )
    assert result.status == "stopped"
    assert "unstable" in result.reason
    assert np.abs(result.v).max() < 1e3  # the rows after MuJoCo's reset are not recorded


def test_a_robot_file_on_a_copy_of_the_bundled_urdf_is_the_users_robot(tmp_path, capsys):
    """A robot TOML whose URDF has the bundled youBot's content (recognised by its sha256) is named
    after the user's file and records the user's URDF path; the start says the URDF was recognised."""
    import json

    from dualmm.robots.bundled import DEFAULT_URDF

    (tmp_path / "my_youbot.urdf").write_bytes(DEFAULT_URDF.read_bytes())
    robot_file = tmp_path / "my_robot.toml"
    robot_file.write_text(
        'urdf = "my_youbot.urdf"\ntools = [{ name = "arm1_tool" }, { name = "arm2_tool" }]\n'
    )
    robot = load_robot_file(robot_file)
    assert robot.name == "my_robot" and robot.spec is not None
    assert robot.spec.name == "my_robot" and Path(robot.spec.urdf) == (tmp_path / "my_youbot.urdf").resolve()
    assert main(["formation", "--robot", str(robot_file)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("my_robot:") and "recognised" in first and "youbot_dual" not in first
    out = tmp_path / "out"
    status = main(
        [
            "simulate",
            "--robot",
            str(robot_file),
            "--duration",
            "1",
            "--no-plots",
            "--no-html",
            "--out",
            str(out),
        ]
    )
    assert status == 0
    recorded = json.loads((out / "summary.json").read_text())["parameters"]["robot"]
    assert (
        recorded["name"] == "my_robot" and Path(recorded["urdf"]) == (tmp_path / "my_youbot.urdf").resolve()
    )


def test_a_dev_zero_motion_under_a_memory_limit_is_one_error_line(tmp_path):
    """Under ``ulimit -v`` (1 GiB of address space) the device is refused before anything is read:
    one error line, no MemoryError traceback."""
    resource = pytest.importorskip("resource")
    limit = 2**30
    scene = _scene_with_motion(tmp_path, "/dev/zero")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run(
        [sys.executable, "-m", "dualmm", "simulate", "--scene", str(scene), "--solver", "qp", "--out",
         str(tmp_path / "o")],
        capture_output=True, text=True, env=env, timeout=300,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)),
    )  # fmt: skip
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
    assert len(lines) == 1 and lines[0].startswith("dualmm: error:") and "it is a device" in lines[0]


def test_the_sweep_without_dask_names_both_install_forms_as_the_readme_does(tmp_path):
    """``distributed`` blocked (``sys.modules[name] = None``, Python's way to make a module not
    found): one line naming ``pip install 'dualmm[sweep]'`` and, in a clone, ``pip install '.[sweep]'``."""
    code = (
        "import sys; sys.modules['distributed'] = None\n"
        "from dualmm.cli import main\n"
        f"sys.exit(main(['sweep', '--out', {str(tmp_path / 'sweep')!r}]))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert run.returncode == 2, run.stderr
    (line,) = run.stderr.strip().splitlines()
    assert line.startswith("dualmm: error: dualmm sweep needs dask.distributed")
    assert "pip install 'dualmm[sweep]'" in line and "pip install '.[sweep]'" in line
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "'.[sweep]'" in readme or '".[sweep]"' in readme
    assert not (tmp_path / "sweep").exists()
