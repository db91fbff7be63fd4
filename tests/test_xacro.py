"""xacro robots (dualmm/model/xacro.py): the test package tree under tests/data/ros_packages/.

Two packages (``dualmm_test_description``: the robot, its arm macro, a base mesh;
``dualmm_test_grippers``: a gripper macro and its mesh), written for these tests: arguments with
defaults, includes through ``$(find pkg)``, macros, ``xacro:if``, ``package://`` meshes.
"""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_process import run_dualmm

from dualmm.errors import XacroError, XacroPackageNotFoundError
from dualmm.kinematics.configuration import tool_positions
from dualmm.model.xacro import PackageSearch, expand_xacro, parse_xacro_arg
from dualmm.robots.loading import load_robot, load_robot_from_spec
from dualmm.robots.robot_file import load_robot_file

DATA = Path(__file__).parent / "data" / "ros_packages"
XACRO = DATA / "src" / "dualmm_test_description" / "urdf" / "robot.urdf.xacro"
EXPECTED = DATA / "expected_robot_arm_length_0.35.urdf"
NO_ROS = {"ROS_PACKAGE_PATH": "", "AMENT_PREFIX_PATH": ""}


def _value(text: str) -> Any:
    """An attribute's value: a tuple of numbers when it is numbers (so 0.175 == 1.75e-1), else the text."""
    try:
        return tuple(round(float(token), 12) for token in text.split())
    except ValueError:
        return text


def _canonical(element: ET.Element) -> Any:
    """The element as (tag, attributes, text, children in order): comments and layout dropped."""
    children = [child for child in element if isinstance(child.tag, str)]
    return (
        element.tag,
        {key: _value(value) for key, value in sorted(element.attrib.items())},
        (element.text or "").strip(),
        [_canonical(child) for child in children],
    )


def test_expanded_urdf_equals_the_hand_expanded_copy() -> None:
    expansion = expand_xacro(XACRO, {"arm_length": "0.35"}, [DATA], environ=NO_ROS)
    assert _canonical(ET.fromstring(expansion.text)) == _canonical(ET.parse(EXPECTED).getroot())
    assert set(expansion.packages) == {"dualmm_test_description", "dualmm_test_grippers"}
    assert [f.name for f in expansion.files] == ["robot.urdf.xacro", "arm.xacro", "gripper.xacro"]


def test_arguments_change_the_expansion() -> None:
    plain = ET.fromstring(expand_xacro(XACRO, {"with_grippers": "false"}, [DATA], environ=NO_ROS).text)
    assert {link.get("name") for link in plain.findall("link")} >= {"arm1_tool", "arm2_tool"}
    assert not [link for link in plain.findall("link") if "finger" in link.get("name", "")]
    tall = ET.fromstring(expand_xacro(XACRO, {"mount_height": "0.3"}, [DATA], environ=NO_ROS).text)
    origin = tall.find("joint[@name='arm1_joint1']/origin")
    assert origin is not None and origin.get("xyz") == "0.15 0 0.3"


def test_packages_are_searched_in_order_package_paths_ros_package_path_ament(tmp_path: Path) -> None:
    """--package-path first, then ROS_PACKAGE_PATH, then AMENT_PREFIX_PATH/share/<pkg>."""
    for place in ("first", "ros", "ament/share"):
        package = tmp_path / place / "pkg_x"
        package.mkdir(parents=True)
        (package / "package.xml").write_text("<package format='3'><name>pkg_x</name></package>")
    renamed = tmp_path / "first" / "folder_named_otherwise"
    renamed.mkdir()
    (renamed / "package.xml").write_text("<package format='3'><name>pkg_y</name></package>")
    ignored = tmp_path / "first" / "ignored"
    (ignored / "pkg_z").mkdir(parents=True)
    (ignored / "pkg_z" / "package.xml").write_text("<package format='3'><name>pkg_z</name></package>")
    (ignored / "COLCON_IGNORE").touch()
    environ = {"ROS_PACKAGE_PATH": str(tmp_path / "ros"), "AMENT_PREFIX_PATH": str(tmp_path / "ament")}
    assert PackageSearch([tmp_path / "first"], environ).find("pkg_x") == tmp_path / "first" / "pkg_x"
    assert PackageSearch([], environ).find("pkg_x") == tmp_path / "ros" / "pkg_x"
    ament_only = {"AMENT_PREFIX_PATH": str(tmp_path / "ament")}
    assert PackageSearch([], ament_only).find("pkg_x") == tmp_path / "ament" / "share" / "pkg_x"
    assert PackageSearch([tmp_path / "first"], {}).find("pkg_y") == renamed  # by package.xml's name
    with pytest.raises(XacroPackageNotFoundError, match="pkg_z"):
        PackageSearch([tmp_path / "first"], {}).find("pkg_z")


