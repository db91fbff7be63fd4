"""Damped least squares with variable damping: exact away from singularities, bounded through them.

The formula is one compiled kernel, :func:`damped_least_squares_into`, which both
:class:`DampedSolver` (the per-call API) and the composed loop's damped stage
(:func:`dualmm.loop.stages.damped_least_squares`) call.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from ..core.checks import positive_finite
from ..core.compile import compiled_once
from ..errors import SingularTaskError
from ._kernels import (
    certainly_regular,
    cholesky,
    cholesky_solve,
    damping_kernel,
    gram_kernel,
    smallest_singular_value_kernel,
)
from .base import Solver, _finite, bounds_violation, gram_overflow_error
from .priorities import LevelDamping, lexicographic
from .problem import DampedSettings, VelocityProblem, VelocitySolution

__all__ = ["DampedSolver", "damped_least_squares_into", "damping_kernel"]

FloatArray = npt.NDArray[np.float64]

_NONE = np.zeros(0)  # the kernel's placeholder for "no secondary velocity"
_NONE.setflags(write=False)


@compiled_once
def damped_least_squares_into(
    J: FloatArray,
    b: FloatArray,
    secondary: FloatArray,
    has_secondary: bool,
    threshold: float,
    max_damping: float,
    certify: bool,
    G: FloatArray,
    L: FloatArray,
    y: FloatArray,
    v: FloatArray,
) -> tuple[bool, float, float]:
    """v = v0 + Jᵀ(JJᵀ + λ²I)⁻¹(b − J v0) into ``v`` (nv,) for J (m, nv), b (m,), v0 = ``secondary``
    when ``has_secondary``, λ = :func:`damping_kernel` (σ_min of J, ε = ``threshold``, λ_max =
    ``max_damping``): (solved, σ_min, λ). ``solved`` is False (v untouched) when JJᵀ + λ²I is not
    numerically positive definite (a Cholesky pivot ≤ 0).

    With ``certify``, σ_min ≥ ε is first proved from the Cholesky factor of JJᵀ
    (:func:`dualmm.solvers._kernels.certainly_regular`: λ_min ≥ 1/‖L⁻¹‖²_F), and σ_min is computed
    (LAPACK ``syevd``) only when that proof fails, NaN in its place otherwise; λ = 0 either way
    and v the same bits. G, L (m, m) and y (m,) are workspace.

    Raises:
        LinAlgError: (from LAPACK) JJᵀ not finite.
    """
    gram_kernel(J, secondary, False, G)  # G = J Jᵀ (the weights' placeholder unused)
    sigma_min, damping = math.nan, 0.0
    if not (certify and cholesky(G, L) and certainly_regular(L, threshold, y)):
        sigma_min = smallest_singular_value_kernel(G)
        damping = damping_kernel(sigma_min, threshold, max_damping)
        if damping > 0.0:
            for i in range(G.shape[0]):
                G[i, i] += damping * damping
        if not cholesky(G, L):
            return False, sigma_min, damping
    cholesky_solve(J, L, b, secondary, False, secondary, has_secondary, y, v)
    return True, sigma_min, damping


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
        """λ [same units as σ] for a smallest singular value σ_min (:func:`damping_kernel`)."""
        return damping_kernel(float(sigma_min), self.threshold, self.max_damping)

    def compiled_stage(self) -> DampedSettings | None:
        """(ε, λ_max) for the composed loop's damped stage, which runs :func:`damped_least_squares_into`
        as :meth:`solve` does; None for a subclass that overrides ``solve``, ``velocity`` or
        ``damping``."""
        if not self._inherits(DampedSolver, ("solve", "velocity", "damping")):
            return None
        return DampedSettings(self.threshold, self.max_damping)

    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """Damped least squares; status "ok" when λ = 0, "damped" otherwise. Never raises on singular J.

        With priority ``levels``: each level in the null space of the levels above, damped only
        where that level is rank-deficient (σ_i < ``threshold``, λ(σ_i) of :func:`damping_kernel` on
        its rows alone: :func:`~dualmm.solvers.priorities.lexicographic`, compiled).

        Raises:
            InvalidArrayError: J Jᵀ or v overflows float64.
            SingularTaskError: JJᵀ + λ²I not numerically positive definite (λ too small for the
                round-off of J Jᵀ).
        """
        if problem.levels is not None:
            variable = LevelDamping(self.max_damping)  # λ(σ_i) of :func:`damping_kernel`
            return lexicographic(problem, problem.levels, None, self.threshold, variable, self.name)
        v, sigma_min, damping = self._solve(problem, certify=False)
        status = "damped" if damping > 0.0 else "ok"
        return VelocitySolution(v, status, sigma_min, bounds_violation(problem, v), {"damping": damping})

    def velocity(self, problem: VelocityProblem) -> FloatArray:
        """The v of :meth:`solve` without its record: σ_min is computed only where the Cholesky
        factor does not already prove σ_min ≥ ε (then λ = 0).

        Raises:
            As :meth:`solve`.
        """
        if problem.levels is not None:
            return self.solve(problem).v
        return self._solve(problem, certify=True)[0]

    def _solve(self, problem: VelocityProblem, *, certify: bool) -> tuple[FloatArray, float, float]:
        """(v, σ_min, λ) of :func:`damped_least_squares_into` on ``problem``."""
        J = problem.J
        m, nv = J.shape
        secondary = _NONE if problem.secondary is None else problem.secondary
        v = np.empty(nv)
        try:
            solved, sigma_min, damping = damped_least_squares_into(
                J, problem.b, secondary, problem.secondary is not None, self.threshold,
                self.max_damping, certify, np.empty((m, m)), np.empty((m, m)), np.empty(m), v,
            )  # fmt: skip
        except np.linalg.LinAlgError as exc:  # LAPACK refuses a J Jᵀ with inf entries
            raise gram_overflow_error() from exc
        if not solved:
            raise SingularTaskError(
                "the (damped) Gram matrix of the task Jacobian is not numerically positive definite; "
                "increase the damping"
            )
        return _finite(v), sigma_min, damping
