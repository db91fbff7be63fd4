"""The ideal plant: the robot moves exactly at the commanded velocity, integrated on SE(2)."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .._checks import choice
from .plant import Plant

__all__ = ["INTEGRATORS", "IdealPlant", "Integrator", "check_integrator", "integrate"]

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
