"""The TOML robot description file, as a user bringing the real youBot dual-arm URDF writes it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from cli_process import run_dualmm

from dualmm import Formation, NumericalMethodsController, line, simulate
from dualmm.robots.home import task_sigma_min
from dualmm.robots.robot_file import RobotFileError, load_robot_file

PACKAGE = Path(__file__).parent / "data" / "youbot_description"
ROBOT_FILE = PACKAGE / "robots" / "youbot_dual_arm.toml"
REPO = Path(__file__).parent.parent


def test_real_youbot_from_its_robot_file_tracks_under_qp_within_limits():
    robot = load_robot_file(ROBOT_FILE)
    assert (
        robot.nq == 12
        and robot.arm_joints[0][0] == "arm_joint_1"
        and robot.arm_joints[1][0] == "arm_2_joint_1"
    )
    assert robot.model.names[2].startswith("arm_2")  # arm 2 comes first in q, as in the real file
    assert robot.spec.base["kind"] == "mecanum" and robot.spec.visuals is False
    sigma = task_sigma_min(robot, robot.home)
    assert sigma > 0.3  # the mid-range of this URDF has 0.0037
    h0 = Formation(robot).coordinates(robot.home)
    controller = NumericalMethodsController(0.05, 0.9, solver="qp")
    result = simulate(robot, controller, line(h0, (0.3, 0.0, 0.0), speed=0.1), duration=4.0)
    assert result.completed
    assert np.abs(result.e[-1]).max() < 1e-3
    margin = result.summary()["margin"]
    assert min(margin["joint_position"].values()) >= 0.0
    assert min(margin["joint_speed"].values()) >= -1e-9 and margin["wheel_speed"] >= -1e-9
    assert min(margin["platform_speed"].values()) >= -1e-9
    assert result.parameters["robot"]["home"]["sigma_min"] == pytest.approx(sigma)


GOOD = """urdf = "youbot_dual_arm.urdf"
package_dirs = [".."]
visuals = false
tools = [
  { name = "arm1_tool", parent = "arm_link_5", offset = [0.0, 0.0, 0.0875] },
  { name = "arm2_tool", parent = "arm_2_link_5", offset = [0.0, 0.0, 0.0875] },
]
[lock]
arm_joint_5 = 2.9234
arm_2_joint_5 = 2.9234
"caster_joint_*" = 0.0
"wheel_joint_*" = 0.0
"gripper*_finger_joint_*" = 0.0
[home]
arm_joint_1 = 2.95
[base]
kind = "omni"
"""


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("visuals = false", "visual = false", "visual: unknown key"),
        ('urdf = "youbot_dual_arm.urdf"', 'urdf = "missing.urdf"', "urdf: file not found"),
        ('urdf = "youbot_dual_arm.urdf"', "", "urdf: missing"),
        ("visuals = false", 'visuals = "no"', "visuals: expected true or false"),
        ("arm_joint_1 = 2.95", "arm_joint_1 = 'x'", "home.arm_joint_1: expected a finite number"),
        ("arm_joint_1 = 2.95", "arm_joint_9 = 2.95", "unknown home joint(s) 'arm_joint_9'"),
        ("arm_joint_5 = 2.9234", "arm_joint_55 = 2.9234", "unknown joint 'arm_joint_55' to lock"),
        ('parent = "arm_link_5"', 'parent = "arm_link_55"', "unknown parent link 'arm_link_55'"),
        (
            'offset = [0.0, 0.0, 0.0875] },\n  { name = "arm2_tool"',
            'offse = [0] },\n  { name = "arm2_tool"',
            "tools[0].offse: unknown key",
        ),
        (
            '  { name = "arm2_tool", parent = "arm_2_link_5", offset = [0.0, 0.0, 0.0875] },\n',
            "",
            "tools: expected exactly two tools",
        ),
        ('kind = "omni"', 'kind = "tracks"', "base.kind: expected one of mecanum, omni, none"),
        ('kind = "omni"', 'kind = "mecanum"', "base.wheel_radius: missing"),
        ('kind = "omni"', 'kind = "omni"\nplatform_speed_limits = [-1, 1, 1]', "base.platform_speed_limits"),
        ("[lock]", "[lock", "is not valid TOML"),
    ],
)
def test_each_mistake_in_a_robot_file_is_one_error_naming_the_key(tmp_path, old, new, message):
    folder = tmp_path / "youbot_description"
    shutil.copytree(PACKAGE, folder)
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    path = folder / "robots" / "mine.toml"
    path.write_text(text)
    with pytest.raises(RobotFileError) as error:
        load_robot_file(path)
    assert message in str(error.value) and str(path) in str(error.value)
    run = run_dualmm("formation", "--robot", str(path), cwd=tmp_path)  # the same line from the CLI
    assert run.returncode == 2 and run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualmm: error:") and message in lines[0], run.stderr


@pytest.mark.slow
def test_robot_file_home_is_kept_and_reported_in_summary(tmp_path):
    folder = tmp_path / "youbot_description"
    shutil.copytree(PACKAGE, folder)
    path = folder / "robots" / "mine.toml"
    path.write_text(GOOD)
    out = tmp_path / "out"
    options = "--solver qp --trajectory line --duration 1 --no-plots --no-html".split()
    run = run_dualmm("simulate", "--robot", str(path), *options, "--out", str(out), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    home = json.loads((out / "summary.json").read_text())["parameters"]["robot"]["home"]
    assert home["method"] == "well-conditioned" and home["given"] == ["arm_joint_1"]
    assert home["joints"]["arm_joint_1"] == 2.95 and home["sigma_min"] > 0.2
    # the run replays after the robot's folder is gone (the URDF text is in the result)
    shutil.rmtree(folder)
    view = run_dualmm("view", str(out), "--html", str(tmp_path / "replay.html"), cwd=tmp_path)
    assert view.returncode == 0, view.stderr
    assert (tmp_path / "replay.html").stat().st_size > 10_000


def test_readme_robot_file_example_loads_the_real_youbot_with_its_meshes(tmp_path):
    text = (REPO / "README.md").read_text()
    example = text[text.index("```toml\n") + len("```toml\n") :]
    example = example[: example.index("```")]
    folder = tmp_path / "youbot_description"
    shutil.copytree(PACKAGE, folder)
    path = folder / "robots" / "my_robot.toml"
    path.write_text(example)
    robot = load_robot_file(path)
    assert robot.visual_model.ngeoms == 20 and robot.base.max_wheel_speed == 10.0
    np.testing.assert_array_equal(robot.platform_speed_limits, [0.8, 0.8, 1.2])
    names = [joint.name for joint in robot._joints]
    assert robot.joint_positions(robot.home)[names.index("arm_joint_1")] == 2.95
