"""The limit interface: rows on v for one control period, read from a configuration; the spec of a
compiled kernel that computes them (:mod:`dualmm.limits.kernel_limit` states the kernels' signature)."""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds
from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration

__all__ = ["Limit", "LimitKernel"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

_NO_FLOATS = np.zeros(0)
_NO_INTEGERS = np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class LimitKernel:
    """One compiled contribution to the combined bounds (module docstring).

    Attributes:
        module: the module that defines the kernels, e.g. ``"dualmm.limits.joint_position"``.
        bounds: the name of the bounds kernel in ``module``.
        nv: the robot's number of velocities.
        rows: m, the number of linear rows the kernel writes.
        floats: (F,) the packed float parameters (read only).
        integers: (I,) the packed integer parameters (read only).
        state: (S,) the limit's own state array (written in place by ``update``), or (0,).
        update: the name of the update kernel in ``module``, or None (a stateless limit).
        constant: whether the kernel reads neither q, T0 nor a state (its bounds are the same every
            period: a limit computes them once).

    Raises:
        InvalidParameterError: rows < 0, arrays of another dtype or dimension, or a kernel that
            ``module`` does not define.
    """

    module: str
    bounds: str
    nv: int
    rows: int = 0
    floats: FloatArray = field(default_factory=lambda: _NO_FLOATS)
    integers: IntArray = field(default_factory=lambda: _NO_INTEGERS)
    state: FloatArray = field(default_factory=lambda: _NO_FLOATS)
    update: str | None = None
    constant: bool = False

    def __post_init__(self) -> None:
        if self.rows < 0 or self.nv < 0:
            raise InvalidParameterError(f"a limit kernel needs rows, nv ≥ 0; got {self.rows}, {self.nv}")
        for name, dtype in (("floats", np.float64), ("integers", np.int64), ("state", np.float64)):
            value = getattr(self, name)
            if not (isinstance(value, np.ndarray) and value.dtype == dtype and value.ndim == 1):
                raise InvalidParameterError(f"a limit kernel's {name} must be a 1-D {dtype.__name__} array")
            if name != "state":
                packed = np.ascontiguousarray(value)
                packed.setflags(write=False)
                object.__setattr__(self, name, packed)
        module = importlib.import_module(self.module)
        for kernel in (self.bounds, self.update):
            if kernel is not None and not hasattr(module, kernel):
                raise InvalidParameterError(f"module {self.module!r} has no limit kernel {kernel!r}")

    def function(self, name: str) -> Callable[..., Any]:
        """The compiled kernel ``name`` of :attr:`module`."""
        return getattr(importlib.import_module(self.module), name)  # type: ignore[no-any-return]


class Limit(ABC):
    """Bounds on the velocity v over one control period: a box and/or linear rows
    (:class:`VelocityBounds`), computed at a configuration.

    A stateful limit (e.g. on accelerations, which needs v(k−1)) overrides :meth:`reset` and
    :meth:`update`; the closed loop calls them at the start of a run and after every period.
    A limit whose formula is compiled declares its kernels (:meth:`kernels`, :class:`LimitKernel`,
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
