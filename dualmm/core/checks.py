"""Argument checks shared by every public function: dtypes, shapes, finiteness, ranges, choices.

Numbers are accepted as Python or numpy integers and floats (or arrays of them). Everything
else where a number is expected — strings (even ``'0.5'``), bytes, booleans, complex numbers,
object arrays, ``None`` — is refused with a message naming the argument, never converted:
numpy would parse ``'0.5'``, truncate ``1+2j`` to its real part or turn ``None`` into NaN.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from ..errors import InvalidArrayError, InvalidParameterError
from .compile import all_finite

__all__ = [
    "as_array",
    "choice",
    "non_negative",
    "non_negative_int",
    "not_finite",
    "positive_finite",
    "positive_int",
    "real_array",
]

_REAL_KINDS = frozenset("iuf")
"""numpy dtype kinds accepted as numbers: signed and unsigned integers, floats."""


def real_array(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``value`` as a float64 array of any shape, refusing every dtype that is not a real number.

    No shape or finiteness test (the callers that broadcast, or check finiteness in compiled
    code, use this); :func:`as_array` does both.

    Raises:
        InvalidArrayError: ``value`` is, or holds, strings, bytes, booleans, complex numbers,
            ``None`` or other objects, or is ragged.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:  # the control loop's case: no copy
        return value
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise InvalidArrayError(f"{name} must be a numeric array; got {_show(value)}") from exc
    if raw.dtype.kind not in _REAL_KINDS:
        raise InvalidArrayError(
            f"{name} must hold real numbers (int or float); got dtype {_dtype_name(raw)}: {_show(value)}"
        )
    return raw.astype(np.float64, copy=False)


def as_array(
    name: str, value: npt.ArrayLike, shape: tuple[int | None, ...] | None
) -> npt.NDArray[np.float64]:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` matches any length; a
    ``shape`` of None matches any shape).

    Cheap on the control loop's small arrays (docs/DESIGN.md §8): a float64 array of the exact shape
    skips the generic tests, and finiteness is one compiled pass
    (:func:`dualmm.core.compile.all_finite`); the offending index is looked up only for the message.

    Raises:
        InvalidArrayError: not real numbers (see :func:`real_array`), wrong shape, or NaN/inf
            entries.
    """
    array = real_array(name, value)
    if shape is not None and array.shape != shape and not _fits(array.shape, shape):
        raise InvalidArrayError(f"{name} must have shape {_shape(shape)}; got shape {array.shape}")
    if not all_finite(array.ravel()):  # ravel: a view unless the array is not contiguous
        raise not_finite(name, array)
    return array


def not_finite(name: str, array: npt.NDArray[np.float64]) -> InvalidArrayError:
    """The error for an array with a NaN/inf entry, naming the first one and its index."""
    bad = np.argwhere(~np.isfinite(array))[0] if array.ndim else ()
    return InvalidArrayError(
        f"{name} must be finite; got {array[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
    )


def _number(name: str, value: Any, expected: str) -> float:
    """``value`` as a float if it is a real number (not a bool, a string or a complex number)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        if not (isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in _REAL_KINDS):
            raise InvalidParameterError(f"{name} must be {expected}; got {_show(value)}")
    return float(value)


def positive_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float that is finite and > 0.

    Raises:
        InvalidParameterError: not a real number, not finite, or ≤ 0.
    """
    number = _number(name, value, "a finite number > 0")
    if not np.isfinite(number) or number <= 0.0:
        raise InvalidParameterError(f"{name} must be a finite number > 0; got {value!r}")
    return number


def non_negative(name: str, value: Any, maximum: float | None = None) -> float:
    """Return ``value`` as a float that is finite, ≥ 0 and (if given) ≤ ``maximum``.

    Raises:
        InvalidParameterError: not a real number, not finite, < 0 or above ``maximum``.
    """
    expected = "a finite number ≥ 0" + ("" if maximum is None else f" and ≤ {maximum:g}")
    number = _number(name, value, expected)
    if not np.isfinite(number) or number < 0.0 or (maximum is not None and number > maximum):
        raise InvalidParameterError(f"{name} must be {expected}; got {value!r}")
    return number


def non_negative_int(name: str, value: Any, maximum: int | None = None) -> int:
    """Return ``value`` as an int that is ≥ 0 and (if given) ≤ ``maximum``.

    Only integers are accepted (Python or numpy; not bools, not floats such as 0.5 or 2.0).

    Raises:
        InvalidParameterError: not an integer, < 0, or above ``maximum``.
    """
    return _integer(name, value, 0, maximum)


def positive_int(name: str, value: Any, maximum: int | None = None) -> int:
    """Return ``value`` as an int that is ≥ 1 and (if given) ≤ ``maximum``.

    Raises:
        InvalidParameterError: not an integer, < 1, or above ``maximum``.
    """
    return _integer(name, value, 1, maximum)


def _integer(name: str, value: Any, minimum: int, maximum: int | None) -> int:
    expected = f"an integer ≥ {minimum}" + ("" if maximum is None else f" and ≤ {maximum}")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(f"{name} must be {expected}; got {_show(value)}")
    if value < minimum or (maximum is not None and value > maximum):
        raise InvalidParameterError(f"{name} must be {expected}; got {value!r}")
    return int(value)


def choice(name: str, value: Any, options: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``options`` (a string; arrays and other objects are refused).

    Raises:
        InvalidParameterError: any other value; the message lists the options.
    """
    options = tuple(options)
    if not isinstance(value, str) or value not in options:
        raise InvalidParameterError(
            f"{name} must be one of {', '.join(map(repr, options))}; got {_show(value)}"
        )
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


def _dtype_name(array: np.ndarray) -> str:
    names = {"b": "bool", "c": "complex", "O": "object", "U": "str", "S": "bytes", "V": "void"}
    return names.get(array.dtype.kind, str(array.dtype))


def _show(value: Any, limit: int = 80) -> str:
    """``repr(value)``, shortened for the message (a large array is summarised by numpy)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
