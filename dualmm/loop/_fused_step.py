"""The paper's closed-loop step compiled in one call: tool kinematics from Pinocchio's joint Jacobians,
the formation h and J (Eq. (4), (6)), b of Eq. (10), the minimum-(M-)norm solve (Eq. (11)), the
plant (ideal, or the actuated plant's saturation), the state update, logged with the tools'
relative pose T1⁻¹T2 (:mod:`dualmm.kinematics.relative_pose`).

:func:`dualmm.loop.simulation.simulate` runs it when the run is the paper's loop — the formation task, a
controller of Eq. (10) whose solver declares a minimum-norm right inverse
(:meth:`dualmm.solvers.Solver.minimum_norm_weights`), the ideal or the actuated plant, no
perturbation — and the loop of seams otherwise. Per step Python calls
``pinocchio.computeJointJacobians`` and one kernel (:func:`_step` for the ideal plant,
:func:`_actuated_step` for :class:`~dualmm.plants.ActuatedPlant`).
The kernel reads the tools' frame Jacobians from ``data.J`` (the joint Jacobians in the world
frame; the columns of each tool's support only) shifted to the tool point,
``J_lin = J_lin,world + ω × p`` (what ``getFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` computes,
:mod:`dualmm.kinematics.tool_kinematics`),
runs the same formation, Eq. (10), Cholesky and saturation kernels as the seams, and integrates
with :func:`dualmm.core.lie.integrate_into` (Pinocchio's arithmetic). The singularity test of
Eq. (11) is certified from the Cholesky factor (:func:`dualmm.solvers._kernels.certified_minimum_norm`);
σ_min itself is computed only when that proof fails.
"""

from __future__ import annotations

import functools
import math
import weakref
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..control.law import _task_velocity_kernel
from ..core.compile import compiled
from ..core.lie import UNIT_COMPLEX_TOLERANCE, configuration_error, integrate_into
from ..kinematics.configuration import tool_kinematics
from ..kinematics.relative_pose import relative_pose_into
from ..kinematics.tool_kinematics import ToolKinematics
from ..model.robot import Robot
from ..plants.actuated import actuate_into, stop_at_limits
from ..plants.ideal import joint_table
from ..solvers._kernels import certified_minimum_norm
from ..tasks._formation_kernels import AngleConvention, convention_code, tools_and_formation_into

__all__ = [
    "NOT_FINITE_COMMAND",
    "NOT_FINITE_STATE",
    "OK",
    "SINGULAR_FORMATION",
    "SINGULAR_JACOBIAN",
    "FusedStep",
    "Series",
    "run_series",
]

FloatArray = npt.NDArray[np.float64]

OK, SINGULAR_FORMATION, SINGULAR_JACOBIAN, NOT_FINITE_COMMAND, NOT_FINITE_STATE = 0, 1, 2, 3, 4  # step codes

_ANGLE_ROWS = np.array([4, 5], dtype=np.int64)  # the formation's θ, φ


class Series(NamedTuple):
    """A run's series, consecutive blocks of one float64 buffer (:func:`run_series`): the compiled
    step takes the buffer whole, one array argument instead of five."""

    buffer: FloatArray
    Q: FloatArray  # (K, nq) states
    V: FloatArray  # (K, nv) applied velocities, 0 until a step applies one
    H: FloatArray  # (K, dim) task values
    HD: FloatArray  # (K + 1, dim) desired task values: hd(k) and hd(k + 1)
    P: FloatArray  # (K, 7) the tools' relative pose T1⁻¹T2


def run_series(rows: int, nq: int, nv: int, dim: int) -> Series:
    """The series of a run of ``rows`` states, allocated at once (V zeroed, the rest unset)."""
    shapes = ((rows, nq), (rows, nv), (rows, dim), (rows + 1, dim), (rows, 7))
    buffer = np.empty(sum(r * c for r, c in shapes))
    views, start = [], 0
    for r, c in shapes:
        views.append(buffer[start : start + r * c].reshape(r, c))
        start += r * c
    views[1][:] = 0.0
    return Series(buffer, *views)


