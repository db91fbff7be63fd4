"""Argument checks shared by every public function: shapes, finiteness, ranges, choices."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from ._compile import all_finite
from .errors import InvalidArrayError, InvalidParameterError


def as_array(name: str, value: npt.ArrayLike, shape: tuple[int | None, ...]) -> npt.NDArray[np.float64]:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` matches any length).

    Cheap on the control loop's small arrays: an array already of the exact shape skips the
    generic shape test, and finiteness is one compiled pass
    (:func:`dualmm._compile.all_finite`); the offending index is looked up only for the message.

    Raises:
        InvalidArrayError: wrong shape, not numeric, or NaN/inf entries.
    """
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidArrayError(
            f"{name} must be a numeric array of shape {_shape(shape)}; got {value!r}"
        ) from exc
    if array.shape != shape and not _fits(array.shape, shape):
        raise InvalidArrayError(f"{name} must have shape {_shape(shape)}; got shape {array.shape}")
    if not all_finite(array.ravel()):  # ravel: a view unless the array is not contiguous
        raise not_finite(name, array)
    return array


def not_finite(name: str, array: npt.NDArray[np.float64]) -> InvalidArrayError:
    """The error for an array with a NaN/inf entry, naming the first one and its index."""
    bad = np.argwhere(~np.isfinite(array))[0]
    return InvalidArrayError(
        f"{name} must be finite; got {array[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
    )


def positive_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float that is finite and > 0.

    Raises:
        InvalidParameterError: not a number, not finite, or ≤ 0.
    """
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(f"{name} must be a finite number > 0; got {value!r}") from exc
    if not np.isfinite(number) or number <= 0.0:
        raise InvalidParameterError(f"{name} must be a finite number > 0; got {value!r}")
    return number


def choice(name: str, value: Any, options: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``options``.

    Raises:
        InvalidParameterError: any other value; the message lists the options.
    """
    options = tuple(options)
    if value not in options:
        raise InvalidParameterError(f"{name} must be one of {', '.join(map(repr, options))}; got {value!r}")
    return value


def _fits(actual: tuple[int, ...], shape: tuple[int | None, ...]) -> bool:
    """Whether an array shape matches ``shape`` (``None`` matches any length)."""
    if len(actual) != len(shape):
        return False
    for expected, n in zip(shape, actual):
        if expected is not None and expected != n:
            return False
    return True


def _shape(shape: tuple[int | None, ...]) -> str:
    return (
        "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    )
