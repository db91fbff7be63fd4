"""The task interface: a vector function of the configuration, its Jacobian, and which rows are angles."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..core.angles import angle_rows_array, wrapped_difference
from ..errors import InvalidArrayError, InvalidParameterError
from ..kinematics.configuration import Configuration

__all__ = ["Task"]


class Task(ABC):
    """A task value h(q) (dim,) and its Jacobian J = ∂h/∂q · dq/dv (dim, nv), ḣ = J v.

    The controller drives h along a desired trajectory hd(t) of the same rows (Eq. (7)–(10)); the
    rows listed in ``angle_rows`` are angles [rad], and every difference of two values of the task
    wraps them to (−π, π] (:meth:`difference`).

    A subclass calls ``super().__init__`` with its rows and implements :meth:`compute`, raising
    :class:`~dualmm.errors.SingularTaskError` (or a child, e.g.
    :class:`~dualmm.errors.SingularFormationError`) where h is not differentiable.

    Args:
        labels: a short name per row (e.g. ``"x"``, ``"theta"``), used in results and figures.
        units: a unit per row, ``"m"``, ``"rad"`` or another SI unit.
        angle_rows: the rows that are angles, wrapped in differences.

    Attributes:
        dim: number of rows (the length of ``labels``).
        angle_rows, labels, units: as given, tuples.
        angle_row_indices: ``angle_rows`` as a read-only int64 array (for the wrapping kernels).
        levels: the rows of each priority level, highest first, as read-only int64 arrays
            (:class:`~dualmm.tasks.TaskStack` with ``priorities``); None (the default) for one
            level, every row solved together.

    Raises:
        InvalidParameterError: no rows, labels and units of different lengths, or an angle row
            outside [0, dim).
    """

    def __init__(self, labels: Sequence[str], units: Sequence[str], angle_rows: Sequence[int]) -> None:
        self.labels = tuple(str(label) for label in labels)
        self.units = tuple(str(unit) for unit in units)
        self.dim = len(self.labels)
        self.angle_rows = tuple(int(row) for row in angle_rows)
        if self.dim == 0 or len(self.units) != self.dim:
            raise InvalidParameterError(
                f"a task needs one label and one unit per row, at least one row; got labels {self.labels} "
                f"and units {self.units}"
            )
        if any(not 0 <= row < self.dim for row in self.angle_rows) or len(set(self.angle_rows)) != len(
            self.angle_rows
        ):
            raise InvalidParameterError(
                f"angle_rows must be distinct rows in [0, {self.dim}); got {self.angle_rows}"
            )
        self.angle_row_indices = angle_rows_array(self.angle_rows)
        self.levels: tuple[npt.NDArray[np.int64], ...] | None = None

    @abstractmethod
    def compute(
        self, configuration: Configuration
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(h (dim,), J (dim, nv)) at ``configuration``, J with respect to v.

        Raises:
            SingularTaskError: h is not differentiable at this configuration.
        """

    def difference(self, a: npt.ArrayLike, b: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """a − b (..., dim) with the angle rows wrapped to (−π, π]; e.g. the error e = hd − h.

        Raises:
            InvalidArrayError: a − b is not (..., dim).
        """
        difference = wrapped_difference(a, b, self.angle_row_indices)
        if difference.shape[-1] != self.dim:
            raise InvalidArrayError(
                f"{type(self).__name__} values must have shape (..., {self.dim}); "
                f"got a − b of shape {difference.shape}"
            )
        return difference

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim}, labels={self.labels})"
