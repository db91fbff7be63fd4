"""Other dual-arm robots from example-robot-data, on a planar root joint: PR2 and Baxter.

Their URDFs have fixed bases; :func:`~dualmm.robots.loading.load_robot` adds the planar root, and the joints
that take no part in carrying the object (head, laser, gripper fingers) are locked.
"""

from __future__ import annotations

import re

from ..model.robot import Robot
from ..model.urdf import read_urdf
from .bundled import EXAMPLE_ROBOTS, example_robot_urdf
from .loading import load_robot

__all__ = ["load_example_robot"]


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
