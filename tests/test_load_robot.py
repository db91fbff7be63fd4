"""load_robot: tools by offset, locks, bases, homes, the recorded spec, and every invalid model refused."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from dualmm.robots.bundled import YOUBOT_HOME
from dualmm.robots.loading import load_robot_from_spec

from dualmm import (
    DEFAULT_URDF,
    Formation,
    InvalidParameterError,
    UnknownFrameError,
    UnknownJointError,
    URDFError,
    load_robot,
)
from dualmm.model.robot import Robot
from dualmm.model.robot_spec import RobotSpec, ToolFrame
from dualmm.model.urdf import MAX_URDF_LINKS, MissingMeshError
from dualmm.robots.examples import load_example_robot
from dualmm.robots.home import task_sigma_min, well_conditioned_home

REAL = Path(__file__).parent / "data" / "youbot_description" / "robots" / "youbot_dual_arm.urdf"
REAL_LOCKS = {
    "arm_joint_5": 2.9234,
    "arm_2_joint_5": 2.9234,
    "caster_joint_*": 0.0,
    "wheel_joint_*": 0.0,
    "gripper*_finger_joint_*": 0.0,
}
REAL_TOOLS = [
    ("arm1_tool", "arm_link_5", (0.0, 0.0, 0.0875)),
    ("arm2_tool", "arm_2_link_5", (0.0, 0.0, 0.0875)),
]

ARM = """<link name="base"/><link name="l1"/><link name="l2"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0.2 0.3"/>
  <axis xyz="{axis}"/><limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="base"/><child link="l2"/><origin xyz="0 -0.2 0.3"/>
  <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{mimic}</joint>
<link name="t1"/><joint name="f1" type="fixed"><parent link="l1"/><child link="t1"/>
  <origin xyz="0.3 0 0"/></joint>
<link name="t2"/><joint name="f2" type="fixed"><parent link="l2"/><child link="t2"/>
  <origin xyz="0.3 0 0"/></joint>
<link name="l3"/><joint name="j3" type="revolute"><parent link="base"/><child link="l3"/>
  <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
