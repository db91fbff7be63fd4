"""The carried object's pose seen from both grasps: the six rows the formation leaves free.

The formation h = [c, d, θ, φ] (Eq. (2)–(4)) places the two tool points: the object's absolute
position c and its axis (θ, φ) and length d. A rigid object held in two rigid grasps has six more
coordinates, the tools' rotations, and this task gives them as

    g = [β, ρ_x, ρ_y, ρ_z, t_a, t_b]

- β [rad], the object's **roll** about its segment, read at grasp 1: the angle of tool 1's axis
  a1 (x, out of the gripper, by default) about u = (p2 − p1)/d, from the horizontal
  e_h = (ẑ × u)/|ẑ × u| towards e_up = u × e_h: β = atan2(a1·e_up, a1·e_h). With (θ, φ) it is the
  object's absolute orientation.
- ρ (3,) [rad], the tools' **relative rotation** about the reference grasp,
  log(R_refᵀ R1ᵀ R2) (:mod:`dualmm.tasks.relative_orientation_task`).
- t_a, t_b [m], the **relative translation** t = R1ᵀ(p2 − p1) of tool 2 in tool 1's frame, across
  its reference direction s0: t_a = b1·t, t_b = b2·t with (s0, b1, b2) orthonormal. With d = |t|
  (the formation's) they are the relative translation.

So ``TaskStack([FormationTask(robot), ObjectPoseTask.at(configuration)])`` (12 rows) is the full
pose of both tools: absolute position c, absolute orientation (θ, φ, β), relative pose (t from
d, t_a, t_b; R1ᵀR2 from ρ). It needs 12 DOF with the wrist roll: the 5-DOF youBot (13 DOF), PR2;
the 4-DOF youBot (11 DOF) has a rank-deficient stack (use :class:`ObjectTwistTask` there).
Holding g at 0 keeps the grasp: the relative pose stays that of the reference.

**Singular set** (refused, :class:`~dualmm.errors.SingularGraspError`): d → 0; tool 1's axis along
the segment (β undefined); the object vertical (e_h undefined, as the formation's spherical
angles); ‖ρ‖ → π; the segment turned a quarter turn from s0 in tool 1's frame (s0·t ≤ 0, where
(d, t_a, t_b) stop determining t).

Jacobians, with δϑ_i the tools' world rotations (J_ω,i v), δr = (J_v,2 − J_v,1) v, n² = a² + b²,
a = a1·e_h, b = a1·e_up, and the frame (u, e_h, e_up) turning at Ω = φ̇ ẑ − θ̇ e_h::

    g_β = (a (a1 × e_up) − b (a1 × e_h)) / n²,        dβ = g_β · (δϑ1 − Ω),
    Ω · g_β = k · δr,   k = ((ẑ·g_β)/cos θ · e_h − (e_h·g_β) e_up) / d,
    ṫ = R1ᵀ (ṙ + [r]× ω1)    (d/dt R1ᵀ = −R1ᵀ[ω1]×).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.checks import as_array
from ..errors import InvalidArrayError
from ..kinematics.configuration import Configuration
from ._grasp_geometry import ToolAxis, check_tool_axis, raise_if_singular_grasp
from ._grasp_kernels import object_pose_into
from .relative_orientation_task import RELATIVE_ORIENTATION_LABELS, RelativeOrientationTask
from .task import Task

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["OBJECT_POSE_LABELS", "OBJECT_POSE_UNITS", "ObjectPoseTask"]

OBJECT_POSE_LABELS = ("roll", *RELATIVE_ORIENTATION_LABELS, "t_a", "t_b")
"""Names of the rows of g."""

OBJECT_POSE_UNITS = ("rad", "rad", "rad", "rad", "m", "m")
"""Units of the rows of g."""


class ObjectPoseTask(Task):
    """g = [β, ρ (3), t_a, t_b] (6,) [rad, rad, m] and J (6, nv): the object's pose beyond the formation.

    Stack after :class:`~dualmm.tasks.FormationTask`; see the module docstring.

    Args:
        robot: the robot (kept for reference: the task reads the tools from the configuration).
        relative_rotation: R_ref (3, 3), the grasps' relative rotation R1ᵀR2 where ρ = 0.
        segment_direction: s0 (3,), the reference direction of tool 2 from tool 1 in tool 1's frame
            (normalised here), where t_a = t_b = 0.
        axis: tool 1's axis whose angle about the segment is the roll, ``"x"`` (out of the
            gripper, default), ``"y"`` or ``"z"``.

    Raises:
        InvalidArrayError: R_ref not a rotation matrix, s0 not a finite non-zero (3,) vector.
        InvalidParameterError: an unknown axis.
    """

    def __init__(
        self,
        robot: Robot,
        relative_rotation: npt.ArrayLike,
        segment_direction: npt.ArrayLike,
        axis: ToolAxis = "x",
    ) -> None:
        super().__init__(OBJECT_POSE_LABELS, OBJECT_POSE_UNITS, (0,))
        self.robot = robot
        self.axis = axis
        self._column = check_tool_axis(axis)
        self.relative_orientation = RelativeOrientationTask(robot, relative_rotation)
        s0 = as_array("segment_direction", segment_direction, (3,))
        norm = float(np.linalg.norm(s0))
        if norm == 0.0:
            raise InvalidArrayError("segment_direction must be a non-zero (3,) vector; got (0, 0, 0)")
        s0 = s0 / norm
        helper = np.eye(3)[int(np.argmin(np.abs(s0)))]  # the coordinate axis least along s0
        b1 = np.cross(s0, helper)
        b1 /= np.linalg.norm(b1)
        self.segment_direction = s0
        self.across = np.stack([b1, np.cross(s0, b1)])  # (2, 3): b1, b2 in tool 1's frame
        for array in (self.segment_direction, self.across):
            array.setflags(write=False)

    @classmethod
    def at(cls, configuration: Configuration, axis: ToolAxis = "x") -> ObjectPoseTask:
        """The task whose reference is the grasp at ``configuration`` (ρ = t_a = t_b = 0 there)."""
        (R1, R2), (p1, p2) = configuration.R_tools, configuration.p_tools
        return cls(configuration.robot, R1.T @ R2, R1.T @ (p2 - p1), axis)

    def compute(
        self, configuration: Configuration
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(g (6,), J (6, nv)) at ``configuration``.

        Raises:
            SingularGraspError: on the singular set of the module docstring.
        """
        h, J = np.empty(6), np.empty((6, configuration.J_tools.shape[2]))
        code, value = object_pose_into(
            configuration.p_tools, configuration.R_tools, configuration.J_tools, self._column,
            self.relative_orientation.reference, self.segment_direction, self.across, h, J,
        )  # fmt: skip
        self.raise_if_singular(code, value)
        return h, J

    def raise_if_singular(self, code: int, value: float) -> None:
        """Raise the error of :meth:`compute` for its kernel's (code, value); nothing for 0.

        Raises:
            SingularGraspError: ``code`` is one of the pose's singular sets.
        """
        raise_if_singular_grasp(code, value, "object's pose", self.axis)

    def __repr__(self) -> str:
        return f"ObjectPoseTask(robot={self.robot.name!r}, axis={self.axis!r})"
