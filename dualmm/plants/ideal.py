"""The ideal plant: the robot moves exactly at the commanded velocity, integrated on SE(2)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..core.lie import check_integrator, integrate_into
from .plant import Plant

__all__ = ["IdealPlant"]


class IdealPlant(Plant):
    """v_applied = v_command and q(k+1) = q(k) ⊕ T0 v(k) (:func:`~dualmm.core.lie.integrate_into`).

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
        """(q ⊕ T0 v_command, v_command): the composed loop's ideal plant, the compiled twin of
        ``pinocchio.integrate`` (:func:`~dualmm.core.lie.integrate_into`, the same bits)."""
        q, v = self._copies(q, v_command)
        q_next = np.empty(q.shape[0])
        integrate_into(q, v, float(period), self.integrator == "euler", self.robot.integration_joints, q_next)
        return q_next, v_command

    def __repr__(self) -> str:
        return f"IdealPlant(integrator={self.integrator!r})"
