"""Several limits as one: their intersection in one ``compute`` a period, for a per-call control loop."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds
from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from .kernel_limit import KernelLimit
from .limit import Limit, LimitKernel

__all__ = ["CombinedLimits"]


class CombinedLimits(Limit):
    """The intersection of ``limits`` as one limit: what a per-call control loop with several limits
    calls once a period (``simulate`` composes the same kernels into its loop)::

        limits = CombinedLimits(default_limits(robot))
        limits.reset(np.zeros(robot.nv))                      # v(−1), as simulate starts a run
        bounds = limits.compute(Configuration(robot, q), T0)  # every period
        v = controller.command(h, J, hd_now, hd_next, bounds)
        limits.update(v_applied)

    :meth:`compute` gives the bits of ``VelocityBounds.combine([limit.compute(configuration, dt) for
    limit in limits])``: each box component max(lower)/min(upper) folded left in the limits' order,
    their linear rows stacked in that order. Where every limit is computed by its own compiled
    kernels (a :class:`KernelLimit` whose ``kernels()`` is not None: the library's joint, platform,
    wheel and acceleration limits, :class:`RobotLimits`), the intersection is one
    :class:`KernelLimit` of all their kernels in order (the same fold,
    :mod:`dualmm.limits.kernel_limit`): one :class:`VelocityBounds` rewritten in place every period,
    read only to the caller and valid until the next ``compute`` (copy it to keep it), the constant
    kernels run once; about a fifth of the parts' ``compute`` and ``combine`` (benchmarks/README.md,
    session 18). With any other limit (the collision rows, a user's Python limit) each part is
    computed and the bounds combined: fresh bounds every period.

    :meth:`reset` and :meth:`update` pass v to every part, so each keeps its own state (v(k−1) of the
    acceleration limits); read or reset the parts themselves as before.

    Args:
        limits: the limits, at least one, all of the same nv where they are kernel limits.

    Attributes:
        parts: the limits, in order.

    Raises:
        InvalidParameterError: no limit, an element that is not a :class:`Limit`, or kernel limits of
            different nv.
    """

    def __init__(self, limits: Sequence[Limit]) -> None:
        parts = tuple(limits) if isinstance(limits, Sequence) else ()
        if not parts or not all(isinstance(limit, Limit) for limit in parts):
            raise InvalidParameterError(f"limits must be a non-empty sequence of Limit; got {limits!r}")
        self.parts: tuple[Limit, ...] = parts
        declared = [limit.kernels() for limit in parts]
        every: list[LimitKernel] = [kernel for kernels in declared for kernel in kernels or ()]
        nvs = {kernel.nv for kernel in every}
        if len(nvs) > 1:
            raise InvalidParameterError(f"limits of different nv cannot be combined; got nv {sorted(nvs)}")
        self._intersection: KernelLimit | None = None
        if every and all(kernels is not None for kernels in declared):
            self._intersection = KernelLimit(nvs.pop(), every, reuse=True)

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The intersection of the parts' bounds for the period ``dt`` [s] from ``configuration``.

        Raises:
            InvalidArrayError: bounds a part's kernels or :class:`VelocityBounds` refuse (NaN, an
                empty intersection).
        """
        if self._intersection is not None:
            return self._intersection.compute(configuration, dt)
        return VelocityBounds.combine([limit.compute(configuration, dt) for limit in self.parts])

    def kernels(self) -> tuple[LimitKernel, ...] | None:
        """Every part's kernels in order, where all parts are kernel limits (else None): what the
        composed loop runs for this limit, as for the parts listed one by one."""
        return None if self._intersection is None else self._intersection.kernels()

    def reset(self, v0: npt.NDArray[np.float64]) -> None:
        """Every part's :meth:`~Limit.reset` with v0 (nv,), the velocity before the run."""
        for limit in self.parts:
            limit.reset(v0)

    def update(self, v_applied: npt.NDArray[np.float64]) -> None:
        """Every part's :meth:`~Limit.update` with the velocity v (nv,) applied over the period (with
        kernel limits: their update kernels on their own states, in one pass)."""
        if self._intersection is not None:
            self._intersection.update(v_applied)
            return
        for limit in self.parts:
            limit.update(v_applied)

    def __repr__(self) -> str:
        return f"CombinedLimits({', '.join(repr(limit) for limit in self.parts)})"
