"""The bounded problem the paper names but does not solve: least squares on J v = b under velocity bounds.

Solved by daqp, a dual active-set method: at this size (nv ≈ 11, a box and a few linear rows) it
is exact, holds the active constraints with equality, and where proxsuite's augmented Lagrangian
converges slowly on the nearly singular Hessian JᵀJ + εM it does not; the measurements behind
this choice and the defaults below are in docs/DESIGN.md §8.
"""

from __future__ import annotations

from typing import Any, ClassVar

import daqp
import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds, bounds_violation
from ..core.checks import non_negative, positive_finite, positive_int
from ..core.compile import all_finite
from ..errors import InfeasibleProblemError
from . import _kernels as kernels
from ._daqp_kernel import EXIT_INFEASIBLE, is_optimal_flag
from .base import (
    DEFAULT_SINGULAR_THRESHOLD,
    Solver,
    check_singular_threshold,
    check_weights,
    check_weights_fit,
    minimum_norm,
    solve_linear,
)
from .priorities import LevelQP, prioritized_qp
from .problem import QPSettings, VelocityProblem, VelocitySolution

__all__ = ["DEFAULT_RESIDUAL_DAMPING", "QPSettings", "QPSolver"]

_RETRY_REGULARIZATION_FACTOR = 1e3  # after a daqp failure other than infeasibility, retry with 1000 ε
_PHASE1_VELOCITY_WEIGHT = 1e-6  # δ of the recovery's phase 1: min ½‖s‖² + ½δ‖v‖²
_RELAXATION_MARGIN = 1e-7  # relative widening of the relaxed rows in the recovery's phase 2

