"""The formation layer: the point of interest and the object's shape, h, and the task Jacobian J.

With p1, p2 the tool positions, c = (p1 + p2)/2 their midpoint (Eq. (2)) and r = p2 − p1 the
segment from arm 1 to arm 2, the formation coordinates of Eq. (3)–(4) are

    h = [c_x, c_y, c_z, d, θ, φ],   d = ‖r‖.

The paper's literal θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) on the centroid make rows 5–6 of J
combinations of rows 1–3 (J Jᵀ singular, Eq. (11) undefined), so the angles are read on the
segment r (DESIGN.md §3), in one of two conventions:

- ``"spherical"`` (default): φ = atan2(r_y, r_x) (azimuth), θ = atan2(r_z, √(r_x² + r_y²))
  (elevation). Singular only when the object is vertical.
- ``"paper"``: θ = atan2(r_z, r_x), φ = atan2(r_y, r_x). Singular on the whole plane r_x = 0
  (the object perpendicular to the world X axis: along world Y, vertical, or any direction between):
  there ∂θ/∂r = [−1/r_z, 0, 0] and ∂φ/∂r = [−1/r_y, 0, 0] are parallel, det ∂(d, θ, φ)/∂r =
  −r_x d / ((r_x² + r_z²)(r_x² + r_y²)) = 0. (DESIGN.md §3 names the world Y axis, one line of
  that plane.)

The task Jacobian is the chain rule J = ∂h/∂p1·J1 + ∂h/∂p2·J2 (Eq. (6)), with ∂c/∂p_i = I/2 and
∂(d, θ, φ)/∂p2 = −∂(d, θ, φ)/∂p1 = ∂(d, θ, φ)/∂r. Every function here broadcasts over leading
dimensions, so the analytic model evaluates N configurations in one call.
"""

from __future__ import annotations

import math
from typing import Any, Literal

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
    "formation_task",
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
    return _coordinates(p1, p2, *_shape(p2 - p1, angles, gradient=False)[:3])


def shape_gradient(r: npt.ArrayLike, angles: AngleConvention = "spherical") -> npt.NDArray[np.float64]:
    """∂(d, θ, φ)/∂r (..., 3, 3) for the segment r = p2 − p1 (..., 3) [m].

    Rows: ∂d/∂r = rᵀ/d; spherical ∂θ/∂r = [−r_z r_x/ρ, −r_z r_y/ρ, ρ]/d² with ρ = √(r_x² + r_y²),
    ∂φ/∂r = [−r_y, r_x, 0]/ρ²; paper ∂θ/∂r = [−r_z, 0, r_x]/(r_x² + r_z²), ∂φ/∂r as above.

    Raises:
        SingularFormationError: d < SINGULAR_DISTANCE, or r within SINGULAR_SINE of the
            convention's singular set (spherical: the vertical; paper: the plane r_x = 0).
    """
    return _shape(np.asarray(r, dtype=np.float64), angles, gradient=True)[3]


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


