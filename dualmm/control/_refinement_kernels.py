"""The refinement's Gauss–Newton corrections compiled for the formation task (minimum-norm or damped δ).

:class:`~dualmm.control.refinement.Refinement` corrects v(k) until the discrete law holds on the robot. When
the task is the formation of the two tool points
(:func:`dualmm.tasks.formation_task.formation_angles`) and the solver that it returns the minimum-(M-)norm
solution or the damped least squares (its :meth:`dualmm.solvers.Solver.compiled_stage`), a
correction at the prediction q⁺ = q ⊕ T0 v is, after ``pinocchio.computeJointJacobians(q⁺)``, one
compiled call:

1. the check of q⁺, the tools' points and translational frame Jacobians from ``data.J`` and
   h(q⁺), J(q⁺) (Eq. (4), (6)) with their finiteness
   (:func:`dualmm.tasks._formation_kernels._formation_kinematics`: what ``Configuration`` and
   ``FormationTask.compute`` compute),
2. r/T0 = (wrap(hd(k+1) − h(q⁺)) − W e(k))/T0 (the controller's law kernel), ‖r‖ and the stop test,
3. δ = M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹ r/T0 by the certified Cholesky solve
   (:func:`dualmm.solvers._kernels.certified_minimum_norm`), or the damped solver's
   (:func:`dualmm.solvers.damped.damped_least_squares_into`), ‖J δ − r/T0‖·T0, v ← v + δ,
4. the next prediction (:func:`dualmm.core.lie.integrate_into`, Pinocchio's arithmetic, Lie or
   Euler).

Each step is the arithmetic of the seams (``Configuration``, ``FormationTask.compute``, the
law's ``task_velocity``, the solver's ``minimum_norm``, ``pinocchio.integrate``), and the
norms ‖r‖ and ‖hd(k+1)‖ are BLAS dot products as numpy's ``b @ b`` is (numba's ``np.dot``: the
same bits where numba's and numpy's BLAS share the ddot kernel, as the bundled OpenBLAS builds
do; tested), so the corrected v and the reported residuals are the seams' bits.
Whatever the seams would report as an error or a stop — q⁺ invalid, a singular formation or J,
a non-finite h, J, r or δ — the compiled correction leaves to them: it stops with v as it was
before that correction (:attr:`CompiledCorrections.finished` False) and the seams take over from
there.

Steps 2–4 are :func:`correct_into`, given h(q⁺), J(q⁺): the one correction, which the composed
loop's refinement stage (:mod:`dualmm.loop.refine_stages`) calls too, after the compiled kinematics
(:func:`dualmm.kinematics.compiled.frames_into`) and the formation kernel in place of step 1.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.compile import all_finite, compiled, compiled_once, copy_into
from ..core.lie import integrate_into
from ..kinematics.configuration import tool_kinematics
from ..solvers._kernels import _residual_norm, certified_minimum_norm
from ..solvers.damped import damped_least_squares_into
from ..tasks._formation_kernels import FORMATION_OK, AngleConvention, _formation_kinematics, convention_code
from .law import law_error_term_into, law_from_error_into

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "CONVERGED",
    "CORRECTED",
    "TO_THE_SEAMS",
    "CompiledCorrections",
    "FormationCorrections",
    "correct_into",
    "stop_threshold",
]

FloatArray = npt.NDArray[np.float64]

CORRECTED, CONVERGED, TO_THE_SEAMS = 0, 1, 2  # what one compiled correction did

_NO_WEIGHTS = np.ones(0)  # M = I
_NO_WEIGHTS.setflags(write=False)

# the workspace of one robot: the settings and inputs of one refinement (written by _start), the
# tools' geometry (written once), then the scratch of a correction
_PERIOD, _THRESHOLD, _SINGULAR, _CONVENTION, _WEIGHTED, _EULER, _NQ, _NV, _DAMPED, _MAX_DAMPING = range(10)
_INPUTS = 10


@compiled
def _layout(work: FloatArray) -> tuple[int, int, int, int]:
    """(nq, nv, start of the tool constants, start of the scratch) of a workspace."""
    nq, nv = int(work[_NQ]), int(work[_NV])
    tools = _INPUTS + 2 * nq + 12 + nv  # after q, q⁺, (W/T0) e(k), hd(k+1), M⁻¹
    return nq, nv, tools, tools + 24 + 2 * nv


def _workspace_size(nq: int, nv: int) -> int:
    """The size of a workspace: the layout of :func:`_layout`, then the scratch of :func:`_correction`."""
    return _INPUTS + 2 * nq + 12 + nv + 24 + 2 * nv + 21 + 6 * nv + 6 * nv + 90 + nv


@compiled
def _inputs(work: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The views (q, q⁺, (W/T0) e(k), hd(k+1), M⁻¹) of a workspace."""
    nq, nv, _, _ = _layout(work)
    start = _INPUTS + 2 * nq
    return (
        work[_INPUTS : _INPUTS + nq],
        work[_INPUTS + nq : start],
        work[start : start + 6],
        work[start + 6 : start + 12],
        work[start + 12 : start + 12 + nv],
    )


