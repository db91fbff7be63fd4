"""What a robot was built from, recorded so that it can be rebuilt anywhere: :class:`RobotSpec`.

A run's ``result.npz`` stores ``robot.spec.to_json()`` as ``parameters["robot"]``;
:func:`dualmm.robots.loading.load_robot_from_spec` (also ``Robot.from_spec``) rebuilds the same model from
it after the install moved: a bundled robot by name, any other by the URDF text it carries.

JSON form (every key always present)::

    {"name": "youbot_dual", "source": "youbot" | "youbot5" | "pr2" | "baxter" | "urdf",
     "urdf": "/path/it/was/loaded/from.urdf", "urdf_sha256": "…", "urdf_text": "…" | null,
     "tools": ["arm1_tool", "arm2_tool"],
     "tool_frames": [{"name": "arm1_tool", "parent": "arm_link_5", "offset": [0, 0, 0.0875]}, …],
     "locks": {"arm_joint_5": 2.9234, …},                     # [rad] or [m]
     "base": {"kind": "mecanum", "wheel_radius": …, "half_length": …, "half_width": …,
              "wheel_speed_limit": …} | {"kind": "omni"} | {"kind": "none"},
     "platform_speed_limits": [0.8, 0.8, 1.2], "default_speed_limit": 3.14…,
     "package_dirs": ["/abs/dir", …], "visuals": true,
     "home": {"method": "youbot" | "youbot5" | "given" | "well-conditioned", "sigma_min": 0.37,
              "given": ["arm_joint_1"], "joints": {"arm_joint_1": 2.95, …}}}
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..errors import URDFError

__all__ = ["BASE_KINDS", "SOURCES", "RobotSpec", "ToolFrame"]

BASE_KINDS = ("mecanum", "omni", "none")
"""Platform kinds: four mecanum wheels (wheel speeds and their limit), an omnidirectional platform
without a wheel model (platform speed limits only), none (a fixed base: platform speed limits 0)."""

SOURCES = ("youbot", "youbot5", "pr2", "baxter", "urdf")
"""Where a robot's URDF comes from: a bundled robot (recognised by content) or a user's file."""

BaseKind = Literal["mecanum", "omni", "none"]


@dataclass(frozen=True)
class ToolFrame:
    """A tool frame added to the model: the point ``offset`` [m] in the frame of ``parent`` (a link
    or any frame of the URDF), with the parent's orientation (a Pinocchio ``OP_FRAME``)."""

    name: str
    parent: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "parent": self.parent, "offset": list(self.offset)}


@dataclass(frozen=True)
class RobotSpec:
    """The inputs of :func:`~dualmm.robots.loading.load_robot` that built a robot, and the home it chose."""

    name: str
    source: str
    urdf: str
    urdf_sha256: str
    urdf_text: str | None
    tools: tuple[str, str]
    tool_frames: tuple[ToolFrame, ...] = ()
    locks: Mapping[str, float] = field(default_factory=dict)
    base: Mapping[str, Any] = field(default_factory=lambda: {"kind": "omni"})
    platform_speed_limits: tuple[float, float, float] = (0.5, 0.5, 1.0)
    default_speed_limit: float = math.pi
    package_dirs: tuple[str, ...] = ()
    visuals: bool = True
    home: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The JSON-ready dict stored in ``Result.parameters["robot"]``."""
        return {
            "name": self.name,
            "source": self.source,
            "urdf": self.urdf,
            "urdf_sha256": self.urdf_sha256,
            "urdf_text": self.urdf_text,
            "tools": list(self.tools),
            "tool_frames": [tool.to_json() for tool in self.tool_frames],
            "locks": {name: float(value) for name, value in self.locks.items()},
            "base": dict(self.base),
            "platform_speed_limits": [float(x) for x in self.platform_speed_limits],
            "default_speed_limit": float(self.default_speed_limit),
            "package_dirs": list(self.package_dirs),
            "visuals": bool(self.visuals),
            "home": dict(self.home),
        }

    @classmethod
    def from_json(cls, record: Any) -> RobotSpec:
        """Check and read a dict written by :meth:`to_json`.

        Raises:
            URDFError: a missing key or a value of the wrong type (the message names the key).
        """
        if not isinstance(record, Mapping):
            raise URDFError(f"robot record must be a mapping; got {type(record).__name__}")
        source = _get(record, "source", str)
        if source not in SOURCES:
            raise URDFError(f"robot record: source must be one of {', '.join(SOURCES)}; got {source!r}")
        text = record.get("urdf_text")
        if source == "urdf" and not isinstance(text, str):
            raise URDFError("robot record: a robot of source 'urdf' must carry urdf_text (a string)")
        tools = _get(record, "tools", list)
        if len(tools) != 2 or not all(isinstance(t, str) for t in tools):
            raise URDFError(f"robot record: tools must be two frame names; got {tools!r}")
        frames = []
        for item in _get(record, "tool_frames", list):
            if not isinstance(item, Mapping):
                raise URDFError(f"robot record: tool_frames entries must be mappings; got {item!r}")
            frames.append(
                ToolFrame(
                    _get(item, "name", str),
                    _get(item, "parent", str),
                    _vector(item.get("offset"), 3, "tool_frames.offset"),
                )
            )
        base = _get(record, "base", Mapping)
        if base.get("kind") not in BASE_KINDS:
            raise URDFError(
                f"robot record: base.kind must be one of {', '.join(BASE_KINDS)}; got {base.get('kind')!r}"
            )
        locks = _get(record, "locks", Mapping)
        if not all(isinstance(k, str) and _is_number(v) for k, v in locks.items()):
            raise URDFError(f"robot record: locks must map joint names to numbers; got {locks!r}")
        home = _get(record, "home", Mapping)
        joints = home.get("joints", {})
        if not isinstance(joints, Mapping) or not all(_is_number(v) for v in joints.values()):
            raise URDFError(f"robot record: home.joints must map joint names to numbers; got {joints!r}")
        dirs = _get(record, "package_dirs", list)
        if not all(isinstance(d, str) for d in dirs):
            raise URDFError(f"robot record: package_dirs must be strings; got {dirs!r}")
        limits = _vector(record.get("platform_speed_limits"), 3, "platform_speed_limits")
        return cls(
            name=_get(record, "name", str),
            source=source,
            urdf=_get(record, "urdf", str),
            urdf_sha256=_get(record, "urdf_sha256", str),
            urdf_text=text if isinstance(text, str) else None,
            tools=(tools[0], tools[1]),
            tool_frames=tuple(frames),
            locks={k: float(v) for k, v in locks.items()},
            base=dict(base),
            platform_speed_limits=limits,
            default_speed_limit=float(_get(record, "default_speed_limit", (int, float))),
            package_dirs=tuple(dirs),
            visuals=bool(_get(record, "visuals", bool)),
            home=dict(home),
        )


def _get(record: Mapping[str, Any], key: str, kind: Any) -> Any:
    if key not in record:
        raise URDFError(f"robot record: missing key {key!r}")
    value = record[key]
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        raise URDFError(f"robot record: {key} has the wrong type ({type(value).__name__}): {value!r}")
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _vector(value: Any, n: int, key: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != n or not all(_is_number(x) for x in value):
        raise URDFError(f"robot record: {key} must be {n} finite numbers; got {value!r}")
    array = np.asarray(value, dtype=np.float64)
    return (float(array[0]), float(array[1]), float(array[2]))
