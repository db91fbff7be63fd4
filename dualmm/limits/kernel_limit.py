"""A limit as compiled kernels: one spec a formula, run by the limit's ``compute`` and by the composed loop.

A :class:`~dualmm.limits.limit.LimitKernel` is one compiled contribution to the combined bounds of a
period: the name of its kernel (imported statically by the composed loop,
:mod:`dualmm.loop.qp_stages`), its parameters checked and packed at construction into one float64
and one int64 array, its state array (the limit's own, written in place by its update kernel), and
the number of linear rows it writes. Every bounds kernel has the signature

    bounds(q (nq,), T0, floats, integers, state, scratch (SCRATCH·nv,), lower (nv,), upper (nv,),
           A (m, nv), linear_lower (m,), linear_upper (m,), row) -> bool

and intersects its box into [lower, upper] (each entry max/min with the other's value on a tie:
:func:`~dualmm.core.bounds.intersect_into`) and writes its rows into A, linear_lower, linear_upper
at rows row … row + rows − 1; it returns False where the bounds it computed would be refused by
:class:`~dualmm.core.bounds.VelocityBounds` (NaN, upper < lower), having written them. An update kernel is
``update(v (nv,), floats, integers, state)``, with v the velocity applied over the period.

Starting from the box (−inf, inf), the kernels of a list of limits applied in order give the bits of
:meth:`VelocityBounds.combine` of the limits' ``compute`` (a left fold of the same intersection, the
rows stacked in order), which is what :class:`KernelLimit.compute` and the composed loop both run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds, intersect_into
from ..core.compile import compiled
from ..errors import InvalidArrayError
from ..kinematics.configuration import Configuration
from .limit import Limit, LimitKernel

__all__ = ["SCRATCH", "KernelLimit", "constant_bounds", "constant_bounds_into"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

SCRATCH = 4
"""The workspace of a bounds kernel, in multiples of nv."""


class KernelLimit(Limit):
    """A limit whose bounds are its :class:`LimitKernel` s' (module docstring): :meth:`compute` and
    :meth:`update` run them, and the composed qp loop runs the same kernels (:meth:`kernels`).

    The leading constant kernels (``LimitKernel.constant``) are run once, at construction: their
    bounds are the start of every period's, the same bits as running them again.

    Args:
        nv: the robot's number of velocities.
        kernels: the limit's kernels, applied in order.
        reuse: whether :meth:`compute` rewrites one :class:`VelocityBounds` in place (read only to the
            caller, valid until the next ``compute``) rather than returning fresh arrays; a limit whose
            kernels are all constant computes :attr:`bounds` once, at construction.
    """

    def __init__(self, nv: int, kernels: Sequence[LimitKernel], *, reuse: bool = False) -> None:
        self._kernels = tuple(kernels)
        self._nv = nv
        rows = sum(kernel.rows for kernel in self._kernels)
        start = (
            np.full(nv, -math.inf),
            np.full(nv, math.inf),
            np.zeros((rows, nv)),
            np.zeros(rows),
            np.zeros(rows),
        )
        prefix = 0
        while prefix < len(self._kernels) and self._kernels[prefix].constant:
            prefix += 1
        self._scratch = np.empty(SCRATCH * nv)
        self._calls = self._bound_calls(0, prefix)
        self._evaluate(np.zeros(0), 1.0, start)  # the constant prefix, once
        self._calls = self._bound_calls(prefix, len(self._kernels))
        self._updates = tuple(
            (kernel.function(kernel.update), kernel.floats, kernel.integers, kernel.state)
            for kernel in self._kernels
            if kernel.update is not None
        )
        self._start = start
        self._constant = not self._calls
        self._reuse = reuse or self._constant
        self.bounds: VelocityBounds | None = None
        """The bounds :meth:`compute` returns (``reuse`` or all kernels constant; else None): the
        constant kernels' alone before the first ``compute``."""
        self._arrays: tuple[FloatArray, ...] = ()
        if self._reuse:
            arrays = self._arrays = tuple(array.copy() for array in start)
            views = [array.view() for array in arrays[:2]]
            rows_views = [array.view() for array in arrays[2:]]
            if not any(self._kernels[i].rows for i in range(prefix, len(self._kernels))):
                rows_views = list(arrays[2:])  # never rewritten: the arrays themselves, read only
            self.bounds = VelocityBounds(*views, *rows_views)  # checked writable, as every other bounds
            for view in (*views, *rows_views):
                view.setflags(write=False)

    def kernels(self) -> tuple[LimitKernel, ...] | None:
        """The limit's kernels; None for a subclass that overrides :meth:`compute` or :meth:`update`
        (its own formula: it runs on the host)."""
        cls = type(self)
        if cls.compute is not KernelLimit.compute or cls.update is not KernelLimit.update:
            return None
        return self._kernels

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """The kernels' bounds for the period ``dt`` [s] from ``configuration``.

        Raises:
            InvalidArrayError: bounds :class:`VelocityBounds` refuses (e.g. a NaN acceleration).
        """
        if self._constant:
            return self.bounds  # type: ignore[return-value]
        if self._reuse:
            arrays = self._arrays
            np.copyto(arrays[0], self._start[0])
            np.copyto(arrays[1], self._start[1])
        else:
            arrays = tuple(array.copy() for array in self._start)
        self._evaluate(configuration.q, dt, arrays)  # type: ignore[arg-type]
        if self.bounds is not None:
            return self.bounds
        return VelocityBounds(*arrays)

    def update(self, v_applied: npt.NDArray[np.float64]) -> None:
        """The update kernels with the velocity v (nv,) applied over the period (state in place)."""
        if self._updates:
            v = np.ascontiguousarray(v_applied, dtype=np.float64)
            for function, floats, integers, state in self._updates:
                function(v, floats, integers, state)

    def _bound_calls(self, first: int, stop: int) -> tuple[tuple[Any, ...], ...]:
        """(kernel, floats, integers, state, first row) of the kernels first … stop − 1."""
        row = sum(kernel.rows for kernel in self._kernels[:first])
        calls = []
        for kernel in self._kernels[first:stop]:
            calls.append((kernel.function(kernel.bounds), kernel.floats, kernel.integers, kernel.state, row))
            row += kernel.rows
        return tuple(calls)

    def _evaluate(
        self,
        q: FloatArray,
        dt: float,
        arrays: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    ) -> None:
        """The kernels of :attr:`_calls` on ``arrays`` in place.

        Raises:
            InvalidArrayError: a kernel refused its bounds (the seams' message where the values
                show it).
        """
        lower, upper, A, linear_lower, linear_upper = arrays
        ok, scratch = True, self._scratch
        for function, floats, integers, state, row in self._calls:
            ok &= function(
                q, dt, floats, integers, state, scratch, lower, upper, A, linear_lower, linear_upper, row
            )
        if not ok:
            VelocityBounds(*(array.copy() for array in arrays))
            raise InvalidArrayError(
                f"{self!r}: the bounds of this period are not valid (NaN or upper < lower)"
            )


