"""The closed-loop step of the qp solver under the default limits, compiled in one call with daqp inside.

:func:`dualmm.loop.simulation.simulate` runs it when the run is the paper's loop (the formation task, a
controller of Eq. (10), the ideal plant, no perturbation) with a solver that declares the qp
algorithm (:meth:`dualmm.solvers.Solver.qp_settings`), limits that compile
(:meth:`dualmm.limits.compiled_limits.CompiledLimits.of`: the lists of
:func:`dualmm.limits.default_limits`) and a daqp whose C entry point a kernel can call
(:func:`available`); the loop of seams otherwise. Per step Python calls
``pinocchio.computeJointJacobians`` and :func:`_step`, which does what the seams do:

1. the tools from ``data.J`` (:mod:`dualmm.kinematics.tool_kinematics`), the formation h and J (Eq. (4),
   (6)), b of Eq. (10), as the compiled min-norm step (:mod:`dualmm.loop._fused_step`);
2. the limits' combined bounds (:func:`dualmm.limits.compiled_limits.bounds_into`);
3. :class:`~dualmm.solvers.QPSolver`'s step 1, the weighted minimum-norm velocity, kept when it
   holds every bound exactly (status "ok"); else its step 2, the QP of H = JᵀJ + εM and the
   stacked bounds solved by daqp (:func:`dualmm.solvers._daqp_kernel.quadprog`, daqp's own C
   function, cold-started as the solver's ``daqp.solve``), and its step 3, the QP again with
   ε₂ = κ r* when κ r* > ε (r* = ‖J v − b‖ at step 2's optimum), keeping step 2's optimum if that
   fails (status "constrained");
4. v(k) recorded, q(k+1) = q(k) ⊕ T0 v(k) (:func:`dualmm.core.lie.integrate_into`, Pinocchio's
   arithmetic) and the limits' update (:func:`dualmm.limits.compiled_limits.update_into`, in the
   limits' own state arrays).

Each part runs the seams' compiled kernels on the same inputs, so a step gives the seams' bits
(the solver's ``least_squares_cost``, ``residual_norm``, ``stack_bounds`` and the bound test of
:func:`dualmm.core.bounds.bounds_violation`). The one difference: step 1's singularity
test is certified from the Cholesky factor of J M⁻¹Jᵀ
(:func:`dualmm.solvers._kernels.certified_minimum_norm`, as in the compiled min-norm step) where
the seams compute σ_min by LAPACK; the two can disagree only for σ_min within round-off of the
threshold. Anything else — a state, task, J or b the seams would refuse, bounds their checks
refuse, a daqp exit other than optimal at step 2 (the solver's retry, recovery and clipping), a
non-finite velocity — returns :data:`SEAM` before any state is changed, and
:class:`FusedQPSteps` runs that step through the seams, which raise or take the rare path
themselves.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..control.law import _task_velocity_kernel
from ..core.bounds import _violation
from ..core.compile import all_finite, compiled
from ..core.lie import UNIT_COMPLEX_TOLERANCE, configuration_error, integrate_into
from ..kinematics.configuration import tool_kinematics
from ..kinematics.relative_pose import relative_pose_into
from ..limits.compiled_limits import CompiledLimits, bounds_into, update_into
from ..model.robot import Robot
from ..plants.ideal import joint_table
from ..solvers import _daqp_kernel
from ..solvers._daqp_kernel import DaqpCall, quadprog
from ..solvers._kernels import _least_squares_cost, _residual_norm, _stack_bounds, certified_minimum_norm
from ..solvers.qp import DAQP_OPTIMAL, QPSettings
from ..tasks._formation_kernels import convention_code, tools_and_formation_into

if TYPE_CHECKING:
    from ..control.controller import NumericalMethodsController
    from ..tasks import FormationTask

__all__ = ["CONSTRAINED", "OK", "SEAM", "FusedQPStep", "FusedQPSteps", "available"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

OK, CONSTRAINED, SEAM = 1, 2, 3  # a step's outcome: done with status "ok" or "constrained", or for the seams
_STATUSES = {OK: "ok", CONSTRAINED: "constrained"}
_ANGLE_ROWS = np.array([4, 5], dtype=np.int64)  # the formation's θ, φ

# the float constants: [T0, σ threshold, convention, weighted, euler, ε, κ, 6 tool offsets, 18 tool
# rotations, 6 rates W/T0, 2 nv support flags, nv weights, nv inverse weights], then the limits'
# packed floats
_PERIOD, _THRESHOLD, _CONVENTION, _WEIGHTED, _EULER, _EPSILON, _KAPPA, _OFFSETS = range(8)
_ROTATIONS = _OFFSETS + 6
_RATES = _ROTATIONS + 18
_SUPPORT = _RATES + 6

# the integers: a header of where each part starts — the workspace offsets, the joint table of
# integrate_into (3, n) flat, the unit pairs of the configuration check, the limits' packed integers
# (to _END) — and where the limits' floats start in the floats
_WORK_AT, _JOINTS_AT, _PAIRS_AT, _LIMITS_AT, _END, _LIMIT_FLOATS_AT = range(6)
_HEADER = 6

# the workspace's arrays, in order (sizes in _offsets): p1, p2 [m]; the tools' translational frame
# Jacobians (2, 3, nv); the tools' rotations (2, 3, 3); the formation's J (6, nv); G, L (6, 6); grad
# (3, 3); the formation's regularity (6,); b of Eq. (10); y (6,); step 1's velocity; the combined
# bounds (box, A (m, nv), the rows' bounds); the QP daqp reads (H, f, the stacked bounds) and its
# solution x; the limits' workspace; step 2's optimum
_POINTS, _J_TOOLS, _R_TOOLS, _J, _G, _L, _GRAD, _STATE, _B, _Y, _V, _LOWER, _UPPER, _A = range(14)
_LINEAR_LOWER, _LINEAR_UPPER, _H, _F, _STACKED_LOWER, _STACKED_UPPER, _X, _SCRATCH, _KEPT = range(14, 23)


def available() -> bool:
    """Whether the compiled qp step can run: it calls daqp's C entry point from its kernel
    (:func:`dualmm.solvers._daqp_kernel.available`)."""
    return _daqp_kernel.available()


def _offsets(nv: int, m: int) -> IntArray:
    """The start of each workspace array, then the workspace's size, for nv velocities and m rows."""
    sizes = [6, 6 * nv, 18, 6 * nv, 36, 36, 9, 6, 6, 6, nv, nv, nv, m * nv, m, m]
    sizes += [nv * nv, nv, nv + m, nv + m, nv, 5 * nv, nv]
    return np.cumsum([0, *sizes]).astype(np.int64)


