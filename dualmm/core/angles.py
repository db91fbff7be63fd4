"""Angle wrapping, and the difference of two task values whose angle rows are wrapped.

A task declares which of its rows are angles (:attr:`dualmm.tasks.Task.angle_rows`); every
difference of two task values wraps those rows to (−π, π] (DESIGN.md §3–4), so an error across
±π is the short way round.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..errors import InvalidArrayError
from .checks import as_array, real_array
from .compile import compiled

__all__ = ["angle_rows_array", "wrap_angle", "wrapped_difference"]


@compiled
def wrap(angle: float) -> float:
    """An angle [rad] wrapped to (−π, π]: π − ((π − angle) mod 2π), the modulo of numpy (sign of 2π)."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


@compiled
def _wrap_all(angles: npt.NDArray[np.float64], wrapped: npt.NDArray[np.float64]) -> None:
    for k in range(angles.shape[0]):
        wrapped[k] = wrap(angles[k])


@compiled
def wrap_rows(values: npt.NDArray[np.float64], rows: npt.NDArray[np.int64]) -> None:
    """Wrap the entries ``rows`` of every row of ``values`` (N, m) to (−π, π], in place."""
    for k in range(values.shape[0]):
        for i in rows:
            values[k, i] = wrap(values[k, i])


def wrap_angle(angle: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Wrap angles [rad] to (−π, π], elementwise: π − ((π − angle) mod 2π) (compiled).

    Raises:
        InvalidArrayError: ``angle`` not real numbers, or NaN/inf entries.
    """
    angle = as_array("angle", angle, None)
    wrapped = np.empty(angle.shape)
    _wrap_all(np.ascontiguousarray(angle).reshape(-1), wrapped.reshape(-1))
    return wrapped if wrapped.ndim else wrapped[()]  # a numpy scalar for a scalar, as numpy's ufuncs


def angle_rows_array(rows: Sequence[int]) -> npt.NDArray[np.int64]:
    """``rows`` as the read-only int64 array the wrapping kernels take."""
    array = np.array(rows, dtype=np.int64).reshape(-1)
    array.setflags(write=False)
    return array


def wrapped_difference(
    a: npt.ArrayLike, b: npt.ArrayLike, angle_rows: npt.NDArray[np.int64]
) -> npt.NDArray[np.float64]:
    """a − b (..., m) with the entries ``angle_rows`` of the last axis wrapped to (−π, π].

    Args:
        a: (..., m) task values.
        b: (..., m), broadcastable against ``a``.
        angle_rows: int64 indices into the last axis (:func:`angle_rows_array`), each < m.

    Raises:
        InvalidArrayError: a or b not real numbers, shapes that do not broadcast, a scalar
            difference, or one with fewer than max(angle_rows) + 1 entries.
    """
    a, b = real_array("a", a), real_array("b", b)
    try:
        difference = np.subtract(a, b)
    except ValueError as exc:
        raise InvalidArrayError(
            f"a and b must broadcast against each other; got shapes {a.shape} and {b.shape}"
        ) from exc
    if difference.ndim == 0 or (angle_rows.size and difference.shape[-1] <= int(angle_rows.max())):
        raise InvalidArrayError(
            f"task vectors must have shape (..., m) with rows {angle_rows.tolist()} as angles; "
            f"got a − b of shape {difference.shape}"
        )
    # difference is fresh and C-ordered: the angle rows are wrapped in place, one compiled pass
    wrap_rows(difference.reshape(-1, difference.shape[-1]), angle_rows)
    return difference
