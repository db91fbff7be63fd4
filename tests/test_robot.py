"""The robot model: eq. (1) to machine precision, configurations, integration, limits, wheels."""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from dualmm.robots.bundled import DEFAULT_URDF, YOUBOT5_URDF
from dualmm.robots.loading import load_robot

from dualmm.errors import InvalidArrayError, InvalidParameterError, UnknownFrameError, URDFError
from dualmm.model.mecanum import MecanumBase, wheel_speeds

# DESIGN.md §1, typed in here rather than read from the URDF: an independent reference.
A, H_ALT, L1, L2, L3, L4 = 0.147, 0.1275, 0.115, 0.155, 0.135, 0.2175
DEG = math.pi / 180


def eq1_tool_position(x, y, psi, arm, sign):
    """Eq. (1) of the paper for arm i with the ± sign of its mount."""
    q1, q2, q3, q4 = arm
    r = L2 * math.cos(q2) + L3 * math.cos(q2 + q3) + L4 * math.cos(q2 + q3 + q4)
    return np.array(
        [
            x + sign * A * math.cos(psi) + r * math.cos(q1 + psi),
            y + sign * A * math.sin(psi) + r * math.sin(q1 + psi),
            H_ALT + L1 + L2 * math.sin(q2) + L3 * math.sin(q2 + q3) + L4 * math.sin(q2 + q3 + q4),
        ]
    )


def test_tool_positions_equal_eq1_to_machine_precision(robot):
    rng = np.random.default_rng(20261214)
    worst = 0.0
    for _ in range(1000):
        q = robot.random_configuration(rng, position_range=5.0)
        x, y, psi, arm1, arm2 = robot.split(q)
        p1, p2 = robot.tool_positions(q)
        worst = max(
            worst,
            np.max(np.abs(p1 - eq1_tool_position(x, y, psi, arm1, +1))),
            np.max(np.abs(p2 - eq1_tool_position(x, y, psi, arm2, -1))),
        )
    assert worst < 1e-12


def test_urdf_carries_the_youbot_limits_of_design_table(robot):
    lower, upper, speed = robot.joint_limits()
    expected_lower = np.array([-169, 0, -146, -102.5] * 2) * DEG
    expected_upper = np.array([169, 155, 151, 102.5] * 2) * DEG
    np.testing.assert_allclose(lower, expected_lower, atol=1e-9)
    np.testing.assert_allclose(upper, expected_upper, atol=1e-9)
    np.testing.assert_allclose(speed, math.pi / 2, atol=1e-9)
    assert robot.nq == 12 and robot.nv == 11
    assert robot.arm_joints == tuple(tuple(f"arm{i}_joint{j}" for j in range(1, 5)) for i in (1, 2))


def test_home_is_inside_the_limits_with_the_tools_about_0p3_m_apart(robot):
    lower, upper, _ = robot.joint_limits()
    angles = robot.joint_positions(robot.home)
    assert np.all(angles > lower + 1.0) and np.all(angles < upper - 1.0)
    p1, p2 = robot.tool_positions(robot.home)
    np.testing.assert_allclose(np.linalg.norm(p2 - p1), 2 * A, atol=1e-12)


def test_configuration_and_split_are_inverse(robot):
    rng = np.random.default_rng(3)
    for _ in range(50):
        x, y, psi = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi)
        arm1, arm2 = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
        q = robot.configuration(x=x, y=y, psi=psi, arm1=arm1, arm2=arm2)
        x2, y2, psi2, arm1_2, arm2_2 = robot.split(q)
        np.testing.assert_allclose([x2, y2, psi2], [x, y, psi], atol=1e-12)
        np.testing.assert_allclose(np.r_[arm1_2, arm2_2], np.r_[arm1, arm2], atol=1e-12)


def test_planar_velocity_is_in_the_platform_frame_as_eq5(robot):
    """pinocchio.integrate of [u_l, 0, 0] moves the platform along its heading ψ."""
    q = robot.configuration(x=1.0, y=2.0, psi=0.7)
    v = np.zeros(robot.nv)
    v[0] = 0.3  # u_l [m/s]
    q_next = robot.integrate(q, v, 1.0)
    np.testing.assert_allclose(q_next[:2], [1.0 + 0.3 * math.cos(0.7), 2.0 + 0.3 * math.sin(0.7)], atol=1e-14)


def test_lie_and_euler_integration_agree_exactly_without_rotation(robot):
    rng = np.random.default_rng(4)
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.nv)
    v[2] = 0.0
    np.testing.assert_allclose(
        robot.integrate(q, v, 0.01, "lie"), robot.integrate(q, v, 0.01, "euler"), atol=1e-15
    )


def test_lie_and_euler_integration_differ_at_second_order_with_rotation(robot):
    rng = np.random.default_rng(5)
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.nv)
    gaps = [
        np.max(np.abs(robot.integrate(q, v, dt, "lie") - robot.integrate(q, v, dt, "euler")))
        for dt in (0.02, 0.01)
    ]
    assert 3.5 < gaps[0] / gaps[1] < 4.5  # one step: O(dt²)


