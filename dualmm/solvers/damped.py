"""Damped least squares with variable damping: exact away from singularities, bounded through them."""

from __future__ import annotations

from typing import ClassVar

from ..core.checks import positive_finite
from .base import Solver, bounds_violation, gram, right_inverse, smallest_singular_value
from .priorities import lexicographic
from .problem import VelocityProblem, VelocitySolution

__all__ = ["DampedSolver"]


class DampedSolver(Solver):
    """v = v0 + Jᵀ(JJᵀ + λ²I)⁻¹(b − J v0) with the variable damping of Maciejewski & Klein (1988)

        λ² = 0                              if σ_min ≥ ε,
        λ² = (1 − (σ_min/ε)²) λ_max²        otherwise,

    σ_min the smallest singular value of J. Away from singularities this is Eq. (11) exactly (no
    bias in the regular case); λ rises continuously from 0 at σ_min = ε to λ_max at σ_min = 0.
    Along the singular direction the gain σ/(σ² + λ²) never exceeds max(1/ε, 1/(2λ_max)) (1/ε when
    ε = λ_max), so ‖v‖ ≤ ‖b‖·max(1/ε, 1/(2λ_max)) through a singularity. Bounds are only measured.

    The defaults ε = λ_max = 0.04 leave about 99 % of random youBot configurations undamped
    (σ_min of the formation Jacobian over 2000 random configurations: 1st percentile 0.042,
    median 0.13) and cap the singular-direction gain at 25.

    Args:
        threshold: ε, the σ_min below which damping starts.
        max_damping: λ_max, the damping at σ_min = 0.

    Raises:
        InvalidParameterError: an option not finite and > 0.
    """

    name: ClassVar[str] = "damped"

    def __init__(self, threshold: float = 0.04, max_damping: float = 0.04) -> None:
        self.threshold = positive_finite("threshold", threshold)
        self.max_damping = positive_finite("max_damping", max_damping)

    def damping(self, sigma_min: float) -> float:
        """λ [same units as σ] for a smallest singular value σ_min."""
        if sigma_min >= self.threshold:
            return 0.0
        return self.max_damping * (1.0 - (sigma_min / self.threshold) ** 2) ** 0.5

    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """Damped least squares; status "ok" when λ = 0, "damped" otherwise. Never raises on singular J.

        With priority ``levels``: each level in the null space of the levels above, damped only
        where that level is rank-deficient (σ_i < ``threshold``, λ(σ_i) on its rows alone:
        :func:`~dualmm.solvers.priorities.lexicographic`).
        """
        if problem.levels is not None:
            return lexicographic(problem, problem.levels, None, self.threshold, self.damping, self.name)
        G = gram(problem.J, None)  # (m, m) J Jᵀ
        sigma_min = smallest_singular_value(G)
        damping = self.damping(sigma_min)
        if damping > 0.0:
            G.flat[:: G.shape[0] + 1] += damping * damping
        v = right_inverse(problem, G)
        status = "damped" if damping > 0.0 else "ok"
        return VelocitySolution(v, status, sigma_min, bounds_violation(problem, v), {"damping": damping})