def formation_task(
    p1: npt.ArrayLike,
    p2: npt.ArrayLike,
    J1: npt.ArrayLike,
    J2: npt.ArrayLike,
    angles: AngleConvention = "spherical",
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(h (..., 6), J (..., 6, nv)) from the tool positions p1, p2 (..., 3) [m] and their
    translational Jacobians J1, J2 (..., 3, nv): Eq. (4) and the chain rule of Eq. (6).

    J = ∂h/∂p1·J1 + ∂h/∂p2·J2 evaluated by blocks (the factors of :func:`formation_gradients`):
    the centre rows are (J1 + J2)/2, the shape rows ∂(d, θ, φ)/∂r · (J2 − J1).

    Raises:
        SingularFormationError: see :func:`shape_gradient`.
    """
    p1 = np.asarray(p1, dtype=np.float64)
    p2 = np.asarray(p2, dtype=np.float64)
    J1 = np.asarray(J1, dtype=np.float64)
    J2 = np.asarray(J2, dtype=np.float64)
    d, theta, phi, grad_shape = _shape(p2 - p1, angles, gradient=True)
    J_relative = J2 - J1  # (..., 3, nv) Jacobian of r = p2 − p1
    J = np.empty(J_relative.shape[:-2] + (6, J_relative.shape[-1]))  # (..., 6, nv)
    np.add(J1, J2, out=J[..., :3, :])
    J[..., :3, :] *= 0.5
    np.matmul(grad_shape, J_relative, out=J[..., 3:, :])
    return _coordinates(p1, p2, d, theta, phi), J


def _shape(r: npt.NDArray[np.float64], angles: str, gradient: bool) -> tuple[Any, Any, Any, Any]:
    """(d, θ, φ) of the segment r (..., 3) and, if ``gradient``, ∂(d, θ, φ)/∂r (..., 3, 3), else None.

    One body for one segment and for many: a single finite r (3,) is computed on Python floats
    with :mod:`math` (an order of magnitude cheaper than numpy on 0-d values, which matters in the
    control loop), anything else on arrays with numpy (which turns 0/0 into NaN where float
    division raises); the arithmetic is the same.
    """
    components = r.tolist() if r.ndim == 1 else None
    if components is not None and math.isfinite(math.fsum(components)):
        rx, ry, rz = components
        sqrt, atan2 = math.sqrt, math.atan2
    else:
        rx, ry, rz = r[..., 0], r[..., 1], r[..., 2]
        sqrt, atan2 = np.sqrt, np.arctan2
    rho2 = rx * rx + ry * ry  # distance² of r from the vertical
    d2 = rho2 + rz * rz
    d = sqrt(d2)
    rho = sqrt(rho2)
    theta = atan2(rz, rho) if angles == "spherical" else atan2(rz, rx)
    phi = atan2(ry, rx)
    if not gradient:
        return d, theta, phi, None
    xz2 = rx * rx + rz * rz  # denominator of the paper θ gradient
    _check_regular(d, d2, rho2, rx * rx if angles == "paper" else None, angles)
    grad = np.empty(r.shape[:-1] + (3, 3))
    grad[..., 0, 0] = rx / d
    grad[..., 0, 1] = ry / d
    grad[..., 0, 2] = rz / d
    if angles == "spherical":
        grad[..., 1, 0] = -rz * rx / (rho * d2)
        grad[..., 1, 1] = -rz * ry / (rho * d2)
        grad[..., 1, 2] = rho / d2
    else:
        grad[..., 1, 0] = -rz / xz2
        grad[..., 1, 1] = 0.0
        grad[..., 1, 2] = rx / xz2
    grad[..., 2, 0] = -ry / rho2
    grad[..., 2, 1] = rx / rho2
    grad[..., 2, 2] = 0.0
    return d, theta, phi, grad


def _coordinates(
    p1: npt.NDArray[np.float64], p2: npt.NDArray[np.float64], d: Any, theta: Any, phi: Any
) -> npt.NDArray[np.float64]:
    """h (..., 6) = [(p1 + p2)/2, d, θ, φ]."""
    centre = p1 + p2
    centre *= 0.5
    h = np.empty(centre.shape[:-1] + (6,))
    h[..., :3] = centre
    h[..., 3] = d
    h[..., 4] = theta
    h[..., 5] = phi
    return h


def _any(mask: Any) -> bool:
    """Whether a boolean (one formation) or any entry of a boolean array (a batch) is true."""
    return mask if isinstance(mask, bool) else bool(mask.any())


def _check_regular(d: Any, d2: Any, rho2: Any, rx2: Any | None, angles: str) -> None:
    """Raise SingularFormationError where d, or the sine of r to the singular set, is too small.

    ``rho2`` = r_x² + r_y² (distance² to the vertical), ``rx2`` = r_x² (distance² to the plane
    r_x = 0, the paper convention's singular set) or None for the spherical convention.
    """
    if _any(d < SINGULAR_DISTANCE):
        raise SingularFormationError(
            f"the tools are {np.min(d):.3g} m apart (< {SINGULAR_DISTANCE} m): "
            "the object's angles are undefined"
        )
    floor = SINGULAR_SINE * SINGULAR_SINE * d2  # sine < SINGULAR_SINE ⇔ distance² < SINGULAR_SINE² d²
    if _any(rho2 < floor):
        raise SingularFormationError(
            f"the object is vertical (sine to the z axis {np.min(np.sqrt(rho2 / d2)):.3g} "
            f"< {SINGULAR_SINE}): φ is undefined in the {angles!r} convention"
        )
    if rx2 is not None and _any(rx2 < floor):
        raise SingularFormationError(
            f"the object is perpendicular to the world X axis, e.g. along world Y (r_x/d = "
            f"{np.min(np.sqrt(rx2 / d2)):.3g} < {SINGULAR_SINE}): in the 'paper' convention "
            "θ = atan2(r_z, r_x) and φ = atan2(r_y, r_x) then vary alike and J loses rank; "
            "use angles='spherical'"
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
        return formation_task(*self.robot.tool_kinematics(q), self.angles)

    def __repr__(self) -> str:
        return f"Formation(robot={self.robot.name!r}, angles={self.angles!r})"


def check_angles(angles: str) -> AngleConvention:
    """Return ``angles`` if it is a known convention, else raise InvalidParameterError."""
    return choice("angles", angles, ANGLE_CONVENTIONS)  # type: ignore[return-value]
