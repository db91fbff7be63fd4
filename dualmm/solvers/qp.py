"""The bounded problem the paper names but does not solve: least squares on J v = b under velocity bounds.

Solver choice, measured on this problem (nv = 11, a box on all 11 components, the (4, 11)
wheel-speed matrix two-sided = 8 inequalities, ε = 1e-8): 100 random problems, each call timed from
Python as the best of 3 × 50 calls; median / 95th percentile / max of the 100 per-problem times,
the cost above daqp's optimum at primal_tol 1e-13, and the largest bound violation:

    daqp 0.11, primal_tol 1e-10             15 /   19 /   31 µs   +0        2e-15
    proxsuite 0.8 dense solve(), 1e-9      163 / 6160 / 7600 µs   +7e-6     9e-10
    proxsuite 0.8 dense solve(), 1e-6      126 /  175 /  203 µs   +7e-6     1e-6
    proxsuite 0.8 QP.update + solve, 1e-9  102 / 5607 / 9499 µs   +6 (*)    9e-10

(*) one problem of the 100 wrongly reported primal-infeasible after ``update``.

daqp, a dual active-set method, is 7–10× faster at this size, holds the active constraints with
equality, and is exact where proxsuite's augmented Lagrangian converges slowly on the nearly
singular Hessian JᵀJ + εM (rank 6 plus ε): it is the solver here. The whole
:meth:`QPSolver.solve` (shortcut test, cost, daqp, violation check) took 54 µs median, 113 µs max
on the same problems.
"""

from __future__ import annotations

from typing import ClassVar

import daqp
import numpy as np
import numpy.typing as npt

from .._checks import positive_finite
from ..bounds import VelocityBounds
from ..errors import InfeasibleProblemError
from .base import (
    DEFAULT_SINGULAR_THRESHOLD,
    Solver,
    check_singular_threshold,
    check_weights,
    check_weights_fit,
    gram,
    right_inverse,
    smallest_singular_value,
)
from .problem import VelocityProblem, VelocitySolution

__all__ = ["QPSolver"]

_DAQP_OPTIMAL = (1, 2)  # optimal, soft-optimal
_DAQP_INFEASIBLE = -1
_RETRY_REGULARIZATION_FACTOR = 1e3  # after a daqp failure other than infeasibility, retry with 1000 ε
_PHASE1_VELOCITY_WEIGHT = 1e-6  # δ of the recovery's phase 1: min ½‖s‖² + ½δ‖v‖²
_RELAXATION_MARGIN = 1e-7  # relative widening of the relaxed rows in the recovery's phase 2