@compiled
def _start(
    q: FloatArray,
    v: FloatArray,
    value: FloatArray,
    hd_now: FloatArray,
    hd_next: FloatArray,
    angle_rows: npt.NDArray[np.int64],
    rates: FloatArray,
    weights_inverse: FloatArray,
    joints: npt.NDArray[np.int64],
    work: FloatArray,
    period: float,
    tolerance: float,
    singular_threshold: float,
    convention: int,
    weighted: bool,
    euler: bool,
    damped: bool,
    max_damping: float,
) -> None:
    """The refinement's settings and inputs into ``work``: the law's term (W/T0) e(k) of every
    correction (:func:`dualmm.control.law.law_error_term_into`), the stop test's bound
    tolerance · (1 + ‖hd(k+1)‖) and the first prediction q⁺ = q ⊕ T0 v."""
    work[_PERIOD], work[_SINGULAR], work[_CONVENTION] = period, singular_threshold, convention
    work[_WEIGHTED], work[_EULER], work[_DAMPED], work[_MAX_DAMPING] = weighted, euler, damped, max_damping
    q_copy, q_plus, error_term, hd_next_copy, inverse = _inputs(work)
    copy_into(q, q_copy)  # copy_into: numba's `a[:] = b` compiles its shape error message
    law_error_term_into(value, hd_now, angle_rows, rates, error_term)
    copy_into(hd_next, hd_next_copy)
    if weighted:
        copy_into(weights_inverse, inverse)
    work[_THRESHOLD] = stop_threshold(hd_next_copy, tolerance)
    integrate_into(q_copy, v, period, euler, joints, q_plus)


@compiled
def stop_threshold(hd_next: FloatArray, tolerance: float) -> float:
    """The early stop's bound on ‖r‖: tolerance · (1 + ‖hd(k+1)‖), ‖·‖² as numpy's ``hd @ hd``."""
    return tolerance * (1.0 + math.sqrt(np.dot(hd_next, hd_next)))


@compiled_once
def correct_into(
    q: FloatArray,
    v: FloatArray,
    error_term: FloatArray,
    hd_next: FloatArray,
    angle_rows: npt.NDArray[np.int64],
    period: float,
    stop: float,
    h_next: FloatArray,
    J_next: FloatArray,
    weights_inverse: FloatArray,
    weighted: bool,
    threshold: float,
    damped: bool,
    max_damping: float,
    G: FloatArray,
    L: FloatArray,
    y: FloatArray,
    b: FloatArray,
    delta: FloatArray,
    euler: bool,
    joints: npt.NDArray[np.int64],
    q_plus: FloatArray,
    predict: bool,
    report: bool,
) -> tuple[int, float, float, bool]:
    """One correction of v (nv,) at the prediction q⁺ whose task value h(q⁺) (6,) and Jacobian J(q⁺)
    (6, nv) are ``h_next``, ``J_next`` (computed by the caller's kinematics, finite): steps 2–4 of the
    module docstring. (what, ‖r‖, ‖J δ − r/T0‖·T0, λ > 0):

    - ``CONVERGED``: ‖r‖ ≤ ``stop``, v unchanged;
    - ``CORRECTED``: v += δ, δ the minimum-(M-)norm solution of J(q⁺) δ = r/T0 (σ_min(J M^(-1/2)) ≥
      ``threshold``, :func:`dualmm.solvers._kernels.certified_minimum_norm`) or, ``damped``, the damped
      least squares of :func:`dualmm.solvers.damped.damped_least_squares_into` (ε = ``threshold``,
      λ_max = ``max_damping``); then, if ``predict``, q⁺ = q ⊕ T0 v into ``q_plus``; ‖J δ − r/T0‖·T0
      only if ``report`` (0.0 otherwise: the composed loop, which records none of them);
    - ``TO_THE_SEAMS``: r or δ not finite, J(q⁺) singular for a minimum-norm solver: v unchanged.

    error_term, hd_next: the law's (W/T0) e(k) (:func:`dualmm.control.law.law_error_term_into`, the
    same for every correction of a period) and hd(k+1) (6,); G, L (6, 6), y, b (6,) and delta (nv,)
    workspace (b holds r/T0 = wrap(hd(k+1) − h(q⁺))/T0 − (W/T0) e(k) after the call)."""
    law_from_error_into(h_next, hd_next, angle_rows, period, error_term, b)
    residual = period * math.sqrt(np.dot(b, b))  # numpy's dot product, as the seams' b @ b
    if residual <= stop:
        return CONVERGED, residual, 0.0, False
    if not all_finite(b):
        return TO_THE_SEAMS, 0.0, 0.0, False
    damping = 0.0
    if damped:
        solved, _, damping = damped_least_squares_into(
            J_next, b, weights_inverse, False, threshold, max_damping, True, G, L, y, delta
        )  # no secondary velocity
    else:
        solved, _ = certified_minimum_norm(
            J_next, b, weights_inverse, weighted, weights_inverse, False, threshold, G, L, y, delta
        )  # no secondary velocity
    if not (solved and all_finite(delta)):
        return TO_THE_SEAMS, 0.0, 0.0, False
    predicted = period * _residual_norm(J_next, delta, b) if report else 0.0
    for i in range(v.shape[0]):
        v[i] += delta[i]
    if predict:
        integrate_into(q, v, period, euler, joints, q_plus)
    return CORRECTED, residual, predicted, damping > 0.0


