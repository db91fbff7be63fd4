"""The ideal plant: the robot moves exactly at the commanded velocity, integrated on SE(2)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import choice
from ..core.compile import compiled
from .plant import Plant

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["INTEGRATORS", "IdealPlant", "Integrator", "check_integrator", "integrate", "integrate_into"]

Integrator = Literal["lie", "euler"]
INTEGRATORS: tuple[Integrator, ...] = ("lie", "euler")


def check_integrator(name: str, value: str) -> Integrator:
    """``value`` if it is one of :data:`INTEGRATORS`, else InvalidParameterError naming ``name``."""
    return choice(name, value, INTEGRATORS)  # type: ignore[return-value]


def integrate(
    model: pin.Model, q: npt.NDArray[np.float64], v: npt.NDArray[np.float64], dt: float, method: Integrator
) -> npt.NDArray[np.float64]:
    """q (nq,) after applying v (nv,) for dt [s], on float64 arrays checked by the caller.

    ``"lie"``: ``pinocchio.integrate(model, q, v·dt)``, exact on SE(2) for constant v.
    ``"euler"``: the paper's forward Euler on Eq. (5) for the platform,
    [x, y, ψ] += dt·R(ψ)·[u_l, u_m, ω], and q += dt·q̇ for the joints. Both agree exactly
    when ω = 0.
    """
    if method == "lie":
        return pin.integrate(model, q, v * dt)
    v_joints = v.copy()
    v_joints[:3] = 0.0
    q_next = pin.integrate(model, q, v_joints * dt)
    c, s = q[2], q[3]
    psi = math.atan2(s, c) + dt * v[2]
    q_next[:4] = [
        q[0] + dt * (c * v[0] - s * v[1]),
        q[1] + dt * (s * v[0] + c * v[1]),
        math.cos(psi),
        math.sin(psi),
    ]
    return q_next


@compiled
def integrate_into(
    q: npt.NDArray[np.float64],
    v: npt.NDArray[np.float64],
    dt: float,
    euler: bool,
    joints: npt.NDArray[np.int64],
    out: npt.NDArray[np.float64],
) -> None:
    """:func:`integrate` compiled, into ``out`` (nq,), for a planar root and one-DOF joints (the
    robots of :class:`~dualmm.model.robot.Robot`); ``joints`` (3, n): each joint's index into q, into v,
    and 1 for a continuous joint ([cos, sin] in q). The arithmetic is Pinocchio's (the same IEEE
    operations, so the same bits as ``pinocchio.integrate``; tested): the SE(2) exponential
    t = [(v_x sin ω − v_y (1 − cos ω)), (v_x (1 − cos ω) + v_y sin ω)]/ω of the platform twist
    (ω = 0: t = [v_x, v_y]), a revolute or prismatic joint q + q̇ dt, a continuous joint's pair
    rotated by q̇ dt and renormalised to first order, (3 − ‖·‖²)/2; ``euler``: Eq. (5) forward
    Euler for the platform instead."""
    c0, s0 = q[2], q[3]
    if euler:
        psi = math.atan2(s0, c0) + dt * v[2]
        out[0] = q[0] + dt * (c0 * v[0] - s0 * v[1])
        out[1] = q[1] + dt * (s0 * v[0] + c0 * v[1])
        out[2], out[3] = math.cos(psi), math.sin(psi)
    else:
        vx, vy, w = v[0] * dt, v[1] * dt, v[2] * dt
        sin_w, cos_w = math.sin(w), math.cos(w)
        if abs(w) < 1e-14:
            tx, ty = vx, vy
        else:
            tx = (-vy - (-vy * cos_w + vx * -sin_w)) / w
            ty = (vx - (-vy * sin_w + vx * cos_w)) / w
        out[0] = c0 * tx - s0 * ty + q[0]
        out[1] = s0 * tx + c0 * ty + q[1]
        out[2] = c0 * cos_w - s0 * sin_w
        out[3] = s0 * cos_w + c0 * sin_w
    for j in range(joints.shape[1]):
        index_q, angle = joints[0, j], v[joints[1, j]] * dt
        if joints[2, j]:
            cos_a, sin_a = q[index_q], q[index_q + 1]
            sin_d, cos_d = math.sin(angle), math.cos(angle)
            x, y = cos_d * cos_a - sin_d * sin_a, sin_d * cos_a + cos_d * sin_a
            factor = (3.0 - (x * x + y * y)) / 2.0
            out[index_q], out[index_q + 1] = x * factor, y * factor
        else:
            out[index_q] = q[index_q] + angle


def joint_table(robot: Robot) -> npt.NDArray[np.int64]:
    """(3, nv − 3) the ``joints`` of :func:`integrate_into`: index into q, into v, continuous (0/1)."""
    lower, _, _ = robot.joint_limits()
    return np.array([robot.joint_q_indices, 3 + np.arange(robot.nv - 3), ~np.isfinite(lower)], dtype=np.int64)


class IdealPlant(Plant):
    """v_applied = v_command and q(k+1) = q(k) ⊕ T0 v(k) (:func:`integrate`).

    Args:
        integrator: ``"lie"`` (``pinocchio.integrate``, exact on SE(2)) or ``"euler"`` (the
            paper's forward Euler on Eq. (5)).

    Raises:
        InvalidParameterError: an unknown integrator.
    """

    def __init__(self, integrator: str = "lie") -> None:
        self.integrator = check_integrator("integrator", integrator)

    def step(
        self, q: npt.NDArray[np.float64], v_command: npt.NDArray[np.float64], period: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(q ⊕ T0 v_command, v_command)."""
        return integrate(self.robot.model, q, v_command, period, self.integrator), v_command

    def __repr__(self) -> str:
        return f"IdealPlant(integrator={self.integrator!r})"
