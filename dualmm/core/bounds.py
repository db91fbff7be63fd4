"""Velocity bounds on v: a box and two-sided linear inequalities, the rows a limit gives the solver.

Every :class:`~dualmm.limits.Limit` returns one; the loop intersects them
(:meth:`VelocityBounds.combine`) and the qp solver takes the union of the rows without knowing
where a row came from.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..errors import InvalidArrayError
from .checks import as_array
from .compile import compiled, read_only_view

__all__ = ["VelocityBounds", "bounds_violation", "intersect_into"]


@dataclass(frozen=True)
class VelocityBounds:
    """Constraints ``lower ≤ v ≤ upper`` and ``linear_lower ≤ A v ≤ linear_upper``.

    The constructor checks (one compiled pass over float64 arrays): consistent shapes, no NaN,
    a finite A, ``upper ≥ lower`` and ``linear_upper ≥ linear_lower``; ±inf marks an unbounded
    side (a limit that bounds some components only leaves the others at ±inf).

    Attributes:
        lower: (nv,) lower bound on each velocity component [m/s or rad/s].
        upper: (nv,) upper bound, ``upper ≥ lower``.
        A: (m, nv) matrix of the linear constraints (m = 0 when there are none), e.g. the
            mecanum wheel speeds as a function of v.
        linear_lower: (m,) lower bound on ``A v``.
        linear_upper: (m,) upper bound on ``A v``.

    Raises:
        InvalidArrayError: shapes that do not fit, NaN, a non-finite A, or upper < lower.
    """

    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    A: npt.NDArray[np.float64]
    linear_lower: npt.NDArray[np.float64]
    linear_upper: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        if _is_float_vector(self.lower) and self.A.__class__ is np.ndarray and self.A.ndim == 2:
            lower, upper, A = self.lower, self.upper, self.A
            linear_lower, linear_upper = self.linear_lower, self.linear_upper
            if (  # float64 arrays of fitting shapes already: only the values are left to check
                _is_float_vector(upper)
                and _is_float_vector(linear_lower)
                and _is_float_vector(linear_upper)
                and A.dtype == np.float64
                and upper.shape == lower.shape
                and A.shape[1] == lower.shape[0]
                and linear_lower.shape == linear_upper.shape == (A.shape[0],)
            ):
                code, index = _bounds_error(lower, upper, A.reshape(-1), linear_lower, linear_upper)
                if code:
                    raise InvalidArrayError(
                        _bounds_message(code, index, lower, upper, A.reshape(-1), linear_lower, linear_upper)
                    )
                return
        lower = _float_array("lower", self.lower)
        if lower.ndim != 1:
            raise InvalidArrayError(f"lower must be a vector; got shape {lower.shape}")
        nv = lower.shape[0]
        upper = _float_array("upper", self.upper)
        A = _float_array("A", self.A)
        if A.size == 0 and A.shape != (0, nv):
            A = np.zeros((0, nv))
        linear_lower = _float_array("linear_lower", self.linear_lower)
        linear_upper = _float_array("linear_upper", self.linear_upper)
        m = A.shape[0] if A.ndim == 2 else -1
        for name, value, shape in (
            ("upper", upper, (nv,)),
            ("A", A, (m, nv)),
            ("linear_lower", linear_lower, (m,)),
            ("linear_upper", linear_upper, (m,)),
        ):
            if value.shape != shape:
                expected = "(m, nv)" if name == "A" else str(shape)
                raise InvalidArrayError(
                    f"{name} must have shape {expected} (nv={nv}); got shape {value.shape}"
                )
        code, index = _bounds_error(lower, upper, A.reshape(-1), linear_lower, linear_upper)
        if code:
            raise InvalidArrayError(
                _bounds_message(code, index, lower, upper, A.reshape(-1), linear_lower, linear_upper)
            )
        for name, value in (("lower", lower), ("upper", upper), ("A", A)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "linear_lower", linear_lower)
        object.__setattr__(self, "linear_upper", linear_upper)

    @property
    def nv(self) -> int:
        """Number of velocity components."""
        return int(self.lower.shape[0])

    @classmethod
    def box(cls, lower: npt.ArrayLike, upper: npt.ArrayLike) -> VelocityBounds:
        """Bounds with a box only, no linear constraint."""
        lower = _float_array("lower", lower)
        nv = lower.shape[0] if lower.ndim == 1 else 0
        return cls(lower, _float_array("upper", upper), np.zeros((0, nv)), np.zeros(0), np.zeros(0))

    @staticmethod
    def combine(bounds: Sequence[VelocityBounds]) -> VelocityBounds:
        """The intersection: the largest lower and smallest upper bound of each component, the
        linear rows of every element stacked in order.

        Raises:
            InvalidArrayError: no bounds, bounds of different nv, or boxes whose intersection is
                empty (some upper < lower).
        """
        bounds = tuple(bounds)
        if not bounds:
            raise InvalidArrayError("combine needs at least one VelocityBounds")
        if len(bounds) == 1:
            return bounds[0]
        nv = bounds[0].nv
        if any(b.nv != nv for b in bounds):
            raise InvalidArrayError(f"cannot combine bounds of nv {[b.nv for b in bounds]}")
        lower, upper = bounds[0].lower.copy(), bounds[0].upper.copy()
        for other in bounds[1:]:
            intersect_into(lower, upper, read_only_view(other.lower), read_only_view(other.upper))
        with_rows = [b for b in bounds if b.A.shape[0]]
        if len(with_rows) <= 1:  # no rows, or the rows of one limit: shared, not copied
            rows = with_rows[0] if with_rows else bounds[0]
            return VelocityBounds(lower, upper, rows.A, rows.linear_lower, rows.linear_upper)
        return VelocityBounds(
            lower,
            upper,
            np.vstack([b.A for b in with_rows]),
            np.concatenate([b.linear_lower for b in with_rows]),
            np.concatenate([b.linear_upper for b in with_rows]),
        )

    def violation(self, v: npt.ArrayLike) -> float:
        """Largest amount by which ``v`` (nv,) breaks a bound (0 when it satisfies all, exactly:
        no tolerance), max(0, lower − v, v − upper, linear_lower − A v, A v − linear_upper).

        Raises:
            InvalidArrayError: v not finite or not (nv,).
        """
        return bounds_violation(self, as_array("v", v, (self.nv,)))


def bounds_violation(bounds: VelocityBounds, v: npt.NDArray[np.float64]) -> float:
    """:meth:`VelocityBounds.violation` of a float64 (nv,) v, computed without checking v (a
    solver's own result); NaN in v gives NaN."""
    return _violation(v, bounds.lower, bounds.upper, bounds.A, bounds.linear_lower, bounds.linear_upper)


def _is_float_vector(value: object) -> bool:
    """Whether ``value`` is a 1-D float64 numpy array."""
    return value.__class__ is np.ndarray and value.dtype == np.float64 and value.ndim == 1  # type: ignore[attr-defined]


def _float_array(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidArrayError(f"{name} must be a numeric array; got {value!r}") from exc


@compiled
def intersect_into(
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    other_lower: npt.NDArray[np.float64],
    other_upper: npt.NDArray[np.float64],
) -> None:
    """The box [lower, upper] (nv,) intersected with [other_lower, other_upper] in place: each
    entry max(lower, other_lower), min(upper, other_upper), the other's value on a tie (as numpy's
    ``maximum`` and ``minimum``, so -0.0 and 0.0 resolve alike). NaN-free inputs (checked bounds)."""
    for i in range(lower.shape[0]):
        lower[i] = lower[i] if lower[i] > other_lower[i] else other_lower[i]
        upper[i] = upper[i] if upper[i] < other_upper[i] else other_upper[i]


@compiled
def _violation(
    v: npt.NDArray[np.float64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    A: npt.NDArray[np.float64],
    linear_lower: npt.NDArray[np.float64],
    linear_upper: npt.NDArray[np.float64],
) -> float:
    """max(0, lower − v, v − upper, linear_lower − A v, A v − linear_upper); NaN in v gives NaN."""
    worst = 0.0
    for k in range(v.shape[0]):
        if not math.isfinite(v[k]):
            return math.nan
        worst = max(worst, lower[k] - v[k], v[k] - upper[k])
    for i in range(A.shape[0]):
        total = 0.0
        for k in range(v.shape[0]):
            total += A[i, k] * v[k]
        worst = max(worst, linear_lower[i] - total, total - linear_upper[i])
    return worst


@compiled
def _bounds_error(
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    A_flat: npt.NDArray[np.float64],
    linear_lower: npt.NDArray[np.float64],
    linear_upper: npt.NDArray[np.float64],
) -> tuple[int, int]:
    """(code, index) of the first broken rule (code 0: none): 1 lower NaN, 2 upper NaN, 3 upper <
    lower, 4 A not finite, 5 linear_lower NaN, 6 linear_upper NaN, 7 linear_upper < linear_lower."""
    for i in range(lower.shape[0]):
        if math.isnan(lower[i]):
            return 1, i
        if math.isnan(upper[i]):
            return 2, i
        if upper[i] < lower[i]:
            return 3, i
    for i in range(A_flat.shape[0]):
        if not math.isfinite(A_flat[i]):
            return 4, i
    for i in range(linear_lower.shape[0]):
        if math.isnan(linear_lower[i]):
            return 5, i
        if math.isnan(linear_upper[i]):
            return 6, i
        if linear_upper[i] < linear_lower[i]:
            return 7, i
    return 0, 0


def _bounds_message(
    code: int,
    i: int,
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    A_flat: npt.NDArray[np.float64],
    linear_lower: npt.NDArray[np.float64],
    linear_upper: npt.NDArray[np.float64],
) -> str:
    """The message of a :func:`_bounds_error` code at index i."""
    if code == 3:
        return f"upper must be ≥ lower; got upper[{i}]={upper[i]} < lower[{i}]={lower[i]}"
    if code == 4:
        return f"A must be finite; got {A_flat[i]} at flat index {i}"
    if code == 7:
        return (
            f"linear_upper must be ≥ linear_lower; got linear_upper[{i}]={linear_upper[i]} "
            f"< linear_lower[{i}]={linear_lower[i]}"
        )
    name, values = {1: ("lower", lower), 2: ("upper", upper), 5: ("linear_lower", linear_lower)}.get(
        code, ("linear_upper", linear_upper)
    )
    return f"{name} must not be NaN; got {name}[{i}]={values[i]}"
