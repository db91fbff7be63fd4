"""Geometry shared by the grasp tasks (object twist, relative orientation, object pose).

Tool frame convention (DESIGN.md §3b): on every bundled robot the tool frame's **x axis points out
of the gripper** (from the wrist through the tool point); y is the finger-opening direction on the
5-DOF youBot and PR2, the wrist-pitch axis on the 4-DOF youBot; z = x × y.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..core.checks import choice
from ..errors import SingularGraspError
from ._formation_kernels import SINGULAR_DISTANCE, SINGULAR_SINE
from ._grasp_kernels import (
    GRASP_HALF_TURN,
    GRASP_OK,
    GRASP_ROLL_ALONG,
    GRASP_TOO_CLOSE,
    GRASP_TOOL1_ALONG,
    GRASP_TOOL2_ALONG,
    GRASP_VERTICAL,
    SINGULAR_ANGLE,
)

__all__ = ["TOOL_AXES", "ToolAxis", "check_tool_axis", "raise_if_singular_grasp"]

ToolAxis = Literal["x", "y", "z"]
TOOL_AXES: tuple[ToolAxis, ...] = ("x", "y", "z")
"""Names of the tool frame's axes; ``"x"`` points out of the gripper."""


def check_tool_axis(axis: str) -> int:
    """The column of the tool rotation holding ``axis`` (``"x"`` → 0).

    Raises:
        InvalidParameterError: not one of :data:`TOOL_AXES`.
    """
    return TOOL_AXES.index(choice("axis", axis, TOOL_AXES))  # type: ignore[arg-type]


def raise_if_singular_grasp(code: int, value: float, task: str, axis: str = "x") -> None:
    """Raise the :class:`SingularGraspError` of a grasp kernel's code (:mod:`dualmm.tasks._grasp_kernels`)
    for ``task`` (its name in the message, e.g. ``"object's twist"``) measured with tool ``axis``;
    nothing for GRASP_OK.

    Raises:
        SingularGraspError: the code of a singular set, with the value that failed its test.
    """
    if code == GRASP_OK:
        return
    if code == GRASP_TOO_CLOSE:
        message = (
            f"the tools are {value:.3g} m apart (< {SINGULAR_DISTANCE} m): the {task} is undefined "
            "without a segment between them"
        )
    elif code in (GRASP_TOOL1_ALONG, GRASP_TOOL2_ALONG):
        message = (
            f"tool {code - GRASP_TOOL1_ALONG + 1}'s {axis} axis lies along the segment between the tools "
            f"(sine {value:.3g} < {SINGULAR_SINE}): its rotation about the segment is undefined; "
            "measure the twist with another tool axis (axis='y' or 'z')"
        )
    elif code == GRASP_VERTICAL:
        message = (
            f"the object is vertical (sine to the z axis {value:.3g} < {SINGULAR_SINE}): its "
            "roll about the segment has no horizontal reference"
        )
    elif code == GRASP_ROLL_ALONG:
        message = (
            f"tool 1's {axis} axis lies along the segment between the tools (sine {value:.3g} "
            f"< {SINGULAR_SINE}): the object's roll is undefined; use another tool axis (axis='y' or 'z')"
        )
    elif code == GRASP_HALF_TURN:
        message = (
            f"the tools' relative rotation is {value:.9g} rad from the reference grasp, within "
            f"{SINGULAR_ANGLE} rad of a half turn: the rotation vector's axis is undefined there "
            "(the log map's cut); take the reference nearer the grasp (RelativeOrientationTask.at)"
        )
    else:
        message = (
            f"tool 2 is {np.degrees(np.arccos(np.clip(value, -1.0, 1.0))):.1f}° from its reference "
            "direction in tool 1's frame (≥ 90°): t_a, t_b and d no longer determine the relative "
            "translation"
        )
    raise SingularGraspError(message)
