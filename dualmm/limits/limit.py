"""The limit seam: a constraint on the velocity v computed from one configuration."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import numpy.typing as npt

from ..bounds import VelocityBounds
from ..configuration import Configuration

__all__ = ["Limit"]


class Limit(ABC):
    """Bounds on v (a box and linear rows) for one control period.

    A stateful limit (one that needs the previous velocity or the run's clock) overrides
    :meth:`reset` and :meth:`update`; the loop calls them at the start of a run and after each
    period.
    """

    @abstractmethod
    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The bounds on v at ``configuration`` for a period of ``dt`` [s]."""

    def reset(self, v0: npt.NDArray[np.float64]) -> None:  # noqa: B027 (a no-op by default)
        """Start of a run; ``v0`` (nv,) is the velocity before it (v(−1))."""

    def update(self, v_applied: npt.NDArray[np.float64]) -> None:  # noqa: B027 (a no-op by default)
        """After each period, with the velocity ``v_applied`` (nv,) actually applied."""
