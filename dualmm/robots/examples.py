"""Other dual-arm robots from example-robot-data, on a planar root joint: PR2 and Baxter.

Their URDFs have fixed bases; :func:`~dualmm.robots.loading.load_robot` adds the planar root, and the joints
that take no part in carrying the object (head, laser, gripper fingers) are locked.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..core.checks import choice
from ..errors import URDFError
from ..model.robot import Robot
from ..model.urdf import read_urdf
from .bundled import example_robot_data_share_dirs
from .loading import load_robot

__all__ = ["EXAMPLE_ROBOTS", "example_robot_urdf", "load_example_robot"]


@dataclass(frozen=True)
class ExampleRobot:
    """Where an example-robot-data robot lives and how dualmm uses it."""

    urdf: str  # relative to example-robot-data/robots
    tools: tuple[str, str]
    locked: str  # regular expression of the joints to lock
    home: Mapping[str, float] = field(default_factory=dict)  # [rad]; joints not named: 0


EXAMPLE_ROBOTS = {
    "pr2": ExampleRobot(
        "pr2_description/urdf/pr2.urdf",
        ("l_gripper_tool_frame", "r_gripper_tool_frame"),
        r"head_.*|laser_.*|torso_lift_joint|._gripper_.*",
        # arms in front, elbows and wrists at mid-range (elbow −2.3213…0, wrist −2.094…0 rad)
        {
            f"{side}_{joint}": value
            for side in "lr"
            for joint, value in (("elbow_flex_joint", -1.16065), ("wrist_flex_joint", -1.047))
        },
    ),
    "baxter": ExampleRobot(
        "baxter_description/urdf/baxter.urdf",
        ("left_gripper", "right_gripper"),
        r"head_.*|._gripper_._finger_joint",
    ),
}
"""The supported example robots: PR2 (two 7-DOF arms, torso locked) and Baxter (two 7-DOF arms)."""


def example_robot_urdf(name: str) -> Path:
    """Path of the URDF of example robot ``name`` ("pr2" or "baxter").

    Raises:
        InvalidParameterError: an unknown name. URDFError: example-robot-data not installed.
    """
    entry = EXAMPLE_ROBOTS[choice("name", name, EXAMPLE_ROBOTS)]
    for share in example_robot_data_share_dirs():
        path = share / "example-robot-data" / "robots" / entry.urdf
        if path.is_file():
            return path
    raise URDFError(
        f"{entry.urdf} not found: install the 'example-robot-data' package (pip install example-robot-data)"
    )


def load_example_robot(name: str) -> Robot:
    """Load PR2 or Baxter with a planar root, its two gripper tool frames, the rest locked at 0,
    and its home: arms in front (every arm joint 0, PR2's elbows and wrists at mid-range)."""
    path = example_robot_urdf(name)
    entry = EXAMPLE_ROBOTS[name]
    movable = [
        str(joint.get("name"))
        for joint in read_urdf(path).root.findall("joint")
        if joint.get("type") in ("revolute", "continuous", "prismatic")
    ]
    locked = [joint for joint in movable if re.fullmatch(entry.locked, joint)]
    home = {joint: entry.home.get(joint, 0.0) for joint in movable if joint not in locked}
    return load_robot(path, tools=entry.tools, locked_joints=locked, home=home)
