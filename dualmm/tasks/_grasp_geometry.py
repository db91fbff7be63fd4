"""Geometry shared by the grasp tasks (object twist, relative orientation, object pose).

Tool frame convention (DESIGN.md §3b): on every bundled robot the tool frame's **x axis points out
of the gripper** (from the wrist through the tool point); y is the finger-opening direction on the
5-DOF youBot and PR2, the wrist-pitch axis on the 4-DOF youBot; z = x × y.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from ..core.checks import choice
from ..errors import SingularGraspError
from ..kinematics.configuration import Configuration
from ._formation_kernels import SINGULAR_DISTANCE

__all__ = ["TOOL_AXES", "ToolAxis", "check_tool_axis", "cross_matrix", "segment"]

ToolAxis = Literal["x", "y", "z"]
TOOL_AXES: tuple[ToolAxis, ...] = ("x", "y", "z")
"""Names of the tool frame's axes; ``"x"`` points out of the gripper."""


def check_tool_axis(axis: str) -> int:
    """The column of the tool rotation holding ``axis`` (``"x"`` → 0).

    Raises:
        InvalidParameterError: not one of :data:`TOOL_AXES`.
    """
    return TOOL_AXES.index(choice("axis", axis, TOOL_AXES))  # type: ignore[arg-type]


def cross_matrix(vector: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """[v]× (3, 3), the matrix of v × ·."""
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def segment(
    configuration: Configuration, task: str
) -> tuple[npt.NDArray[np.float64], float, npt.NDArray[np.float64]]:
    """(r (3,), d, u (3,)): the segment r = p2 − p1 from tool 1 to tool 2 (world) [m], its length
    d [m] and direction u = r / d.

    Raises:
        SingularGraspError: d < SINGULAR_DISTANCE (the tools coincide).
    """
    r = configuration.p_tools[1] - configuration.p_tools[0]
    d = float(np.linalg.norm(r))
    if d < SINGULAR_DISTANCE:
        raise SingularGraspError(
            f"the tools are {d:.3g} m apart (< {SINGULAR_DISTANCE} m): the {task} is undefined "
            "without a segment between them"
        )
    return r, d, r / d