def test_wheel_speeds_of_pure_motions():
    r, k = 0.0475, 0.228 + 0.158
    np.testing.assert_allclose(wheel_speeds([0.1, 0, 0]), [0.1 / r] * 4, rtol=1e-14)
    np.testing.assert_allclose(wheel_speeds([0, 0.1, 0]), np.array([-1, 1, 1, -1]) * 0.1 / r, rtol=1e-14)
    np.testing.assert_allclose(wheel_speeds([0, 0, 1.0]), np.array([-1, 1, -1, 1]) * k / r, rtol=1e-14)


def test_wheel_matrix_is_consistent_with_rolling_wheels():
    """Each wheel's contact point speed along its roller-free direction equals R ω_w."""
    rng = np.random.default_rng(7)
    positions = np.array([[0.228, 0.158], [0.228, -0.158], [-0.228, 0.158], [-0.228, -0.158]])
    rollers = np.array([[1, -1], [1, 1], [1, 1], [1, -1]]) / math.sqrt(2)  # free-rolling direction ⊥
    for _ in range(20):
        u_l, u_m, omega = rng.normal(size=3)
        w = wheel_speeds([u_l, u_m, omega])
        for i, (px, py) in enumerate(positions):
            contact = np.array([u_l - omega * py, u_m + omega * px])
            # the wheel drives along x; the roller at 45° passes the component along `rollers[i]`
            driven = contact @ rollers[i] / rollers[i][0]
            assert driven == pytest.approx(0.0475 * w[i], rel=1e-12, abs=1e-12)


def test_mecanum_base_rejects_bad_geometry():
    with pytest.raises(InvalidParameterError, match="wheel_radius"):
        MecanumBase(wheel_radius=0.0, half_length=0.2, half_width=0.1, max_wheel_speed=10)
    with pytest.raises(InvalidArrayError, match="v_platform"):
        wheel_speeds([1.0, 2.0])


def test_bundled_urdf_ships_inside_the_wheel(tmp_path):
    """load_robot() finds the URDF from an installed (non-editable) package: it is in the wheel."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(root),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("dualmm-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        for bundled in (DEFAULT_URDF, YOUBOT5_URDF):
            assert archive.read(f"dualmm/robots/{bundled.name}") == bundled.read_bytes()


def test_missing_urdf_is_refused():
    with pytest.raises(URDFError, match="not found"):
        load_robot("/no/such/robot.urdf")


def test_malformed_urdf_is_refused(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(URDFError, match="well-formed"):
        load_robot(bad)
    not_urdf = tmp_path / "not.urdf"
    not_urdf.write_text("<sdf/>")
    with pytest.raises(URDFError, match="<robot>"):
        load_robot(not_urdf)


def test_unknown_tool_frame_lists_the_frames_the_urdf_has():
    with pytest.raises(UnknownFrameError, match=r"unknown frame 'arm1_ee'.*arm1_tool"):
        load_robot(tools=("arm1_ee", "arm2_tool"))
    with pytest.raises(LookupError):
        load_robot(locked_joints=["no_such_joint"])


def test_bad_configurations_are_refused(robot):
    with pytest.raises(InvalidArrayError, match=r"shape \(12,\); got shape \(11,\)"):
        robot.tool_positions(np.zeros(11))
    q = robot.home.copy()
    q[5] = np.nan
    with pytest.raises(InvalidArrayError, match="finite"):
        robot.tool_jacobians(q)
    q = robot.home.copy()
    q[2:4] = [0.5, 0.5]
    with pytest.raises(InvalidArrayError, match="unit"):
        robot.tool_positions(q)
    with pytest.raises(InvalidArrayError, match="arm1"):
        robot.configuration(arm1=[0.0, 1.0])
    with pytest.raises(InvalidParameterError, match="method"):
        robot.integrate(robot.home, np.zeros(11), 0.01, method="rk4")


def test_locked_joints_leave_the_task_joints_only(robot):
    locked = load_robot(locked_joints={"arm1_joint1": 0.3, "arm2_joint1": -0.2})
    assert locked.nv == 9 and locked.arm_joints[0] == ("arm1_joint2", "arm1_joint3", "arm1_joint4")
    q = locked.configuration(arm1=(1.3, -1.4, -0.4), arm2=(1.3, -1.4, -0.4))
    full = robot.configuration(arm1=(0.3, 1.3, -1.4, -0.4), arm2=(-0.2, 1.3, -1.4, -0.4))
    for p_locked, p_full in zip(locked.tool_positions(q), robot.tool_positions(full)):
        np.testing.assert_allclose(p_locked, p_full, atol=1e-14)


def test_pinocchio_model_is_planar_rooted(robot):
    assert robot.model.joints[1].shortname() == "JointModelPlanar"
    assert robot.model.joints[1].nq == 4 and robot.model.joints[1].nv == 3
    assert pin.neutral(robot.model).shape == (12,)
