"""The robots dualmm knows by name: the bundled youBot URDFs (shipped in ``dualmm/robots/``) and
the dual-arm robots of example-robot-data (PR2, Baxter), with their tools, locks and homes.

Data only: :func:`dualmm.robots.loading.load_robot` reads it, and
:func:`dualmm.robots.examples.load_example_robot` loads an example robot by name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ..core.checks import choice
from ..errors import URDFError

__all__ = [
    "BUNDLED_ROBOTS",
    "DEFAULT_URDF",
    "EXAMPLE_ROBOTS",
    "TASK_HOMES",
    "YOUBOT5_HOME",
    "YOUBOT5_OBJECT_POSE_HOME",
    "YOUBOT5_URDF",
    "YOUBOT_HOME",
    "ExampleRobot",
    "example_robot_data_share_dirs",
    "example_robot_urdf",
]

DEFAULT_URDF: Path = Path(str(resources.files("dualmm") / "robots" / "youbot_dual.urdf"))
"""The bundled dual-arm youBot, ``robots/youbot_dual.urdf`` (shipped inside the package)."""

YOUBOT_HOME = {"arm1": (math.pi / 2, 1.3, -1.4, -0.4), "arm2": (math.pi / 2, 1.3, -1.4, -0.4)}
"""Home joint angles [rad] of the dual-arm youBot: both arms turned to the platform's left
(q1 = 90°), elbows bent, grippers pitched 29° down. Every joint is ≥ 1.1 rad inside its limits;
the tools are 0.294 m apart (= 2a), 0.367 m left of the platform axis and 0.274 m above the floor,
so the carried object is horizontal and parallel to the platform's x axis."""

YOUBOT5_URDF: Path = Path(str(resources.files("dualmm") / "robots" / "youbot_dual_5dof.urdf"))
"""The bundled dual-arm youBot with the real 5-DOF arms (wrist roll), 13 DOF (DESIGN.md §1b)."""

YOUBOT5_HOME = {
    "arm1": (math.pi / 2, 1.3, -1.4, -0.4, 0.0),
    "arm2": (-math.pi / 2, 1.3, -1.4, -0.4, 0.0),
}
"""Home joint angles [rad] of the 5-DOF youBot: the pitches of :data:`YOUBOT_HOME`, both arms turned
to the platform's left (arm 2 is mounted yawed 180°, so its q1 is −90°), wrists unrolled. The tools
are 0.294 m apart, 0.400 m left of the platform axis, at the same height: the object is horizontal
and parallel to the platform's x axis."""

YOUBOT5_OBJECT_POSE_HOME = {
    "arm1": (math.pi / 2 + 0.1, 1.3, -1.4, -0.4, 0.0),
    "arm2": (-math.pi / 2 - 0.1, 1.3, -1.4, -0.4, 0.0),
}
"""The 5-DOF youBot's start for the object-pose task: :data:`YOUBOT5_HOME` with both shoulder yaws
turned 0.1 rad inwards, so that the arms' planes are not parallel. At :data:`YOUBOT5_HOME` they are,
and that is the task's singular set: both tools then move along the segment only by turning their
shoulder yaw, which turns their relative yaw too, so d cannot change while the grasp holds the
relative rotation (σ_min of the formation in the grasp's null space 5.5e-17). Here it is 0.0128, the
tools 0.214 m apart at the same height, the object horizontal and parallel to the platform's x axis;
on the paper scenario from it min_norm (ideal plant) keeps the tools' relative rotation within 1.3e-6
rad and their relative translation within 1.4e-5 m of the start. (Turned further, 0.15 rad, or
outwards, the null-space motion drives an elbow straight within the 30 s and the grasp drifts by
1e-3 m.)"""

TASK_HOMES: dict[str, dict[str, Mapping[str, Any]]] = {"youbot5": {"object-pose": YOUBOT5_OBJECT_POSE_HOME}}
"""Homes chosen for a named task, by bundled robot (:func:`dualmm.robots.home.task_home`)."""

BUNDLED_ROBOTS: dict[str, tuple[Path, Mapping[str, Any]]] = {
    "youbot": (DEFAULT_URDF, YOUBOT_HOME),
    "youbot5": (YOUBOT5_URDF, YOUBOT5_HOME),
}
"""The URDFs shipped with dualmm by name (``--robot``), with their home configurations; both get the
youBot's mecanum base."""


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


def example_robot_data_share_dirs() -> list[Path]:
    """Folders holding ``example-robot-data/robots`` (for ``package://example-robot-data/...``)."""
    import sys

    candidates = [Path(p) / "cmeel.prefix" / "share" for p in sys.path if p]
    candidates += [Path(sys.prefix) / "share"]
    return [d for d in dict.fromkeys(candidates) if (d / "example-robot-data" / "robots").is_dir()]
