"""The carried object's twist: how far tool 2 is turned about the segment relative to tool 1.

With u = (p2 − p1)/d the direction of the segment from tool 1 to tool 2 and a1, a2 one axis of
each tool frame (the x axis, out of the gripper, by default), project both axes on the plane
perpendicular to the segment, w_i = (I − u uᵀ) a_i. The twist is the signed angle from w1 to w2,
positive counter-clockwise about u::

    τ = atan2(u · (w1 × w2), w1 · w2) = atan2(S, C),
    S = u · (a1 × a2),   C = a1 · a2 − (u · a1)(u · a2),      S² + C² = |w1|² |w2|².

It is what a rigidly grasped object feels as torsion: τ − τ(0) is the relative rotation of the two
grasps about the object's axis (the twist component of R1ᵀR2 for small bending). It needs no
reference axis, so it is defined everywhere except on its **singular set**: the tools coincide
(d → 0) or one tool's axis lies along the segment (|w_i| = sin∠(a_i, u) → 0), where the angle of
that tool about the segment is undefined; there a grasp along the segment should use the tool's
y or z axis (``axis=``). τ is an angle row: differences wrap to (−π, π].

Jacobian, with δa_i = δϑ_i × a_i (δϑ_i the tool's world rotation, J_ω,i v) and δu = (I − u uᵀ) δr/d::

    ∂S/∂ϑ1 = (u·a1) a2 − (a1·a2) u        ∂S/∂ϑ2 = (a1·a2) u − (u·a2) a1        ∂S/∂u = a1 × a2
    ∂C/∂ϑ1 = a1 × a2 − (u·a2)(a1 × u)     ∂C/∂ϑ2 = a2 × a1 − (u·a1)(a2 × u)     ∂C/∂u = −(u·a2) a1 − (u·a1) a2
    dτ = (C dS − S dC) / (S² + C²)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..kinematics.configuration import Configuration
from ._grasp_geometry import ToolAxis, check_tool_axis, raise_if_singular_grasp
from ._grasp_kernels import twist_into
from .task import Task

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["ObjectTwistTask"]


class ObjectTwistTask(Task):
    """τ (1,) [rad], the twist of tool 2 relative to tool 1 about the segment between them, and J (1, nv).

    Stack it with the formation (``TaskStack([FormationTask(robot), ObjectTwistTask(robot)])``) to
    hold the grasp's torsion while the paper's h = [c, d, θ, φ] is tracked (rank 7 on the 4-DOF
    youBot). See the module docstring for the definition and its singular set.

    Args:
        robot: the robot (kept for reference: the task reads the tools from the configuration).
        axis: the tool axis whose rotation about the segment is measured, ``"x"`` (out of the
            gripper, default), ``"y"`` or ``"z"``.

    Raises:
        InvalidParameterError: an unknown axis.
    """

    def __init__(self, robot: Robot, axis: ToolAxis = "x") -> None:
        super().__init__(("twist",), ("rad",), (0,))
        self.robot = robot
        self.axis = axis
        self._column = check_tool_axis(axis)

    def compute(
        self, configuration: Configuration
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(τ (1,), J (1, nv)) at ``configuration``.

        Raises:
            SingularGraspError: d → 0, or a tool axis along the segment (sine < SINGULAR_SINE).
        """  # one kernel, the compiled loop's too (dualmm.tasks._grasp_kernels.twist_into)
        h, J = np.empty(1), np.empty((1, configuration.J_tools.shape[2]))
        code, value = twist_into(
            configuration.p_tools, configuration.R_tools, configuration.J_tools, self._column, h, J
        )
        self.raise_if_singular(code, value)
        return h, J

    def raise_if_singular(self, code: int, value: float) -> None:
        """Raise the error of :meth:`compute` for its kernel's (code, value); nothing for 0.

        Raises:
            SingularGraspError: ``code`` is one of the twist's singular sets.
        """
        raise_if_singular_grasp(code, value, "object's twist", self.axis)

    def __repr__(self) -> str:
        return f"ObjectTwistTask(robot={self.robot.name!r}, axis={self.axis!r})"
