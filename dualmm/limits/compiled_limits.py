"""A list of limits with kernels, packed for the composed qp loop.

:meth:`CompiledLimits.of` accepts any list of limits whose :meth:`~dualmm.limits.Limit.kernels` are
not None — any subset of the joint position, joint velocity, joint acceleration, platform velocity,
wheel speed and wheel acceleration limits and :class:`~dualmm.limits.RobotLimits`, in any order,
a class repeated or not — and None for a list with another limit (the collision rows, the torque
rows, a user's Python limit: the run's limits then run on the host stages). The kernels are the
limits' own (:mod:`dualmm.limits.kernel_limit`): the composed loop calls each, in the list's
order, on the slices of the packed arrays :attr:`CompiledLimits.layout` gives and on the limit's
own state array, then checks the combined bounds as :meth:`VelocityBounds.combine` does; so its
bounds are the limits' ``compute`` combined, bit for bit, and the limits' state stays in step.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError
from .kernel_limit import SCRATCH
from .limit import Limit, LimitKernel

__all__ = ["SCRATCH", "CompiledLimits"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class CompiledLimits:
    """The kernels of a list of limits and their packed arguments (module docstring).

    Args:
        kernels: the kernels, in order (:meth:`of` gathers them from limits).

    Attributes:
        kernels: the kernels, in order.
        nv: the robot's number of velocities.
        rows: m, the number of linear rows of the combined bounds.
        floats: every kernel's packed floats, concatenated.
        integers: every kernel's packed integers, concatenated.
        layout: (n + 1, 3) int64, row i the offsets of kernel i's floats, integers and first linear
            row (row n: the totals).
        states: kernel i's state array (the limit's own), or None for a stateless kernel.

    Raises:
        ValueError: no kernel, or kernels of different nv.
        InvalidParameterError: two kernels of one name from different modules.
    """

    def __init__(self, kernels: Sequence[LimitKernel]) -> None:
        self.kernels = tuple(kernels)
        if not self.kernels or len({kernel.nv for kernel in self.kernels}) != 1:
            raise ValueError(f"CompiledLimits needs kernels of one nv; got {[k.nv for k in self.kernels]}")
        self.nv = self.kernels[0].nv
        modules: dict[str, str] = {}
        for kernel in self.kernels:  # the composed loop imports the kernels by name
            for name in (kernel.bounds, kernel.update):
                if name is not None and modules.setdefault(name, kernel.module) != kernel.module:
                    raise InvalidParameterError(
                        f"two limit kernels named {name!r}, in {modules[name]!r} and {kernel.module!r}: "
                        "the composed loop imports kernels by name; rename one"
                    )
        sizes = [(k.floats.shape[0], k.integers.shape[0], k.rows) for k in self.kernels]
        self.layout = np.concatenate([np.zeros((1, 3), dtype=np.int64), np.cumsum(sizes, axis=0)]).astype(
            np.int64
        )
        self.rows = int(self.layout[-1, 2])
        self.floats = np.concatenate([kernel.floats for kernel in self.kernels]).astype(np.float64)
        self.integers = np.concatenate([kernel.integers for kernel in self.kernels]).astype(np.int64)
        for packed in (self.floats, self.integers):  # read only, as each kernel's own (LimitKernel):
            packed.setflags(write=False)  # the kernels take them with one signature, loop and per call
        self.states: tuple[FloatArray | None, ...] = tuple(
            kernel.state if kernel.update is not None else None for kernel in self.kernels
        )

    @classmethod
    def of(cls, limits: Sequence[Limit]) -> CompiledLimits | None:
        """The kernels of ``limits``, in order, or None when the list is empty, a limit declares no
        kernels, or the limits are of robots of different nv."""
        kernels: list[LimitKernel] = []
        for limit in limits:
            own = limit.kernels()
            if own is None:
                return None
            kernels += own
        if not kernels or len({kernel.nv for kernel in kernels}) != 1:
            return None
        return cls(kernels)

    @property
    def scratch(self) -> int:
        """The size of the kernels' shared workspace (:data:`SCRATCH` · nv)."""
        return SCRATCH * self.nv
