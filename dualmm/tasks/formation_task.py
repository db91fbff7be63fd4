"""The paper's task: the carried object's point of interest and shape, h = [c, d, θ, φ] (Eq. (2)–(4)).

With p1, p2 the tool positions, c = (p1 + p2)/2 their midpoint (Eq. (2)) and r = p2 − p1 the
segment from arm 1 to arm 2,

    h = [c_x, c_y, c_z, d, θ, φ],   d = ‖r‖.

The paper's literal θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) on the centroid make rows 5–6 of J
combinations of rows 1–3 (J Jᵀ singular, Eq. (11) undefined), so the angles are read on the
segment r (DESIGN.md §3), in one of two conventions:

- ``"spherical"`` (default): φ = atan2(r_y, r_x) (azimuth), θ = atan2(r_z, √(r_x² + r_y²))
  (elevation). Singular only when the object is vertical.
- ``"paper"``: θ = atan2(r_z, r_x), φ = atan2(r_y, r_x). Singular on the whole plane r_x = 0
  (the object perpendicular to the world X axis): there ∂θ/∂r = [−1/r_z, 0, 0] and
  ∂φ/∂r = [−1/r_y, 0, 0] are parallel, det ∂(d, θ, φ)/∂r = −r_x d / ((r_x² + r_z²)(r_x² + r_y²)) = 0.

The Jacobian is the chain rule J = ∂h/∂p1·J1 + ∂h/∂p2·J2 (Eq. (6)) on the tools' translational
frame Jacobians J1, J2 (3, nv) of the :class:`~dualmm.kinematics.configuration.Configuration`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.checks import choice
from ..kinematics.configuration import Configuration
from ._formation_kernels import ANGLE_CONVENTIONS, AngleConvention, formation_of_tools, raise_if_singular
from .task import Task

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "ANGLE_CONVENTIONS",
    "FORMATION_ANGLE_ROWS",
    "FORMATION_LABELS",
    "FORMATION_UNITS",
    "AngleConvention",
    "FormationTask",
    "check_angles",
    "formation_angles",
]

FORMATION_LABELS = ("x", "y", "z", "d", "theta", "phi")
"""Names of the formation coordinates, in the order of h."""

FORMATION_UNITS = ("m", "m", "m", "m", "rad", "rad")
"""Units of the formation coordinates."""

FORMATION_ANGLE_ROWS = (4, 5)
"""Rows of h that are angles (θ, φ) [rad]."""


def check_angles(angles: str) -> AngleConvention:
    """Return ``angles`` if it is a known convention, else raise InvalidParameterError."""
    return choice("angles", angles, ANGLE_CONVENTIONS)  # type: ignore[return-value]


class FormationTask(Task):
    """h = [c_x, c_y, c_z [m], d [m], θ, φ [rad]] of the two tool frames and J (6, nv) (Eq. (4), (6)).

    Args:
        robot: the robot; its two tool frames are the ends of the carried object (kept for
            reference: the task reads the tools from the configuration).
        angles: ``"spherical"`` (default) or ``"paper"``, see the module docstring.

    Raises:
        InvalidParameterError: an unknown angle convention.
    """

    def __init__(self, robot: Robot, angles: AngleConvention = "spherical") -> None:
        super().__init__(FORMATION_LABELS, FORMATION_UNITS, FORMATION_ANGLE_ROWS)
        self.robot = robot
        self.angles = check_angles(angles)

    def compute(
        self, configuration: Configuration
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(h (6,), J (6, nv)) at ``configuration``.

        Raises:
            SingularFormationError: d → 0, or r on the convention's singular set.
        """
        return formation_of_tools(
            p_tools=configuration.p_tools, J_tools=configuration.J_tools, angles=self.angles
        )

    def raise_if_singular(self, code: int, value: float) -> None:
        """Raise the error of :meth:`compute` for its kernel's (code, value); nothing for 0.

        Raises:
            SingularFormationError: ``code`` is one of the formation's singular sets.
        """
        raise_if_singular(code, value, self.angles)

    def __repr__(self) -> str:
        return f"FormationTask(robot={self.robot.name!r}, angles={self.angles!r})"


def formation_angles(task: Task) -> AngleConvention | None:
    """The angle convention when ``task`` is a :class:`FormationTask` itself, whose h and J compiled
    code may evaluate from the tools' kinematics (the composed loop's formation stage, the per-call
    refinement's corrections, :mod:`dualmm.control._refinement_kernels`); None for any other task,
    a subclass included (its :meth:`~Task.compute` may compute something else), which only
    ``compute`` evaluates."""
    return task.angles if type(task) is FormationTask else None
