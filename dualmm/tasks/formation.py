"""The formation layer's per-call API: h and J of the carried object from tool positions or a q.

The formation task itself (Eq. (2)–(4), (6), both angle conventions) is
:class:`dualmm.tasks.FormationTask`; this module keeps the functions a user calls directly, on
checked arguments: :func:`formation_coordinates`, :func:`formation_task` and the gradients on
tool positions (broadcasting over leading dimensions, so the analytic model evaluates N
configurations in one call), :class:`Formation` on a configuration q, and
:func:`task_difference`, the difference of two formations with θ, φ wrapped. All run the
compiled arithmetic of :mod:`dualmm.tasks._formation_kernels`, one loop for one formation and
for many.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..core.angles import angle_rows_array, wrapped_difference
from ..core.checks import as_array
from ..core.compile import all_finite
from ..errors import InvalidArrayError
from ..kinematics.configuration import Configuration, tool_kinematics
from ..model.robot import Robot
from . import _formation_kernels as kernels
from ._formation_kernels import (
    FORMATION_BAD_CONFIGURATION,
    FORMATION_NOT_FINITE,
    FORMATION_SINGULAR,
    SINGULAR_DISTANCE,
    SINGULAR_SINE,
    tool_formation,
)
from .formation_task import (
    ANGLE_CONVENTIONS,
    FORMATION_ANGLE_ROWS,
    FORMATION_LABELS,
    AngleConvention,
    FormationTask,
    check_angles,
)

__all__ = [
    "ANGLE_CONVENTIONS",
    "FORMATION_LABELS",
    "SINGULAR_DISTANCE",
    "SINGULAR_SINE",
    "Formation",
    "check_angles",
    "formation_coordinates",
    "formation_gradients",
    "formation_task",
    "shape_gradient",
    "task_difference",
]

_FORMATION_DIM = len(FORMATION_LABELS)
_ANGLE_ROWS = angle_rows_array(FORMATION_ANGLE_ROWS)


def task_difference(h_a: npt.ArrayLike, h_b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """h_a − h_b (..., 6) of two formations, θ and φ (rows 4, 5) wrapped to (−π, π]: the
    :meth:`~dualmm.tasks.Task.difference` of :class:`~dualmm.tasks.FormationTask`; e.g. the
    tracking error e = task_difference(hd, h).

    Raises:
        InvalidArrayError: h_a or h_b not finite real numbers, shapes that do not broadcast, or a
            difference that is not (..., 6).
    """
    difference = wrapped_difference(as_array("h_a", h_a, None), as_array("h_b", h_b, None), _ANGLE_ROWS)
    if difference.shape[-1] != _FORMATION_DIM:
        raise InvalidArrayError(
            f"task vectors must have shape (..., {_FORMATION_DIM}); got h_a − h_b of shape {difference.shape}"
        )
    return difference


def formation_coordinates(
    p1: npt.ArrayLike, p2: npt.ArrayLike, angles: AngleConvention = "spherical"
) -> npt.NDArray[np.float64]:
    """Formation coordinates h (..., 6) of tool positions p1, p2 (..., 3) [m] (Eq. (2)–(4)).

    Angles in (−π, π] [rad]. Raises no singularity error: at a singular formation the angles are
    those of ``atan2`` (its value at 0/0 is 0); :func:`formation_gradients` refuses such points.

    Raises:
        InvalidArrayError: p1 or p2 not finite real (..., 3) arrays, or not broadcastable against
            each other.
        InvalidParameterError: an unknown angle convention.
    """
    angles = check_angles(angles)
    (P1, P2), lead = _batches((_points("p1", p1), _points("p2", p2)), (1, 1))
    return _finite_output(kernels.formation_values(P1=P1, P2=P2, angles=angles)).reshape(lead + (6,))


def shape_gradient(r: npt.ArrayLike, angles: AngleConvention = "spherical") -> npt.NDArray[np.float64]:
    """∂(d, θ, φ)/∂r (..., 3, 3) for the segment r = p2 − p1 (..., 3) [m].

    Rows: ∂d/∂r = rᵀ/d; spherical ∂θ/∂r = [−r_z r_x/ρ, −r_z r_y/ρ, ρ]/d² with ρ = √(r_x² + r_y²),
    ∂φ/∂r = [−r_y, r_x, 0]/ρ²; paper ∂θ/∂r = [−r_z, 0, r_x]/(r_x² + r_z²), ∂φ/∂r as above.

    Raises:
        SingularFormationError: d < SINGULAR_DISTANCE, or r within SINGULAR_SINE of the
            convention's singular set (spherical: the vertical; paper: the plane r_x = 0).
        InvalidArrayError: r not (..., 3). InvalidParameterError: an unknown angle convention.
    """
    angles = check_angles(angles)
    (R,), lead = _batches((_points("r", r),), (1,))
    return _finite_output(kernels.shape_gradients(R=R, angles=angles)).reshape(lead + (3, 3))


def formation_gradients(
    p1: npt.ArrayLike, p2: npt.ArrayLike, angles: AngleConvention = "spherical"
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(∂h/∂p1, ∂h/∂p2), each (..., 6, 3): the chain-rule factors of J = ∂h/∂p1·J1 + ∂h/∂p2·J2.

    Raises:
        SingularFormationError: see :func:`shape_gradient`.
        InvalidArrayError: p1 or p2 not (..., 3) or not broadcastable against each other.
    """
    grad_shape = shape_gradient(_points("p2", p2) - _points("p1", p1), angles)
    dh_dp2 = np.zeros(grad_shape.shape[:-2] + (6, 3))
    dh_dp2[..., 0, 0] = dh_dp2[..., 1, 1] = dh_dp2[..., 2, 2] = 0.5
    dh_dp1 = dh_dp2.copy()
    dh_dp2[..., 3:, :] = grad_shape
    dh_dp1[..., 3:, :] = -grad_shape
    return dh_dp1, dh_dp2