def constant_bounds(
    lower: npt.ArrayLike,
    upper: npt.ArrayLike,
    A: npt.ArrayLike | None = None,
    linear_lower: npt.ArrayLike | None = None,
    linear_upper: npt.ArrayLike | None = None,
) -> LimitKernel:
    """The kernel of constant bounds (:func:`constant_bounds_into`), checked as :class:`VelocityBounds`.

    Raises:
        InvalidArrayError: bounds :class:`VelocityBounds` refuses.
    """
    lower = np.asarray(lower, dtype=np.float64)
    nv = lower.shape[0]
    A = np.zeros((0, nv)) if A is None else A
    no_rows = np.zeros(0)
    bounds = VelocityBounds(
        lower,
        np.asarray(upper, dtype=np.float64),
        np.asarray(A, dtype=np.float64),
        no_rows if linear_lower is None else np.asarray(linear_lower, dtype=np.float64),
        no_rows if linear_upper is None else np.asarray(linear_upper, dtype=np.float64),
    )
    floats = np.concatenate(
        [bounds.lower, bounds.upper, bounds.A.ravel(), bounds.linear_lower, bounds.linear_upper]
    )
    return LimitKernel(__name__, "constant_bounds_into", nv, bounds.A.shape[0], floats, constant=True)


@compiled
def constant_bounds_into(
    q: FloatArray,
    period: float,
    floats: FloatArray,
    integers: IntArray,
    state: FloatArray,
    scratch: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    A: FloatArray,
    linear_lower: FloatArray,
    linear_upper: FloatArray,
    row: int,
) -> bool:
    """Constant bounds packed as floats = [lower (nv), upper (nv), A (m·nv), linear_lower (m),
    linear_upper (m)]: the box intersected into [lower, upper], the rows written at ``row``."""
    nv = lower.shape[0]
    m = (floats.shape[0] - 2 * nv) // (nv + 2)
    intersect_into(lower, upper, floats[:nv], floats[nv : 2 * nv])
    rows = 2 * nv
    limits = rows + m * nv
    for r in range(m):
        for j in range(nv):
            A[row + r, j] = floats[rows + r * nv + j]
        linear_lower[row + r] = floats[limits + r]
        linear_upper[row + r] = floats[limits + m + r]
    return True