"""


def _urdf(tmp_path: Path, body: str, name: str = "r.urdf") -> Path:
    path = tmp_path / name
    path.write_text(f'<robot name="r">{body}</robot>')
    return path


def _arm(tmp_path: Path, axis: str = "0 1 0", lower: str = "-1", upper: str = "1", mimic: str = "") -> Path:
    return _urdf(tmp_path, ARM.format(axis=axis, lower=lower, upper=upper, mimic=mimic))


def test_tool_given_by_parent_and_offset_is_where_the_urdf_tool_frame_is():
    robot = load_robot()
    frame = robot.model.frames[robot.tool_frame_ids[0]]
    parent = robot.model.frames[frame.parentFrame]
    offset = (parent.placement.inverse() * frame.placement).translation  # the URDF's fixed joint
    added = load_robot(tools=[ToolFrame("tip", parent.name, tuple(offset)), "arm2_tool"])
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = robot.random_configuration(rng)
        np.testing.assert_allclose(added.tool_positions(q)[0], robot.tool_positions(q)[0], atol=1e-12)
    assert added.tools == ("tip", "arm2_tool") and added.spec.tool_frames[0].parent == parent.name


def test_joints_locked_by_name_stay_at_their_home_value():
    full = load_robot()
    locked = load_robot(locked_joints=["arm1_joint4"])
    assert locked.nv == full.nv - 1 and locked.spec.locks == {"arm1_joint4": YOUBOT_HOME["arm1"][3]}
    np.testing.assert_allclose(
        locked.tool_positions(locked.home)[0], full.tool_positions(full.home)[0], atol=1e-12
    )


def test_locks_accept_glob_patterns_and_values(tmp_path):
    robot = load_robot(REAL, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, visuals=False)
    assert robot.nv == 3 + 8 and set(robot.spec.locks) >= {"wheel_joint_fl", "caster_joint_br"}
    assert robot.spec.locks["arm_joint_5"] == 2.9234


def test_copy_of_the_bundled_urdf_elsewhere_is_the_bundled_robot(tmp_path):
    copy = tmp_path / "elsewhere.urdf"
    shutil.copy(DEFAULT_URDF, copy)
    robot, bundled = load_robot(copy), load_robot()
    assert robot.spec.source == "youbot" and robot.base == bundled.base
    np.testing.assert_array_equal(robot.home, bundled.home)


def test_foreign_home_is_well_conditioned_and_inside_the_limits():
    robot = load_robot(REAL, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, visuals=False)
    mid = robot._default_home()  # the mid-range the issue measured
    assert task_sigma_min(robot, mid) == pytest.approx(0.0037, abs=2e-4)
    sigma = task_sigma_min(robot, robot.home)
    assert sigma > 0.3 and robot.spec.home == {
        **robot.spec.home,
        "method": "well-conditioned",
        "sigma_min": sigma,
    }
    lower, upper, _ = robot.joint_limits()
    angles = robot.joint_positions(robot.home)
    assert np.all(angles >= lower + 0.1 * (upper - lower) - 1e-12)
    assert np.all(angles <= upper - 0.1 * (upper - lower) + 1e-12)
    np.testing.assert_array_equal(well_conditioned_home(robot), robot.home)  # deterministic


def test_home_values_are_kept_and_the_rest_chosen():
    robot = load_robot(
        REAL, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, visuals=False, home={"arm_joint_1": 2.95}
    )
    names = [j.name for j in robot._joints]
    assert robot.joint_positions(robot.home)[names.index("arm_joint_1")] == 2.95
    assert robot.spec.home["given"] == ["arm_joint_1"] and task_sigma_min(robot, robot.home) > 0.2


def test_spec_rebuilds_the_robot_after_its_urdf_is_gone(tmp_path):
    folder = tmp_path / "youbot_description"
    shutil.copytree(REAL.parent.parent, folder)
    robot = load_robot(
        folder / "robots" / REAL.name, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, package_dirs=[folder]
    )
    assert robot.visual_model.ngeoms > 0
    record = robot.spec.to_json()
    shutil.rmtree(folder)
    with pytest.warns(UserWarning, match="was not found"):
        rebuilt = Robot.from_spec(record)  # meshes gone: kinematics only
    assert rebuilt.nq == robot.nq and rebuilt.visual_model.ngeoms == 0
    np.testing.assert_array_equal(rebuilt.home, robot.home)
    np.testing.assert_allclose(
        rebuilt.tool_positions(robot.home)[1], robot.tool_positions(robot.home)[1], atol=1e-15
    )


def test_spec_of_a_locked_example_robot_rebuilds_it():
    pr2 = load_example_robot("pr2")
    rebuilt = load_robot_from_spec(RobotSpec.from_json(pr2.spec.to_json()))
    assert rebuilt.nq == pr2.nq == 22 and rebuilt.spec.source == "pr2"
    np.testing.assert_array_equal(rebuilt.home, pr2.home)


def test_spec_record_names_the_wrong_key():
    record = load_robot().spec.to_json()
    with pytest.raises(URDFError, match="missing key 'locks'"):
        RobotSpec.from_json({k: v for k, v in record.items() if k != "locks"})
    with pytest.raises(URDFError, match=r"tools has the wrong type \(int\)"):
        RobotSpec.from_json({**record, "tools": 5})


def test_visuals_false_loads_kinematics_without_meshes():
    with pytest.raises(MissingMeshError) as error:
        load_robot(REAL, tools=REAL_TOOLS, locked_joints=REAL_LOCKS)
    message = str(error.value)
    assert "package://youbot_description/meshes/" in message and "looked at:" in message
    assert "package_dirs" in message and "visuals" in message
    robot = load_robot(REAL, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, visuals=False)
    assert robot.visual_model.ngeoms == 0 and robot.collision_model.ngeoms == 0


def test_package_dirs_may_name_the_package_folder_itself():
    robot = load_robot(REAL, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, package_dirs=[REAL.parent.parent])
    assert robot.visual_model.ngeoms == 20


def test_fixed_base_kind_none_has_zero_platform_speed():
    robot = load_robot(REAL, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, visuals=False, base="none")
    np.testing.assert_array_equal(robot.platform_speed_limits, 0.0)
    bounds = robot.velocity_bounds(robot.home, 0.05)
    np.testing.assert_array_equal(bounds.upper[:3], 0.0)


@pytest.mark.parametrize(
    ("make", "options", "error", "match"),
    [
        (lambda t: _arm(t, axis="0 0 0"), {}, URDFError, "axis"),
        (lambda t: _arm(t, lower="1", upper="-1"), {}, URDFError, "lower=1 > upper=-1"),
        (lambda t: _arm(t, mimic='<mimic joint="j1" multiplier="2"/>'), {}, URDFError, "mimics 'j1'"),
        (lambda t: _arm(t), {"platform_speed_limits": (-1, -1, -1)}, InvalidParameterError, "> 0"),
        (lambda t: _arm(t), {"locked_joints": ["root_joint"]}, URDFError, "planar base"),
        (lambda t: _arm(t), {"tools": ("t1", "t1")}, InvalidParameterError, "different frames"),
        (lambda t: _arm(t), {"locked_joints": {"j1": 5.0}}, InvalidParameterError, r"within its limits"),
        (lambda t: _arm(t), {"locked_joints": ["nope"]}, UnknownJointError, "j1, j2, j3"),
        (lambda t: _arm(t), {"home": {"nope": 0.0}}, UnknownJointError, "unknown home joint"),
        (
            lambda t: _arm(t),
            {"tools": (("tip", "nolink", (0, 0, 0)), "t2")},
            UnknownFrameError,
            "parent link",
        ),
        (lambda t: _arm(t), {"tools": ("t1",)}, UnknownFrameError, "exactly two"),
        (
            lambda t: _urdf(
                t,
                '<link name="a"/><link name="b"/><joint name="f" type="fixed">'
                '<parent link="a"/><child link="b"/></joint>',
            ),
            {},
            URDFError,
            "no movable joint",
        ),
    ],
)
def test_invalid_models_are_refused(tmp_path, make, options, error, match):
    path = make(tmp_path)
    with pytest.raises(error, match=match):
        load_robot(path, **{"tools": ("t1", "t2"), **options})


def test_mimic_joints_locked_with_their_leader_follow_it(tmp_path):
    path = _arm(tmp_path, mimic='<mimic joint="j1" multiplier="-0.5" offset="0.1"/>')
    robot = load_robot(path, tools=("t1", "t2"), locked_joints=["j1", "j2"], home={"j1": 0.4})
    assert robot.spec.locks == {"j1": 0.4, "j2": pytest.approx(-0.1, abs=1e-15)}
    with pytest.raises(InvalidParameterError, match=r"must be -0\.5"):
        load_robot(path, tools=("t1", "t2"), locked_joints={"j1": 0.4, "j2": 0.3})
    with pytest.raises(URDFError, match="lock both"):
        load_robot(path, tools=("t1", "t2"), locked_joints=["j2"])


def test_too_many_links_are_refused_before_pinocchio(tmp_path):
    links = "".join(f'<link name="l{i}"/>' for i in range(MAX_URDF_LINKS + 1))
    with pytest.raises(URDFError, match=f"{MAX_URDF_LINKS + 1} links"):
        load_robot(_urdf(tmp_path, links))


def test_urdf_parser_errors_do_not_reach_stderr(tmp_path):
    bad = _urdf(
        tmp_path,
        '<link name="a"/><joint name="j" type="revolute"><parent link="a"/><child link="zz"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
    )
    run = subprocess.run(
        [sys.executable, "-m", "dualmm", "simulate", "--robot", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).parent.parent,
    )
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualmm: error:"), run.stderr
    assert "child link [zz] of joint [j] not found" in lines[0]


def test_auto_home_moves_a_robot_off_its_singular_mid_range():
    robot = load_robot(REAL, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, visuals=False)
    h0, jacobian = Formation(robot).task(robot.home)
    assert np.linalg.matrix_rank(jacobian) == 6 and h0[3] > 0.1
    assert math.isclose(robot.spec.home["sigma_min"], np.linalg.svd(jacobian, compute_uv=False)[-1])
    assert pin.neutral(robot.model).shape == robot.home.shape


def test_design_md_conversion_maps_the_real_arm_angles_onto_the_bundled_model(tmp_path):
    """DESIGN.md §6: with the two offsets the bundled model drops set to 0, the real URDF at the
    converted angles puts both tools where the bundled youBot puts them."""
    text = REAL.read_text()
    for old, new in (
        ('xyz="0.033 0 0.019"', 'xyz="0 0 0.019"'),  # joint-1/joint-2 offset
        ('xyz="-0.002 0 0.13"', 'xyz="0 0 0.13"'),  # joint-5 offset
        ('rpy="0 0 3.1415"', f'rpy="0 0 {math.pi!r}"'),  # arm 2 yawed exactly 180°
        (
            '<origin xyz="0 0 0" rpy="0 0 0"/>\n    <parent link="base_footprint"/>',
            '<origin xyz="0 0 0.0815" rpy="0 0 0"/>\n    <parent link="base_footprint"/>',
        ),  # platform height
    ):
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "real_without_offsets.urdf"
    path.write_text(text)
    real = load_robot(path, tools=REAL_TOOLS, locked_joints=REAL_LOCKS, visuals=False)
    bundled = load_robot()
    deg = math.pi / 180
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = bundled.random_configuration(rng)
        x, y, psi, arm1, arm2 = bundled.split(q)
        joints = {}
        for prefix, angles, mount in (("arm", arm1, 0.0), ("arm_2", arm2, math.pi)):
            q1, q2, q3, q4 = angles
            joints[f"{prefix}_joint_1"] = (170 * deg + mount - q1) % (
                2 * math.pi
            )  # heading = mount + 170° − q1'
            joints[f"{prefix}_joint_2"] = 155 * deg - q2
            joints[f"{prefix}_joint_3"] = -146 * deg - q3
            joints[f"{prefix}_joint_4"] = 102.5 * deg - q4
        q_real = real.configuration(x, y, psi, joints=joints)
        for p_real, p_bundled in zip(real.tool_positions(q_real), bundled.tool_positions(q)):
            np.testing.assert_allclose(p_real, p_bundled, atol=1e-8)
