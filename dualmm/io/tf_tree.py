"""The link tree of a URDF as tf publishes it: parent link → child link, from Pinocchio's placements.

What robot_state_publisher would publish for a run's q, computed by dualmm's own model (its locks
and added tool frames included): the root link in ``odom`` (the planar joint's pose, REP 105), every
link moved by a joint of the model relative to its parent link (``/tf``), and the links fixed to
their parent — fixed joints, and joints locked in the model — with the tool frames dualmm added
(``/tf_static``). Links above a planar root joint of the URDF are left out (``odom`` replaces them).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["MOVABLE_TYPES", "ODOM_FRAME", "LinkTree"]

ODOM_FRAME = "odom"
"""The world frame of a run (REP 105)."""

MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
"""URDF joint types that move a link relative to its parent (one DOF below the planar root)."""


class LinkTree:
    """The URDF ``description``'s link tree for ``robot`` (the module docstring).

    Attributes:
        root: the root link (the planar joint's child, else the URDF's root link).
        moving_pairs: (parent, child) frames whose transform follows q, ``odom`` → root first.
        static_pairs: (parent, child) links fixed to their parent.
        tool_frames: (parent link, tool, placement) of the tool frames dualmm added to the model.
    """

    def __init__(self, description: str, robot: Robot) -> None:
        self.model = robot.model
        self.data = robot.model.createData()
        root = ET.fromstring(description)
        links = {link.get("name", "") for link in root.findall("link")}
        joints = []
        for joint in root.findall("joint"):
            parent_element, child_element = joint.find("parent"), joint.find("child")
            if parent_element is None or child_element is None:
                continue
            joints.append(
                (
                    joint.get("name", ""),
                    joint.get("type", ""),
                    parent_element.get("link", ""),
                    child_element.get("link", ""),
                )
            )
        planar = [j for j in joints if j[1] == "planar"]
        children = {child for _, _, _, child in joints}
        if planar:
            self.root = planar[0][3]
            above = {planar[0][2]}
        else:
            roots = sorted(links - children)
            self.root = roots[0] if roots else ""
            above = set()
        moving_joints = set(robot.model.names)
        self.moving_pairs: list[tuple[str, str]] = [(ODOM_FRAME, self.root)]
        self.static_pairs: list[tuple[str, str]] = []
        for name, kind, parent, child in joints:
            if kind == "planar" or parent in above or not self.model.existBodyName(child):
                continue
            if kind in MOVABLE_TYPES and name in moving_joints:
                self.moving_pairs.append((parent, child))
            else:
                self.static_pairs.append((parent, child))
        self.tool_frames: list[tuple[str, str, pin.SE3]] = []
        spec_frames = {} if robot.spec is None else {f.name: f for f in robot.spec.tool_frames}
        for tool in robot.tools:
            frame = spec_frames.get(tool)
            if frame is None:
                continue  # a link of the URDF: already in the tree
            if frame.parent in links:
                self.tool_frames.append((frame.parent, tool, pin.SE3(np.eye(3), np.asarray(frame.offset))))
            else:
                self.moving_pairs.append((ODOM_FRAME, tool))

    def placements(self, q: npt.NDArray[np.float64]) -> Any:
        """Pinocchio's data with every frame placed (``oMf``, world = ``odom``) at q (nq,)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=np.float64))
        return self.data

    def _placement(self, data: Any, frame: str) -> pin.SE3:
        if frame == ODOM_FRAME:
            return pin.SE3.Identity()
        return data.oMf[self.model.getFrameId(frame)]

    def _relative(self, data: Any, pairs: Sequence[tuple[str, str]]) -> list[tuple[str, str, pin.SE3]]:
        return [
            (parent, child, self._placement(data, parent).actInv(self._placement(data, child)))
            for parent, child in pairs
        ]

    def moving(self, data: Any) -> list[tuple[str, str, pin.SE3]]:
        """(parent, child, child's placement in parent) of the moving pairs, from ``placements``."""
        return self._relative(data, self.moving_pairs)

    def static(self, data: Any) -> list[tuple[str, str, pin.SE3]]:
        """The same for the fixed links, then the tool frames."""
        return self._relative(data, self.static_pairs) + self.tool_frames
