"""Angle wrapping and the task-space difference that wraps the two formation angles.

The formation coordinates are h = [c_x, c_y, c_z, d, θ, φ] (Eq. (4)); rows 4 and 5 are angles,
and every difference of two h vectors wraps them to (−π, π] (DESIGN.md §3–4).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["ANGLE_ROWS", "TASK_DIM", "TASK_LABELS", "task_difference", "wrap_angle"]

TASK_DIM = 6
"""Number of formation coordinates: h = [c_x, c_y, c_z, d, θ, φ]."""

TASK_LABELS = ("x", "y", "z", "d", "theta", "phi")
"""Names of the formation coordinates, in the order of h."""

ANGLE_ROWS = (4, 5)
"""Rows of h that are angles (θ, φ) [rad]."""


def wrap_angle(angle: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Wrap angles [rad] to (−π, π], elementwise."""
    angle = np.asarray(angle, dtype=np.float64)
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def task_difference(h_a: npt.ArrayLike, h_b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """h_a − h_b with the angle rows wrapped to (−π, π].

    Args:
        h_a: (..., 6) formation coordinates.
        h_b: (..., 6) formation coordinates, broadcastable against ``h_a``.

    Returns:
        (..., 6) difference; e.g. the tracking error e = task_difference(hd, h).
    """
    difference = np.subtract(h_a, h_b, dtype=np.float64)
    difference[..., ANGLE_ROWS] = wrap_angle(difference[..., ANGLE_ROWS])
    return difference
