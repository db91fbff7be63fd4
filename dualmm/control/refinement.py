"""The paper's law made exact on the robot: Gauss–Newton corrections of v(k) on the discrete map.

The control law of Eq. (7)–(8), h(k+1) = hd(k+1) − W e(k), is solved in Eq. (9)–(11) on the
linearised plant h(k+1) = h(k) + T0 J v(k). The robot moves on h(q ⊕ T0 v) instead, so the law —
and the contraction e(k+1) = W e(k) of the paper's proof — holds only to second order in T0: the
residual of the law is O(T0²) per period and the steady-state tracking error has an O(T0²) floor.

:class:`Refinement` solves the discrete law itself,

    r(v) = wrap(hd(k+1) − h(q ⊕ T0 v)) − W wrap(hd(k) − h(k)) = e(k+1) − W e(k) = 0,

the task's angle rows wrapped (:meth:`dualmm.tasks.Task.difference`), by Gauss–Newton started
from the paper's v(k). Each correction

1. predicts q⁺ = q ⊕ T0 v with the plant's integration (``"lie"``: ``pinocchio.integrate``, exact
   on SE(2); ``"euler"``: the paper's forward Euler on Eq. (5), :func:`dualmm.plants.integrate`),
2. evaluates h(q⁺) and J(q⁺) (one forward-kinematics-and-Jacobian evaluation, ``task.compute``
   on ``Configuration(robot, q⁺)``) and the residual r,
3. stops when ‖r‖ ≤ tolerance · (1 + ‖hd(k+1)‖) (Euclidean norms over the task rows),
4. otherwise solves J(q⁺) δ = r / T0 with the controller's own solver and sets v ← v + δ.

In the common case — the formation task (:func:`dualmm.tasks.formation_task.formation_angles`) and a
solver whose correction is the minimum-(M-)norm δ (min_norm, weighted:
:meth:`dualmm.solvers.Solver.compiled_stage`) or the damped solver's — a correction is
``pinocchio.computeJointJacobians(q⁺)`` and one compiled call doing steps 2–4 and the next
prediction (:func:`dualmm.control._refinement_kernels.correct_into`) with the seams' arithmetic, so
v and the reported residuals are the same bits; every other case (qp, other tasks, stacks) runs the
seams. The composed loop's refinement stage (:mod:`dualmm.loop.refine_stages`) calls the same
``correct_into`` on its compiled kinematics.

J(q⁺) is the derivative of h(q ⊕ T0 v) with respect to v up to O(T0 ‖v‖) (the right Jacobian of
the exponential map), so the iteration converges linearly with a ratio of order T0 ‖v‖ times the
curvature of h: on the paper scenario each correction gains about three digits, and two or three
reach round-off (``benchmarks/README.md``, notebook 01).

Every solver refines in its own sense, because the correction is a problem of the same solver:
min_norm adds the minimum-norm δ = J(q⁺)⁺ r / T0; damped damps δ near a singularity of J(q⁺);
weighted adds the M-weighted minimum-norm δ, so v keeps the metric and the null-space term of its
first solve; qp solves the same bounded least-squares problem for δ with the period's bounds
shifted by v,

    min ‖J(q⁺) δ − r/T0‖² + ε‖δ‖²_M   s.t.  lower ≤ v + δ ≤ upper,  linear_lower ≤ A (v + δ) ≤ linear_upper,

i.e. the QP for the corrected velocity v + δ with the target J(q⁺)(v⁺ − v) = r/T0 (a sequential
QP whose regularisation, and residual damping, act on the step, as Levenberg–Marquardt's do): no
correction breaks a bound, and where the bounds leave the law infeasible the correction still
reduces the residual as far as they allow. That remaining linearised residual ‖J(q⁺)δ − r/T0‖·T0
is reported (``info["refine_predicted_residual"]``).

The prediction must integrate as the plant does. Against an Euler plant, a Lie prediction makes
the law exact on a map the robot does not follow: the two differ by O(T0² |ω| ‖u‖) in the
platform position per period (zero when the platform does not turn), which is of the order of the
paper's own floor, so the refinement then leaves an O(T0²) residual where the platform turns.
``prediction="plant"`` (the default) predicts with the integration the closed loop reports for
its plant (:meth:`dualmm.control.controller.NumericalMethodsController.follow_plant`, which
:func:`dualmm.loop.simulation.simulate` calls with the integrator of an
:class:`~dualmm.plants.IdealPlant`, or its ``integrator`` argument for another plant), Lie until
told; ``"lie"`` or ``"euler"`` fix it.

The law is resolved down to the smoothness of the map itself: Pinocchio 4.1's SE(2) exponential
(``pinocchio.integrate`` on the planar base) loses accuracy when ω·T0 is tiny but not zero
(1e-12 … 1e-7 rad): there q ⊕ T0 v moves by up to ~1e-10 m for a change of v at round-off, and no
correction resolves the law below that (the qp tests along the too-fast line, where ψ stays ~1e-8).

The prediction starts from the configuration the controller is given (under a measurement delay,
the delayed one) and the law's e(k) is the measured one. The kinematics at q⁺ are evaluated on
the robot's one ``pinocchio.Data``: after a refined step, the given configuration's ``data``
holds the last prediction's kinematics (its own arrays ``q``, ``p_tools``, ``J_tools``, ... are
unchanged).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from ..core.angles import angle_rows_array, wrapped_difference
from ..core.bounds import VelocityBounds, bounds_violation
from ..core.checks import choice, non_negative_int, positive_finite
from ..core.lie import INTEGRATORS, Integrator, integrate
from ..core.run_limits import MAX_REFINE
from ..errors import SingularTaskError
from ..kinematics.configuration import Configuration
from ..solvers import Solver, VelocityProblem, VelocitySolution
from ..solvers import _kernels as kernels
from ..solvers.problem import DampedSettings, MinimumNormSettings
from ..tasks.formation_task import formation_angles
from ..tasks.task import Task
from ._refinement_kernels import FormationCorrections
from .law import task_velocity

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "DEFAULT_REFINE_TOLERANCE",
    "PREDICTIONS",
    "Prediction",
    "Refinement",
    "correction_plan",
    "law_residual",
]

DEFAULT_REFINE_TOLERANCE = 1e-13
"""Relative tolerance of the refinement: stop when ‖r‖ ≤ 1e-13 · (1 + ‖hd(k+1)‖), a few hundred
ulp of the task values, below which a correction only moves round-off."""

Prediction = Literal["plant", "lie", "euler"]
PREDICTIONS: tuple[Prediction, ...] = ("plant", *INTEGRATORS)
"""``"plant"``: the integration the loop reports for its plant (Lie until told); or a fixed one."""

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Refinement:
    """Up to ``iterations`` Gauss–Newton corrections of a command on the discrete law (module docstring).

    Args:
        iterations: N ≥ 0, the most corrections per period (0: the paper's linearised step).
        tolerance: relative tolerance > 0 of the early stop, ‖r‖ ≤ tolerance · (1 + ‖hd(k+1)‖).
        prediction: ``"plant"``, ``"lie"`` or ``"euler"``: how q⁺ = q ⊕ T0 v is predicted.

    Raises:
        InvalidParameterError: iterations not an integer ≥ 0, tolerance not finite and > 0, or
            an unknown prediction.
    """

    iterations: int = 0
    tolerance: float = DEFAULT_REFINE_TOLERANCE
    prediction: Prediction = "plant"

    def __post_init__(self) -> None:
        iterations = non_negative_int("refine", self.iterations, MAX_REFINE)
        object.__setattr__(self, "iterations", iterations)
        object.__setattr__(self, "tolerance", positive_finite("refine_tolerance", self.tolerance))
        choice("prediction", self.prediction, PREDICTIONS)

    def integrator(self, plant: Integrator) -> Integrator:
        """The integration of the prediction: ``plant`` (the plant's) for ``"plant"``, else the fixed one."""
        return plant if self.prediction == "plant" else self.prediction

    def refine(
        self,
        solution: VelocitySolution,
        *,
        solver: Solver,
        configuration: Configuration,
        task: Task,
        value: FloatArray,
        hd_now: FloatArray,
        hd_next: FloatArray,
        rates: FloatArray,
        period: float,
        bounds: VelocityBounds | None,
        integrator: Integrator,
    ) -> VelocitySolution:
        """``solution`` (v of the linearised law) corrected until the discrete law holds.

        The law is the controller's: r/T0 = (wrap(hd(k+1) − h⁺) − W e(k))/T0 at h⁺ = h(q ⊕ T0 v),
        e(k) = wrap(hd(k) − h(k)) the measured error, the task's angle rows wrapped. When the task
        is the formation of the two tools (:func:`~dualmm.tasks.formation_task.formation_angles`) and the
        solver's correction is the minimum-(M-)norm or the damped δ (:func:`correction_plan`, no
        bound it enforces), each correction is one compiled call after
        ``pinocchio.computeJointJacobians`` (:mod:`dualmm.control._refinement_kernels`), the same bits
        as the seams that serve every other case.

        Args:
            solution: the solver's solution of J(q) v = b (Eq. (10)).
            solver: the solver of the corrections (the one that gave ``solution``).
            configuration: the configuration q the command starts from.
            task: the task; ``task.compute`` is evaluated at each prediction.
            value: h(k) (dim,), the task value the law's e(k) is measured from.
            hd_now, hd_next: hd(k), hd(k+1) (dim,).
            rates: W / T0 (dim,) [1/s].
            period: T0 [s].
            bounds: the period's bounds (constraints when ``solver.enforces_bounds``), or None.
            integrator: the plant's integration (used when the prediction is ``"plant"``).

        Returns:
            The corrected solution: the last correction's status, σ_min of the first solve, the
            violation of ``bounds`` by the corrected v, and in ``info`` (besides the first
            solve's): ``refinements`` (corrections made), ``refine_residual`` (‖r‖ at the last
            prediction evaluated, before its correction if one followed), ``refine_predicted_residual``
            (‖J(q⁺) δ − r/T0‖·T0 of the last correction, 0 when it solved the linearised law
            exactly) and, when a prediction was singular, ``refine_stopped`` (why the
            refinement kept the last velocity).
        """
        method = self.integrator(integrator)
        robot, q, rows = configuration.robot, configuration.q, task.angle_row_indices
        v, status = solution.v, solution.status
        stopped: dict[str, Any] = {}  # why a singular prediction stopped the refinement
        corrections, residual, predicted, remaining = 0, math.nan, 0.0, self.iterations
        angles = formation_angles(task)
        plan = None if angles is None else correction_plan(solver, bounds, v, robot.nv)
        if angles is not None and plan is not None:
            v = v.copy()
            weights_inverse, singular_threshold, max_damping = plan
            compiled = _formation_corrections(robot).correct(
                q=q,
                v=v,
                value=value,
                hd_now=hd_now,
                hd_next=hd_next,
                angle_rows=rows,
                rates=rates,
                period=period,
                angles=angles,
                weights_inverse=weights_inverse,
                singular_threshold=singular_threshold,
                tolerance=self.tolerance,
                euler=method == "euler",
                iterations=self.iterations,
                max_damping=max_damping,
            )
            corrections, residual, predicted = compiled.corrections, compiled.residual, compiled.predicted
            if corrections:  # the status of the last correction's solve
                status = "damped" if compiled.damped else "ok"
            remaining = 0 if compiled.finished else self.iterations - corrections
        if remaining:
            threshold = self.tolerance * (1.0 + math.sqrt(float(hd_next @ hd_next)))
            law = task_velocity
        for _ in range(remaining):  # the seams: every other case, and where the compiled path stopped
            try:
                h_next, J_next = task.compute(
                    Configuration(robot, integrate(robot.model, q, v, period, method))
                )
                b = law(value, hd_now, hd_next, rows, period, rates, h_next)  # r / T0
                residual = period * math.sqrt(float(b @ b))
                if residual <= threshold:
                    break
                correction = solver.solve(
                    VelocityProblem(J_next, b, _shifted(bounds, v, solver), levels=task.levels)
                )
            except SingularTaskError as exc:  # the prediction is singular: keep the last velocity
                stopped["refine_stopped"] = f"{type(exc).__name__}: {exc}"
                break
            predicted = period * kernels.residual_norm(J=J_next, v=correction.v, b=b)
            v, status = v + correction.v, correction.status
            corrections += 1
        info = {
            **solution.info,
            **stopped,
            "refinements": corrections,
            "refine_residual": residual,
            "refine_predicted_residual": predicted,
        }
        violation = 0.0 if bounds is None else bounds_violation(bounds, v)
        return VelocitySolution(v, status, solution.sigma_min, violation, info)


def correction_plan(
    solver: Solver, bounds: VelocityBounds | None, v: FloatArray, nv: int
) -> tuple[FloatArray | None, float, float | None] | None:
    """(M⁻¹ diagonal or None, σ_min threshold, None) when a correction of ``solver`` is the
    minimum-(M-)norm δ of J δ = r/T0, (None, ε, λ_max) when it is the damped solver's (the
    solver's :meth:`~dualmm.solvers.Solver.compiled_stage`), provided it enforces no bound of this
    period and v and the weights have the robot's nv (the compiled corrections index by it); else
    None (the corrections run the seams)."""
    if (bounds is not None and solver.enforces_bounds) or v.shape != (nv,):
        return None
    stage = solver.compiled_stage()
    if isinstance(stage, DampedSettings):
        return (None, stage.threshold, stage.max_damping)
    if not isinstance(stage, MinimumNormSettings):
        return None
    if stage.weights_inverse is not None and stage.weights_inverse.shape != (nv,):
        return None
    return (stage.weights_inverse, stage.threshold, None)


_CORRECTIONS: weakref.WeakKeyDictionary[Robot, FormationCorrections] = weakref.WeakKeyDictionary()


def _formation_corrections(robot: Robot) -> FormationCorrections:
    """The robot's compiled corrections (:mod:`dualmm.control._refinement_kernels`), built on first use."""
    corrections = _CORRECTIONS.get(robot)
    if corrections is None:
        corrections = _CORRECTIONS[robot] = FormationCorrections(robot)
    return corrections


def _shifted(bounds: VelocityBounds | None, v: FloatArray, solver: Solver) -> VelocityBounds | None:
    """The bounds on δ that keep v + δ within ``bounds``, for a solver that enforces them; else
    ``bounds`` (only measured, on δ they mean nothing: None)."""
    if bounds is None or not solver.enforces_bounds:
        return None
    Av = bounds.A @ v
    return VelocityBounds(
        bounds.lower - v, bounds.upper - v, bounds.A, bounds.linear_lower - Av, bounds.linear_upper - Av
    )


def law_residual(e: npt.ArrayLike, gains: npt.ArrayLike, angle_rows: Sequence[int]) -> FloatArray:
    """max_i |e_i(k+1) − W_i e_i(k)| (K,) of recorded errors e (K, dim): how far each period's step
    is from the contraction of Eq. (8) (0 on the linearised plant); the last row, whose step was
    not taken, is NaN. The ``angle_rows`` of the difference wrapped to (−π, π].

    Args:
        e: (K, dim) errors wrap(hd − h).
        gains: W's diagonal (dim,) or a scalar.
        angle_rows: the task's angle rows (``task.angle_rows``).
    """
    e = np.asarray(e, dtype=np.float64)
    residual = np.full(e.shape[0], np.nan)
    if e.shape[0] > 1:
        scaled = np.asarray(gains, dtype=np.float64) * e[:-1]
        step = np.abs(wrapped_difference(e[1:], scaled, angle_rows_array(list(angle_rows))))
        largest = residual[:-1]
        largest[:] = step[:, 0]
        for i in range(1, step.shape[1]):  # the rows' max a column at a time: numpy's max(axis=1)
            np.maximum(largest, step[:, i], out=largest)  # loops over the short rows slowly
    return residual
