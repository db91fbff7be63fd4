"""The paper's closed-loop step compiled in one call: tool kinematics from Pinocchio's joint Jacobians,
the formation h and J (Eq. (4), (6)), b of Eq. (10), the minimum-(M-)norm solve (Eq. (11)), the
state update, logged with the tools' relative pose T1⁻¹T2 (:mod:`dualmm._relative_pose`).

:func:`dualmm.simulation.simulate` runs it when the run is the paper's loop — the formation task, a
controller of Eq. (10) whose solver declares a minimum-norm right inverse
(:meth:`dualmm.solvers.Solver.minimum_norm_weights`), the ideal plant, no perturbation — and the
loop of seams otherwise. Per step Python calls ``pinocchio.computeJointJacobians`` and this kernel.
The kernel reads the tools' frame Jacobians from ``data.J`` (the joint Jacobians in the world
frame; the columns of each tool's support only) shifted to the tool point,
``J_lin = J_lin,world + ω × p`` (what ``getFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` computes,
:mod:`dualmm._tool_kinematics`),
runs the same formation, Eq. (10) and Cholesky kernels as the seams, and integrates with
:func:`dualmm.plants.ideal.integrate_into` (Pinocchio's arithmetic). The singularity test of
Eq. (11) is certified from the Cholesky factor (:func:`dualmm.solvers._kernels.certified_minimum_norm`);
σ_min itself is computed only when that proof fails.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ._compile import compiled
from ._relative_pose import relative_pose_into
from ._tool_kinematics import ToolKinematics, tool_point_jacobian_into, tool_rotation_into
from .controller import _task_velocity_kernel
from .plants.ideal import integrate_into, joint_table
from .robot import UNIT_COMPLEX_TOLERANCE, Robot, configuration_error
from .solvers._kernels import certified_minimum_norm
from .tasks._formation_kernels import AngleConvention, convention_code, task_into, verdict

__all__ = [
    "NOT_FINITE_COMMAND",
    "NOT_FINITE_STATE",
    "OK",
    "SINGULAR_FORMATION",
    "SINGULAR_JACOBIAN",
    "FusedStep",
]

FloatArray = npt.NDArray[np.float64]

OK, SINGULAR_FORMATION, SINGULAR_JACOBIAN, NOT_FINITE_COMMAND, NOT_FINITE_STATE = 0, 1, 2, 3, 4  # step codes

_ANGLE_ROWS = np.array([4, 5], dtype=np.int64)  # the formation's θ, φ


# layout of the kernel's float constants: [T0, threshold, convention, weighted, euler, 6 tool offsets,
# 18 tool rotations, 6 rates W/T0, 2 nv support flags, nv diagonal of M⁻¹ (when weighted)]
_PERIOD, _THRESHOLD, _CONVENTION, _WEIGHTED, _EULER, _OFFSETS = 0, 1, 2, 3, 4, 5
_ROTATIONS = _OFFSETS + 6
_RATES = _ROTATIONS + 18
_SUPPORT = _RATES + 6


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
    constants: FloatArray,
    joints: npt.NDArray[np.int64],
    unit_pairs: npt.NDArray[np.int64],
    work: FloatArray,
) -> tuple[int, int, float]:
    """Step k on the state Q[k] whose joint Jacobians are in ``J_world`` (6, nv) and whose tools'
    parent joints are placed at (t1, R1), (t2, R2): the tools' relative pose P[k] (7,), H[k], V[k]
    and, unless k is the last row, Q[k + 1] = Q[k] ⊕ T0 v(k). Returns (code, detail, value): OK;
    NOT_FINITE_STATE (Q[k] non-finite or a [cos, sin] pair off the unit circle, the test of
    ``Robot.check_configuration``); SINGULAR_FORMATION (the formation code and value of
    :func:`dualmm.tasks._formation_kernels.verdict`); SINGULAR_JACOBIAN (value σ_min);
    NOT_FINITE_COMMAND."""
    nv = V.shape[1]
    if configuration_error(Q[k], unit_pairs, UNIT_COMPLEX_TOLERANCE)[0] != 0:
        return NOT_FINITE_STATE, 0, 0.0
    period, threshold = constants[_PERIOD], constants[_THRESHOLD]
    convention, weighted = int(constants[_CONVENTION]), constants[_WEIGHTED] != 0.0
    offsets = constants[_OFFSETS:_ROTATIONS].reshape(2, 3)
    rotations = constants[_ROTATIONS:_RATES].reshape(2, 3, 3)
    rates = constants[_RATES:_SUPPORT]
    support = constants[_SUPPORT : _SUPPORT + 2 * nv].reshape(2, nv)
    weights_inverse = constants[_SUPPORT + 2 * nv :]
    points = work[0:6].reshape(2, 3)  # p1, p2 [m], world
    J_tools = work[6 : 6 + 6 * nv].reshape(2, 3, nv)  # translational frame Jacobians
    J = work[6 + 6 * nv : 6 + 12 * nv].reshape(6, nv)
    base = 6 + 12 * nv
    G = work[base : base + 36].reshape(6, 6)
    L = work[base + 36 : base + 72].reshape(6, 6)
    grad = work[base + 72 : base + 81].reshape(3, 3)
    state = work[base + 81 : base + 87]
    b = work[base + 87 : base + 93]
    y = work[base + 93 : base + 99]
    R_tools = work[base + 99 : base + 117].reshape(2, 3, 3)
    for tool in range(2):
        t, R = (t1, R1) if tool == 0 else (t2, R2)  # the placement of the tool's parent joint
        tool_point_jacobian_into(J_world, t, R, offsets[tool], support[tool], points[tool], J_tools[tool])
        tool_rotation_into(R, rotations[tool], R_tools[tool])
    relative_pose_into(points[0], R_tools[0], points[1], R_tools[1], P[k])
    state[0], state[1], state[2], state[3], state[4], state[5] = 0.0, np.inf, 0.0, np.inf, 0.0, np.inf
    h = H[k]
    task_into(points[0], points[1], J_tools[0], J_tools[1], convention, state, grad, h, J)
    code, value = verdict(state)
    if code != 0:
        return SINGULAR_FORMATION, code, value
    _task_velocity_kernel(h, HD[k], HD[k + 1], _ANGLE_ROWS, period, rates, b)
    v = V[k]
    solved, sigma_min = certified_minimum_norm(
        J, b, weights_inverse, weighted, weights_inverse, False, threshold, G, L, y, v
    )  # no secondary
    if not solved:
        return SINGULAR_JACOBIAN, 0, sigma_min
    for i in range(nv):
        if not math.isfinite(v[i]):
            return NOT_FINITE_COMMAND, 0, 0.0
    if k + 1 < Q.shape[0]:
        integrate_into(Q[k], v, period, constants[_EULER] != 0.0, joints, Q[k + 1])
    return OK, 0, 0.0


class FusedStep:
    """The compiled step of one run: ``pinocchio.computeJointJacobians``, then :func:`_step`.

    Args:
        robot: the robot (its model and data are used).
        Q, V, H, HD: the run's (K, nq), (K, nv), (K, 6) records and (K + 1, 6) desired values.
        P: the run's (K, 7) record of the tools' relative pose (:mod:`dualmm._relative_pose`).
        angles: the formation's angle convention.
        period: T0 [s].
        rates: W / T0 (6,) [1/s].
        weights_inverse: the diagonal of M⁻¹ (nv,), or None for M = I.
        threshold: σ_min below which J is singular.
        euler: integrate by Eq. (5) forward Euler instead of on SE(2).
    """

    def __init__(
        self,
        robot: Robot,
        Q: FloatArray,
        V: FloatArray,
        H: FloatArray,
        HD: FloatArray,
        P: FloatArray,
        angles: AngleConvention,
        period: float,
        rates: FloatArray,
        weights_inverse: FloatArray | None,
        threshold: float,
        euler: bool,
    ) -> None:
        model, data = robot.model, robot.data
        self.model, self.data, self.Q = model, data, Q
        tools = ToolKinematics(robot)
        (t1, R1), (t2, R2) = tools.parent_placements
        scalars = [period, threshold, convention_code(angles), weights_inverse is not None, euler]
        constants = np.concatenate(
            [
                scalars,
                tools.offsets.ravel(),
                tools.rotations.ravel(),
                rates,
                tools.supports.ravel(),
                np.zeros(0) if weights_inverse is None else weights_inverse,
            ]
        )
        # data.J and the joint placements are views: Pinocchio keeps these buffers in place, so
        # they follow every update
        self._arguments = (
            Q,
            V,
            H,
            HD,
            P,
            data.J,
            t1,
            R1,
            t2,
            R2,
            constants,
            joint_table(robot),
            robot.unit_pairs,
            np.empty(6 + 12 * model.nv + 117),  # the kernel's workspace
        )

    def __call__(self, k: int) -> tuple[int, int, float]:
        """Step k: (code, detail, value) of :func:`_step`."""
        pin.computeJointJacobians(self.model, self.data, self.Q[k])
        return _step(k, *self._arguments)
