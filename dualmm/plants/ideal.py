"""The ideal plant: the robot moves exactly at the commanded velocity, integrated on SE(2)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..core.lie import check_integrator, integrate
from .plant import Plant

__all__ = ["IdealPlant"]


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