@compiled
def _correction(
    v: FloatArray,
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    joints: npt.NDArray[np.int64],
    unit_pairs: npt.NDArray[np.int64],
    angle_rows: npt.NDArray[np.int64],
    work: FloatArray,
    predict: bool,
) -> tuple[int, float, float, bool]:
    """One correction of v (nv,) at the prediction q⁺ in ``work`` whose joint Jacobians are in
    ``J_world`` (6, nv) and whose tools' parent joints are placed at (t1, R1), (t2, R2) (Pinocchio's,
    after ``computeJointJacobians(q⁺)``): the check of q⁺, h(q⁺) and J(q⁺), both finite, then
    :func:`correct_into`; ``TO_THE_SEAMS`` (v unchanged) where q⁺ is invalid or the formation singular."""
    _, nv, tools, scratch = _layout(work)
    period, threshold, singular_threshold = work[_PERIOD], work[_THRESHOLD], work[_SINGULAR]
    q, q_plus, error_term, hd_next, weights_inverse = _inputs(work)
    tool_constants = work[tools:scratch]  # ToolKinematics': offsets, rotations, supports
    formation_work = work[scratch : scratch + 21 + 6 * nv]
    base = scratch + 21 + 6 * nv
    J = work[base : base + 6 * nv].reshape(6, nv)  # J(q⁺)
    base += 6 * nv
    G = work[base : base + 36].reshape(6, 6)
    L = work[base + 36 : base + 72].reshape(6, 6)
    h_next = work[base + 72 : base + 78]  # h(q⁺)
    b = work[base + 78 : base + 84]  # r / T0
    y = work[base + 84 : base + 90]
    delta = work[base + 90 : base + 90 + nv]
    outcome, _, _ = _formation_kinematics(
        q_plus,
        unit_pairs,
        J_world,
        t1,
        R1,
        t2,
        R2,
        tool_constants,
        int(work[_CONVENTION]),
        formation_work,
        h_next,
        J,
    )  # the check of q⁺, then h(q⁺) and J(q⁺), both finite
    if outcome != FORMATION_OK:
        return TO_THE_SEAMS, 0.0, 0.0, False
    return correct_into(
        q, v, error_term, hd_next, angle_rows, period, threshold, h_next, J, weights_inverse,
        work[_WEIGHTED] != 0.0, singular_threshold, work[_DAMPED] != 0.0, work[_MAX_DAMPING], G, L, y,
        b, delta, work[_EULER] != 0.0, joints, q_plus, predict, True,
    )  # fmt: skip


