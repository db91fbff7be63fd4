"""Configuration: the kinematics of one q, computed once, against Pinocchio and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dualmm.errors import InvalidArrayError, UnknownFrameError
from dualmm.kinematics.configuration import Configuration
from dualmm.robots.examples import load_example_robot


def test_tool_placements_and_jacobians_are_pinocchios(robot):
    rng = np.random.default_rng(0)
    model, data = robot.model, robot.model.createData()
    for _ in range(20):
        q = robot.random_configuration(rng)
        configuration = Configuration(robot, q)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        for i, frame in enumerate(robot.tool_frame_ids):
            np.testing.assert_array_equal(configuration.p_tools[i], data.oMf[frame].translation)
            np.testing.assert_array_equal(configuration.R_tools[i], data.oMf[frame].rotation)
            expected = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(configuration.J_tools[i], expected, rtol=0, atol=1e-15)


def test_tool_jacobians_match_central_differences_on_the_manifold(robot):
    """[ṗ; ω] = J v with v = [u_l, u_m, ω, q̇...]: positions and rotations moved along q ⊕ ε e_i."""
    rng = np.random.default_rng(1)
    step = 1e-6
    for _ in range(5):
        q = robot.random_configuration(rng)
        configuration = Configuration(robot, q)
        for i in range(robot.nv):
            dv = np.zeros(robot.nv)
            dv[i] = step
            plus = Configuration(robot, pin.integrate(robot.model, q, dv))
            minus = Configuration(robot, pin.integrate(robot.model, q, -dv))
            linear = (plus.p_tools - minus.p_tools) / (2 * step)  # (2, 3)
            angular = np.stack(
                [pin.log3(plus.R_tools[t] @ minus.R_tools[t].T) / (2 * step) for t in range(2)]
            )
            np.testing.assert_allclose(configuration.J_tools[:, :3, i], linear, atol=1e-8)
            np.testing.assert_allclose(configuration.J_tools[:, 3:, i], angular, atol=1e-8)


def test_arrays_are_read_only_copies(robot):
    q = robot.home.copy()
    configuration = Configuration(robot, q)
    q[0] = 5.0
    assert configuration.q[0] == robot.home[0]
    for array in (configuration.q, configuration.p_tools, configuration.R_tools, configuration.J_tools):
        with pytest.raises(ValueError):
            array.flat[0] = 1.0


def test_frame_queries_by_name_or_id(robot):
    configuration = Configuration(robot, robot.home)
    name = robot.tools[1]
    placement = configuration.frame_placement(name)
    np.testing.assert_array_equal(placement.translation, configuration.p_tools[1])
    np.testing.assert_array_equal(
        configuration.frame_jacobian(robot.tool_frame_ids[1]), configuration.J_tools[1]
    )
    joint = robot.model.frames[robot.tool_frame_ids[0]].parentJoint
    J_joint = configuration.joint_jacobian(joint)
    assert J_joint.shape == (6, robot.nv)
    np.testing.assert_allclose(J_joint[3:], configuration.J_tools[0, 3:], atol=1e-15)  # same rigid body
    with pytest.raises(UnknownFrameError, match="arm1_tool"):
        configuration.frame_placement("gripper")


def test_bad_configurations_are_refused_once_with_the_culprit(robot):
    with pytest.raises(InvalidArrayError, match="shape"):
        Configuration(robot, np.zeros(11))
    q = robot.home.copy()
    q[6] = np.nan
    with pytest.raises(InvalidArrayError, match=r"finite; got nan at index \(6,\)"):
        Configuration(robot, q)
    q = robot.home.copy()
    q[2:4] = [0.5, 0.5]
    with pytest.raises(InvalidArrayError, match=r"q\[2:4\] must be a unit"):
        Configuration(robot, q)


def test_other_robots_get_their_own_configuration():
    pr2 = load_example_robot("pr2")
    configuration = Configuration(pr2, pr2.home)
    assert configuration.J_tools.shape == (2, 6, pr2.nv)
    np.testing.assert_allclose(pr2.tool_positions(pr2.home)[0], configuration.p_tools[0], atol=0)
