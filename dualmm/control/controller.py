"""The numerical-methods controller of the paper (Eq. (7)–(11)): task-space error → platform and joint speeds.

A function of task-space quantities — h(k), J(q(k)), hd(k), hd(k+1) — that knows nothing of
URDFs, so it runs on any robot and any task with a Jacobian, and on a linear plant in the tests.
:class:`Controller` is the contract :func:`dualmm.loop.simulation.simulate` calls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol, cast, runtime_checkable

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds, bounds_violation
from ..core.checks import not_finite
from ..core.compile import all_finite, compiled
from ..core.run_limits import check_period
from ..errors import InvalidParameterError
from ..solvers import SOLVERS, Solver, VelocityProblem, VelocitySolution, make_solver
from ..solvers._kernels import certified_minimum_norm
from ..solvers.base import gram_overflow_error, singular_task_error, velocity_overflow_error
from ..solvers.problem import MinimumNormSettings, QPSettings, check_levels
from ..tasks.formation_task import FORMATION_ANGLE_ROWS
from .law import checked_task_velocity, task_velocity
from .refinement import DEFAULT_REFINE_TOLERANCE, Prediction, Refinement

if TYPE_CHECKING:
    from ..core.lie import Integrator
    from ..kinematics.configuration import Configuration
    from ..tasks import Task

from .inputs import FORMATION_ROWS, angle_rows_of, checked_gains, task_rows, vector

QP_RESIDUAL_DAMPING_PER_SECOND = 0.5
"""κ / T0 [1/s] for the qp solver's residual damping when the caller gives none."""

__all__ = ["Controller", "NumericalMethodsController", "PlantFollowingController"]


@runtime_checkable
class Controller(Protocol):
    """What the closed loop of :func:`dualmm.loop.simulation.simulate` calls once per period.

    Attributes:
        period: T0 [s], the control period.
        uses_limits: whether :meth:`step` uses ``bounds`` (the loop computes them only then).
    """

    period: float

    @property
    def uses_limits(self) -> bool: ...

    def step(
        self,
        configuration: Configuration,
        task: Task,
        value: npt.NDArray[np.float64],
        jacobian: npt.NDArray[np.float64],
        hd_now: npt.NDArray[np.float64],
        hd_next: npt.NDArray[np.float64],
        bounds: VelocityBounds | None,
    ) -> VelocitySolution:
        """v(k) for one period from the task's (possibly measured: noisy, delayed) value (dim,) and
        Jacobian (dim, nv), the desired hd(k), hd(k+1) (dim,) and the bounds (when used). Inputs come
        checked from the loop; ``configuration`` and ``task`` are given so a controller can predict.

        Raises:
            DualmmError: no velocity for this step (e.g. SingularTaskError); the loop stops there.
        """
        ...


@runtime_checkable
class DescribedController(Protocol):
    """A controller that reports its settings for the result's parameters."""

    def settings(self, task: Task) -> dict[str, Any]:
        """JSON-ready settings of the controller for a run on ``task``."""
        ...


@runtime_checkable
class PlantFollowingController(Protocol):
    """A controller that predicts the plant: the loop tells it how the plant integrates (issue 18)."""

    def follow_plant(self, integrator: Integrator) -> None:
        """Called once at the start of a run with the plant's integration, ``"lie"`` or ``"euler"``."""
        ...


