"""Write tests/data/youbot_description/: a stand-in for the real KUKA youBot dual-arm description.

``robots/youbot_dual_arm.urdf`` has the shape of ``xacro robots/youbot_dual_arm.urdf.xacro`` of
youbot_description (a2s-institute/youbot_description): a fixed base (base_footprint), eight
continuous caster and wheel joints, two 5-joint arms with their zeros at the mechanical stops
(figures of ``urdf/youbot_arm/arm.urdf.xacro`` and ``limits.urdf.xacro``), arm 2 mounted yawed
180° (``rpy="0 0 3.1415"`` as the xacro writes it) and written before arm 1, two grippers with
prismatic fingers, a laser, ``package://youbot_description/meshes/...`` meshes and no tool frame.
The meshes under ``meshes/`` are one-triangle Collada files: enough for Pinocchio to load them.

Run ``python tests/data/make_youbot_dual_arm.py`` to rewrite the files.
"""

from __future__ import annotations

import math
from pathlib import Path

ROOT = Path(__file__).parent / "youbot_description"
DEG = math.pi / 180

# (joint, origin xyz, origin rpy, axis, lower, upper) of urdf/youbot_arm/arm.urdf.xacro
ARM = [
    ("joint_1", (0.024, 0, 0.096), (0, 0, 170 * DEG), (0, 0, -1), 0.0, (169 + 169) * DEG),
    ("joint_2", (0.033, 0, 0.019), (0, -65 * DEG, 0), (0, 1, 0), 0.0, (90 + 65) * DEG),
    ("joint_3", (0, 0, 0.155), (0, 146 * DEG, 0), (0, 1, 0), -(146 + 151) * DEG, 0.0),
    ("joint_4", (0, 0, 0.135), (0, -102.5 * DEG, 0), (0, 1, 0), 0.0, (102.5 + 102.5) * DEG),
    ("joint_5", (-0.002, 0, 0.130), (0, 0, 167.5 * DEG), (0, 0, -1), 0.0, (167.5 + 167.5) * DEG),
]
FINGER_LIMIT = 0.0115

MESH = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="m"><mesh>
    <source id="p"><float_array id="a" count="9">0 0 0 0.02 0 0 0 0.02 0</float_array>
      <technique_common><accessor source="#a" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#m"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def _v(values: tuple[float, ...]) -> str:
    return " ".join(f"{x:.10g}" for x in values)


def _link(name: str, mesh: str | None) -> str:
    geometry = ""
    if mesh is not None:
        geometry = (
            f'\n    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry>'
            f'<mesh filename="package://youbot_description/meshes/{mesh}.dae"/></geometry></visual>'
            f'\n    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry>'
            f'<mesh filename="package://youbot_description/meshes/{mesh}_convex.dae"/></geometry></collision>'
        )
    inertial = (
        '<inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
    )
    return f'  <link name="{name}">\n    {inertial}</inertial>{geometry}\n  </link>\n'


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=None, limits=None, speed=None):
    text = f'  <joint name="{name}" type="{kind}">\n    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n'
    text += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    if axis is not None:
        text += f'    <axis xyz="{_v(axis)}"/>\n'
    if limits is not None:
        lower, upper = limits
        text += (
            f'    <limit effort="9.5" velocity="{speed:.10g}" lower="{lower:.10g}" upper="{upper:.10g}"/>\n'
        )
    elif speed is not None:
        text += f'    <limit effort="30" velocity="{speed:.10g}"/>\n'
    return text + "  </joint>\n"


def _arm(name: str, xyz: tuple[float, ...], rpy: tuple[float, ...]) -> str:
    text = _joint(f"{name}_joint_0", "fixed", "base_link", f"{name}_link_0", xyz, rpy)
    text += _link(f"{name}_link_0", "youbot_arm/arm0")
    for i, (joint, origin, orientation, axis, lower, upper) in enumerate(ARM, start=1):
        text += _joint(
            f"{name}_{joint}",
            "revolute",
            f"{name}_link_{i - 1}",
            f"{name}_link_{i}",
            origin,
            orientation,
            axis,
            (lower, upper),
            math.pi / 2,
        )
        text += _link(f"{name}_link_{i}", f"youbot_arm/arm{i}")
    return text


def _gripper(name: str, parent: str) -> str:
    text = _joint(f"{name}_palm_joint", "fixed", parent, f"{name}_palm_link")
    text += _link(f"{name}_palm_link", "youbot_gripper/palm")
    for side, y, yaw in (("l", 0.008, math.pi), ("r", -0.008, 0.0)):
        text += _joint(
            f"{name}_finger_joint_{side}",
            "prismatic",
            f"{name}_palm_link",
            f"{name}_finger_link_{side}",
            (0.004, y, 0.046),
            (0, 0, yaw),
            (0, -1, 0),
            (0.0, FINGER_LIMIT),
            0.1,
        )
        text += _link(f"{name}_finger_link_{side}", "youbot_gripper/finger")
    return text


def urdf() -> str:
    text = '<?xml version="1.0" ?>\n'
    text += "<!-- expanded from robots/youbot_dual_arm.urdf.xacro (youbot_description) -->\n"
    text += '<robot name="youbot">\n'
    text += _link("base_footprint", None)
    text += _joint("base_footprint_joint", "fixed", "base_footprint", "base_link")
    text += _link("base_link", "youbot_base/base")
    for corner, x, y in (("fl", 1, 1), ("fr", 1, -1), ("bl", -1, 1), ("br", -1, -1)):
        text += _joint(
            f"caster_joint_{corner}",
            "continuous",
            "base_link",
            f"caster_link_{corner}",
            (0.228 * x, 0.158 * y, -0.034),
            axis=(0, 0, 1),
            speed=10.0,
        )
        text += _link(f"caster_link_{corner}", None)
        text += _joint(
            f"wheel_joint_{corner}",
            "continuous",
            f"caster_link_{corner}",
            f"wheel_link_{corner}",
            axis=(0, 1, 0),
            speed=10.0,
        )
        text += _link(f"wheel_link_{corner}", None)
    text += _joint("plate_joint", "fixed", "base_link", "plate_link", (-0.159, 0, 0.046))
    text += _link("plate_link", "youbot_plate/plate")
    text += _arm("arm_2", (-0.123, 0, 0.046), (0, 0, 3.1415))  # arm 2 first, as in the expanded file
    text += _gripper("gripper_2", "arm_2_link_5")
    text += _arm("arm", (0.123, 0, 0.046), (0, 0, 0))
    text += _gripper("gripper", "arm_link_5")
    text += _joint("base_laser_front_joint", "fixed", "base_link", "base_laser_front_link", (0.3, 0, -0.03))
    text += _link("base_laser_front_link", None)
    return text + "</robot>\n"


def main() -> None:
    (ROOT / "robots").mkdir(parents=True, exist_ok=True)
    text = urdf()
    (ROOT / "robots" / "youbot_dual_arm.urdf").write_text(text)
    for mesh in sorted(
        {line.split("meshes/")[1].split('"')[0] for line in text.splitlines() if "meshes/" in line}
    ):
        path = ROOT / "meshes" / mesh
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(MESH)


if __name__ == "__main__":
    main()
