"""Argument checks shared by every public function: shapes, finiteness, ranges, choices."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import InvalidArrayError, InvalidParameterError


def as_array(name: str, value: npt.ArrayLike, shape: tuple[int | None, ...]) -> npt.NDArray[np.float64]:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` matches any length).

    Raises:
        InvalidArrayError: wrong shape, not numeric, or NaN/inf entries.
    """
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidArrayError(
            f"{name} must be a numeric array of shape {_shape(shape)}; got {value!r}"
        ) from exc
    if array.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, array.shape)):
        raise InvalidArrayError(f"{name} must have shape {_shape(shape)}; got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise InvalidArrayError(
            f"{name} must be finite; got {array[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
        )
    return array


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


def _shape(shape: tuple[int | None, ...]) -> str:
    return (
        "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    )