@compiled
def _part(work: FloatArray, offsets: IntArray, i: int) -> FloatArray:
    """Workspace array i (flat)."""
    return work[offsets[i] : offsets[i + 1]]


@compiled
def _write_qp(
    J: FloatArray,
    b: FloatArray,
    epsilon: float,
    weights: FloatArray,
    weighted: bool,
    work: FloatArray,
    offsets: IntArray,
) -> None:
    """H = JᵀJ + εM and f = −Jᵀb (QPSolver's cost) and the bounds stacked as daqp takes them, into
    the arrays daqp reads."""
    nv = J.shape[1]
    H = _part(work, offsets, _H).reshape(nv, nv)
    _least_squares_cost(J, b, epsilon, weights, weighted, weights, False, H, _part(work, offsets, _F))
    _stack_bounds(
        _part(work, offsets, _LOWER),
        _part(work, offsets, _UPPER),
        _part(work, offsets, _LINEAR_LOWER),
        _part(work, offsets, _LINEAR_UPPER),
        _part(work, offsets, _STACKED_LOWER),
        _part(work, offsets, _STACKED_UPPER),
    )


@compiled
def _command(
    q: FloatArray,
    HD_now: FloatArray,
    HD_next: FloatArray,
    h: FloatArray,
    pose: FloatArray,
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    floats: FloatArray,
    integers: IntArray,
    previous: FloatArray,
    wheels: FloatArray,
    work: FloatArray,
    daqp_buffer: npt.NDArray[np.uint8],
) -> int:
    """v(k) into the workspace's step-1 velocity (OK) or x (CONSTRAINED), h(k) into ``h`` and the
    tools' relative pose T1⁻¹T2 (7,) into ``pose`` (:mod:`dualmm.kinematics.relative_pose`), for the state q
    whose joint Jacobians are in ``J_world`` (6, nv) and whose tools' parent joints are placed at
    (t1, R1), (t2, R2); or SEAM."""
    nv = J_world.shape[1]
    if configuration_error(q, integers[integers[_PAIRS_AT] : integers[_LIMITS_AT]], UNIT_COMPLEX_TOLERANCE)[
        0
    ]:
        return SEAM
    offsets = integers[integers[_WORK_AT] : integers[_JOINTS_AT]]
    limit_integers = integers[integers[_LIMITS_AT] : integers[_END]]
    limit_floats = floats[integers[_LIMIT_FLOATS_AT] :]
    period, epsilon = floats[_PERIOD], floats[_EPSILON]
    weighted = floats[_WEIGHTED] != 0.0
    tool_offsets = floats[_OFFSETS:_ROTATIONS].reshape(2, 3)
    tool_rotations = floats[_ROTATIONS:_RATES].reshape(2, 3, 3)
    support = floats[_SUPPORT : _SUPPORT + 2 * nv].reshape(2, nv)
    weights = floats[_SUPPORT + 2 * nv : _SUPPORT + 3 * nv]
    weights_inverse = floats[_SUPPORT + 3 * nv : _SUPPORT + 4 * nv]
    # the formation task and b of Eq. (10), as the compiled min-norm step
    points = _part(work, offsets, _POINTS).reshape(2, 3)
    J_tools = _part(work, offsets, _J_TOOLS).reshape(2, 3, nv)
    R_tools = _part(work, offsets, _R_TOOLS).reshape(2, 3, 3)
    J_flat = _part(work, offsets, _J)
    J = J_flat.reshape(6, nv)
    state, b = _part(work, offsets, _STATE), _part(work, offsets, _B)
    grad = _part(work, offsets, _GRAD).reshape(3, 3)
    singular = tools_and_formation_into(
        J_world, t1, R1, t2, R2, tool_offsets, tool_rotations, support, int(floats[_CONVENTION]),
        points, J_tools, R_tools, state, grad, h, J,
    )[0]  # fmt: skip
    relative_pose_into(points[0], R_tools[0], points[1], R_tools[1], pose)
    if singular != 0:
        return SEAM
    _task_velocity_kernel(h, HD_now, HD_next, _ANGLE_ROWS, period, floats[_RATES:_SUPPORT], b)
    if not (all_finite(J_flat) and all_finite(b)):  # the problem's check
        return SEAM
    # the limits' bounds
    lower, upper = _part(work, offsets, _LOWER), _part(work, offsets, _UPPER)
    A_flat = _part(work, offsets, _A)
    A = A_flat.reshape(A_flat.shape[0] // nv, nv)
    linear_lower, linear_upper = _part(work, offsets, _LINEAR_LOWER), _part(work, offsets, _LINEAR_UPPER)
    scratch = _part(work, offsets, _SCRATCH)
    rows = (
        limit_integers,
        limit_floats,
        previous,
        wheels,
        scratch,
        lower,
        upper,
        A,
        linear_lower,
        linear_upper,
    )
    if not bounds_into(q, period, *rows):
        return SEAM
    # step 1: the weighted minimum-norm velocity, if it holds every bound
    v = _part(work, offsets, _V)
    G, L = _part(work, offsets, _G).reshape(6, 6), _part(work, offsets, _L).reshape(6, 6)
    y = _part(work, offsets, _Y)
    threshold = floats[_THRESHOLD]
    solved, _ = certified_minimum_norm(
        J, b, weights_inverse, weighted, weights_inverse, False, threshold, G, L, y, v
    )
    if solved:
        if not all_finite(v):
            return SEAM
        if _violation(v, lower, upper, A, linear_lower, linear_upper) == 0.0:  # exact: no tolerance
            return OK
    # step 2: the QP
    _write_qp(J, b, epsilon, weights, weighted, work, offsets)
    flag, _ = quadprog(daqp_buffer)
    if flag != DAQP_OPTIMAL[0] and flag != DAQP_OPTIMAL[1]:  # the solver's retry, recovery, clipping
        return SEAM
    x = _part(work, offsets, _X)
    damping = floats[_KAPPA] * _residual_norm(J, x, b)
    if not damping <= epsilon:  # step 3: the QP again with ε₂ = κ r*, r* its least residual
        kept = _part(work, offsets, _KEPT)
        kept[:] = x
        factor = damping / epsilon
        _write_qp(J, b, factor * epsilon, weights, weighted, work, offsets)
        flag, _ = quadprog(daqp_buffer)
        if flag != DAQP_OPTIMAL[0] and flag != DAQP_OPTIMAL[1]:  # a failed step 3 keeps step 2's optimum
            x[:] = kept
    if not all_finite(x):
        return SEAM
    return CONSTRAINED


@compiled
def _step(
    k: int,
    Q: FloatArray,
    V: FloatArray,
    H: FloatArray,
    HD: FloatArray,
    P: FloatArray,
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    floats: FloatArray,
    integers: IntArray,
    previous: FloatArray,
    wheels: FloatArray,
    work: FloatArray,
    daqp_buffer: npt.NDArray[np.uint8],
) -> int:
    """Step k on the state Q[k] (its joint Jacobians in ``J_world``): P[k], H[k], V[k] and, unless k is the
    last row, Q[k + 1] = Q[k] ⊕ T0 v(k) and the limits' update with v(k) (the ideal plant applies
    it): OK or CONSTRAINED. SEAM: P[k] and H[k] may be written, nothing else."""
    code = _command(
        Q[k],
        HD[k],
        HD[k + 1],
        H[k],
        P[k],
        J_world,
        t1,
        R1,
        t2,
        R2,
        floats,
        integers,
        previous,
        wheels,
        work,
        daqp_buffer,
    )
    if code == SEAM:
        return SEAM
    offsets = integers[integers[_WORK_AT] : integers[_JOINTS_AT]]
    V[k, :] = _part(work, offsets, _V if code == OK else _X)
    if k + 1 < Q.shape[0]:
        joints = integers[integers[_JOINTS_AT] : integers[_PAIRS_AT]]
        table = joints.reshape(3, joints.shape[0] // 3)
        integrate_into(Q[k], V[k], floats[_PERIOD], floats[_EULER] != 0.0, table, Q[k + 1])
        limit_integers = integers[integers[_LIMITS_AT] : integers[_END]]
        update_into(V[k], limit_integers, floats[integers[_LIMIT_FLOATS_AT] :], previous, wheels)
    return code


class FusedQPStep:
    """The compiled qp step of one run: ``pinocchio.computeJointJacobians``, then :func:`_step`.

    Args:
        robot: the robot (its model and data are used).
        Q, V, H, HD: the run's (K, nq), (K, nv), (K, 6) records and (K + 1, 6) desired values.
        P: the run's (K, 7) record of the tools' relative pose (:mod:`dualmm.kinematics.relative_pose`).
        task: the formation task (its angle convention).
        controller: the controller of Eq. (10) (its gains).
        settings: the qp solver's settings.
        limits: the run's limits, compiled.
        period: T0 [s].
        euler: integrate by Eq. (5) forward Euler instead of on SE(2).

    Raises:
        RuntimeError: daqp's C entry point is not :func:`available`.
    """

    def __init__(
        self,
        robot: Robot,
        Q: FloatArray,
        V: FloatArray,
        H: FloatArray,
        HD: FloatArray,
        P: FloatArray,
        task: FormationTask,
        controller: NumericalMethodsController,
        settings: QPSettings,
        limits: CompiledLimits,
        period: float,
        euler: bool,
    ) -> None:
        model, data = robot.model, robot.data
        nv, m = model.nv, limits.rows
        self.model, self.data, self.Q = model, data, Q
        tools = tool_kinematics(robot)
        (t1, R1), (t2, R2) = tools.parent_placements
        ones = np.ones(nv)
        scalars = [
            period,
            settings.singular_threshold,
            convention_code(task.angles),
            settings.weights is not None,
            euler,
            settings.regularization,
            settings.residual_damping,
        ]
        limit_integers, limit_floats, previous, wheels = limits.arguments
        constants = [
            scalars,
            tools.offsets.ravel(),
            tools.rotations.ravel(),
            controller.gains_for(task.dim) / period,
            tools.supports.ravel(),
            ones if settings.weights is None else settings.weights,
            ones if settings.weights_inverse is None else settings.weights_inverse,
        ]
        floats = np.concatenate([*constants, limit_floats])
        offsets = _offsets(nv, m)
        parts = [offsets, joint_table(robot).ravel(), robot.unit_pairs, limit_integers]
        starts = _HEADER + np.cumsum([0, *(part.size for part in parts)])
        header = [*starts, floats.size - limit_floats.size]
        integers = np.concatenate([header, *parts]).astype(np.int64)
        work = np.zeros(offsets[-1])

        def part(i: int) -> FloatArray:
            return work[offsets[i] : offsets[i + 1]]

        self._daqp = DaqpCall(
            part(_H).reshape(nv, nv),
            part(_F),
            part(_A).reshape(m, nv),
            part(_STACKED_LOWER),
            part(_STACKED_UPPER),
            part(_X),
            settings.primal_tol,
            settings.iter_limit,
        )
        # data.J and the joint placements are views: Pinocchio keeps these buffers in place
        self._arguments: tuple[Any, ...] = (Q, V, H, HD, P, data.J, t1, R1, t2, R2, floats, integers)
        self._arguments += (previous, wheels, work, self._daqp.buffer)

    def __call__(self, k: int) -> int:
        """Step k: OK or CONSTRAINED (P[k], H[k], V[k], Q[k + 1] and the limits' state written), or SEAM
        (the step is for the seams; the limits' state untouched)."""
        pin.computeJointJacobians(self.model, self.data, self.Q[k])
        try:
            return _step(k, *self._arguments)
        except np.linalg.LinAlgError:  # LAPACK refused J M⁻¹Jᵀ (it overflows): the seams say so
            return SEAM


class _Seams(Protocol):
    """The loop of seams' steps (:class:`dualmm.loop.simulation._SeamSteps`)."""

    rows: int

    def __call__(self, k: int) -> None: ...


class FusedQPSteps:
    """:func:`dualmm.loop.simulation.simulate`'s steps on a run :class:`FusedQPStep` supports: each step
    compiled, or, where it returns SEAM, by the loop of seams, which the compiled steps leave in the
    same state (the records, and the limits' state in their own arrays).

    Args:
        kernel: the compiled step.
        seams: the loop of seams of the same run.
        statuses: the run's (K,) solver statuses, filled at :meth:`close` for the compiled steps.
    """

    def __init__(self, kernel: FusedQPStep, seams: _Seams, statuses: npt.NDArray[np.str_]) -> None:
        self._step, self._seams, self._statuses = kernel.__call__, seams, statuses
        self._codes = np.zeros(statuses.shape[0], dtype=np.int8)  # OK, CONSTRAINED; 0: the seams' row
        self.rows = 0

    def __call__(self, k: int) -> None:
        """Step k. Raises what the seams raise on a step they refuse."""
        code = self._step(k)
        if code == SEAM:
            self._seams.rows = k
            try:
                self._seams(k)
            finally:
                self.rows = self._seams.rows
            return
        self._codes[k] = code
        self.rows = k + 1

    def close(self) -> None:
        """The statuses of the compiled steps."""
        codes = self._codes[: self.rows]
        for code, status in _STATUSES.items():
            self._statuses[: self.rows][codes == code] = status