class QPSolver(Solver):
    """minimise ‖J v − b‖² + ε‖v − v0‖²_M  s.t.  lower ≤ v ≤ upper,  linear_lower ≤ A v ≤ linear_upper.

    M = diag(weights) (I by default), v0 the secondary velocity (0 by default), ε the
    ``regularization``: it makes the Hessian JᵀJ + εM positive definite and picks, among the
    velocities with the least task residual, the one nearest v0 in the M-norm.

    Steps, cheapest first:

    1. The ε → 0 limit of the problem without bounds is the weighted minimum-norm velocity
       v* = v0 + M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹(b − J v0). When J is regular and v* satisfies every bound, v* is
       the solution (zero residual, least norm): status "ok", equal to min_norm (M = I, no v0) to
       round-off. No QP is solved.
    2. Otherwise the QP, solved by daqp: status "constrained" (or "regularized" without bounds,
       when J is singular).
    3. Bounds that contradict each other (the box and the linear rows have no common point), or
       that daqp reports so: phase 1 finds the box point v1 nearest the linear rows (min ½‖s‖² +
       ½δ‖v‖², δ = 1e-6, ll ≤ A v + s ≤ lu), so the box holds and the rows are relaxed by the
       least amount (to O(δ)); phase 2 optimises the task within the rows relaxed to A v1.
       Status "recovered", ``info["linear_violation"]``; "constrained" with ``info["recovered"]``
       when the rows turn out to hold (daqp misreports very thin feasible sets as infeasible).
    4. daqp failing otherwise (cycling, iteration limit): one retry with 1000 ε (status
       "constrained", ``info["retry_exitflag"]``), then the regularised least-squares velocity
       clipped to the box. Status "clipped" (the linear rows may then be broken).

    ε = 1e-8 (default): on 1000 random problems (J 6 × 11, one in five rank-deficient, random box
    and wheel rows) daqp failed (cycled) 7 times at ε = 1e-9 and never at 1e-8 to 1e-5, while the
    bias it puts on J v grows as ε/σ² (1e-7 at ε = 1e-8 for σ ≈ 0.3, 1e-5 at ε = 1e-6).

    Args:
        weights: (nv,) diagonal of M, every entry > 0; None for M = I.
        regularization: ε > 0.
        singular_threshold: σ_min(J M^(-1/2)) below which step 1 is skipped.
        primal_tol: daqp's primal feasibility tolerance: bounds hold to this.
        iter_limit: daqp's iteration limit.

    Raises:
        InvalidParameterError: an option not finite and > 0.
        InvalidArrayError: weights not a finite positive vector.
    """

    name: ClassVar[str] = "qp"
    enforces_bounds: ClassVar[bool] = True

    def __init__(
        self,
        weights: npt.ArrayLike | None = None,
        regularization: float = 1e-8,
        singular_threshold: float = DEFAULT_SINGULAR_THRESHOLD,
        primal_tol: float = 1e-10,
        iter_limit: int = 1000,
    ) -> None:
        self.weights = check_weights(weights)
        self._inverse = None if self.weights is None else 1.0 / self.weights  # diagonal of M⁻¹
        self.regularization = positive_finite("regularization", regularization)
        self.singular_threshold = check_singular_threshold(singular_threshold)
        self.primal_tol = positive_finite("primal_tol", primal_tol)
        self.iter_limit = int(positive_finite("iter_limit", iter_limit))

    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """The bounded least-squares velocity; never NaN.

        Raises:
            InvalidArrayError: weights not of length nv.
            InfeasibleProblemError: no finite velocity could be computed (not expected: the
                box is finite, so clipping always gives one).
        """
        check_weights_fit(self._inverse, problem.nv)
        bounds = problem.bounds
        G = gram(problem.J, self._inverse)  # (m, m) J M⁻¹ Jᵀ
        sigma_min = smallest_singular_value(G)
        if sigma_min >= self.singular_threshold:
            v = right_inverse(problem, G, self._inverse)
            if bounds is None or _satisfies(bounds, v):
                return VelocitySolution(v, "ok", sigma_min, 0.0, {"qp": False})
        H, f = self._cost(problem)
        if bounds is None:
            v = np.linalg.solve(H, -f)
            return _finite(VelocitySolution(v, "regularized", sigma_min, 0.0, {"qp": False}))
        v, flag, iterations = self._daqp(H, f, bounds.A, bounds)
        info = {"qp": True, "exitflag": flag, "iterations": iterations}
        if flag not in _DAQP_OPTIMAL and flag != _DAQP_INFEASIBLE:  # cycling, iteration limit, ...
            H, f = self._cost(problem, _RETRY_REGULARIZATION_FACTOR)
            v, flag, iterations = self._daqp(H, f, bounds.A, bounds)
            info.update(retry_exitflag=flag, retry_iterations=iterations)
        if flag in _DAQP_OPTIMAL:
            return _finite(VelocitySolution(v, "constrained", sigma_min, bounds.violation(v), info))
        if flag == _DAQP_INFEASIBLE:
            recovered = self._recover(problem, bounds)
            if recovered is not None:
                v, info["linear_violation"] = recovered
                info["recovered"] = True
                status = "recovered" if info["linear_violation"] > self.primal_tol else "constrained"
                return _finite(VelocitySolution(v, status, sigma_min, bounds.violation(v), info))
        v = np.clip(np.linalg.solve(H, -f), bounds.lower, bounds.upper)
        return _finite(VelocitySolution(v, "clipped", sigma_min, bounds.violation(v), info))

    def _cost(
        self, problem: VelocityProblem, factor: float = 1.0
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """H (nv, nv), f (nv,) of ½vᵀHv + fᵀv = ½(‖Jv − b‖² + ε‖v − v0‖²_M) + const, ε scaled by factor."""
        J, nv = problem.J, problem.nv
        epsilon_weights = factor * self.regularization * (1.0 if self._inverse is None else self.weights)
        H = J.T @ J
        H.flat[:: nv + 1] += epsilon_weights
        f = -(problem.b @ J)
        if problem.secondary is not None:
            f -= epsilon_weights * problem.secondary
        return H, f

    def _daqp(
        self,
        H: npt.NDArray[np.float64],
        f: npt.NDArray[np.float64],
        A: npt.NDArray[np.float64],
        bounds: VelocityBounds,
        linear_lower: npt.NDArray[np.float64] | None = None,
        linear_upper: npt.NDArray[np.float64] | None = None,
    ) -> tuple[npt.NDArray[np.float64], int, int]:
        """daqp on ½xᵀHx + fᵀx: the first nv entries of x in the box of ``bounds``, and
        linear_lower ≤ A x ≤ linear_upper (the bounds' linear rows by default)."""
        linear_lower = bounds.linear_lower if linear_lower is None else linear_lower
        linear_upper = bounds.linear_upper if linear_upper is None else linear_upper
        upper = np.concatenate((bounds.upper, linear_upper))
        lower = np.concatenate((bounds.lower, linear_lower))
        sense = np.zeros(upper.shape[0], dtype=np.int32)
        A = np.require(A, np.float64, ("C", "W"))  # daqp takes writable C-ordered buffers only
        x, _, flag, info = daqp.solve(
            H, f, A, upper, lower, sense, primal_tol=self.primal_tol, iter_limit=self.iter_limit
        )
        return x, int(flag), int(info["iterations"])

    def _recover(
        self, problem: VelocityProblem, bounds: VelocityBounds
    ) -> tuple[npt.NDArray[np.float64], float] | None:
        """Step 3: the box point nearest the linear rows, then the task within the rows relaxed to it.

        Phase 1 (variables [v, s], (nv + m)): min ½‖s‖² + ½δ‖v‖² s.t. box, ll ≤ A v + s ≤ lu — always
        feasible and well conditioned. Phase 2: the task QP (with the retry ε) on the rows relaxed
        to A v1 plus a 1e-7 relative margin (daqp misreports a set that thin as infeasible); v1
        itself if that fails.
        """
        nv, m = bounds.nv, bounds.A.shape[0]
        H_phase1 = np.zeros((nv + m, nv + m))
        H_phase1.flat[:: nv + m + 1] = np.concatenate((np.full(nv, _PHASE1_VELOCITY_WEIGHT), np.ones(m)))
        A_phase1 = np.hstack((bounds.A, np.eye(m)))  # ll ≤ A v + s ≤ lu, s free
        x, flag, _ = self._daqp(H_phase1, np.zeros(nv + m), A_phase1, bounds)
        if flag not in _DAQP_OPTIMAL:
            return None
        v = x[:nv]
        Av = bounds.A @ v
        margin = _RELAXATION_MARGIN * (1.0 + np.abs(Av))
        relaxed_lower = np.minimum(bounds.linear_lower, Av - margin)
        relaxed_upper = np.maximum(bounds.linear_upper, Av + margin)
        H, f = self._cost(problem, _RETRY_REGULARIZATION_FACTOR)
        polished, flag, _ = self._daqp(H, f, bounds.A, bounds, relaxed_lower, relaxed_upper)
        if flag in _DAQP_OPTIMAL:
            v = polished
            Av = bounds.A @ v
        violation = max(
            np.max(bounds.linear_lower - Av, initial=0.0), np.max(Av - bounds.linear_upper, initial=0.0)
        )
        return v, float(violation)


def _satisfies(bounds: VelocityBounds, v: npt.NDArray[np.float64]) -> bool:
    """Whether v satisfies every bound exactly (no tolerance)."""
    if np.any(v < bounds.lower) or np.any(v > bounds.upper):
        return False
    Av = bounds.A @ v
    return not (np.any(Av < bounds.linear_lower) or np.any(Av > bounds.linear_upper))


def _finite(solution: VelocitySolution) -> VelocitySolution:
    if not np.all(np.isfinite(solution.v)):
        raise InfeasibleProblemError(
            f"the qp solver found no finite velocity (status {solution.status!r}); check the bounds and J"
        )
    return solution