def formation_task(
    p1: npt.ArrayLike,
    p2: npt.ArrayLike,
    J1: npt.ArrayLike,
    J2: npt.ArrayLike,
    angles: AngleConvention = "spherical",
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(h (..., 6), J (..., 6, nv)) from the tool positions p1, p2 (..., 3) [m] and their
    translational Jacobians J1, J2 (..., 3, nv): Eq. (4) and the chain rule of Eq. (6).

    J = ∂h/∂p1·J1 + ∂h/∂p2·J2 evaluated by blocks (the factors of :func:`formation_gradients`):
    the centre rows are (J1 + J2)/2, the shape rows ∂(d, θ, φ)/∂r · (J2 − J1), in one compiled
    pass over the batch.

    Raises:
        SingularFormationError: see :func:`shape_gradient`.
        InvalidArrayError: p1, p2 not (..., 3), J1, J2 not (..., 3, nv) of one nv, not finite
            real numbers, or leading dimensions that do not broadcast.
        InvalidParameterError: an unknown angle convention.
    """
    angles = check_angles(angles)
    p1, p2 = _points("p1", p1), _points("p2", p2)
    J1, J2 = _jacobian("J1", J1), _jacobian("J2", J2)
    nv = J1.shape[-1]
    if J2.shape[-1] != nv:
        raise InvalidArrayError(f"J1 and J2 must have as many columns; got shapes {J1.shape} and {J2.shape}")
    if p1.ndim == 1 and p2.ndim == 1 and J1.ndim == 2 and J2.ndim == 2:  # one formation: no batch axes
        h, J = kernels.formation_task_one(p1=p1, p2=p2, J1=J1, J2=J2, angles=angles)
        return _finite_output(h), _finite_output(J)
    (P1, P2, J1s, J2s), lead = _batches((p1, p2, J1, J2), (1, 1, 2, 2))
    H, J = kernels.formation_task_batch(P1=P1, P2=P2, J1=J1s, J2=J2s, angles=angles)
    return _finite_output(H).reshape(lead + (6,)), _finite_output(J).reshape(lead + (6, nv))


def _points(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``value`` as a finite float64 array (..., 3)."""
    array = as_array(name, value, None)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise InvalidArrayError(f"{name} must have shape (..., 3); got shape {array.shape}")
    return array


def _jacobian(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``value`` as a finite float64 array (..., 3, nv)."""
    array = as_array(name, value, None)
    if array.ndim < 2 or array.shape[-2] != 3:
        raise InvalidArrayError(f"{name} must have shape (..., 3, nv); got shape {array.shape}")
    return array


def _batches(
    arrays: tuple[npt.NDArray[np.float64], ...], core_dims: tuple[int, ...]
) -> tuple[tuple[npt.NDArray[np.float64], ...], tuple[int, ...]]:
    """The arrays broadcast over their leading dimensions (all but the last ``core_dims``) and
    flattened to C-contiguous batches (N, *core), with the common leading shape."""
    leads = [array.shape[: array.ndim - core] for array, core in zip(arrays, core_dims)]
    try:
        lead = leads[0] if all(other == leads[0] for other in leads) else np.broadcast_shapes(*leads)
    except ValueError as exc:
        shapes = ", ".join(str(array.shape) for array in arrays)
        raise InvalidArrayError(f"the leading dimensions of shapes {shapes} do not broadcast") from exc
    batches = []
    for array, core in zip(arrays, core_dims):
        core_shape = array.shape[array.ndim - core :]
        if array.shape[: array.ndim - core] != lead:
            array = np.broadcast_to(array, tuple(lead) + core_shape)
        batches.append(np.ascontiguousarray(array).reshape((-1,) + core_shape))
    return tuple(batches), tuple(lead)


def _finite_output(array: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``array`` itself if finite.

    Raises:
        InvalidArrayError: the result overflowed float64 (see :func:`_overflow_error`).
    """
    if not all_finite(array.reshape(-1)):
        raise _overflow_error()
    return array


def _overflow_error() -> InvalidArrayError:
    """The error of a formation that overflows float64: finite tool positions or Jacobians beyond
    about 1e150 make d = ‖r‖, c = (p1 + p2)/2 or J infinite."""
    return InvalidArrayError(
        "the formation overflows float64: tool positions or Jacobians too large "
        "(beyond about 1e150); check the configuration"
    )


class Formation:
    """Formation coordinates h(q) and the task Jacobian J(q) of a :class:`~dualmm.model.robot.Robot`: the
    values of :class:`~dualmm.tasks.FormationTask` on a checked
    :class:`~dualmm.kinematics.configuration.Configuration` (the same arithmetic, bit for bit), computed per
    call in one compiled pass after ``pinocchio.computeJointJacobians``
    (:meth:`dualmm.kinematics.tool_kinematics.ToolKinematics.formation`).

    Args:
        robot: the robot; its two tool frames are the ends of the carried object.
        angles: ``"spherical"`` (default) or ``"paper"``, see :mod:`dualmm.tasks.formation_task`.

    Raises:
        InvalidParameterError: an unknown angle convention.
    """

    def __init__(self, robot: Robot, angles: AngleConvention = "spherical") -> None:
        self.robot = robot
        self.task_model = FormationTask(robot, angles)
        self.angles = self.task_model.angles
        self._tools = tool_kinematics(robot)
        self._work = np.empty(21 + 6 * robot.nv)  # the workspace of tool_formation
        self._convention = kernels.convention_code(self.angles)
        self._shapes = ((robot.nq,), (6, robot.nv))

    def coordinates(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """h (6,) = [c_x, c_y, c_z [m], d [m], θ, φ [rad]] at configuration q (nq,), also at a singular
        formation (:func:`formation_coordinates`), by the kernel of :class:`FormationTask`.

        Raises:
            InvalidArrayError: bad q, or h overflowing float64.
        """
        configuration = Configuration(self.robot, q)
        h, _ = kernels.formation_of_tools(
            p_tools=configuration.p_tools, J_tools=configuration.J_tools, angles=self.angles, singular="allow"
        )
        return _finite_output(h)

    def task(self, q: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(h (6,), J (6, nv)): formation coordinates and task Jacobian, ḣ = J v (Eq. (6)).

        Raises:
            InvalidArrayError: bad q, or h or J overflowing float64 (a platform position beyond
                about 1e150 m). SingularFormationError: d → 0 or a singular direction.
        """
        q_shape, J_shape = self._shapes
        if not (q.__class__ is np.ndarray and q.dtype == np.float64 and q.shape == q_shape):  # type: ignore[union-attr]
            q = self.robot.check_configuration(q)  # converts, or raises naming the culprit
        h, J = np.empty(6), np.empty(J_shape)
        outcome, code, value = tool_formation(self._tools, q, self._convention, self._work, h, J)  # type: ignore[arg-type]
        if outcome == FORMATION_BAD_CONFIGURATION:
            self.robot.check_configuration(q)  # raises, naming the entry
        elif outcome == FORMATION_SINGULAR:
            kernels.raise_if_singular(code, value, self.angles)
        elif outcome == FORMATION_NOT_FINITE:
            raise _overflow_error()
        return h, J

    def __repr__(self) -> str:
        return f"Formation(robot={self.robot.name!r}, angles={self.angles!r})"
