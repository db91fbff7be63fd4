"""The robot's two tools: given by frame name or by (name, parent link, offset), checked, and added to
the Pinocchio model as frames (:func:`dualmm.robots.loading.load_robot`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import as_array
from ..errors import InvalidParameterError, UnknownFrameError, URDFError
from ..model.robot_spec import ToolFrame

__all__ = ["ToolArgument", "add_tool_frames", "tool_arguments"]

ToolArgument = str | ToolFrame | tuple[str, str, npt.ArrayLike]
"""A tool: the name of a frame of the URDF, or (name, parent link, offset [m] in the link's frame)."""


def tool_arguments(tools: Sequence[ToolArgument]) -> list[str | ToolFrame]:
    """The two tools as frame names or :class:`ToolFrame` s: exactly two, different, well formed."""
    if isinstance(tools, (str, bytes)) or not isinstance(tools, Sequence) or len(tools) != 2:
        raise UnknownFrameError(f"tools must give exactly two tool frames (arm 1, arm 2); got {tools!r}")
    parsed: list[str | ToolFrame] = []
    for tool in tools:
        if isinstance(tool, (str, ToolFrame)):
            parsed.append(tool)
        elif isinstance(tool, Sequence) and len(tool) == 3 and all(isinstance(x, str) for x in tool[:2]):
            offset = as_array(f"offset of tool {tool[0]!r}", tool[2], (3,))
            parsed.append(ToolFrame(tool[0], tool[1], (float(offset[0]), float(offset[1]), float(offset[2]))))
        else:
            raise UnknownFrameError(
                f"a tool must be a frame name or (name, parent link, offset [x, y, z] m); got {tool!r}"
            )
    names = [t if isinstance(t, str) else t.name for t in parsed]
    if names[0] == names[1]:
        raise InvalidParameterError(f"the two tools must be different frames; got {names[0]!r} twice")
    return parsed


def add_tool_frames(model: pin.Model, tools: Sequence[str | ToolFrame]) -> tuple[str, str]:
    """Add the tool frames given by parent and offset to ``model`` (in place); the two tool names."""
    for tool in tools:
        if isinstance(tool, str):
            if not model.existFrame(tool):
                raise UnknownFrameError(
                    f"unknown frame {tool!r} for a tool; the model has: "
                    + ", ".join(frame.name for frame in model.frames)
                    + "; or add it as (name, parent link, offset)"
                )
            continue
        if model.existFrame(tool.name):
            raise URDFError(
                f"tool {tool.name!r}: the URDF already has a frame of that name; give the tool by name "
                "alone to use it, or choose another name"
            )
        if not model.existFrame(tool.parent):
            links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
            raise UnknownFrameError(
                f"tool {tool.name!r}: unknown parent link {tool.parent!r}; the model's links are: "
                + ", ".join(links)
            )
        parent_id = int(model.getFrameId(tool.parent))
        parent = model.frames[parent_id]
        placement = parent.placement * pin.SE3(np.eye(3), np.array(tool.offset))
        model.addFrame(
            pin.Frame(tool.name, parent.parentJoint, parent_id, placement, pin.FrameType.OP_FRAME), False
        )
    names = [t if isinstance(t, str) else t.name for t in tools]
    for name in names:
        if model.frames[model.getFrameId(name)].parentJoint == 0:
            raise InvalidParameterError(
                f"tool {name!r} is fixed to the world (no joint moves it, not even the platform's): a tool "
                "must be carried by the robot; give a frame on an arm"
            )
    return names[0], names[1]
