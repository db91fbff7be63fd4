"""Velocity bounds on v: a box and two-sided linear inequalities, the constraints of the QP.

The robot layer builds them (joint position limits over one period, joint speed limits, the
mecanum wheel-speed limit); the controller consumes them without knowing where they came from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._checks import as_array
from .errors import InvalidArrayError

__all__ = ["VelocityBounds"]


@dataclass(frozen=True)
class VelocityBounds:
    """Constraints ``lower ≤ v ≤ upper`` and ``linear_lower ≤ A v ≤ linear_upper``.

    Attributes:
        lower: (nv,) lower bound on each velocity component [m/s or rad/s].
        upper: (nv,) upper bound, ``upper ≥ lower``.
        A: (m, nv) matrix of the linear constraints (m = 0 when there are none), e.g. the
            mecanum wheel speeds as a function of v.
        linear_lower: (m,) lower bound on ``A v``.
        linear_upper: (m,) upper bound on ``A v``.
    """

    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    A: npt.NDArray[np.float64]
    linear_lower: npt.NDArray[np.float64]
    linear_upper: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        nv = np.shape(self.lower)[0] if np.ndim(self.lower) == 1 else -1
        if nv < 0:
            raise InvalidArrayError(f"lower must be a vector; got shape {np.shape(self.lower)}")
        lower = as_array("lower", self.lower, (nv,))
        upper = as_array("upper", self.upper, (nv,))
        A = np.asarray(self.A, dtype=np.float64)
        A = as_array("A", A.reshape(0, nv) if A.size == 0 else A, (None, nv))
        m = A.shape[0]
        linear_lower = np.asarray(self.linear_lower, dtype=np.float64)
        linear_upper = np.asarray(self.linear_upper, dtype=np.float64)
        for name, value in (("linear_lower", linear_lower), ("linear_upper", linear_upper)):
            if value.shape != (m,) or np.any(np.isnan(value)):
                raise InvalidArrayError(f"{name} must have shape ({m},) without NaN; got {value!r}")
        if np.any(upper < lower):
            i = int(np.argmax(upper < lower))
            raise InvalidArrayError(
                f"upper must be ≥ lower; got upper[{i}]={upper[i]} < lower[{i}]={lower[i]}"
            )
        if np.any(linear_upper < linear_lower):
            raise InvalidArrayError("linear_upper must be ≥ linear_lower")
        for field, value in (
            ("lower", lower),
            ("upper", upper),
            ("A", A),
            ("linear_lower", linear_lower),
            ("linear_upper", linear_upper),
        ):
            object.__setattr__(self, field, value)

    @property
    def nv(self) -> int:
        """Number of velocity components."""
        return int(self.lower.shape[0])

    @classmethod
    def box(cls, lower: npt.ArrayLike, upper: npt.ArrayLike) -> VelocityBounds:
        """Bounds with a box only, no linear constraint."""
        lower = np.asarray(lower, dtype=np.float64)
        return cls(lower, upper, np.zeros((0, lower.shape[0])), np.zeros(0), np.zeros(0))

    def violation(self, v: npt.ArrayLike) -> float:
        """Largest amount by which ``v`` (nv,) breaks a bound (0 when it satisfies all)."""
        v = as_array("v", v, (self.nv,))
        Av = self.A @ v
        return float(
            max(
                0.0,
                np.max(self.lower - v, initial=0.0),
                np.max(v - self.upper, initial=0.0),
                np.max(self.linear_lower - Av, initial=0.0),
                np.max(Av - self.linear_upper, initial=0.0),
            )
        )
