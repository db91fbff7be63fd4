"""The bundled youBots carry the published link masses, with the inertia of their primitive shapes."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from dualmm.robots.bundled import DEFAULT_URDF, YOUBOT5_URDF
from dualmm.robots.loading import load_robot

# youbot_description (a2s-institute): urdf/youbot_arm/limits.urdf.xacro (arm links, "Alu data sheet"),
# urdf/youbot_gripper/gripper.urdf.xacro (palm 0.1, fingers 2 x 0.01), urdf/youbot_base/base.urdf.xacro
# (base_link 22.0, wheels 1.4 each); each arm's fixed link 0 (0.961) sits on the platform.
ARM_LINK_MASSES = (1.390, 1.318, 0.821, 0.769, 0.687)
GRIPPER_MASS = 0.1 + 2 * 0.01
PLATFORM_MASS = 22.0 + 4 * 1.4 + 2 * 0.961
PUBLISHED_MASSES = {
    "youbot": (*ARM_LINK_MASSES[:3], ARM_LINK_MASSES[3] + ARM_LINK_MASSES[4] + GRIPPER_MASS),
    "youbot5": (*ARM_LINK_MASSES[:4], ARM_LINK_MASSES[4] + GRIPPER_MASS),
}
URDFS = {"youbot": DEFAULT_URDF, "youbot5": YOUBOT5_URDF}


def platform_primitive_mass(shape: coal.ShapeBase) -> float:
    """The published mass of one platform primitive: the chassis box, a wheel, an arm's link 0."""
    if isinstance(shape, coal.Cylinder):
        return 1.4
    return 22.0 if shape.halfSide[0] > 0.25 else 0.961


def primitive_inertia(geometry: pin.GeometryObject, mass: float) -> pin.Inertia:
    """Inertia (about the joint frame) of one collision primitive of the given mass, by coal."""
    shape = geometry.geometry
    volume = shape.computeVolume()
    centred = pin.Inertia(mass, np.zeros(3), mass / volume * shape.computeMomentofInertiaRelatedToCOM())
    return geometry.placement.act(centred)


def expected_body_inertia(robot, joint_id: int, link_mass: float | None) -> pin.Inertia:
    """The body's primitives: each its published mass (platform) or a share ∝ volume (arm links)."""
    geometries = [g for g in robot.collision_model.geometryObjects if g.parentJoint == joint_id]
    volumes = [g.geometry.computeVolume() for g in geometries]
    total = pin.Inertia.Zero()
    for geometry, volume in zip(geometries, volumes):
        if link_mass is None:
            mass = platform_primitive_mass(geometry.geometry)
        else:
            mass = link_mass * volume / sum(volumes)
        total += primitive_inertia(geometry, mass)
    return total


@pytest.mark.parametrize("name", sorted(URDFS))
def test_links_carry_the_published_masses(name):
    robot = load_robot(URDFS[name])
    masses = PUBLISHED_MASSES[name]
    assert robot.model.inertias[1].mass == pytest.approx(PLATFORM_MASS, abs=1e-9)
    for arm in robot.arm_joints:
        for joint, mass in zip(arm, masses, strict=True):
            assert robot.model.inertias[robot.model.getJointId(joint)].mass == pytest.approx(mass, abs=1e-9)


@pytest.mark.parametrize("name", sorted(URDFS))
def test_inertias_are_those_of_the_primitive_shapes(name):
    """Centre of mass to 1e-9 m and rotational inertia to 1e-8 kg m² of coal's own computation."""
    robot = load_robot(URDFS[name])
    masses = dict.fromkeys(range(2, robot.model.njoints), 0.0)
    for arm in robot.arm_joints:
        for joint, mass in zip(arm, PUBLISHED_MASSES[name]):
            masses[robot.model.getJointId(joint)] = mass
    for joint_id in range(1, robot.model.njoints):
        inertia = robot.model.inertias[joint_id]
        expected = expected_body_inertia(robot, joint_id, masses.get(joint_id))
        np.testing.assert_allclose(inertia.lever, expected.lever, atol=1e-9)
        np.testing.assert_allclose(inertia.inertia, expected.inertia, atol=1e-8)
        principal = np.linalg.eigvalsh(inertia.inertia)
        assert principal[0] > 0 and principal[2] <= principal[0] + principal[1]  # a physical body
