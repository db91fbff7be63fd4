"""The bundled 5-DOF dual-arm youBot: the real arm's kinematics in dualmm's joint convention."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from dualmm.robots.bundled import YOUBOT5_HOME, YOUBOT5_URDF
from dualmm.robots.loading import load_robot
from example_tasks import ToolPositionTask

from dualmm.analysis import finite_difference_jacobian
from dualmm.cli import build_parser, robot_from_args
from dualmm.kinematics.configuration import Configuration
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation

DEG = math.pi / 180

# youbot_description (a2s-institute): robots/youbot_dual_arm.urdf.xacro mounts each arm's link 0 at
# (±0.123, 0, 0.046) from base_link (arm 2 yawed 180°); base_link is 0.0815 m above the floor;
# urdf/youbot_arm/arm.urdf.xacro gives each joint's origin (xyz, rpy) and axis in its parent link.
REAL_JOINTS = (
    ((0.024, 0, 0.096), (0, 0, 170 * DEG), (0, 0, -1)),
    ((0.033, 0, 0.019), (0, -65 * DEG, 0), (0, 1, 0)),
    ((0, 0, 0.155), (0, 146 * DEG, 0), (0, 1, 0)),
    ((0, 0, 0.135), (0, -102.5 * DEG, 0), (0, 1, 0)),
    ((-0.002, 0, 0.130), (0, 0, 167.5 * DEG), (0, 0, -1)),
)
REAL_RANGES = np.array([(0, 338), (0, 155), (-297, 0), (0, 205), (0, 335)]) * DEG  # limits.urdf.xacro
JOINT_OFFSETS = np.array([170, 155, -146, 102.5, 167.5]) * DEG  # q = c − θ (the URDF's header)
TOOL_BEYOND_JOINT5 = 0.0875  # [m] along the real link 5's z: 0.2175 from joint 4 (DH d5) − 0.130
REAL_TO_DUALMM_AXES = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]])  # columns: tool x, y, z in link 5


@pytest.fixture(scope="module")
def robot5():
    return load_robot(YOUBOT5_URDF)


def real_tool_placement(x, y, psi, theta, arm):
    """World placement of the gripper tip of arm 1 or 2 from the youbot_description chain."""
    sign = 1 if arm == 1 else -1
    mount_yaw = pin.rpy.rpyToMatrix(0, 0, 0 if arm == 1 else math.pi)
    mount = pin.SE3(mount_yaw, np.array([0.123 * sign, 0, 0.0815 + 0.046]))
    oMi = pin.SE3(pin.rpy.rpyToMatrix(0, 0, psi), np.array([x, y, 0.0])) * mount
    for (xyz, rpy, axis), angle in zip(REAL_JOINTS, theta):
        rotation = pin.rpy.rpyToMatrix(*rpy) @ pin.exp3(np.array(axis, dtype=float) * angle)
        oMi = oMi * pin.SE3(rotation, np.array(xyz, dtype=float))
    tip = oMi * pin.SE3(np.eye(3), np.array([0, 0, TOOL_BEYOND_JOINT5]))
    return pin.SE3(tip.rotation @ REAL_TO_DUALMM_AXES, tip.translation)


def test_loads_with_13_dof_five_joints_per_arm_and_the_youbot_base(robot5):
    assert (robot5.nq, robot5.nv) == (14, 13)
    assert robot5.arm_joints == tuple(tuple(f"arm{i}_joint{j}" for j in range(1, 6)) for i in (1, 2))
    assert robot5.tools == ("arm1_tool", "arm2_tool")
    assert robot5.base is not None
    assert robot5.model.joints[1].shortname() == "JointModelPlanar"


def test_limits_are_the_real_ranges_in_dualmm_convention(robot5):
    lower, upper, speed = robot5.joint_limits()
    expected_lower = np.tile(JOINT_OFFSETS - REAL_RANGES[:, 1], 2)
    expected_upper = np.tile(JOINT_OFFSETS - REAL_RANGES[:, 0], 2)
    np.testing.assert_allclose(lower, expected_lower, atol=1e-9)
    np.testing.assert_allclose(upper, expected_upper, atol=1e-9)
    np.testing.assert_allclose(speed, math.pi / 2, atol=1e-9)
    np.testing.assert_allclose(robot5.model.effortLimit[3:], [9.5, 9.5, 6, 2, 1] * 2)


def test_forward_kinematics_equals_the_youbot_description_chain(robot5):
    """q = c − θ maps the real robot's joint angles θ to dualmm's: same tool placement to 1e-12."""
    rng = np.random.default_rng(14)
    for _ in range(50):
        theta1, theta2 = (rng.uniform(REAL_RANGES[:, 0], REAL_RANGES[:, 1]) for _ in range(2))
        x, y, psi = rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)
        q = robot5.configuration(x, y, psi, arm1=JOINT_OFFSETS - theta1, arm2=JOINT_OFFSETS - theta2)
        pin.framesForwardKinematics(robot5.model, robot5.data, q)
        for arm, (frame, theta) in enumerate(zip(robot5.tool_frame_ids, (theta1, theta2)), start=1):
            expected = real_tool_placement(x, y, psi, theta, arm)
            placement = robot5.data.oMf[frame]
            np.testing.assert_allclose(placement.translation, expected.translation, atol=1e-12)
            np.testing.assert_allclose(placement.rotation, expected.rotation, atol=1e-12)


def test_stretched_arm_reaches_0p6875_m_with_the_joint2_and_joint5_offsets(robot5):
    p1, p2 = robot5.tool_positions(robot5.configuration(arm1=[0] * 5, arm2=[0] * 5))
    # 0.147 mount + 0.033 + 0.155 + 0.135 + 0.2175; height 0.1275 + 0.115 + 0.002
    np.testing.assert_allclose(p1, [0.6875, 0, 0.2445], atol=1e-15)
    np.testing.assert_allclose(p2, [-0.6875, 0, 0.2445], atol=1e-15)  # arm 2 yawed 180°


def test_home_holds_the_object_horizontal_beside_the_platform_inside_the_limits(robot5):
    q = robot5.home
    _, _, _, arm1, arm2 = robot5.split(q)
    np.testing.assert_allclose(arm1, YOUBOT5_HOME["arm1"])
    np.testing.assert_allclose(arm2, YOUBOT5_HOME["arm2"])
    lower, upper, _ = robot5.joint_limits()
    angles = robot5.joint_positions(q)
    assert np.min(np.minimum(angles - lower, upper - angles)) > 1.1
    p1, p2 = robot5.tool_positions(q)
    assert abs(p1[2] - p2[2]) < 1e-15 and abs(p1[1] - p2[1]) < 1e-15
    assert math.isclose(np.linalg.norm(p2 - p1), 0.294, abs_tol=1e-12)
    assert p1[1] > 0.36  # left of the platform, clear of its 0.18 m half-width


def test_formation_task_has_full_rank_at_home(robot5):
    _, J = Formation(robot5).task(robot5.home)
    singular_values = np.linalg.svd(J, compute_uv=False)
    assert singular_values.shape == (6,)
    assert singular_values[-1] > 0.3  # 0.372


def test_jacobians_match_finite_differences_on_the_manifold(robot5):
    rng = np.random.default_rng(5)
    formation, task = Formation(robot5), FormationTask(robot5)
    for _ in range(20):
        q = robot5.random_configuration(rng)
        configuration = Configuration(robot5, q)
        for tool, J in enumerate(robot5.tool_jacobians(q)):
            J_fd = finite_difference_jacobian(ToolPositionTask(tool), configuration)
            np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-8)
        _, J_task = formation.task(q)
        np.testing.assert_allclose(J_task, finite_difference_jacobian(task, configuration), rtol=0, atol=1e-6)


def test_cli_robot_youbot5_loads_the_bundled_5dof_urdf():
    robot = robot_from_args(build_parser().parse_args(["simulate", "--robot", "youbot5"]))
    assert robot.nv == 13 and robot.urdf_path == YOUBOT5_URDF
    np.testing.assert_array_equal(robot.home, load_robot(YOUBOT5_URDF).home)