class CompiledCorrections(NamedTuple):
    """What :meth:`FormationCorrections.correct` did.

    Attributes:
        corrections: the corrections made (v ← v + δ).
        residual: ‖r‖ at the last prediction evaluated (NaN if none was).
        predicted: ‖J(q⁺) δ − r/T0‖·T0 of the last correction (0.0 if none was made).
        finished: True when the corrections ended here (converged, or all made); False when the
            next one is the seams' (an invalid prediction, a singular or non-finite step).
        damped: whether the last correction made was damped (λ > 0; the damped solver only).
    """

    corrections: int
    residual: float
    predicted: float
    finished: bool
    damped: bool = False


class FormationCorrections:
    """The compiled corrections on one robot: its tool geometry, Pinocchio buffers and workspace.

    Args:
        robot: the robot whose ``model`` and ``data`` the corrections evaluate.
    """

    def __init__(self, robot: Robot) -> None:
        model = robot.model
        nq, nv = model.nq, model.nv
        tools = tool_kinematics(robot)
        (t1, R1), (t2, R2) = tools.parent_placements
        work = np.zeros(_workspace_size(nq, nv))
        work[_NQ], work[_NV] = nq, nv
        _, _, start, scratch = _layout(work)
        work[start:scratch] = tools.constants  # the layout _formation_kinematics reads
        self._model, self._data, self._work = model, robot.data, work
        self._q_plus = work[_INPUTS + nq : _INPUTS + 2 * nq]  # the prediction q ⊕ T0 v, a view
        self._joints = robot.integration_joints
        # data.J and the joint placements are views: Pinocchio keeps these buffers in place
        self._tools = (robot.data.J, t1, R1, t2, R2, self._joints, robot.unit_pairs)

    def correct(
        self,
        *,
        q: FloatArray,
        v: FloatArray,
        value: FloatArray,
        hd_now: FloatArray,
        hd_next: FloatArray,
        angle_rows: npt.NDArray[np.int64],
        rates: FloatArray,
        period: float,
        angles: AngleConvention,
        weights_inverse: FloatArray | None,
        singular_threshold: float,
        tolerance: float,
        euler: bool,
        iterations: int,
        max_damping: float | None = None,
    ) -> CompiledCorrections:
        """Up to ``iterations`` corrections of ``v`` (nv,), in place, from q (nq,) (module docstring).

        Args:
            q: the configuration the command starts from (nq,).
            v: the velocity (nv,) to correct, overwritten.
            value, hd_now, hd_next: h(k), hd(k), hd(k+1) (6,) of the law.
            angle_rows: the formation's angle rows (int64).
            rates: W / T0 (6,) [1/s].
            period: T0 [s].
            angles: the formation's angle convention.
            weights_inverse: the diagonal of M⁻¹ (nv,), or None for M = I.
            singular_threshold: σ_min(J M^(-1/2)) below which J is singular; with ``max_damping``,
                ε of the damped solver (the σ_min below which it damps).
            tolerance: the stop test's, ‖r‖ ≤ tolerance · (1 + ‖hd(k+1)‖).
            euler: predict with Eq. (5) forward Euler instead of on SE(2).
            iterations: the most corrections.
            max_damping: λ_max of the damped solver's corrections, or None for minimum-(M-)norm ones.
        """
        work, model, data, q_plus, tools = self._work, self._model, self._data, self._q_plus, self._tools
        weighted = weights_inverse is not None
        _start(
            q,
            v,
            value,
            hd_now,
            hd_next,
            angle_rows,
            rates,
            weights_inverse if weights_inverse is not None else _NO_WEIGHTS,
            self._joints,
            work,
            period,
            tolerance,
            singular_threshold,
            convention_code(angles),
            weighted,
            euler,
            max_damping is not None,
            0.0 if max_damping is None else max_damping,
        )
        corrections, residual, predicted, damped = 0, math.nan, 0.0, False
        for i in range(iterations):
            pin.computeJointJacobians(model, data, q_plus)
            try:
                what, evaluated, solved, was_damped = _correction(
                    v, *tools, angle_rows, work, i + 1 < iterations
                )
            except np.linalg.LinAlgError:  # σ_min of an overflowing Gram matrix: the seams raise
                what = TO_THE_SEAMS
            if what == TO_THE_SEAMS:
                return CompiledCorrections(corrections, residual, predicted, False, damped)
            residual = evaluated
            if what == CONVERGED:
                break
            predicted, corrections, damped = solved, corrections + 1, was_damped
        return CompiledCorrections(corrections, residual, predicted, True, damped)