def test_missing_package_names_it_and_every_place_looked(tmp_path: Path) -> None:
    environ = {"ROS_PACKAGE_PATH": str(tmp_path / "ros"), "AMENT_PREFIX_PATH": str(tmp_path / "prefix")}
    with pytest.raises(XacroPackageNotFoundError) as caught:
        expand_xacro(XACRO, {}, [tmp_path / "given"], environ=environ)
    message = str(caught.value)
    assert "'dualmm_test_description'" in message
    for place in ("given (package path)", "ros (ROS_PACKAGE_PATH)", "prefix/share/<pkg> (AMENT_PREFIX_PATH)"):
        assert place in message
    assert "--package-path" in message


def test_expansion_restores_sys_modules() -> None:
    import sys

    before = {name: sys.modules.get(name) for name in ("ament_index_python", "ament_index_python.packages")}
    expand_xacro(XACRO, {}, [DATA], environ=NO_ROS)
    with pytest.raises(XacroPackageNotFoundError):
        expand_xacro(XACRO, {}, [], environ=NO_ROS)
    after = {name: sys.modules.get(name) for name in before}
    assert after == before


def test_bad_arguments_and_syntax_errors_are_xacro_errors(tmp_path: Path) -> None:
    with pytest.raises(XacroError, match="not NAME:=VALUE"):
        parse_xacro_arg("arm_length=0.3")
    assert parse_xacro_arg(" prefix :=left_") == ("prefix", "left_")
    with pytest.raises(XacroError, match=r"unknown xacro argument.*armlength.*arm_length"):
        expand_xacro(XACRO, {"armlength": "0.3"}, [DATA], environ=NO_ROS)
    with pytest.raises(XacroError, match="xacro cannot expand"):
        expand_xacro(XACRO, {"with_grippers": "maybe"}, [DATA], environ=NO_ROS)
    broken = tmp_path / "broken.urdf.xacro"
    broken.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="b"><link name="a"></robot>')
    with pytest.raises(XacroError, match="not well-formed XML"):
        expand_xacro(broken, {}, [], environ=NO_ROS)


def test_load_robot_from_xacro_is_the_robot_of_its_urdf(tmp_path: Path) -> None:
    robot = load_robot(XACRO, xacro_args={"arm_length": "0.35"}, package_dirs=[DATA])
    copy = tmp_path / "expected.urdf"
    shutil.copy(EXPECTED, copy)
    reference = load_robot(copy, package_dirs=[DATA / "src"])
    assert robot.joint_names == reference.joint_names
    q = robot.random_configuration(np.random.default_rng(3))
    for tool, expected in zip(tool_positions(robot, q), tool_positions(reference, q)):
        np.testing.assert_allclose(tool, expected, rtol=0, atol=1e-12)
    assert len(robot.visual_model.geometryObjects) == 3  # the base and the two fingers: meshes found
    assert robot.spec is not None and robot.spec.urdf == str(XACRO.resolve())
    assert robot.spec.xacro is not None and robot.spec.xacro["args"] == {"arm_length": "0.35"}
    assert ET.fromstring(robot.spec.urdf_text or "").get("name") == "xacro_dual_arm"
    rebuilt = load_robot_from_spec(robot.spec.to_json())
    assert rebuilt.joint_names == robot.joint_names and rebuilt.spec.xacro == robot.spec.xacro  # type: ignore[union-attr]


def test_robot_file_takes_the_xacro_table() -> None:
    robot = load_robot_file(DATA / "robot.toml")
    assert robot.spec is not None and robot.spec.xacro is not None
    assert robot.spec.xacro["args"] == {"arm_length": "0.35", "with_grippers": "true"}
    overridden = load_robot_file(DATA / "robot.toml", xacro_args={"arm_length": "0.4"})
    q = robot.home
    assert not np.allclose(tool_positions(robot, q)[0], tool_positions(overridden, q)[0])


def _one_error_line(completed: Any) -> str:
    assert completed.returncode == 2, completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1, completed.stderr
    assert lines[0].startswith("dualmm: error:") and "Traceback" not in completed.stderr
    return lines[0]


@pytest.fixture()
def no_ros(monkeypatch: pytest.MonkeyPatch) -> None:
    """The subprocesses see no ROS install (environment only; nothing of xacro's is patched)."""
    monkeypatch.setenv("ROS_PACKAGE_PATH", "")
    monkeypatch.setenv("AMENT_PREFIX_PATH", "")