class NumericalMethodsController:
    """v(k) from the control law h(k+1) = hd(k+1) − W (hd(k) − h(k)) (Eq. (7)–(8)).

    With the linearisation h(k+1) ≈ h(k) + T0 J v(k) the law becomes J v = b (Eq. (9)–(10)),

        b = (wrap(hd(k+1) − h(k)) − W e(k)) / T0,    e(k) = wrap(hd(k) − h(k)),

    the task's angle rows wrapped to (−π, π] (DESIGN.md §4), solved for v by the chosen solver —
    ``min_norm`` is Eq. (11), v = Jᵀ(JJᵀ)⁻¹b. On the linear plant the error then contracts
    exactly: e(k+1) = W e(k).

    Args:
        period: T0 [s], finite and ≥ :data:`dualmm.core.run_limits.MIN_PERIOD` (1e-6 s).
        gains: W, a scalar (W = w I on any task) or one value per task row (the diagonal of W),
            each strictly in (0, 1).
        solver: "min_norm", "damped", "weighted" or "qp", or a :class:`~dualmm.solvers.Solver`.
        refine: N ≥ 0 Gauss–Newton corrections of v(k) on the discrete law
            e(k+1) = W e(k) of the robot's own kinematics (:mod:`dualmm.control.refinement`); 0 (default)
            is the paper's linearised step exactly.
        refine_tolerance: relative tolerance of the refinement's early stop,
            ‖r‖ ≤ tol · (1 + ‖hd(k+1)‖) (default 1e-13).
        prediction: how the refinement predicts q ⊕ T0 v: ``"plant"`` (default: as the plant
            integrates, reported by :meth:`follow_plant`; Lie until then), ``"lie"`` or ``"euler"``.
        **solver_options: passed to the solver (e.g. ``weights=...`` for weighted / qp,
            ``threshold=``, ``max_damping=`` for damped). For ``"qp"``, ``residual_damping``
            defaults to κ = 0.5 s⁻¹ · T0 (κ = T0·L, L the curvature of h, see the qp solver).

    Raises:
        InvalidParameterError: period or gains out of range, unknown solver or solver option,
            refine not an integer ≥ 0, refine_tolerance not finite and > 0, unknown prediction.

    Example:
        >>> import numpy as np
        >>> controller = NumericalMethodsController(period=0.01, gains=0.9)
        >>> J = np.eye(6, 11)  # (6, nv)
        >>> v = controller.command(np.zeros(6), J, np.zeros(6), np.full(6, 0.01))
        >>> v[:6]  # (0.01 − 0.9 · 0) / 0.01 on every row
        array([1., 1., 1., 1., 1., 1.])
    """

    def __init__(
        self,
        period: float,
        gains: npt.ArrayLike,
        solver: str | Solver = "min_norm",
        *,
        refine: int = 0,
        refine_tolerance: float = DEFAULT_REFINE_TOLERANCE,
        prediction: Prediction = "plant",
        **solver_options: Any,
    ) -> None:
        self.period = check_period("period", period)
        self.gains = checked_gains(gains)
        self.refinement = Refinement(refine, refine_tolerance, prediction)
        self._plant_integrator: Integrator = "lie"  # what follow_plant last reported
        if not isinstance(solver, (str, Solver)):
            raise InvalidParameterError(
                f"solver must be one of {', '.join(SOLVERS)} (a solver's name) or a Solver; got {solver!r}"
            )
        if solver == "qp":  # the saturation damping κ = T0·L of the qp solver (see its docstring)
            solver_options.setdefault("residual_damping", QP_RESIDUAL_DAMPING_PER_SECOND * self.period)
        self.solver = make_solver(solver, **solver_options)
        self._gains_over_period: dict[int, npt.NDArray[np.float64]] = {}  # W / T0 [1/s] by task dim
        self._command_plans: dict[tuple[int, int], _CommandPlan] = {}  # by J's shape, see _command_plan

    @property
    def uses_limits(self) -> bool:
        """Whether the solver enforces velocity bounds (``Solver.enforces_bounds``, e.g. qp)."""
        return self.solver.enforces_bounds

    def gains_for(self, dim: int) -> npt.NDArray[np.float64]:
        """W's diagonal (dim,) for a task of ``dim`` rows, read-only.

        Raises:
            InvalidParameterError: the gains are a vector of another length.
        """
        self._rates(dim)  # checks the length
        return np.broadcast_to(self.gains, (dim,))

    def follow_plant(self, integrator: Integrator) -> None:
        """Predict as the plant integrates (``"lie"`` or ``"euler"``) when ``prediction="plant"``;
        :func:`dualmm.loop.simulation.simulate` calls it at the start of every run."""
        self._plant_integrator = integrator

    def settings(self, task: Task) -> dict[str, Any]:
        """The gains (one per task row), the solver's name and the refinement (N, tolerance and
        the prediction's integration), for a run's parameters."""
        refinement = self.refinement
        return {
            "gains": self.gains_for(task.dim).tolist(),
            "solver": self.solver.name,
            "refinement": {
                "iterations": refinement.iterations,
                "tolerance": refinement.tolerance,
                "prediction": refinement.integrator(self._plant_integrator),
            },
        }

    def __repr__(self) -> str:
        gains = self.gains.tolist()
        refinement = self.refinement
        refine = (
            f", refine={refinement.iterations}, refine_tolerance={refinement.tolerance!r}, "
            f"prediction={refinement.prediction!r}"
            if refinement.iterations
            else ""
        )
        return (
            f"NumericalMethodsController(period={self.period!r}, gains={gains!r}, solver={self.solver!r}"
            f"{refine})"
        )

    def build(
        self,
        h: npt.ArrayLike,
        J: npt.ArrayLike,
        hd_now: npt.ArrayLike,
        hd_next: npt.ArrayLike,
        bounds: VelocityBounds | None = None,
        secondary: npt.ArrayLike | None = None,
        angle_rows: npt.ArrayLike = FORMATION_ANGLE_ROWS,
        levels: Sequence[Sequence[int]] | None = None,
    ) -> VelocityProblem:
        """The problem J v = b of Eq. (10), without solving it.

        Args:
            h: (m,) task value h(k), e.g. the formation [c_x, c_y, c_z, d, θ, φ] [m, rad].
            J: (m, nv) task Jacobian ∂h/∂q · (dq/dv), with respect to v.
            hd_now: (m,) desired value hd(k).
            hd_next: (m,) desired value hd(k+1).
            bounds: constraints on v (enforced by qp, measured by the others), or None.
            secondary: (nv,) velocity to follow in the null space of J, or None.
            angle_rows: the rows of h that are angles (wrapped); default the formation task's
                θ, φ (rows 4, 5); ``()`` for a task without angles.
            levels: the rows of each priority level, highest first (a task's ``levels``,
                :class:`~dualmm.tasks.TaskStack`), or None for one level.

        Raises:
            InvalidArrayError: an array of the wrong shape or not finite; bounds or secondary
                of another nv than J; angle rows outside [0, m).
            InvalidParameterError: bounds not a VelocityBounds, gains of another length than m,
                levels that do not split the m rows.
        """
        h = vector("h", h)
        m = h.shape[0]
        hd_now, hd_next = vector("hd_now", hd_now, m), vector("hd_next", hd_next, m)
        jacobian = task_rows(J, m)
        formation_rows = angle_rows is FORMATION_ANGLE_ROWS and m > 5
        rows = FORMATION_ROWS if formation_rows else angle_rows_of(angle_rows, m)
        b = np.empty(m)
        culprit = checked_task_velocity(h, hd_now, hd_next, rows, self.period, self._rates(m), b)
        if culprit:  # name the first non-finite input and its entry
            name, value = (("h", h), ("hd_now", hd_now), ("hd_next", hd_next))[culprit - 1]
            raise not_finite(name, value)
        # J and b: checked finite by the problem's constructor, in one pass; secondary: converted and
        # checked ((nv,), finite) there too
        return VelocityProblem(
            jacobian,
            b,
            bounds,
            cast("npt.NDArray[np.float64] | None", secondary),
            levels=check_levels(levels, m),
        )

    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """v, status, σ_min and details for a problem from :meth:`build`.

        Raises:
            SingularTaskError: min_norm or weighted on a singular J.
            InvalidArrayError: the problem does not fit the solver (e.g. weights of another nv).
            InfeasibleProblemError: qp found no finite velocity.
        """
        return self.solver.solve(problem)

    def command(
        self,
        h: npt.ArrayLike,
        J: npt.ArrayLike,
        hd_now: npt.ArrayLike,
        hd_next: npt.ArrayLike,
        bounds: VelocityBounds | None = None,
        secondary: npt.ArrayLike | None = None,
        angle_rows: npt.ArrayLike = FORMATION_ANGLE_ROWS,
        levels: Sequence[Sequence[int]] | None = None,
    ) -> npt.NDArray[np.float64]:
        """v(k) (nv,) = [u_l, u_m, ω, q̇...] for one control period: :meth:`build`, then the solver's
        velocity (``Solver.velocity``: the v of :meth:`solve`, bit for bit, without the record).

        Raises:
            As :meth:`build` and :meth:`solve`.
        """
        if (  # the common case: Eq. (10) and a minimum-norm right inverse in one compiled call
            secondary is None
            and levels is None
            and angle_rows is FORMATION_ANGLE_ROWS
            and h.__class__ is J.__class__ is hd_now.__class__ is hd_next.__class__ is np.ndarray
            and h.dtype == J.dtype == hd_now.dtype == hd_next.dtype == np.float64  # type: ignore[union-attr]
            and J.ndim == 2  # type: ignore[union-attr]
            and h.shape == hd_now.shape == hd_next.shape == J.shape[:1]  # type: ignore[union-attr]
        ):
            plan = self._command_plans.get(J.shape)  # type: ignore[union-attr]
            if plan is None or plan[0] is not self.solver:
                plan = self._command_plan(J.shape)  # type: ignore[union-attr]
            constants, first_step = plan[1], plan[3]
            if constants is not None and (bounds is None or (first_step and _fits(bounds, J.shape[1]))):  # type: ignore[union-attr]
                v = self._compiled_command(h, J, hd_now, hd_next, plan, bounds)  # type: ignore[arg-type]
                if v is not None:
                    return v
        return self.solver.velocity(self.build(h, J, hd_now, hd_next, bounds, secondary, angle_rows, levels))

    def _command_plan(self, shape: tuple[int, int]) -> _CommandPlan:
        """The plan of :meth:`command`'s compiled case for a task of J's ``shape`` (m, nv): the solver,
        the kernel's constants [T0, threshold, weighted, W/T0 (m), diagonal of M⁻¹ (nv)], its
        workspace and whether the velocity is the qp solver's first step (kept only within the
        bounds); constants None when the case does not apply (a solver without a minimum-norm right
        inverse or the qp's algorithm, a task of ≤ 5 rows, weights of another nv: :meth:`build` then
        decides)."""
        m, nv = shape
        stage = self.solver.compiled_stage()
        constants, first_step = None, isinstance(stage, QPSettings)
        if isinstance(stage, MinimumNormSettings | QPSettings) and m > 5:
            inverse = stage.weights_inverse
            threshold = stage.singular_threshold if isinstance(stage, QPSettings) else stage.threshold
            if inverse is None or inverse.shape[0] == nv:
                rates = self._rates(m)
                weights = np.zeros(0) if inverse is None else inverse
                constants = np.concatenate([[self.period, threshold, inverse is not None], rates, weights])
        plan = self._command_plans[shape] = (self.solver, constants, np.empty(2 * m * m + 2 * m), first_step)
        return plan

    def _compiled_command(
        self,
        h: npt.NDArray[np.float64],
        J: npt.NDArray[np.float64],
        hd_now: npt.NDArray[np.float64],
        hd_next: npt.NDArray[np.float64],
        plan: _CommandPlan,
        bounds: VelocityBounds | None,
    ) -> npt.NDArray[np.float64] | None:
        """v of :meth:`command` by :func:`_minimum_norm_command_kernel`: the same v, bit for bit, and
        the same errors as ``solver.velocity(build(...))``. For the qp solver's first step (the
        plan's flag) the minimum-norm v only when it is computed and within ``bounds`` (exactly, as
        :meth:`~dualmm.solvers.QPSolver.solve` checks it), None otherwise: that path then decides,
        daqp or the error."""
        _, constants, work, first_step = plan
        v = np.empty(J.shape[1])
        try:
            code, sigma_min = _minimum_norm_command_kernel(h, J, hd_now, hd_next, constants, work, v)  # type: ignore[arg-type]
        except np.linalg.LinAlgError as exc:  # LAPACK refuses a Gram matrix with inf entries
            if first_step:
                return None
            raise gram_overflow_error() from exc
        if first_step:
            within = code == _COMMAND_OK and (bounds is None or bounds_violation(bounds, v) == 0.0)
            return v if within else None
        if code == _COMMAND_OK:
            return v
        if code <= _COMMAND_BAD_B:
            b = work[: h.shape[0]]
            name, value = (("h", h), ("hd_now", hd_now), ("hd_next", hd_next), ("J", J), ("b", b))[code - 1]
            raise not_finite(name, value.copy())
        if code == _COMMAND_SINGULAR:
            raise singular_task_error(sigma_min, float(constants[1]), self.solver.name)  # type: ignore[index]
        raise velocity_overflow_error()

    def step(
        self,
        configuration: Configuration,
        task: Task,
        value: npt.NDArray[np.float64],
        jacobian: npt.NDArray[np.float64],
        hd_now: npt.NDArray[np.float64],
        hd_next: npt.NDArray[np.float64],
        bounds: VelocityBounds | None,
    ) -> VelocitySolution:
        """The :class:`Controller` step: b of Eq. (10) on the task's angle rows, then the solver
        (on the task's priority ``levels``, :class:`~dualmm.tasks.TaskStack`);
        with ``refine`` > 0, the Gauss–Newton corrections of :class:`~dualmm.control.refinement.Refinement`
        at the predictions from ``configuration``. The problem's constructor checks that J and b
        are finite (the run-time check of a step).

        Raises:
            InvalidArrayError: a non-finite J or b. As :meth:`solve` otherwise.
        """
        b = task_velocity(value, hd_now, hd_next, task.angle_row_indices, self.period, self._rates(task.dim))
        solution = self.solver.solve(VelocityProblem(jacobian, b, bounds, levels=task.levels))
        if not self.refinement.iterations:
            return solution
        return self.refinement.refine(
            solution,
            solver=self.solver,
            configuration=configuration,
            task=task,
            value=value,
            hd_now=hd_now,
            hd_next=hd_next,
            rates=self._rates(task.dim),
            period=self.period,
            bounds=bounds,
            integrator=self._plant_integrator,
        )

    def _rates(self, dim: int) -> npt.NDArray[np.float64]:
        """W / T0 (dim,) [1/s], read-only, computed once per task dimension."""
        rates = self._gains_over_period.get(dim)
        if rates is None:
            if self.gains.ndim == 1 and self.gains.shape[0] != dim:
                raise InvalidParameterError(
                    f"gains has {self.gains.shape[0]} values but the task has {dim} rows; give one "
                    "value per row or a scalar"
                )
            rates = np.broadcast_to(self.gains, (dim,)) / self.period
            rates.setflags(write=False)
            self._gains_over_period[dim] = rates
        return rates


