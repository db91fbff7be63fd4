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
dimensions, so the analytic model evaluates N configurations in one call; the arithmetic is
that of :mod:`dualmm._kernels`, one compiled loop for one formation and for many.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from . import _kernels
from ._checks import as_array, choice
from .errors import InvalidArrayError, SingularFormationError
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
ANGLE_CONVENTIONS: tuple[AngleConvention, ...] = ("spherical", "paper")

SINGULAR_DISTANCE = 1e-6
"""Smallest tool separation d [m] for which the angles θ, φ are defined."""

SINGULAR_SINE = 1e-6
"""Smallest sine of the angle between r and the convention's singular axis; below it, the angle
gradients (which grow like 1/(d·sine)) are refused."""


def formation_coordinates(
    p1: npt.ArrayLike, p2: npt.ArrayLike, angles: AngleConvention = "spherical"
) -> npt.NDArray[np.float64]:
    """Formation coordinates h (..., 6) of tool positions p1, p2 (..., 3) [m] (Eq. (2)–(4)).

    Angles in (−π, π] [rad]. Raises no singularity error: at a singular formation the angles are
    those of ``atan2`` (its value at 0/0 is 0); :func:`formation_gradients` refuses such points.

    Raises:
        InvalidArrayError: p1 or p2 not finite real (..., 3) arrays, or not broadcastable against
            each other.
        InvalidParameterError: an unknown angle convention.
    """
    convention = _CONVENTION_CODES[check_angles(angles)]
    (P1, P2), lead = _batches((_points("p1", p1), _points("p2", p2)), (1, 1))
    H = np.empty((P1.shape[0], 6))
    _kernels.formation_coordinates(P1, P2, convention, H)
    _check_finite_output(H)
    return H.reshape(lead + (6,))


def shape_gradient(r: npt.ArrayLike, angles: AngleConvention = "spherical") -> npt.NDArray[np.float64]:
    """∂(d, θ, φ)/∂r (..., 3, 3) for the segment r = p2 − p1 (..., 3) [m].

    Rows: ∂d/∂r = rᵀ/d; spherical ∂θ/∂r = [−r_z r_x/ρ, −r_z r_y/ρ, ρ]/d² with ρ = √(r_x² + r_y²),
    ∂φ/∂r = [−r_y, r_x, 0]/ρ²; paper ∂θ/∂r = [−r_z, 0, r_x]/(r_x² + r_z²), ∂φ/∂r as above
    (computed by :func:`dualmm._kernels.shape_gradient`).

    Raises:
        SingularFormationError: d < SINGULAR_DISTANCE, or r within SINGULAR_SINE of the
            convention's singular set (spherical: the vertical; paper: the plane r_x = 0).
        InvalidArrayError: r not (..., 3). InvalidParameterError: an unknown angle convention.
    """
    angles = check_angles(angles)
    (R,), lead = _batches((_points("r", r),), (1,))
    grad = np.empty((R.shape[0], 3, 3))
    code, value = _kernels.shape_gradient(
        R, _CONVENTION_CODES[angles], SINGULAR_DISTANCE, SINGULAR_SINE, grad
    )
    _raise_if_singular(code, value, angles)
    _check_finite_output(grad)
    return grad.reshape(lead + (3, 3))


