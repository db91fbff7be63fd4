"""The controller's inputs as float64 arrays of the shapes Eq. (10) needs: vectors, the task
Jacobian, the gains W, the angle rows, each refusal naming what was given and what was expected."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ..core.angles import angle_rows_array
from ..core.checks import real_array
from ..errors import InvalidArrayError, InvalidParameterError
from ..tasks.formation_task import FORMATION_ANGLE_ROWS

if TYPE_CHECKING:
    pass

__all__ = ["FORMATION_ROWS", "angle_rows_of", "checked_gains", "task_rows", "vector"]


def vector(name: str, value: Any, m: int | None = None) -> npt.NDArray[np.float64]:
    """``value`` as a float64 vector (of length m if given); finiteness is checked by the caller.

    Raises:
        InvalidArrayError: ``value`` does not hold real numbers (strings, complex, objects), or is
            not a vector (of length m).
    """
    if value.__class__ is np.ndarray and value.dtype == np.float64 and value.ndim == 1:
        if m is None or value.shape[0] == m:
            return value  # type: ignore[no-any-return]
    array = real_array(name, value)
    if array.ndim != 1 or (m is not None and array.shape[0] != m):
        expected = "(m,)" if m is None else f"({m},)"
        raise InvalidArrayError(f"{name} must have shape {expected}; got shape {array.shape}")
    return array


def checked_gains(gains: Any) -> npt.NDArray[np.float64]:
    """W as a read-only array: shape () for a scalar, (m,) for a diagonal, each strictly in (0, 1)."""
    expected = "a number or one number per task row, each strictly between 0 and 1"
    try:
        values = real_array("gains", gains).copy()
    except InvalidArrayError as exc:
        raise InvalidParameterError(f"gains must be {expected}; got {gains!r}") from exc
    if values.ndim > 1 or values.size == 0:
        raise InvalidParameterError(f"gains must be {expected}; got shape {values.shape}: {gains!r}")
    outside = ~((values > 0.0) & (values < 1.0))  # also catches NaN
    if np.any(outside):
        i = int(np.argmax(outside.reshape(-1)))
        raise InvalidParameterError(
            f"gains must be {expected}; got gains[{i}]={values.reshape(-1)[i]!r} in {gains!r}"
        )
    values.setflags(write=False)
    return values


def task_rows(value: Any, m: int) -> npt.NDArray[np.float64]:
    """``value`` as a float64 (m, nv) array; the problem's constructor checks that it is finite.

    Raises:
        InvalidArrayError: ``value`` does not hold real numbers (strings, complex, objects), or is
            not (m, nv).
    """
    if (
        value.__class__ is np.ndarray
        and value.dtype == np.float64
        and value.ndim == 2
        and value.shape[0] == m
    ):
        return value  # type: ignore[no-any-return]
    array = real_array("J", value)
    if array.ndim != 2 or array.shape[0] != m:
        raise InvalidArrayError(
            f"J must have shape ({m}, nv) (one row per entry of h); got shape {array.shape}"
        )
    return array


FORMATION_ROWS = angle_rows_array(FORMATION_ANGLE_ROWS)


def angle_rows_of(angle_rows: npt.ArrayLike, m: int) -> npt.NDArray[np.int64]:
    """The angle rows of :meth:`NumericalMethodsController.build` as an int64 array, each in [0, m)."""
    rows = (
        FORMATION_ROWS
        if angle_rows is FORMATION_ANGLE_ROWS
        else angle_rows_array(np.asarray(angle_rows, dtype=np.int64).tolist())
    )
    if np.any((rows < 0) | (rows >= m)):
        raise InvalidArrayError(
            f"angle_rows must be in [0, {m}) (the rows of h); got {rows.tolist()}; pass angle_rows=() "
            "for a task without angles"
        )
    return rows