# codes of _minimum_norm_command_kernel (1–3: h, hd(k), hd(k+1) not finite)
_COMMAND_OK, _COMMAND_BAD_J, _COMMAND_BAD_B, _COMMAND_SINGULAR, _COMMAND_NOT_FINITE = 0, 4, 5, 6, 7

_CommandPlan = tuple[Solver, "npt.NDArray[np.float64] | None", "npt.NDArray[np.float64]", bool]
"""(solver, constants or None, workspace, the qp's first step?) of
:meth:`NumericalMethodsController._command_plan`."""


def _fits(bounds: VelocityBounds, nv: int) -> bool:
    """Whether ``bounds`` is a :class:`VelocityBounds` (itself, not a subclass) of ``nv`` velocities:
    what :meth:`NumericalMethodsController.command`'s compiled qp step takes as checked."""
    return bounds.__class__ is VelocityBounds and bounds.lower.shape[0] == nv


@compiled
def _minimum_norm_command_kernel(
    h: npt.NDArray[np.float64],
    J: npt.NDArray[np.float64],
    hd_now: npt.NDArray[np.float64],
    hd_next: npt.NDArray[np.float64],
    constants: npt.NDArray[np.float64],
    work: npt.NDArray[np.float64],
    v: npt.NDArray[np.float64],
) -> tuple[int, float]:
    """b of Eq. (10) on the formation's angle rows (:func:`checked_task_velocity`), then
    v = M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹b into ``v`` (:func:`dualmm.solvers._kernels.certified_minimum_norm`):
    (code, σ_min) — 0 (σ_min NaN when the Cholesky factor certified it); 1, 2, 3: h, hd(k), hd(k+1)
    not finite; 4: J not finite; 5: b not finite (overflow); 6: σ_min < threshold or J M⁻¹Jᵀ not
    numerically positive definite; 7: v not finite. ``constants``: [T0, threshold, weighted,
    W/T0 (m), diagonal of M⁻¹ (nv, when weighted)]; ``work``: (2m² + 2m,), b in its first m."""
    m, nv = J.shape
    period, threshold, weighted = constants[0], constants[1], constants[2] != 0.0
    rates, weights_inverse = constants[3 : 3 + m], constants[3 + m :]
    b, y = work[0:m], work[m : 2 * m]
    culprit = checked_task_velocity(h, hd_now, hd_next, FORMATION_ROWS, period, rates, b)
    if culprit:
        return culprit, math.nan
    for i in range(m):
        for j in range(nv):
            if not math.isfinite(J[i, j]):
                return _COMMAND_BAD_J, math.nan
    if not all_finite(b):
        return _COMMAND_BAD_B, math.nan
    G = work[2 * m : 2 * m + m * m].reshape(m, m)
    L = work[2 * m + m * m : 2 * m + 2 * m * m].reshape(m, m)
    solved, sigma_min = certified_minimum_norm(
        J, b, weights_inverse, weighted, weights_inverse, False, threshold, G, L, y, v
    )  # no secondary
    if not solved:
        return _COMMAND_SINGULAR, sigma_min
    if not all_finite(v):
        return _COMMAND_NOT_FINITE, sigma_min
    return _COMMAND_OK, sigma_min
