"""The plant interface: what happens to the robot over one control period, given the command."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..errors import InvalidArrayError

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["Plant"]


class Plant(ABC):
    """The robot the controller commands: the state one period later, and the velocity applied.

    The closed loop calls :meth:`reset` once, then :meth:`step` every period with a finite command
    on a checked state; a plant may record time series of its own (e.g. an internal force),
    returned by :meth:`records` with one row per recorded instant (the rows of
    :attr:`dualmm.results.result.Result.t`) and stored in :attr:`dualmm.results.result.Result.extras`.
    """

    def reset(self, robot: Robot, q0: npt.NDArray[np.float64], period: float) -> None:
        """Start of a run at q0 (nq,) with the control period T0 [s]. Default: keep the robot."""
        self.robot = robot

    @abstractmethod
    def step(
        self, q: npt.NDArray[np.float64], v_command: npt.NDArray[np.float64], period: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(q_next (nq,), v_applied (nv,)): the state after ``period`` [s] under the command
        ``v_command`` (nv,) from q (nq,), and the velocity actually applied."""

    def _copies(
        self, q: npt.ArrayLike, v_command: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """q (nq,) and v_command (nv,) of :attr:`robot` as new float64 arrays, for a compiled step,
        which reads them without bounds checks.

        Raises:
            InvalidArrayError: a shape other than (nq,), (nv,).
        """
        q, v = np.array(q, dtype=np.float64), np.array(v_command, dtype=np.float64)
        if q.shape != (self.robot.nq,) or v.shape != (self.robot.nv,):
            raise InvalidArrayError(
                f"a plant step takes q ({self.robot.nq},) and v_command ({self.robot.nv},); "
                f"got shapes {q.shape} and {v.shape}"
            )
        return q, v

    def records(self) -> dict[str, npt.NDArray[np.float64]]:
        """Extra time series (K, ·) to store with the result, by name. Default: none."""
        return {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
