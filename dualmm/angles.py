"""Angle wrapping and the task-space difference that wraps the two formation angles.

The formation coordinates are h = [c_x, c_y, c_z, d, θ, φ] (Eq. (4)); rows 4 and 5 are angles,
and every difference of two h vectors wraps them to (−π, π] (DESIGN.md §3–4).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from . import _kernels
from ._checks import as_array
from .errors import InvalidArrayError

__all__ = ["ANGLE_ROWS", "TASK_DIM", "TASK_LABELS", "task_difference", "wrap_angle"]

TASK_DIM = 6
"""Number of formation coordinates: h = [c_x, c_y, c_z, d, θ, φ]."""

TASK_LABELS = ("x", "y", "z", "d", "theta", "phi")
"""Names of the formation coordinates, in the order of h."""

ANGLE_ROWS = (4, 5)
"""Rows of h that are angles (θ, φ) [rad]."""


def wrap_angle(angle: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Wrap angles [rad] to (−π, π], elementwise: π − ((π − angle) mod 2π) (compiled,
    :func:`dualmm._kernels.wrap`).

    Raises:
        InvalidArrayError: ``angle`` not real numbers, or NaN/inf entries.
    """
    angle = as_array("angle", angle, None)
    wrapped = np.empty(angle.shape)
    _kernels.wrap_all(np.ascontiguousarray(angle).reshape(-1), wrapped.reshape(-1))
    return wrapped if wrapped.ndim else wrapped[()]  # a numpy scalar for a scalar, as numpy's ufuncs


def task_difference(h_a: npt.ArrayLike, h_b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """h_a − h_b with the angle rows wrapped to (−π, π].

    Args:
        h_a: (..., 6) formation coordinates.
        h_b: (..., 6) formation coordinates, broadcastable against ``h_a``.

    Returns:
        (..., 6) difference; e.g. the tracking error e = task_difference(hd, h).

    Raises:
        InvalidArrayError: not real finite numbers, shapes that do not broadcast, or a difference
            that is not (..., 6).
    """
    a, b = as_array("h_a", h_a, None), as_array("h_b", h_b, None)
    try:
        difference = np.subtract(a, b)
    except ValueError as exc:
        raise InvalidArrayError(
            f"h_a and h_b must broadcast against each other; got shapes {a.shape} and {b.shape}"
        ) from exc
    if difference.ndim == 0 or difference.shape[-1] != TASK_DIM:
        raise InvalidArrayError(
            f"task vectors must have shape (..., {TASK_DIM}); got h_a − h_b of shape {difference.shape}"
        )
    # rows 4, 5 (ANGLE_ROWS) wrapped in place, one compiled pass (difference is fresh, C-ordered)
    _kernels.wrap_columns(difference.reshape(-1, TASK_DIM), ANGLE_ROWS[0], ANGLE_ROWS[-1] + 1)
    return difference