def test_cli_errors_are_one_line_exit_2(tmp_path: Path, no_ros: None) -> None:
    missing = _one_error_line(run_dualmm("formation", "--robot", str(XACRO), cwd=tmp_path))
    assert "ROS package 'dualmm_test_description' not found" in missing and "AMENT_PREFIX_PATH" in missing
    bad = _one_error_line(
        run_dualmm("formation", "--robot", str(XACRO), "--xacro-arg", "arm_length", cwd=tmp_path)
    )
    assert "--xacro-arg" in bad and "NAME:=VALUE" in bad
    unknown = _one_error_line(
        run_dualmm(
            "formation",
            "--robot",
            str(XACRO),
            "--package-path",
            str(DATA),
            "--xacro-arg",
            "reach:=1",
            cwd=tmp_path,
        )
    )
    assert "unknown xacro argument(s) reach" in unknown
    stray = _one_error_line(run_dualmm("formation", "--robot", "youbot", "--xacro-arg", "a:=1", cwd=tmp_path))
    assert "--xacro-arg is for a xacro robot" in stray and "youbot" in stray
    broken = tmp_path / "broken.urdf.xacro"
    broken.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="b"><link name="a"></robot>')
    syntax = _one_error_line(run_dualmm("formation", "--robot", str(broken), cwd=tmp_path))
    assert "not well-formed XML" in syntax and "broken.urdf.xacro" in syntax


def test_run_of_a_xacro_robot_replays_after_the_packages_are_removed(tmp_path: Path, no_ros: None) -> None:
    packages = tmp_path / "ws" / "src"
    shutil.copytree(DATA / "src", packages)
    xacro_file = packages / "dualmm_test_description" / "urdf" / "robot.urdf.xacro"
    simulated = run_dualmm(
        "simulate",
        "--robot",
        str(xacro_file),
        "--package-path",
        str(tmp_path / "ws"),
        "--xacro-arg",
        "arm_length:=0.35",
        "--duration",
        "1",
        "--no-plots",
        "--no-html",
        "--out",
        "run",
        cwd=tmp_path,
    )
    assert simulated.returncode in (0, 3), simulated.stderr
    shutil.rmtree(tmp_path / "ws")
    viewed = run_dualmm("view", "run", "--html", "replay.html", cwd=tmp_path)
    assert viewed.returncode == 0, viewed.stderr
    assert (tmp_path / "replay.html").stat().st_size > 100_000  # the scene and the animation of 21 frames
    # rebuilt from the URDF text the run recorded: the meshes went with the packages
    assert "loading the kinematics only" in viewed.stderr and "dualmm_test_description" in viewed.stderr
    exported = run_dualmm("export", "run", "--rosbag2", "bag", cwd=tmp_path)  # no package needed either
    assert exported.returncode == 0, exported.stderr
    reader = pytest.importorskip("mcap_ros2.reader")
    messages = {}
    for item in reader.read_ros2_messages(
        str(tmp_path / "bag" / "bag.mcap"), topics=["/robot_description", "/tf_static"]
    ):
        messages[item.channel.topic] = item.ros_msg
    expanded = expand_xacro(XACRO, {"arm_length": "0.35"}, [DATA], environ=NO_ROS).text
    assert _canonical(ET.fromstring(messages["/robot_description"].data)) == _canonical(
        ET.fromstring(expanded)
    )
    static = {(t.header.frame_id, t.child_frame_id) for t in messages["/tf_static"].transforms}
    assert ("base_footprint", "base_link") in static and ("arm1_tool", "arm1_finger") in static


def test_robot_file_xacro_table_mistakes_name_the_key(tmp_path: Path) -> None:
    from dualmm.robots.robot_file import RobotFileError

    def robot_file(urdf: str, table: str) -> Path:
        path = tmp_path / "robot.toml"
        path.write_text(
            f'urdf = "{urdf}"\ntools = [{{ name = "arm1_tool" }}, {{ name = "arm2_tool" }}]\n{table}'
        )
        return path

    (tmp_path / "plain.urdf").write_text(EXPECTED.read_text())
    with pytest.raises(RobotFileError, match=r"xacro: only a \.xacro urdf takes a \[xacro\] table"):
        load_robot_file(robot_file("plain.urdf", "[xacro]\npackage_paths = []\n"))
    with pytest.raises(
        RobotFileError, match=r"xacro\.prefix: unknown key; expected one of args, package_paths"
    ):
        load_robot_file(robot_file(str(XACRO), '[xacro]\nprefix = "a"\n'))
    with pytest.raises(
        RobotFileError, match=r"xacro\.args.*arm_length.*expected a string, number or boolean"
    ):
        load_robot_file(robot_file(str(XACRO), "[xacro.args]\narm_length = [1, 2]\n"))
    with pytest.raises(RobotFileError, match=r"--xacro-arg given, but its urdf is not a \.xacro file"):
        load_robot_file(robot_file("plain.urdf", ""), xacro_args={"a": "1"})
