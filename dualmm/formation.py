"""The formation layer: the point of interest and the object's shape, h, and the task Jacobian J.

With p1, p2 the tool positions, c = (p1 + p2)/2 their midpoint (Eq. (2)) and r = p2 − p1 the
segment from arm 1 to arm 2, the formation coordinates of Eq. (3)–(4) are

    h = [c_x, c_y, c_z, d, θ, φ],   d = ‖r‖.

The paper's literal θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) on the centroid make rows 5–6 of J
combinations of rows 1–3 (J Jᵀ singular, Eq. (11) undefined), so the angles are read on the
segment r (DESIGN.md §3), in one of two conventions:

- ``"spherical"`` (default): φ = atan2(r_y, r_x) (azimuth), θ = atan2(r_z, √(r_x² + r_y²))
  (elevation). Singular only when the object is vertical.
- ``"paper"``: θ = atan2(r_z, r_x), φ = atan2(r_y, r_x). Singular when r_x = r_z = 0 (the object
  along the world Y axis) and when r_x = r_y = 0 (vertical).

The task Jacobian is the chain rule J = ∂h/∂p1·J1 + ∂h/∂p2·J2 (Eq. (6)), with ∂c/∂p_i = I/2 and
∂(d, θ, φ)/∂p2 = −∂(d, θ, φ)/∂p1 = ∂(d, θ, φ)/∂r. Every function here broadcasts over leading
dimensions, so the analytic model evaluates N configurations in one call.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from ._checks import choice
from .errors import SingularFormationError
from .robot import Robot

__all__ = [
    "ANGLE_CONVENTIONS",
    "SINGULAR_DISTANCE",
    "SINGULAR_SINE",
    "Formation",
    "check_angles",
    "formation_coordinates",
    "formation_gradients",
    "shape_gradient",
]

AngleConvention = Literal["spherical", "paper"]
ANGLE_CONVENTIONS = ("spherical", "paper")

SINGULAR_DISTANCE = 1e-6
"""Smallest tool separation d [m] for which the angles θ, φ are defined."""

SINGULAR_SINE = 1e-6
"""Smallest sine of the angle between r and the convention's singular axis; below it, the angle
gradients (which grow like 1/(d·sine)) are refused."""


def formation_coordinates(
    p1: npt.ArrayLike, p2: npt.ArrayLike, angles: AngleConvention = "spherical"
) -> npt.NDArray[np.float64]:
    """Formation coordinates h (..., 6) of tool positions p1, p2 (..., 3) [m] (Eq. (2)–(4)).

    Angles in (−π, π] [rad]. Raises nothing: at a singular formation the angles are those of
    ``atan2`` (its value at 0/0 is 0); :func:`formation_gradients` refuses such points.
    """
    p1 = np.asarray(p1, dtype=np.float64)
    p2 = np.asarray(p2, dtype=np.float64)
    r = p2 - p1
    h = np.empty(np.broadcast_shapes(p1.shape, p2.shape)[:-1] + (6,))
    h[..., :3] = 0.5 * (p1 + p2)
    h[..., 3] = np.linalg.norm(r, axis=-1)
    rx, ry, rz = r[..., 0], r[..., 1], r[..., 2]
    if angles == "spherical":
        h[..., 4] = np.arctan2(rz, np.hypot(rx, ry))
    else:
        h[..., 4] = np.arctan2(rz, rx)
    h[..., 5] = np.arctan2(ry, rx)
    return h


def shape_gradient(r: npt.ArrayLike, angles: AngleConvention = "spherical") -> npt.NDArray[np.float64]:
    """∂(d, θ, φ)/∂r (..., 3, 3) for the segment r = p2 − p1 (..., 3) [m].

    Rows: ∂d/∂r = rᵀ/d; spherical ∂θ/∂r = [−r_z r_x/ρ, −r_z r_y/ρ, ρ]/d² with ρ = √(r_x² + r_y²),
    ∂φ/∂r = [−r_y, r_x, 0]/ρ²; paper ∂θ/∂r = [−r_z, 0, r_x]/(r_x² + r_z²), ∂φ/∂r as above.

    Raises:
        SingularFormationError: d < SINGULAR_DISTANCE, or r within SINGULAR_SINE of the
            convention's singular axis (spherical: vertical; paper: world Y or vertical).
    """
    r = np.asarray(r, dtype=np.float64)
    rx, ry, rz = r[..., 0], r[..., 1], r[..., 2]
    d2 = rx**2 + ry**2 + rz**2
    d = np.sqrt(d2)
    rho2 = rx**2 + ry**2  # distance² of r from the vertical
    xz2 = rx**2 + rz**2  # distance² of r from the world Y axis (paper θ)
    _check_regular(d, rho2, xz2 if angles == "paper" else None, angles)
    grad = np.zeros(r.shape[:-1] + (3, 3))
    grad[..., 0, :] = r / d[..., None]
    if angles == "spherical":
        rho = np.sqrt(rho2)
        grad[..., 1, 0] = -rz * rx / (rho * d2)
        grad[..., 1, 1] = -rz * ry / (rho * d2)
        grad[..., 1, 2] = rho / d2
    else:
        grad[..., 1, 0] = -rz / xz2
        grad[..., 1, 2] = rx / xz2
    grad[..., 2, 0] = -ry / rho2
    grad[..., 2, 1] = rx / rho2
    return grad


def formation_gradients(
    p1: npt.ArrayLike, p2: npt.ArrayLike, angles: AngleConvention = "spherical"
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(∂h/∂p1, ∂h/∂p2), each (..., 6, 3): the chain-rule factors of J = ∂h/∂p1·J1 + ∂h/∂p2·J2.

    Raises:
        SingularFormationError: see :func:`shape_gradient`.
    """
    p1 = np.asarray(p1, dtype=np.float64)
    p2 = np.asarray(p2, dtype=np.float64)
    grad_shape = shape_gradient(p2 - p1, angles)
    dh_dp2 = np.zeros(grad_shape.shape[:-2] + (6, 3))
    dh_dp2[..., 0, 0] = dh_dp2[..., 1, 1] = dh_dp2[..., 2, 2] = 0.5
    dh_dp1 = dh_dp2.copy()
    dh_dp2[..., 3:, :] = grad_shape
    dh_dp1[..., 3:, :] = -grad_shape
    return dh_dp1, dh_dp2


