"""Configurations on the robot's manifold: checks of q and its integration by v over a period.

A configuration q (nq,) is a planar root [x, y, cos ψ, sin ψ] (Pinocchio's SE(2) joint, DESIGN.md
§2) followed by one-DOF joints, each a scalar or, for a continuous joint, a [cos, sin] pair. Its
velocity v (nv,) is [u_l, u_m, ω] in the platform frame (Eq. (5)) followed by the joint speeds.
:func:`integrate` and its compiled twin :func:`integrate_into` move q by v over dt, on SE(2)
(``"lie"``, Pinocchio's exponential) or by the paper's forward Euler on Eq. (5) (``"euler"``);
:func:`configuration_error` is the validity test every layer above shares.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .checks import choice
from .compile import compiled, compiled_once

__all__ = [
    "INTEGRATORS",
    "NOT_FINITE",
    "OFF_CIRCLE",
    "UNIT_COMPLEX_TOLERANCE",
    "Integrator",
    "check_integrator",
    "checked_integration",
    "configuration_error",
    "integrate",
    "integrate_into",
]

UNIT_COMPLEX_TOLERANCE = 1e-6
"""Largest accepted |cos² + sin² − 1| of the [cos, sin] pairs of q (planar and continuous joints)."""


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


@compiled_once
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


NOT_FINITE, OFF_CIRCLE = 1, 2
"""The codes of :func:`configuration_error` (0: a valid q)."""


@compiled
def configuration_error(
    q: npt.NDArray[np.float64], pair_starts: npt.NDArray[np.int64], tolerance: float
) -> tuple[int, int]:
    """(NOT_FINITE, i) if q[i] is NaN/inf, else (OFF_CIRCLE, i) for the first [cos, sin] pair
    q[i:i+2] (i in pair_starts) with |cos² + sin² − 1| > tolerance, else (0, 0)."""
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            return NOT_FINITE, i
    for i in pair_starts:
        if abs(q[i] * q[i] + q[i + 1] * q[i + 1] - 1.0) > tolerance:
            return OFF_CIRCLE, i
    return 0, 0


@compiled
def checked_integration(
    q: npt.NDArray[np.float64],
    pair_starts: npt.NDArray[np.int64],
    v: npt.NDArray[np.float64],
    dt: float,
    euler: bool,
    joints: npt.NDArray[np.int64],
    out: npt.NDArray[np.float64],
) -> bool:
    """The checks of :meth:`Robot.integrate` on q (:func:`configuration_error`) and v (finite), then
    :func:`integrate_into` into ``out`` (the bits of ``pinocchio.integrate``);
    False, ``out`` unset, when q or v fails its check."""
    if configuration_error(q, pair_starts, UNIT_COMPLEX_TOLERANCE)[0] != 0:
        return False
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    integrate_into(q, v, dt, euler, joints, out)
    return True
