"""Joint torque limits: the quasi-static torques at the next configuration within the motors' limits.

Holding the robot and the carried object still at q takes the joint torques

    τ_s(q) = g(q) + Σ_i J_i(q)ᵀ (0, 0, m_i g),    m_1 = m_2 = m/2,

g(q) the generalized gravity of the robot (Pinocchio's ``computeGeneralizedGravity``), J_i the
translational Jacobian (world frame) of tool i and m the payload: the object's weight hangs half
from each tool, as the MuJoCo plant splits it (its centre of mass midway; its preload,
:mod:`dualmm.plants.mujoco`). The payload's term is the gravity of a point mass m/2 at each tool
point, so τ_s is the generalized gravity of the robot with those two point masses added to the
tools' links, and its derivative along the manifold is Pinocchio's
``computeGeneralizedGravityDerivatives`` of that model: G(q) = ∂τ_s/∂q (nv × nv, w.r.t. q ⊕ δ).

Over one period, q(k+1) = q ⊕ T0 v. Where the robot has joint acceleration limits a_k, the
commanded accelerations are bounded, |q̈_k| ≤ a_k, and so is the inertial torque of each joint's
own acceleration: r_j(q) = M_jj(q) a_j (M the joint-space inertia, ``crba``, the payload's point
masses included), which the rows keep in reserve. (The couplings Σ_k≠j |M_jk| a_k would bound
every joint accelerating at its limit at once; on the youBot they quadruple the wrist's reserve and
leave no 1 kg payload room at home, so they are left out, as are the platform's accelerations.)
The rows, linear in v, are

    −(τ_max − r) ≤ τ_s(q) + T0 G(q) v ≤ τ_max − r

for every one-DOF joint with a finite limit τ_max (the robot's ``actuators.joint_torques``: a
robot file's ``[actuators] joint_torque``, else the URDF efforts); r ≥ τ_max leaves no room
(both bounds 0 on the torque). The inertial torque is kept as a reserve rather than as a term of
the commanded acceleration (v − v(k−1))/T0: that term, M/T0 ≈ 20 times the gravity rows' T0 G
on the youBot, would make each row a one-period acceleration bound at the torque limit, which the
measured v(k−1) of a physics plant breaks by its own servo lag. Measured on MuJoCo, the 4-DOF
youBot's paper run with a 1.2 kg bar (point grasp): without the limit the wrists saturate and the
tools sag 83 mm; with it the run settles within 0.2 mm; with the term instead of the reserve it
diverges. Velocity-dependent terms (Coriolis, the servos' damping) are left out: at the youBot's
speeds they are a few per cent of g.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.bounds import VelocityBounds
from ..core.checks import as_array, non_negative
from ..errors import PayloadError
from ..kinematics.configuration import Configuration
from .limit import Limit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["GRAVITY", "JointTorqueLimit", "check_payload"]

GRAVITY = 9.81
"""[m/s²] along −z, the MuJoCo plant's."""