def _check_regular(
    d: npt.NDArray[np.float64],
    rho2: npt.NDArray[np.float64],
    xz2: npt.NDArray[np.float64] | None,
    angles: str,
) -> None:
    if np.any(d < SINGULAR_DISTANCE):
        raise SingularFormationError(
            f"the tools are {np.min(d):.3g} m apart (< {SINGULAR_DISTANCE} m): "
            "the object's angles are undefined"
        )
    sine_vertical = np.sqrt(rho2) / d
    if np.any(sine_vertical < SINGULAR_SINE):
        raise SingularFormationError(
            f"the object is vertical (sine to the z axis {np.min(sine_vertical):.3g} < {SINGULAR_SINE}): "
            f"φ is undefined in the {angles!r} convention"
        )
    if xz2 is not None:
        sine_y = np.sqrt(xz2) / d
        if np.any(sine_y < SINGULAR_SINE):
            raise SingularFormationError(
                f"the object lies along the world Y axis (sine {np.min(sine_y):.3g} < {SINGULAR_SINE}): "
                "θ = atan2(r_z, r_x) is undefined in the 'paper' convention; use angles='spherical'"
            )


class Formation:
    """Formation coordinates h(q) and the task Jacobian J(q) of a :class:`~dualmm.robot.Robot`.

    Args:
        robot: the robot; its two tool frames are the ends of the carried object.
        angles: ``"spherical"`` (default) or ``"paper"``, see the module docstring.

    Raises:
        InvalidParameterError: an unknown angle convention.
    """

    def __init__(self, robot: Robot, angles: AngleConvention = "spherical") -> None:
        self.robot = robot
        self.angles = check_angles(angles)

    def coordinates(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """h (6,) = [c_x, c_y, c_z [m], d [m], θ, φ [rad]] at configuration q (nq,)."""
        p1, p2 = self.robot.tool_positions(q)
        return formation_coordinates(p1, p2, self.angles)

    def task(self, q: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(h (6,), J (6, nv)): formation coordinates and task Jacobian, ḣ = J v (Eq. (6)).

        Raises:
            InvalidArrayError: bad q. SingularFormationError: d → 0 or a singular direction.
        """
        p1, p2, J1, J2 = self.robot.tool_kinematics(q)
        dh_dp1, dh_dp2 = formation_gradients(p1, p2, self.angles)
        return formation_coordinates(p1, p2, self.angles), dh_dp1 @ J1 + dh_dp2 @ J2  # (6,), (6, nv)

    def __repr__(self) -> str:
        return f"Formation(robot={self.robot.name!r}, angles={self.angles!r})"


def check_angles(angles: str) -> AngleConvention:
    """Return ``angles`` if it is a known convention, else raise InvalidParameterError."""
    return choice("angles", angles, ANGLE_CONVENTIONS)  # type: ignore[return-value]