def formation_gradients(
    p1: npt.ArrayLike, p2: npt.ArrayLike, angles: AngleConvention = "spherical"
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(∂h/∂p1, ∂h/∂p2), each (..., 6, 3): the chain-rule factors of J = ∂h/∂p1·J1 + ∂h/∂p2·J2.

    Raises:
        SingularFormationError: see :func:`shape_gradient`.
        InvalidArrayError: p1 or p2 not (..., 3) or not broadcastable against each other.
    """
    grad_shape = shape_gradient(_points("p2", p2) - _points("p1", p1), angles)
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
    the centre rows are (J1 + J2)/2, the shape rows ∂(d, θ, φ)/∂r · (J2 − J1), in one compiled
    pass over the batch (:func:`dualmm._kernels.formation_task`).

    Raises:
        SingularFormationError: see :func:`shape_gradient`.
        InvalidArrayError: p1, p2 not (..., 3), J1, J2 not (..., 3, nv) of one nv, not finite
            real numbers, or leading dimensions that do not broadcast.
        InvalidParameterError: an unknown angle convention.
    """
    angles = check_angles(angles)
    return _task(_points("p1", p1), _points("p2", p2), _jacobian("J1", J1), _jacobian("J2", J2), angles)


def _task(
    p1: npt.NDArray[np.float64],
    p2: npt.NDArray[np.float64],
    J1: npt.NDArray[np.float64],
    J2: npt.NDArray[np.float64],
    angles: str,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """:func:`formation_task` on float64 arrays of checked trailing shapes and a checked convention."""
    nv = J1.shape[-1]
    if J2.shape[-1] != nv:
        raise InvalidArrayError(f"J1 and J2 must have as many columns; got shapes {J1.shape} and {J2.shape}")
    convention = _CONVENTION_CODES[angles]
    if p1.ndim == 1 and p2.ndim == 1 and J1.ndim == 2 and J2.ndim == 2:  # one formation: no batch axes
        h, J = np.empty(6), np.empty((6, nv))
        code, value = _kernels.formation_task_one(
            p1, p2, J1, J2, convention, SINGULAR_DISTANCE, SINGULAR_SINE, h, J
        )
        _raise_if_singular(code, value, angles)
        _check_finite_output(h, J)
        return h, J
    (P1, P2, J1s, J2s), lead = _batches((p1, p2, J1, J2), (1, 1, 2, 2))
    H = np.empty((P1.shape[0], 6))
    J = np.empty((P1.shape[0], 6, nv))
    code, value = _kernels.formation_task(
        P1, P2, J1s, J2s, convention, SINGULAR_DISTANCE, SINGULAR_SINE, H, J
    )
    _raise_if_singular(code, value, angles)
    _check_finite_output(H, J)
    return H.reshape(lead + (6,)), J.reshape(lead + (6, nv))


_CONVENTION_CODES = {"spherical": _kernels.SPHERICAL, "paper": _kernels.PAPER}


def _points(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``value`` as a finite float64 array (..., 3)."""
    array = as_array(name, value, None)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise InvalidArrayError(f"{name} must have shape (..., 3); got shape {array.shape}")
    return array


def _jacobian(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``value`` as a finite float64 array (..., 3, nv)."""
    array = as_array(name, value, None)
    if array.ndim < 2 or array.shape[-2] != 3:
        raise InvalidArrayError(f"{name} must have shape (..., 3, nv); got shape {array.shape}")
    return array


def _batches(
    arrays: tuple[npt.NDArray[np.float64], ...], core_dims: tuple[int, ...]
) -> tuple[tuple[npt.NDArray[np.float64], ...], tuple[int, ...]]:
    """The arrays broadcast over their leading dimensions (all but the last ``core_dims``) and
    flattened to C-contiguous batches (N, *core), with the common leading shape."""
    leads = [array.shape[: array.ndim - core] for array, core in zip(arrays, core_dims)]
    try:
        lead = leads[0] if all(other == leads[0] for other in leads) else np.broadcast_shapes(*leads)
    except ValueError as exc:
        shapes = ", ".join(str(array.shape) for array in arrays)
        raise InvalidArrayError(f"the leading dimensions of shapes {shapes} do not broadcast") from exc
    batches = []
    for array, core in zip(arrays, core_dims):
        core_shape = array.shape[array.ndim - core :]
        if array.shape[: array.ndim - core] != lead:
            array = np.broadcast_to(array, tuple(lead) + core_shape)
        batches.append(np.ascontiguousarray(array).reshape((-1,) + core_shape))
    return tuple(batches), tuple(lead)


def _check_finite_output(*arrays: npt.NDArray[np.float64]) -> None:
    """Raise InvalidArrayError if a result overflowed float64 (finite tool positions or Jacobians
    beyond about 1e150 make d = ‖r‖, c = (p1 + p2)/2 or J infinite)."""
    for array in arrays:
        if not _kernels.all_finite(array.reshape(-1)):
            raise InvalidArrayError(
                "the formation overflows float64: tool positions or Jacobians too large "
                "(beyond about 1e150); check the configuration"
            )


def _raise_if_singular(code: int, value: float, angles: str) -> None:
    """Raise SingularFormationError for a kernel's singularity code (:data:`dualmm._kernels.REGULAR`
    passes); ``value`` is the smallest d, or sine to the singular set, over the batch."""
    if code == _kernels.TOO_CLOSE:
        raise SingularFormationError(
            f"the tools are {value:.3g} m apart (< {SINGULAR_DISTANCE} m): the object's angles are undefined"
        )
    if code == _kernels.VERTICAL:
        raise SingularFormationError(
            f"the object is vertical (sine to the z axis {value:.3g} "
            f"< {SINGULAR_SINE}): φ is undefined in the {angles!r} convention"
        )
    if code == _kernels.OFF_PLANE:
        raise SingularFormationError(
            f"the object is perpendicular to the world X axis, e.g. along world Y (r_x/d = "
            f"{value:.3g} < {SINGULAR_SINE}): in the 'paper' convention "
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
        return _task(*self.robot.tool_kinematics(q), self.angles)

    def __repr__(self) -> str:
        return f"Formation(robot={self.robot.name!r}, angles={self.angles!r})"


def check_angles(angles: str) -> AngleConvention:
    """Return ``angles`` if it is a known convention, else raise InvalidParameterError."""
    return choice("angles", angles, ANGLE_CONVENTIONS)  # type: ignore[return-value]