class JointTorqueLimit(Limit):
    """|τ_j| ≤ τ_max,j at the next configuration for every limited joint (module docstring).

    Args:
        robot: the robot; its ``actuators`` give the torque limits, the acceleration limits of
            the inertial reserve and, by default, the payload.
        payload: the mass [kg] carried between the tools (None: ``robot.actuators.payload``).

    Raises:
        InvalidParameterError: a negative or non-finite payload.
    """

    def __init__(self, robot: Robot, payload: float | None = None) -> None:
        self.payload = non_negative("payload", robot.actuators.payload if payload is None else payload)
        model = robot.model.copy()
        for frame_id in robot.tool_frame_ids:
            frame = model.frames[frame_id]
            half = pin.Inertia(0.5 * self.payload, frame.placement.translation, np.zeros((3, 3)))
            model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + half
        self.model = model
        """The robot's Pinocchio model with the payload's point masses at the tools."""
        self._data = model.createData()
        limits = robot.actuators.joint_torques(robot.joint_names, robot.model.effortLimit[3:])
        limited = np.flatnonzero(np.isfinite(limits))
        self.joint_names = tuple(robot.joint_names[j] for j in limited)
        self._rows = (3 + limited).astype(np.int64)  # index into v of each limited joint
        self.torque_limit = limits[limited]  # (m,) [N·m or N]
        acceleration = robot.actuators.joint_accelerations(robot.joint_names)
        self._acceleration = np.zeros(robot.nv)  # (nv,) a_k of the arm joints, 0: none
        self._acceleration[3:] = np.where(np.isfinite(acceleration), acceleration, 0.0)
        self._nv = robot.nv

    def static_torques(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """τ_s(q) (m,): the limited joints' quasi-static torques [N·m or N] (module docstring).

        Raises:
            InvalidArrayError: q not of shape (nq,) or not finite.
        """
        q = as_array("q", q, (self.model.nq,))
        return np.asarray(pin.computeGeneralizedGravity(self.model, self._data, q))[self._rows].copy()

    def inertial_reserve(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """r(q) (m,) = M_jj(q) a_j [N·m or N]: the inertial torque of each limited joint accelerating at
        its limit (module docstring); zeros without acceleration limits.

        Raises:
            InvalidArrayError: q not of shape (nq,) or not finite.
        """
        q = as_array("q", q, (self.model.nq,))
        if not np.any(self._acceleration):
            return np.zeros(len(self._rows))
        inertia = np.asarray(pin.crba(self.model, self._data, q))
        return np.diag(inertia)[self._rows] * self._acceleration[self._rows]

    def margins(self, Q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(K, m) τ_max − |τ_s(q_k)| [N·m or N] at K configurations Q (K, nq): negative where the
        payload cannot be held."""
        Q = np.asarray(Q, dtype=np.float64).reshape(-1, self.model.nq)
        return np.array([self.torque_limit - np.abs(self.static_torques(q)) for q in Q]).reshape(len(Q), -1)

    def torque_rows(
        self, q: npt.NDArray[np.float64], dt: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(A (m, nv), c (m,)) of the linearised torques τ_s(q ⊕ dt v) ≈ c + A v over the period ``dt``."""
        tau = np.asarray(pin.computeGeneralizedGravity(self.model, self._data, q))
        derivative = np.asarray(pin.computeGeneralizedGravityDerivatives(self.model, self._data, q))
        return dt * derivative[self._rows], tau[self._rows].copy()

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The rows −(τ_max − r) − c ≤ A v ≤ τ_max − r − c (module docstring) for the period ``dt`` [s]."""
        A, c = self.torque_rows(configuration.q, dt)
        room = np.maximum(self.torque_limit - self.inertial_reserve(configuration.q), 0.0)
        lower, upper = np.full(self._nv, -np.inf), np.full(self._nv, np.inf)
        return VelocityBounds(lower, upper, A, -room - c, room - c)

    def __repr__(self) -> str:
        return f"JointTorqueLimit({len(self.joint_names)} joints, payload {self.payload:g} kg)"


def check_payload(robot: Robot, q: npt.ArrayLike, payload: float | None = None) -> None:
    """Refuse a payload the robot cannot hold at rest at q: no command can change the configuration
    a run starts from, so a quasi-static torque beyond a joint's limit there is a sag no controller
    can prevent.

    Args:
        robot: the robot (its torque limits, and its ``actuators.payload`` when ``payload`` is None).
        q: (nq,) the start configuration.
        payload: the carried mass [kg].

    Raises:
        PayloadError: naming the joint with the least margin, its torque and its limit.
        InvalidArrayError: q not of shape (nq,).
    """
    limit = JointTorqueLimit(robot, payload)
    torques = limit.static_torques(q)
    margins = limit.torque_limit - np.abs(torques)
    if margins.size == 0 or margins.min() >= 0.0:
        return
    j = int(np.argmin(margins))
    raise PayloadError(
        f"a payload of {limit.payload:g} kg cannot be held at the start: {limit.joint_names[j]} needs "
        f"{abs(torques[j]):.3g} N·m of its {limit.torque_limit[j]:g} N·m limit (gravity and half the payload "
        "at each tool); lighten the object (--object-mass) or start from a configuration that holds it"
    )
