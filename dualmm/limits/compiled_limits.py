"""The default limits as one compiled kernel: the bounds ``VelocityBounds.combine`` gives for them,
written into preallocated arrays, and their per-period state update.

:meth:`CompiledLimits.of` accepts exactly the lists :func:`dualmm.limits.default_limits` builds — a
:class:`~dualmm.limits.RobotLimits`, then optionally a :class:`~dualmm.limits.JointAccelerationLimit`,
then optionally a :class:`~dualmm.limits.WheelAccelerationLimit`, each of exactly that class (a
subclass may compute otherwise) — and None for any other list, whose limits the loop then calls one
by one. :func:`bounds_into` runs the limits' own compiled kernels on their own arrays (their
``kernel_data()``) in the order of the seams — each limit's ``compute``, then the intersection of
:meth:`VelocityBounds.combine` (:func:`~dualmm.core.bounds.intersect_into`, the rows
stacked in order) — and the checks the seams' :class:`VelocityBounds` make, so its bounds are the
seams' bit for bit; :func:`update_into` is the limits' ``update`` (v(k−1) copied, the wheel speeds
by :func:`~dualmm.limits.wheel_acceleration.wheel_speeds_into`) on the limits' own state arrays, so
the limit objects stay in step with a compiled loop. The composed qp loop calls both
(:mod:`dualmm.loop.qp_stages`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..core.bounds import _bounds_error, intersect_into
from ..core.compile import compiled, copy_into, copy_matrix_into
from .joint_acceleration import JointAccelerationLimit, _acceleration_box
from .joint_position import JointRateBox, _joint_rate_box
from .limit import Limit
from .robot_limits import RobotLimits
from .wheel_acceleration import WheelAccelerationLimit, wheel_speeds_into

__all__ = ["CompiledLimits", "bounds_into", "update_into"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

# the parts of the packed float array, in order: RobotLimits' speed box, its position limit, its rows;
# the joint acceleration limit's position limit and its own arrays; the wheel acceleration limit's
_BOX_LOWER, _BOX_UPPER, _R_LOWER, _R_UPPER, _R_SPEED, _ROWS, _ROWS_LOWER, _ROWS_UPPER = range(8)
_P_LOWER, _P_UPPER, _P_SPEED, _A_LOWER, _A_UPPER, _A_ACCELERATION = range(8, 14)
_W_ACCELERATION, _W_MATRIX, _W_ROWS, _W_BOX = range(14, 18)
_FLOAT_PARTS = 18
# the parts of the packed integer array, after its header: indices into q and v of the bounded joints
_R_Q, _R_V, _P_Q, _P_V, _A_Q, _A_V = range(6)
_INT_PARTS = 6
# the header: [has joint acceleration, has wheel acceleration, rows of RobotLimits, float part
# offsets (_FLOAT_PARTS + 1), integer part offsets (_INT_PARTS + 1)]
_HAS_JOINT, _HAS_WHEEL, _ROBOT_ROWS, _FLOAT_OFFSETS = 0, 1, 2, 3
_INT_OFFSETS = _FLOAT_OFFSETS + _FLOAT_PARTS + 1
_HEADER = _INT_OFFSETS + _INT_PARTS + 1


@compiled
def _floats(floats: FloatArray, integers: IntArray, part: int) -> FloatArray:
    """Part ``part`` of the packed float array."""
    return floats[integers[_FLOAT_OFFSETS + part] : integers[_FLOAT_OFFSETS + part + 1]]


@compiled
def _integers(integers: IntArray, part: int) -> IntArray:
    """Part ``part`` of the packed integer array."""
    return integers[integers[_INT_OFFSETS + part] : integers[_INT_OFFSETS + part + 1]]


@compiled
def _rate_box_into(
    q: FloatArray,
    period: float,
    integers: IntArray,
    floats: FloatArray,
    indices: int,
    limits: int,
    lower: FloatArray,
    upper: FloatArray,
) -> None:
    """:meth:`JointPositionLimit.box_into` of the packed box whose index parts start at part
    ``indices`` (into q, into v) and float parts at part ``limits`` (q_min, q_max, q̇_max)."""
    _joint_rate_box(
        q,
        _integers(integers, indices),
        _integers(integers, indices + 1),
        _floats(floats, integers, limits),
        _floats(floats, integers, limits + 1),
        _floats(floats, integers, limits + 2),
        period,
        lower,
        upper,
    )


@compiled
def bounds_into(
    q: FloatArray,
    period: float,
    integers: IntArray,
    floats: FloatArray,
    previous: FloatArray,
    wheels: FloatArray,
    scratch: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    A: FloatArray,
    linear_lower: FloatArray,
    linear_upper: FloatArray,
) -> bool:
    """The limits' combined bounds at q (nq,) for the period T0 [s] into ``lower``, ``upper``
    (nv,), ``A`` (m, nv), ``linear_lower``, ``linear_upper`` (m,) (:attr:`CompiledLimits.rows` =
    m); ``previous``, ``wheels``: the acceleration limits' states; ``scratch`` (5 nv,) workspace.
    False when one of the seams' :class:`VelocityBounds` checks fails (they would raise; the
    outputs are then unspecified)."""
    nv = lower.shape[0]
    empty = floats[0:0]
    box_lower, box_upper = _floats(floats, integers, _BOX_LOWER), _floats(floats, integers, _BOX_UPPER)
    for i in range(nv):  # RobotLimits.compute: its speed box, the bounded joints' rates rewritten
        lower[i], upper[i] = box_lower[i], box_upper[i]
    _rate_box_into(q, period, integers, floats, _R_Q, _R_LOWER, lower, upper)
    robot_rows = integers[_ROBOT_ROWS]
    rows = _floats(floats, integers, _ROWS).reshape(robot_rows, nv)
    rows_lower, rows_upper = _floats(floats, integers, _ROWS_LOWER), _floats(floats, integers, _ROWS_UPPER)
    for r in range(robot_rows):
        copy_into(rows[r], A[r])
        linear_lower[r], linear_upper[r] = rows_lower[r], rows_upper[r]
    if integers[_HAS_JOINT]:  # JointAccelerationLimit.compute, its position box first
        position_lower, position_upper = scratch[0:nv], scratch[nv : 2 * nv]
        joint_lower, joint_upper = scratch[2 * nv : 3 * nv], scratch[3 * nv : 4 * nv]
        position_lower[:], position_upper[:] = -math.inf, math.inf
        _rate_box_into(q, period, integers, floats, _P_Q, _P_LOWER, position_lower, position_upper)
        if _bounds_error(position_lower, position_upper, empty, empty, empty)[0]:
            return False
        joint_lower[:], joint_upper[:] = -math.inf, math.inf
        _acceleration_box(
            q,
            previous,
            position_lower,
            position_upper,
            _integers(integers, _A_Q),
            _integers(integers, _A_V),
            _floats(floats, integers, _A_LOWER),
            _floats(floats, integers, _A_UPPER),
            _floats(floats, integers, _A_ACCELERATION),
            period,
            joint_lower,
            joint_upper,
        )
        if _bounds_error(joint_lower, joint_upper, empty, empty, empty)[0]:
            return False
        intersect_into(lower, upper, joint_lower, joint_upper)
    if integers[_HAS_WHEEL]:  # WheelAccelerationLimit.compute: ω_w(k−1) ± a_w T0
        step = _floats(floats, integers, _W_ACCELERATION)[0] * period
        box = _floats(floats, integers, _W_BOX)
        negative_box = scratch[4 * nv : 5 * nv]
        for i in range(nv):
            negative_box[i] = -box[i]
        wheel_rows = _floats(floats, integers, _W_ROWS)
        wheel_lower = linear_lower[robot_rows : robot_rows + 4]
        wheel_upper = linear_upper[robot_rows : robot_rows + 4]
        for w in range(4):
            wheel_lower[w], wheel_upper[w] = wheels[w] - step, wheels[w] + step
        if _bounds_error(negative_box, box, wheel_rows, wheel_lower, wheel_upper)[0]:
            return False
        intersect_into(lower, upper, negative_box, box)
        copy_matrix_into(wheel_rows.reshape(4, nv), A[robot_rows : robot_rows + 4])
    if integers[_HAS_JOINT] or integers[_HAS_WHEEL]:  # combine's check (one limit: its own bounds)
        if _bounds_error(lower, upper, A.reshape(A.size), linear_lower, linear_upper)[0]:
            return False
    return True


@compiled
def update_into(
    v: FloatArray, integers: IntArray, floats: FloatArray, previous: FloatArray, wheels: FloatArray
) -> None:
    """The limits' ``update`` with the velocity v (nv,) applied over the period: v(k−1) = v and
    ω_w(k−1) = M v[:3], in place."""
    if integers[_HAS_JOINT]:
        copy_into(v, previous)
    if integers[_HAS_WHEEL]:
        wheel_speeds_into(_floats(floats, integers, _W_MATRIX).reshape(4, 3), v, wheels)


class CompiledLimits:
    """The arrays :func:`bounds_into` and :func:`update_into` read for one list of limits.

    Build it with :meth:`of`. The packed arrays are copies of the limits' constant arrays, taken at
    construction; ``previous`` and ``wheels`` are the acceleration limits' own state arrays (their
    ``update`` and :func:`update_into` write them in place), a 0-length array for a limit the list
    does not have.

    Attributes:
        rows: m, the number of linear rows of the combined bounds.
        arguments: (integers, floats, previous, wheels), the kernels' arguments after q and T0.
    """

    def __init__(
        self,
        robot_limits: RobotLimits,
        joint_acceleration: JointAccelerationLimit | None,
        wheel_acceleration: WheelAccelerationLimit | None,
    ) -> None:
        robot = robot_limits.kernel_data()
        nothing, no_indices = np.zeros(0), np.zeros(0, dtype=np.int64)
        joint = None if joint_acceleration is None else joint_acceleration.kernel_data()
        wheel = None if wheel_acceleration is None else wheel_acceleration.kernel_data()
        joint_floats: list[npt.ArrayLike] = [nothing] * 6
        joint_integers = [no_indices] * 4
        if joint is not None:
            joint_floats = [*_rate_floats(joint.position), joint.lower, joint.upper, joint.acceleration]
            joint_integers = [joint.position.idx_q, joint.position.idx_v, joint.idx_q, joint.idx_v]
        wheel_floats: list[npt.ArrayLike] = [nothing] * 4
        if wheel is not None:
            wheel_floats = [[wheel.acceleration], wheel.matrix, wheel.rows, wheel.box]
        floats = [  # in the order of the _BOX_LOWER … _W_BOX parts
            robot.lower,
            robot.upper,
            *_rate_floats(robot.position),
            robot.A,
            robot.linear_lower,
            robot.linear_upper,
            *joint_floats,
            *wheel_floats,
        ]
        integers = [robot.position.idx_q, robot.position.idx_v, *joint_integers]  # _R_Q … _A_V
        previous = nothing if joint is None else joint.previous
        wheels = nothing if wheel is None else wheel.wheels
        float_parts = [np.ascontiguousarray(part, dtype=np.float64).ravel() for part in floats]
        int_parts = [np.asarray(part, dtype=np.int64).ravel() for part in integers]
        float_offsets = np.cumsum([0, *(part.size for part in float_parts)])
        int_offsets = _HEADER + np.cumsum([0, *(part.size for part in int_parts)])
        header = [joint_acceleration is not None, wheel_acceleration is not None, robot.A.shape[0]]
        self._integers = np.concatenate(
            [np.array(header, dtype=np.int64), float_offsets, int_offsets, *int_parts]
        ).astype(np.int64)
        self._floats = np.concatenate(float_parts)
        self.rows = int(robot.A.shape[0] + (4 if wheel_acceleration is not None else 0))
        self.nv = int(robot.lower.shape[0])
        self.arguments = (self._integers, self._floats, previous, wheels)

    @classmethod
    def of(cls, limits: Sequence[Limit]) -> CompiledLimits | None:
        """The compiled form of ``limits`` if they are [RobotLimits, (JointAccelerationLimit),
        (WheelAccelerationLimit)] of exactly those classes, else None."""
        limits = list(limits)
        if not limits or type(limits[0]) is not RobotLimits:
            return None
        robot_limits = limits.pop(0)
        joint = limits.pop(0) if limits and type(limits[0]) is JointAccelerationLimit else None
        wheel = limits.pop(0) if limits and type(limits[0]) is WheelAccelerationLimit else None
        if limits:  # another limit, or these in another order
            return None
        return cls(robot_limits, joint, wheel)  # type: ignore[arg-type]


def _rate_floats(position: JointRateBox) -> list[FloatArray]:
    """The float arrays of a joint position box, in their packed order."""
    return [position.lower, position.upper, position.max_speed]
