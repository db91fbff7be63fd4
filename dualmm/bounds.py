"""Velocity bounds on v: a box and two-sided linear inequalities, the constraints of the QP.

The robot layer builds them (joint position limits over one period, joint speed limits, the
mecanum wheel-speed limit); the controller consumes them without knowing where they came from.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt

from . import _kernels
from ._checks import as_array
from .errors import InvalidArrayError, InvalidParameterError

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
        lower = np.asarray(self.lower, dtype=np.float64)
        if lower.ndim != 1:
            raise InvalidArrayError(f"lower must be a vector; got shape {lower.shape}")
        nv = lower.shape[0]
        lower = as_array("lower", lower, (nv,))
        upper = as_array("upper", self.upper, (nv,))
        A = np.asarray(self.A, dtype=np.float64)
        A = as_array("A", A.reshape(0, nv) if A.size == 0 else A, (None, nv))
        m = A.shape[0]
        linear_lower = np.asarray(self.linear_lower, dtype=np.float64)
        linear_upper = np.asarray(self.linear_upper, dtype=np.float64)
        for name, value in (("linear_lower", linear_lower), ("linear_upper", linear_upper)):
            if value.shape != (m,) or np.isnan(value).any():  # ±inf allowed: a one-sided row
                raise InvalidArrayError(f"{name} must have shape ({m},) without NaN; got {value!r}")
        if (upper < lower).any():
            i = int(np.argmax(upper < lower))
            raise InvalidArrayError(
                f"upper must be ≥ lower; got upper[{i}]={upper[i]} < lower[{i}]={lower[i]}"
            )
        if (linear_upper < linear_lower).any():
            raise InvalidArrayError("linear_upper must be ≥ linear_lower")
        self.__dict__.update(
            lower=lower, upper=upper, A=A, linear_lower=linear_lower, linear_upper=linear_upper
        )

    @classmethod
    def _of_checked(
        cls,
        lower: npt.NDArray[np.float64],
        upper: npt.NDArray[np.float64],
        A: npt.NDArray[np.float64],
        linear_lower: npt.NDArray[np.float64],
        linear_upper: npt.NDArray[np.float64],
    ) -> VelocityBounds:
        """Bounds from arrays their caller guarantees to pass :meth:`__post_init__`'s checks
        (float64, consistent shapes, finite box, no NaN, upper ≥ lower), e.g. those the robot
        builds every period from its checked limits: the checks are not repeated."""
        bounds = object.__new__(cls)
        bounds.__dict__.update(
            lower=lower, upper=upper, A=A, linear_lower=linear_lower, linear_upper=linear_upper
        )
        return bounds

    @staticmethod
    def combine(bounds: Sequence[VelocityBounds]) -> VelocityBounds:
        """The bounds holding all of ``bounds``: the boxes intersected, the linear rows stacked.

        Raises:
            InvalidParameterError: no bounds, or bounds of different nv.
            InvalidArrayError: boxes with no common point.
        """
        if not bounds or len({b.nv for b in bounds}) != 1:
            raise InvalidParameterError(
                f"combine needs one or more bounds of the same nv; got nv {[b.nv for b in bounds]}"
            )
        return VelocityBounds(
            np.max([b.lower for b in bounds], axis=0),
            np.min([b.upper for b in bounds], axis=0),
            np.vstack([b.A for b in bounds]),
            np.concatenate([b.linear_lower for b in bounds]),
            np.concatenate([b.linear_upper for b in bounds]),
        )

    @property
    def nv(self) -> int:
        """Number of velocity components."""
        return int(self.lower.shape[0])

    @classmethod
    def box(cls, lower: npt.ArrayLike, upper: npt.ArrayLike) -> VelocityBounds:
        """Bounds with a box only, no linear constraint."""
        lower = np.asarray(lower, dtype=np.float64)
        upper = cast("npt.NDArray[np.float64]", upper)  # converted and checked by __post_init__
        return cls(lower, upper, np.zeros((0, lower.shape[0])), np.zeros(0), np.zeros(0))

    def _violation_of_checked(self, v: npt.NDArray[np.float64]) -> float:
        """:meth:`violation` of a v the caller guarantees to be a float64 (nv,) array (e.g. a
        solver's own result): the check is not repeated; NaN in v gives NaN."""
        return _kernels.bounds_violation(
            v, self.lower, self.upper, self.A, self.linear_lower, self.linear_upper
        )

    def violation(self, v: npt.ArrayLike) -> float:
        """Largest amount by which ``v`` (nv,) breaks a bound (0 when it satisfies all, exactly:
        no tolerance), max(0, lower − v, v − upper, linear_lower − A v, A v − linear_upper).

        Raises:
            InvalidArrayError: v not finite or not (nv,).
        """
        return self._violation_of_checked(as_array("v", v, (self.nv,)))
