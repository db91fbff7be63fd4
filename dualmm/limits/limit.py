"""The limit interface: rows on v for one control period, read from a configuration."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds
from ..kinematics.configuration import Configuration

if TYPE_CHECKING:
    from .kernel_limit import LimitKernel

__all__ = ["Limit"]


class Limit(ABC):
    """Bounds on the velocity v over one control period: a box and/or linear rows
    (:class:`VelocityBounds`), computed at a configuration.

    A stateful limit (e.g. on accelerations, which needs v(k−1)) overrides :meth:`reset` and
    :meth:`update`; the closed loop calls them at the start of a run and after every period.
    A limit whose formula is compiled declares its kernels (:meth:`kernels`,
    :class:`~dualmm.limits.kernel_limit.KernelLimit`): the composed qp loop runs them; any other
    limit (a user's Python limit, the collision rows) runs on the host stages.
    """

    @abstractmethod
    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The bounds on v for the period [t, t + dt] starting at ``configuration``.

        Args:
            configuration: the (checked) configuration at the start of the period.
            dt: the period T0 [s], finite and > 0 (checked by the caller).
        """

    def kernels(self) -> tuple[LimitKernel, ...] | None:
        """The compiled kernels that compute this limit's bounds (and update its state), in order;
        None (the default): only :meth:`compute` does."""
        return None

    def reset(self, v0: npt.NDArray[np.float64]) -> None:  # noqa: B027 - a no-op by default
        """Start of a run: v0 (nv,) is the velocity before it (v(−1)). Default: nothing."""

    def update(self, v_applied: npt.NDArray[np.float64]) -> None:  # noqa: B027 - a no-op by default
        """After a period, with the velocity v (nv,) actually applied over it. Default: nothing."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
