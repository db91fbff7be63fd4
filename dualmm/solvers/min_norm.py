"""The paper's solver: the minimum-norm velocity of Eq. (11), v = Jᵀ(JJᵀ)⁻¹b."""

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
    minimum_norm,
    singular_task_error,
)
from .priorities import lexicographic
from .problem import MinimumNormSettings, VelocityProblem, VelocitySolution

__all__ = ["MinNormSolver"]


class MinNormSolver(Solver):
    """v = Jᵀ(JJᵀ)⁻¹b (Eq. (11)); with a secondary v0, v = v0 + Jᵀ(JJᵀ)⁻¹(b − J v0).

    Exact, and undefined at singular J: below ``singular_threshold`` it raises rather than return
    a velocity dominated by round-off. Bounds are not enforced, only measured. A problem with
    priority ``levels`` is solved level by level in the null space of the levels above
    (:func:`~dualmm.solvers.priorities.lexicographic`; a rank-deficient level raises).

    Args:
        singular_threshold: σ_min(J) below which J counts as singular (default
            :data:`~dualmm.solvers.base.DEFAULT_SINGULAR_THRESHOLD` = 1e-6).

    Raises:
        InvalidParameterError: threshold not finite and > 0.
    """

    name: ClassVar[str] = "min_norm"

    def __init__(self, singular_threshold: float = DEFAULT_SINGULAR_THRESHOLD) -> None:
        self.singular_threshold = check_singular_threshold(singular_threshold)

    def compiled_stage(self) -> MinimumNormSettings | None:
        """(None, threshold): Eq. (11) itself; None for a subclass that overrides ``solve`` or
        ``velocity``."""
        if not self._inherits(MinNormSolver, ("solve", "velocity")):
            return None
        return MinimumNormSettings(None, self.singular_threshold)

    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """Eq. (11).

        Raises:
            SingularTaskError: σ_min(J) < singular_threshold; the message suggests the damped solver.
        """
        if problem.levels is not None:  # priority levels: the null-space projections, level by level
            return lexicographic(problem, problem.levels, None, self.singular_threshold, None, self.name)
        v, sigma_min = minimum_norm(problem, None, self.singular_threshold)
        if v is None:
            raise singular_task_error(sigma_min, self.singular_threshold, self.name)
        return VelocitySolution(v, "ok", sigma_min, bounds_violation(problem, v))

    def velocity(self, problem: VelocityProblem) -> npt.NDArray[np.float64]:
        """The v of :meth:`solve`, bit for bit, without its record: σ_min is computed only where the
        Cholesky factor does not already prove J regular (:func:`~dualmm.solvers.base.certified_velocity`).

        Raises:
            As :meth:`solve`.
        """
        if problem.levels is not None:
            return self.solve(problem).v
        return certified_velocity(problem, None, self.singular_threshold, self.name)