DEFAULT_RESIDUAL_DAMPING = 0.005
"""κ = T0 L [s · m/rad²] of :class:`QPSolver`'s residual damping: L ≈ 0.5 m/rad², the curvature of
the youBot's formation along an infeasible run, times T0 = 0.01 s, the shortest period in use (see the
class docstring)."""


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
    3. Residual damping, when the bounds leave the task infeasible: the step-2 optimum keeps the
       least residual the bounds allow, r* = ‖J v − b‖ (``info["residual"]``); if κ r* > ε the QP
       is solved again with ε₂ = κ r* (``info["regularization"]``, the ε of the returned v).
    4. Bounds that contradict each other (the box and the linear rows have no common point), or
       that daqp reports so: phase 1 finds the box point v1 nearest the linear rows (min ½‖s‖² +
       ½δ‖v‖², δ = 1e-6, ll ≤ A v + s ≤ lu), so the box holds and the rows are relaxed by the
       least amount (to O(δ)); phase 2 optimises the task within the rows relaxed to A v1.
       Status "recovered", ``info["linear_violation"]``; "constrained" with ``info["recovered"]``
       when the rows turn out to hold (daqp misreports very thin feasible sets as infeasible).
    5. daqp failing otherwise (cycling, iteration limit): one retry with 1000 ε (status
       "constrained", ``info["retry_exitflag"]``, then step 3), then the regularised least-squares
       velocity clipped to the box. Status "clipped" (the linear rows may then be broken).

    Priority ``levels`` (:mod:`dualmm.solvers.priorities`): each level with the levels above as
    equality rows together with the bounds (daqp: equal lower and upper bounds), asked exactly
    first and as least squares where infeasible; level 0 infeasible within the bounds gives the
    status "relaxed" (``info["relaxed"]``: the level and its residual ‖J_0 v − b_0‖). Steps 3–5
    are the flat problem's.

    ε = 1e-8 (default): the smallest ε at which daqp never cycled on random problems; the bias it
    puts on J v grows as ε/σ².

    Why step 3. The QP is one Gauss–Newton step on the period's true cost
    ‖h(q ⊕ T0 v) − h(k) − T0 b‖²/T0² = ‖J v − b + ½T0 Q(v)‖² + O(T0²), Q(v)_i = vᵀ∇²h_i v. It
    drops the cross term T0 (J v − b)ᵀQ(v), as large as T0 L r ‖v‖² with L the curvature of h:
    nothing while the task is feasible (r = 0), but when it is not, that term is what says an arm
    stretched to its reach gains nothing by swinging past it. Without it the optimum sits on a
    vertex of the box that flips every period. Step 3 puts it back as Levenberg–Marquardt damping
    proportional to the residual (Fan & Yuan 2005), ε₂ = κ r* with κ = T0 L. The solver does not
    know T0: the default κ is T0 L at the shortest period in use, so it never over-damps. ε₂ is
    continuous in r*, and steps with r* = O(ε) keep ε: the command stays continuous, and exact
    whenever the task is feasible (the measured effect, and what else was tried: DESIGN.md §8).

    Args:
        weights: (nv,) diagonal of M, every entry > 0; None for M = I.
        regularization: ε > 0.
        singular_threshold: σ_min(J M^(-1/2)) below which step 1 is skipped.
        primal_tol: daqp's primal feasibility tolerance: bounds hold to this.
        iter_limit: daqp's iteration limit.
        residual_damping: κ = T0 L ≥ 0 of step 3 [s · m/rad² on the youBot]; 0 turns step 3 off.

    Raises:
        InvalidParameterError: an option not finite and > 0 (residual_damping: ≥ 0).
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
        residual_damping: float = DEFAULT_RESIDUAL_DAMPING,
    ) -> None:
        self.weights = check_weights(weights)
        self._inverse = None if self.weights is None else 1.0 / self.weights  # diagonal of M⁻¹
        self.regularization = positive_finite("regularization", regularization)
        self.residual_damping = non_negative("residual_damping", residual_damping)
        self.singular_threshold = check_singular_threshold(singular_threshold)
        self.primal_tol = positive_finite("primal_tol", primal_tol)
        self.iter_limit = positive_int("iter_limit", iter_limit)
        self._read_only_rows: tuple[Any, Any] = (None, None)  # (read-only A, its writable copy)

    def compiled_stage(self) -> QPSettings | None:
        """This solver's options, for a compiled step that runs the algorithm of :meth:`solve`
        (steps 1–3 of the class docstring compiled, the rest by :meth:`solve`); None for a subclass
        that overrides a part of it."""
        if not self._inherits(QPSolver, ("solve", "velocity", "_damp_residual", "_cost", "_daqp")):
            return None
        return QPSettings(
            self.weights,
            self._inverse,
            self.regularization,
            self.singular_threshold,
            self.primal_tol,
            self.iter_limit,
            self.residual_damping,
        )

    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """The bounded least-squares velocity; never NaN.

        Raises:
            InvalidArrayError: weights not of length nv.
            InfeasibleProblemError: no finite velocity could be computed (not expected: the
                box is finite, so clipping always gives one).
        """
        check_weights_fit(self._inverse, problem.nv)
        if problem.levels is not None:  # priority levels: the levels above as equality rows
            level_qp = LevelQP(
                self.name,
                self.weights,
                self._inverse,
                self.regularization,
                self.singular_threshold,
                self._daqp,
                self.solve,
                self.primal_tol,
                self.iter_limit,
            )
            return _finite(prioritized_qp(level_qp, problem, problem.levels))
        bounds = problem.bounds
        v, sigma_min = minimum_norm(problem, self._inverse, self.singular_threshold)  # step 1
        if v is not None:
            if bounds is None or bounds_violation(bounds, v) == 0.0:  # exact: no tolerance
                return VelocitySolution(v, "ok", sigma_min, 0.0, {"qp": False})
        H, f = self._cost(problem)
        if bounds is None:
            v = solve_linear(H, -f, "the QP Hessian JᵀJ + εM")
            return _finite(VelocitySolution(v, "regularized", sigma_min, 0.0, {"qp": False}))
        v, flag, iterations = self._daqp(H, f, bounds.A, bounds)
        info = {"qp": True, "exitflag": flag, "iterations": iterations, "regularization": self.regularization}
        if not is_optimal_flag(flag) and flag != EXIT_INFEASIBLE:  # cycling, iteration limit, ...
            H, f = self._cost(problem, _RETRY_REGULARIZATION_FACTOR)
            v, flag, iterations = self._daqp(H, f, bounds.A, bounds)
            info.update(retry_exitflag=flag, retry_iterations=iterations)
            info["regularization"] = _RETRY_REGULARIZATION_FACTOR * self.regularization
        if is_optimal_flag(flag):
            v = self._damp_residual(problem, bounds, v, info)
            violation = bounds_violation(bounds, v)
            return _finite(VelocitySolution(v, "constrained", sigma_min, violation, info))
        if flag == EXIT_INFEASIBLE:
            recovered = self._recover(problem, bounds)
            if recovered is not None:
                v, info["linear_violation"] = recovered
                info["recovered"] = True
                status = "recovered" if info["linear_violation"] > self.primal_tol else "constrained"
                return _finite(VelocitySolution(v, status, sigma_min, bounds_violation(bounds, v), info))
        v = np.clip(solve_linear(H, -f, "the QP Hessian JᵀJ + εM"), bounds.lower, bounds.upper)
        return _finite(VelocitySolution(v, "clipped", sigma_min, bounds_violation(bounds, v), info))

    def _damp_residual(
        self,
        problem: VelocityProblem,
        bounds: VelocityBounds,
        v: npt.NDArray[np.float64],
        info: dict[str, Any],
    ) -> npt.NDArray[np.float64]:
        """Step 3: v again with ε₂ = κ r* when that exceeds the ε v was solved with; v itself otherwise.

        r* = ‖J v − b‖ (v the step-2 optimum: the least residual the bounds allow, to O(ε)) goes to
        ``info["residual"]``; the ε of the returned v to ``info["regularization"]``.
        """
        residual = kernels.residual_norm(J=problem.J, v=v, b=problem.b)
        info["residual"] = residual
        damping = self.residual_damping * residual
        if damping <= info["regularization"]:  # task feasible (r* = O(ε)) or κ = 0: v is the answer
            return v
        H, f = self._cost(problem, damping / self.regularization)
        damped, flag, iterations = self._daqp(H, f, bounds.A, bounds)
        info.update(damped_exitflag=flag, damped_iterations=iterations)
        if not is_optimal_flag(flag):
            return v
        info["regularization"] = damping
        return damped

    def _cost(
        self, problem: VelocityProblem, factor: float = 1.0
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """H (nv, nv), f (nv,) of ½vᵀHv + fᵀv = ½(‖Jv − b‖² + ε‖v − v0‖²_M) + const, ε scaled by factor."""
        return kernels.least_squares_cost(
            J=problem.J,
            b=problem.b,
            epsilon=factor * self.regularization,
            weights=self.weights,
            secondary=problem.secondary,
        )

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
        lower, upper = kernels.stack_bounds(
            lower=bounds.lower, upper=bounds.upper, linear_lower=linear_lower, linear_upper=linear_upper
        )
        sense = np.zeros(lower.shape[0], dtype=np.int32)  # daqp writes its working set here: fresh each call
        A = self._writable(A)
        x, _, flag, info = daqp.solve(
            H, f, A, upper, lower, sense, primal_tol=self.primal_tol, iter_limit=self.iter_limit
        )
        return x, int(flag), int(info["iterations"])

    def _writable(self, A: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """A (float64) as the writable C-ordered buffer daqp takes (daqp does not write to it).

        A read-only A that owns its data (the robot's wheel rows, one array shared by every
        period's bounds) cannot change: its copy is made once and kept for as long as the same
        array comes back.
        """
        if A.flags.c_contiguous and A.flags.writeable:
            return A
        if A.flags.writeable or not A.flags.owndata:  # a read-only view may change through its base
            return np.require(A, np.float64, ("C", "W"))
        source, copy = self._read_only_rows
        if A is not source:
            copy = np.require(A, np.float64, ("C", "W", "O"))
            self._read_only_rows = (A, copy)
        return copy

    def _recover(
        self, problem: VelocityProblem, bounds: VelocityBounds
    ) -> tuple[npt.NDArray[np.float64], float] | None:
        """Step 4: the box point nearest the linear rows, then the task within the rows relaxed to it.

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
        if not is_optimal_flag(flag):
            return None
        v = x[:nv]
        Av = bounds.A @ v
        margin = _RELAXATION_MARGIN * (1.0 + np.abs(Av))
        relaxed_lower = np.minimum(bounds.linear_lower, Av - margin)
        relaxed_upper = np.maximum(bounds.linear_upper, Av + margin)
        H, f = self._cost(problem, _RETRY_REGULARIZATION_FACTOR)
        polished, flag, _ = self._daqp(H, f, bounds.A, bounds, relaxed_lower, relaxed_upper)
        if is_optimal_flag(flag):
            v = polished
            Av = bounds.A @ v
        violation = max(
            np.max(bounds.linear_lower - Av, initial=0.0), np.max(Av - bounds.linear_upper, initial=0.0)
        )
        return v, float(violation)


def _finite(solution: VelocitySolution) -> VelocitySolution:
    if not all_finite(solution.v):
        raise InfeasibleProblemError(
            f"the qp solver found no finite velocity (status {solution.status!r}); check the bounds and J"
        )
    return solution
