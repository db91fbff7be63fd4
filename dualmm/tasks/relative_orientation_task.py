"""The relative orientation of the two tool frames, as a rotation vector about a reference grasp.

With R1, R2 the world rotations of the tool frames and R_ref a reference relative rotation (the
grasp to keep, by default the one at the start: :meth:`RelativeOrientationTask.at`)::

    ρ = log(R_refᵀ R1ᵀ R2)   (3,) [rad],   ‖ρ‖ ∈ [0, π)

is the rotation vector that turns the reference placement of tool 2 (R1 R_ref, as seen from
tool 1) into tool 2: its axis and angle are expressed in tool 2's frame (equally in the reference
frame, which a rotation vector's own rotation leaves fixed). ρ = 0 is the reference grasp.

**Why a reference, and why no angle rows.** The log map is a chart of SO(3) on the open ball
‖ρ‖ < π; at ‖ρ‖ = π its axis flips sign (ρ jumps from π n to −π n). A value of R1ᵀR2 itself would
put that cut wherever the grasps happen to be a half turn apart — exactly where two grippers facing
each other across an object are. Centred on the reference grasp, the cut is a half turn away from
it, and inside the ball the chart is smooth and its coordinates subtract: the controller's
e = hd − h (Eq. (10), row by row) is the error in the chart, zero exactly when R1ᵀR2 = R_ref exp(hd),
and on the linearised plant it contracts by W like any other row. The rows are therefore not
wrapped element-wise (the ball is the chart's wrapping) and :meth:`Task.difference` is not
overridden: it must stay the difference the controller uses, or the recorded e and the law of
Eq. (10) would disagree. A desired trajectory hd(t) of these rows is a relative rotation
R_ref exp(hd(t)) in the same chart (constant 0: keep the reference grasp).

**Singular set**: ‖ρ‖ ≥ π − SINGULAR_ANGLE (the chart's cut), refused.

Jacobian: d(R1ᵀR2)/dt = (R1ᵀR2)[R2ᵀ(ω2 − ω1)]×, so with Jlog the inverse right Jacobian of the
log map (log(R exp(δ)) ≈ log R + Jlog(ρ) δ)::

    J = Jlog(ρ) R2ᵀ (J_ω,2 − J_ω,1)       (3, nv)
    Jlog(ρ) = I + ½[ρ]× + (1/θ² − cot(θ/2)/(2θ)) [ρ]×²,   θ = ‖ρ‖  (the coefficient → 1/12 as θ → 0)

The log itself is θ = atan2(|vee(R − Rᵀ)|/2, (tr R − 1)/2) with the axis from the skew part below a
quarter turn and from the symmetric part R + Rᵀ − 2 cos θ I = 2(1 − cos θ) n nᵀ above: accurate to a
few ulps at every angle (``pinocchio.log3`` loses up to ~1e-11 rad a hundredth of a radian from
π, which finite differences of the task amplify to 1e-5).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.checks import as_array
from ..errors import InvalidArrayError
from ..kinematics.configuration import Configuration
from ._grasp_geometry import raise_if_singular_grasp
from ._grasp_kernels import SINGULAR_ANGLE, log_jacobian_into, log_rotation_kernel, relative_orientation_into
from .task import Task

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "RELATIVE_ORIENTATION_LABELS",
    "SINGULAR_ANGLE",
    "RelativeOrientationTask",
    "check_rotation",
    "log_jacobian",
    "log_rotation",
]

RELATIVE_ORIENTATION_LABELS = ("rho_x", "rho_y", "rho_z")
"""Names of the rows of ρ."""


def check_rotation(name: str, rotation: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``rotation`` as a (3, 3) rotation matrix (orthonormal to 1e-9, determinant +1).

    Raises:
        InvalidArrayError: not a finite (3, 3) rotation matrix.
    """
    matrix = as_array(name, rotation, (3, 3))
    if not np.allclose(matrix.T @ matrix, np.eye(3), atol=1e-9) or np.linalg.det(matrix) <= 0.0:
        raise InvalidArrayError(
            f"{name} must be a rotation matrix (RᵀR = I, det R = +1); got {matrix.tolist()}"
        )
    return matrix


def log_rotation(rotation: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], float]:
    """(ρ (3,), θ = ‖ρ‖ ∈ [0, π]): the rotation vector of a float64 rotation matrix (3, 3) (module
    docstring; :func:`dualmm.tasks._grasp_kernels.log_rotation_kernel`)."""
    rho = np.empty(3)
    angle = log_rotation_kernel(np.ascontiguousarray(rotation, dtype=np.float64), rho)
    return rho, angle


def log_jacobian(rho: npt.NDArray[np.float64], angle: float) -> npt.NDArray[np.float64]:
    """Jlog(ρ) (3, 3), the inverse right Jacobian of SO(3) at ρ of norm ``angle`` < π
    (:func:`dualmm.tasks._grasp_kernels.log_jacobian_into`)."""
    Jlog = np.empty((3, 3))
    log_jacobian_into(np.ascontiguousarray(rho, dtype=np.float64), float(angle), Jlog)
    return Jlog


class RelativeOrientationTask(Task):
    """ρ = log(R_refᵀ R1ᵀ R2) (3,) [rad] and J (3, nv): the tools' relative rotation about a reference.

    See the module docstring for the chart, the frame of ρ and the singular set. Stack it with the
    formation where the robot has the DOF (the 5-DOF youBot, PR2); on the 4-DOF youBot the stack is
    rank-deficient (each tool has only yaw and pitch).

    Args:
        robot: the robot (kept for reference: the task reads the tools from the configuration).
        reference: R_ref (3, 3), the relative rotation R1ᵀR2 of the grasp whose ρ is 0; default
            the identity (tools parallel). :meth:`at` takes it from a configuration.

    Raises:
        InvalidArrayError: ``reference`` is not a rotation matrix.
    """

    def __init__(self, robot: Robot, reference: npt.ArrayLike | None = None) -> None:
        super().__init__(RELATIVE_ORIENTATION_LABELS, ("rad",) * 3, ())
        self.robot = robot
        self.reference = np.eye(3) if reference is None else check_rotation("reference", reference)
        self.reference.setflags(write=False)

    @classmethod
    def at(cls, configuration: Configuration) -> RelativeOrientationTask:
        """The task whose reference is the grasp at ``configuration`` (ρ = 0 there)."""
        R1, R2 = configuration.R_tools
        return cls(configuration.robot, R1.T @ R2)

    def compute(
        self, configuration: Configuration
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(ρ (3,), J (3, nv)) at ``configuration``.

        Raises:
            SingularGraspError: ‖ρ‖ within SINGULAR_ANGLE of π.
        """
        h, J = np.empty(3), np.empty((3, configuration.J_tools.shape[2]))
        code, value = relative_orientation_into(
            configuration.R_tools, configuration.J_tools, self.reference, h, J
        )  # one kernel, the compiled loop's too
        self.raise_if_singular(code, value)
        return h, J

    def raise_if_singular(self, code: int, value: float) -> None:
        """Raise the error of :meth:`compute` for its kernel's (code, value); nothing for 0.

        Raises:
            SingularGraspError: ‖ρ‖ within SINGULAR_ANGLE of π.
        """
        raise_if_singular_grasp(code, value, "relative orientation")

    def __repr__(self) -> str:
        reference = np.array2string(self.reference, precision=4, separator=", ").replace("\n", "")
        return f"RelativeOrientationTask(robot={self.robot.name!r}, reference={reference})"
