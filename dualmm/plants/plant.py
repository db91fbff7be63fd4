"""The plant seam: what turns the commanded velocity into the next state (SEAMS.md)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["Plant"]


class Plant(ABC):
    """The system the controller drives: one period at a time, from q(k) and v(k) to q(k+1).

    The closed loop calls :meth:`reset` once, then :meth:`step` once a period, and stores
    :meth:`records` in the result.
    """

    def reset(self, robot: Robot, q0: npt.NDArray[np.float64], period: float) -> None:  # noqa: B027
        """Start a run at q0 (nq,) with control period ``period`` [s]; default: nothing to do."""

    @abstractmethod
    def step(
        self, q: npt.NDArray[np.float64], v_command: npt.NDArray[np.float64], period: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Apply v_command (nv,) for one period [s] from q (nq,).

        Returns:
            (q_next (nq,), v_applied (nv,)): the state one period later and the velocity actually
            applied.
        """

    def records(self) -> dict[str, npt.NDArray[np.float64]]:
        """Extra time series to store in the result, rows aligned with its t (default: none)."""
        return {}
