"""The trajectory interface: hd(t) of a task's value (``dim`` rows, ``angle_rows`` wrapped), as a
function of time or as samples interpolated by a natural cubic spline."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.angles import wrap_angle
from ..core.checks import as_array, positive_finite
from ..errors import InvalidArrayError, InvalidParameterError
from ..tasks.formation_task import FORMATION_ANGLE_ROWS, FORMATION_LABELS

_FORMATION_DIM = len(FORMATION_LABELS)  # the formation task's rows, the default dim

__all__ = ["FunctionTrajectory", "SampledTrajectory", "Trajectory"]


class Trajectory(ABC):
    """A desired task value hd(t) (dim,) defined for every t ≥ 0.

    Attributes:
        name: short name, recorded with a simulation's results.
        duration: natural length of the trajectory [s]; the default length of a simulation.
        parameters: the values that define it (JSON-serialisable), recorded with the results.
        dim: number of rows (6 for the formation task, the default).
        angle_rows: rows that are angles, wrapped to (−π, π] in every sample (the formation's
            θ, φ by default).
    """

    name: str
    duration: float
    parameters: dict[str, Any]
    dim: int = _FORMATION_DIM
    angle_rows: tuple[int, ...] = FORMATION_ANGLE_ROWS

    def sample(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The desired formation at time ``t`` [s].

        Args:
            t: a scalar time, or (K,) times.

        Returns:
            hd (dim,) for a scalar ``t``, (K, dim) for (K,) times; angle rows wrapped to (−π, π].

        Raises:
            InvalidArrayError: ``t`` is not a finite scalar or vector.
        """
        times = as_array("t", t, None)
        if times.ndim > 1:
            raise InvalidArrayError(f"t must be a scalar or a vector of times; got shape {times.shape}")
        samples = self._evaluate(np.atleast_1d(times))  # (K, dim)
        rows = list(self.angle_rows)
        samples[:, rows] = wrap_angle(samples[:, rows])
        return samples[0] if times.ndim == 0 else samples

    @abstractmethod
    def _evaluate(self, times: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """hd at (K,) finite times, (K, dim), angles not necessarily wrapped (a fresh array)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, duration={self.duration:g})"


class FunctionTrajectory(Trajectory):
    """A trajectory given by a vectorised function of time.

    Args:
        name: short name.
        function: maps (K,) times [s] to (K, dim) task values.
        duration: natural length [s].
        parameters: values that define it, recorded with the results.
        dim: number of rows (default 6, a formation).
        angle_rows: rows that are angles (default the formation's θ, φ).

    Raises:
        InvalidParameterError: ``duration`` not finite and > 0, or angle rows outside [0, dim).
    """

    def __init__(
        self,
        name: str,
        function: Callable[[npt.NDArray[np.float64]], npt.ArrayLike],
        duration: float,
        parameters: Mapping[str, Any] | None = None,
        *,
        dim: int = _FORMATION_DIM,
        angle_rows: Sequence[int] = FORMATION_ANGLE_ROWS,
    ) -> None:
        self.dim, self.angle_rows = _rows(dim, angle_rows)
        self.name = str(name)
        self.duration = positive_finite("duration", duration)
        self.parameters = dict(parameters or {})
        self._function = function

    def _evaluate(self, times: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        samples = self._function(times)
        return as_array(f"trajectory {self.name!r} samples", samples, (times.shape[0], self.dim)).copy()


class SampledTrajectory(Trajectory):
    """Samples (t_i, hd_i) joined by a natural cubic spline (C², exact at every sample).

    The angle columns are unwrapped before interpolating, so a sample crossing ±π is joined the
    short way round, and wrapped again after. Before the first and after the last sample the
    trajectory holds that sample; its ``duration`` is the last sample's time (the simulation
    starts at t = 0).

    Args:
        times: (N,) strictly increasing times [s], N ≥ 2.
        samples: (N, dim) task values, e.g. formations [x, y, z, d, θ, φ].
        name: short name.
        angle_rows: rows that are angles (default the formation's θ, φ).

    Raises:
        InvalidArrayError: wrong shapes, non-finite values, fewer than 2 samples, times not
            strictly increasing, or (a formation trajectory: 6 rows, angles θ, φ) a distance d
            (column 3) ≤ 0.
        InvalidParameterError: angle rows outside [0, dim).
    """

    def __init__(
        self,
        times: npt.ArrayLike,
        samples: npt.ArrayLike,
        name: str = "sampled",
        *,
        angle_rows: Sequence[int] = FORMATION_ANGLE_ROWS,
    ) -> None:
        times = as_array("times", times, (None,))
        samples = as_array("samples", samples, (times.shape[0], None))
        self.dim, self.angle_rows = _rows(samples.shape[1], angle_rows)
        rows = list(self.angle_rows)
        if times.shape[0] < 2:
            raise InvalidArrayError(f"a sampled trajectory needs at least 2 samples; got {times.shape[0]}")
        formation = self.dim == _FORMATION_DIM and self.angle_rows == FORMATION_ANGLE_ROWS
        if formation and np.any(samples[:, 3] <= 0.0):
            i = int(np.argmax(samples[:, 3] <= 0.0))
            raise InvalidArrayError(
                f"samples[:, 3] = d must be > 0 [m] (the tools' distance); got d={samples[i, 3]} in row {i}"
            )
        steps = np.diff(times)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise InvalidArrayError(
                f"times must be strictly increasing; got times[{i + 1}]={times[i + 1]} "
                f"after times[{i}]={times[i]}"
            )
        self.name = str(name)
        self.times = times
        self.samples = samples.copy()
        self.samples[:, rows] = wrap_angle(self.samples[:, rows])
        if times[-1] <= 0.0:
            raise InvalidArrayError(f"the last sample time must be > 0 [s]; got {times[-1]}")
        self.duration = float(times[-1])
        self.parameters = {"samples": len(times), "t_first": float(times[0]), "t_last": float(times[-1])}
        knots = self.samples.copy()
        knots[:, rows] = np.unwrap(knots[:, rows], axis=0)
        self._knots = knots  # (N, dim), angles continuous
        self._second = _natural_spline_second_derivatives(times, knots)  # (N, dim)

    def _evaluate(self, times: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        t = np.clip(times, self.times[0], self.times[-1])
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.shape[0] - 2)
        h = (self.times[i + 1] - self.times[i])[:, None]  # (K, 1) interval lengths [s]
        a = (self.times[i + 1] - t)[:, None] / h
        b = 1.0 - a
        y0, y1 = self._knots[i], self._knots[i + 1]
        m0, m1 = self._second[i], self._second[i + 1]
        return a * y0 + b * y1 + ((a**3 - a) * m0 + (b**3 - b) * m1) * h**2 / 6.0


def _rows(dim: int, angle_rows: Sequence[int]) -> tuple[int, tuple[int, ...]]:
    """(dim, angle_rows) checked: dim ≥ 1, distinct angle rows in [0, dim)."""
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise InvalidParameterError(f"dim must be an integer ≥ 1 (rows of the task); got {dim!r}")
    rows = tuple(int(row) for row in angle_rows)
    if any(not 0 <= row < dim for row in rows) or len(set(rows)) != len(rows):
        raise InvalidParameterError(f"angle_rows must be distinct rows in [0, {dim}); got {rows}")
    return int(dim), rows


def _natural_spline_second_derivatives(
    times: npt.NDArray[np.float64], values: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Second derivatives (N, m) at the knots of the natural cubic spline through (times, values).

    Solves the tridiagonal system of the C² conditions (zero curvature at both ends) by the
    Thomas algorithm, O(N).
    """
    n = times.shape[0]
    second = np.zeros_like(values)
    if n < 3:
        return second
    h = np.diff(times)  # (N-1,)
    slopes = np.diff(values, axis=0) / h[:, None]  # (N-1, m)
    rhs = 6.0 * (slopes[1:] - slopes[:-1])  # (N-2, m)
    diagonal = 2.0 * (h[:-1] + h[1:])  # (N-2,)
    off = h[1:-1]  # (N-3,) sub/super diagonal
    c_prime = np.zeros(n - 2)
    d_prime = np.zeros_like(rhs)
    c_prime[0] = off[0] / diagonal[0] if n > 3 else 0.0
    d_prime[0] = rhs[0] / diagonal[0]
    for k in range(1, n - 2):
        denominator = diagonal[k] - off[k - 1] * c_prime[k - 1]
        c_prime[k] = off[k] / denominator if k < n - 3 else 0.0
        d_prime[k] = (rhs[k] - off[k - 1] * d_prime[k - 1]) / denominator
    interior = np.empty_like(rhs)
    interior[-1] = d_prime[-1]
    for k in range(n - 4, -1, -1):
        interior[k] = d_prime[k] - c_prime[k] * interior[k + 1]
    second[1:-1] = interior
    return second


# --- the library -----------------------------------------------------------------------------
