"""Weighted minimum norm: the cheapest v (in ½vᵀMv) that achieves J v = b, plus a null-space objective."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import numpy.typing as npt

from .base import (
    DEFAULT_SINGULAR_THRESHOLD,
    Solver,
    bounds_violation,
    certified_velocity,
    check_singular_threshold,
    check_weights,
    check_weights_fit,
    minimum_norm,
    singular_task_error,
)
from .priorities import lexicographic
from .problem import MinimumNormSettings, VelocityProblem, VelocitySolution

__all__ = ["WeightedSolver"]


class WeightedSolver(Solver):
    """min ½(v − v0)ᵀM(v − v0) s.t. J v = b, M = diag(weights):

        v = v0 + M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹(b − J v0).

    Without a secondary velocity v0 this is min ½vᵀMv; a large weight makes a joint (e.g. the
    platform columns) costlier, so the arms do more of the work. v0 (``problem.secondary``, e.g. a
    pull of the arms towards a posture) enters through the M-weighted null-space projector
    I − M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹J, so it never changes J v. With ``weights=None`` (M = I) and no v0 this
    is Eq. (11). Bounds are only measured. Priority ``levels``: each level in the M-weighted
    null space of the levels above (:func:`~dualmm.solvers.priorities.lexicographic`).

    Args:
        weights: (nv,) diagonal of M, every entry > 0; None for M = I.
        singular_threshold: σ_min(J M^(-1/2)) below which the task counts as singular.

    Raises:
        InvalidArrayError: weights not a finite positive vector.
        InvalidParameterError: threshold not finite and > 0.
    """

    name: ClassVar[str] = "weighted"

    def __init__(
        self, weights: npt.ArrayLike | None = None, singular_threshold: float = DEFAULT_SINGULAR_THRESHOLD
    ) -> None:
        self.weights = check_weights(weights)
        self._inverse = None if self.weights is None else 1.0 / self.weights  # diagonal of M⁻¹
        self.singular_threshold = check_singular_threshold(singular_threshold)

    def compiled_stage(self) -> MinimumNormSettings | None:
        """(M⁻¹ diagonal, threshold): the weighted minimum norm; None for a subclass that overrides
        ``solve`` or ``velocity``."""
        if not self._inherits(WeightedSolver, ("solve", "velocity")):
            return None
        return MinimumNormSettings(self._inverse, self.singular_threshold)

    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """The weighted minimum-norm velocity.

        Raises:
            InvalidArrayError: weights not of length nv.
            SingularTaskError: σ_min(J M^(-1/2)) < singular_threshold.
        """
        check_weights_fit(self._inverse, problem.nv)
        if problem.levels is not None:  # priority levels: the M-weighted null-space projections
            return lexicographic(
                problem, problem.levels, self._inverse, self.singular_threshold, None, self.name
            )
        v, sigma_min = minimum_norm(problem, self._inverse, self.singular_threshold)
        if v is None:
            raise singular_task_error(sigma_min, self.singular_threshold, self.name)
        return VelocitySolution(v, "ok", sigma_min, bounds_violation(problem, v))

    def velocity(self, problem: VelocityProblem) -> npt.NDArray[np.float64]:
        """The v of :meth:`solve`, bit for bit, without its record: σ_min is computed only where the
        Cholesky factor does not already prove J regular (:func:`~dualmm.solvers.base.certified_velocity`).

        Raises:
            As :meth:`solve`.
        """
        check_weights_fit(self._inverse, problem.nv)
        if problem.levels is not None:
            return self.solve(problem).v
        return certified_velocity(problem, self._inverse, self.singular_threshold, self.name)
