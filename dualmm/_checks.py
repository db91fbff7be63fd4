"""Argument checks shared by every public function: shapes, finiteness, ranges, choices."""

from __future__ import annotations

import numbers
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


def non_negative(name: str, value: Any, maximum: float | None = None) -> float:
    """Return ``value`` as a float that is finite, ≥ 0 and (if given) ≤ ``maximum``.

    Raises:
        InvalidParameterError: not a real number (bools and strings are refused), not finite, < 0
            or above ``maximum``.
    """
    expected = "a finite number ≥ 0" + ("" if maximum is None else f" and ≤ {maximum:g}")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        if not (isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"):
            raise InvalidParameterError(f"{name} must be {expected}; got {value!r}")
    number = float(value)
    if not np.isfinite(number) or number < 0.0 or (maximum is not None and number > maximum):
        raise InvalidParameterError(f"{name} must be {expected}; got {value!r}")
    return number


def non_negative_int(name: str, value: Any, maximum: int | None = None) -> int:
    """Return ``value`` as an int that is ≥ 0 and (if given) ≤ ``maximum``.

    Only integers are accepted (Python or numpy; not bools, not floats such as 0.5 or 2.0).

    Raises:
        InvalidParameterError: not an integer, < 0, or above ``maximum``.
    """
    expected = "an integer ≥ 0" + ("" if maximum is None else f" and ≤ {maximum}")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(f"{name} must be {expected}; got {value!r}")
    if value < 0 or (maximum is not None and value > maximum):
        raise InvalidParameterError(f"{name} must be {expected}; got {value!r}")
    return int(value)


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