@compiled
def _series_views(
    series: FloatArray, rows: int, nq: int, nv: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(Q, V, H, HD, P) of a formation run's series buffer (:func:`run_series`, dim 6)."""
    a = rows * nq
    b = a + rows * nv
    c = b + rows * 6
    d = c + (rows + 1) * 6
    return (
        series[:a].reshape(rows, nq),
        series[a:b].reshape(rows, nv),
        series[b:c].reshape(rows, 6),
        series[c:d].reshape(rows + 1, 6),
        series[d : d + rows * 7].reshape(rows, 7),
    )


# layout of the kernels' floats: [T0, threshold, convention, weighted, euler, rows K, nq, 6 tool
# offsets, 18 tool rotations, 6 rates W/T0, 2 nv support flags, nv diagonal of M⁻¹ (read when
# weighted), the workspace (_work_size(nv)), the current state q(k) (nq; Pinocchio's input), then,
# for the actuated plant, ActuatedPlant.saturation]; the kernels' integers: [the (3, nv − 3) joint
# table of integrate_into, the [cos, sin] pair starts]
_PERIOD, _THRESHOLD, _CONVENTION, _WEIGHTED, _EULER, _ROWS, _NQ, _OFFSETS = range(8)
_ROTATIONS = _OFFSETS + 6
_RATES = _ROTATIONS + 18
_SUPPORT = _RATES + 6


@compiled
def _work_size(nv: int) -> int:
    """Floats of the workspace: tool points, tool and task Jacobians, Cholesky, formation state, b,
    tool rotations; v(−1) = 0 and the stop flags of the actuated plant."""
    return 6 + 12 * nv + 117 + nv + (nv - 3)


@compiled
def _state_start(nv: int) -> int:
    """Where the current state q(k) starts in the kernels' floats."""
    return _SUPPORT + 3 * nv + _work_size(nv)


@compiled
def _control(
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
    integers: npt.NDArray[np.int64],
) -> tuple[int, int, float]:
    """The control part of step k on the state Q[k] whose joint Jacobians are in ``J_world``
    (6, nv) and whose tools' parent joints are placed at (t1, R1), (t2, R2): the tools' relative
    pose P[k] (7,), H[k] and the command V[k] = v(k). Returns (code, detail, value): OK;
    NOT_FINITE_STATE (Q[k] non-finite or a [cos, sin] pair off the unit circle, the test of
    ``Robot.check_configuration``); SINGULAR_FORMATION (the formation code and value of
    :func:`dualmm.tasks._formation_kernels.verdict`); SINGULAR_JACOBIAN (value σ_min);
    NOT_FINITE_COMMAND."""
    nv = V.shape[1]
    if configuration_error(Q[k], integers[3 * (nv - 3) :], UNIT_COMPLEX_TOLERANCE)[0] != 0:
        return NOT_FINITE_STATE, 0, 0.0
    period, threshold = floats[_PERIOD], floats[_THRESHOLD]
    convention, weighted = int(floats[_CONVENTION]), floats[_WEIGHTED] != 0.0
    offsets = floats[_OFFSETS:_ROTATIONS].reshape(2, 3)
    rotations = floats[_ROTATIONS:_RATES].reshape(2, 3, 3)
    rates = floats[_RATES:_SUPPORT]
    support = floats[_SUPPORT : _SUPPORT + 2 * nv].reshape(2, nv)
    weights_inverse = floats[_SUPPORT + 2 * nv : _SUPPORT + 3 * nv]
    work = floats[_SUPPORT + 3 * nv :]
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
    h = H[k]
    code, value = tools_and_formation_into(
        J_world, t1, R1, t2, R2, offsets, rotations, support, convention,
        points, J_tools, R_tools, state, grad, h, J,
    )  # fmt: skip
    relative_pose_into(points[0], R_tools[0], points[1], R_tools[1], P[k])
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
    return OK, 0, 0.0


@compiled
def _step(
    series: FloatArray,
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    floats: FloatArray,
    integers: npt.NDArray[np.int64],
    k: int,
) -> tuple[int, int, float]:
    """Step k with the ideal plant on the run's ``series`` (:func:`run_series`): :func:`_control`,
    then, unless k is the last row, Q[k + 1] = Q[k] ⊕ T0 v(k), also the current state of the
    floats. Returns :func:`_control`'s (code, detail, value)."""
    nv = J_world.shape[1]
    Q, V, H, HD, P = _series_views(series, int(floats[_ROWS]), int(floats[_NQ]), nv)
    code, detail, value = _control(k, Q, V, H, HD, P, J_world, t1, R1, t2, R2, floats, integers)
    if code == OK and k + 1 < Q.shape[0]:
        joints = integers[: 3 * (nv - 3)].reshape(3, nv - 3)
        integrate_into(Q[k], V[k], floats[_PERIOD], floats[_EULER] != 0.0, joints, Q[k + 1])
        start = _state_start(nv)
        floats[start : start + Q.shape[1]] = Q[k + 1]
    return code, detail, value


@compiled
def _actuated_step(
    series: FloatArray,
    VC: FloatArray,
    J_world: FloatArray,
    t1: FloatArray,
    R1: FloatArray,
    t2: FloatArray,
    R2: FloatArray,
    floats: FloatArray,
    integers: npt.NDArray[np.int64],
    k: int,
) -> tuple[int, int, float]:
    """Step k with :class:`~dualmm.plants.ActuatedPlant`: :func:`_control`, then, unless k is the
    last row, the command into VC[k], V[k] ← the velocity the actuators apply after V[k − 1]
    (:func:`~dualmm.plants.actuated.actuate_into`; 0 before the run) and Q[k + 1] = Q[k] ⊕ T0 V[k],
    a stopped joint exactly on its limit (:func:`~dualmm.plants.actuated.stop_at_limits`), also the
    current state of the floats. Returns :func:`_control`'s (code, detail, value)."""
    nv = J_world.shape[1]
    Q, V, H, HD, P = _series_views(series, int(floats[_ROWS]), int(floats[_NQ]), nv)
    code, detail, value = _control(k, Q, V, H, HD, P, J_world, t1, R1, t2, R2, floats, integers)
    if code == OK and k + 1 < Q.shape[0]:
        n = nv - 3
        joints = integers[: 3 * n].reshape(3, n)
        period = floats[_PERIOD]
        start, nq = _state_start(nv), Q.shape[1]
        saturation = floats[start + nq :]
        stopped = floats[start - n : start]
        rest = floats[start - n - nv : start - n]  # v(−1) = 0, never written
        v = V[k]
        VC[k] = v
        stopped[:] = 0.0
        actuate_into(Q[k], v, V[k - 1] if k > 0 else rest, saturation, joints[0], period, stopped)
        integrate_into(Q[k], v, period, floats[_EULER] != 0.0, joints, Q[k + 1])
        stop_at_limits(Q[k + 1], v, saturation, joints[0], stopped)
        floats[start : start + nq] = Q[k + 1]
    return code, detail, value


_TABLES: weakref.WeakKeyDictionary[Robot, tuple[ToolKinematics, npt.NDArray[np.int64]]] = (
    weakref.WeakKeyDictionary()
)


def _robot_tables(robot: Robot) -> tuple[ToolKinematics, npt.NDArray[np.int64]]:
    """A robot's tool kinematics and the kernels' integers (the joint table of
    :func:`~dualmm.core.lie.integrate_into`, the [cos, sin] pair starts), built on its first run."""
    tables = _TABLES.get(robot)
    if tables is None:
        integers = np.concatenate([joint_table(robot).ravel(), robot.unit_pairs])
        integers.setflags(write=False)
        tables = _TABLES[robot] = (tool_kinematics(robot), integers)
    return tables


class FusedStep:
    """The compiled step of one run: ``pinocchio.computeJointJacobians``, then :func:`_step` (the
    ideal plant) or :func:`_actuated_step` (``actuated`` given).

    Args:
        robot: the robot (its model and data are used).
        series: the run's series (:func:`run_series`, dim 6), Q[0] = q0 and HD set.
        angles: the formation's angle convention.
        period: T0 [s].
        rates: W / T0 (6,) [1/s].
        weights_inverse: the diagonal of M⁻¹ (nv,), or None for M = I.
        threshold: σ_min below which J is singular.
        euler: integrate by Eq. (5) forward Euler instead of on SE(2).
        actuated: for the actuated plant, (its table :attr:`dualmm.plants.ActuatedPlant.saturation`
            after its ``reset``, the (K, nv) record of the commands received: row k for every
            period the plant applied, k < K − 1); None for the ideal plant.
    """

    def __init__(
        self,
        robot: Robot,
        series: Series,
        angles: AngleConvention,
        period: float,
        rates: FloatArray,
        weights_inverse: FloatArray | None,
        threshold: float,
        euler: bool,
        *,
        actuated: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        model, data = robot.model, robot.data
        nv = model.nv
        self.model, self.data = model, data
        tools, integers = _robot_tables(robot)
        (t1, R1), (t2, R2) = tools.parent_placements
        code = convention_code(angles)
        rows = series.Q.shape[0]
        scalars = [period, threshold, code, weights_inverse is not None, euler, rows, model.nq]
        floats = np.concatenate(
            [
                scalars,
                tools.offsets.ravel(),
                tools.rotations.ravel(),
                rates,
                tools.supports.ravel(),
                np.zeros(nv) if weights_inverse is None else weights_inverse,
                np.zeros(_work_size(nv)),
                series.Q[0],  # the current state
                np.zeros(0) if actuated is None else actuated[0],
            ]
        )
        # data.J and the joint placements are views: Pinocchio keeps these buffers in place, so
        # they follow every update
        kinematics = (data.J, t1, R1, t2, R2, floats, integers)
        start = _state_start(nv)
        self.q = floats[start : start + model.nq]  # q(k), kept by the kernel: no view of Q[k] a step
        self._advance: Callable[[int], tuple[int, int, float]]
        if actuated is None:
            self._advance = functools.partial(_step, series.buffer, *kinematics)
        else:
            self._advance = functools.partial(_actuated_step, series.buffer, actuated[1], *kinematics)

    def __call__(self, k: int) -> tuple[int, int, float]:
        """Step k (the steps in order from 0): (code, detail, value) of :func:`_control`."""
        pin.computeJointJacobians(self.model, self.data, self.q)
        return self._advance(k)
