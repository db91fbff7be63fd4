"""Desired trajectories hd(t) of a task's value: the formation library [x, y, z, d, θ, φ](t) and CSV files.

A :class:`Trajectory` gives the desired task value (``dim`` rows, its ``angle_rows`` wrapped) at
any time, so the controller gets the exact
hd(k) and hd(k+1) of Eq. (10). The library trajectories start from a formation ``h0`` (typically
the home configuration's, ``Formation(robot).coordinates(robot.home)``) and move the point of
interest while the shape (d, θ, φ) holds; a CSV file describes any other experiment.

Times are in [s], positions and d in [m], angles in [rad]; the angles of every sample are
wrapped to (−π, π].
"""

from __future__ import annotations

import csv
import io
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .core.angles import wrap_angle
from .core.atomic import atomic_open
from .core.checks import as_array, positive_finite
from .core.user_files import MAX_TABLE_BYTES, parse_number, read_user_text
from .errors import InvalidArrayError, InvalidParameterError, TrajectoryFileError
from .tasks.formation_task import FORMATION_ANGLE_ROWS, FORMATION_LABELS

__all__ = [
    "CSV_COLUMNS",
    "LIBRARY",
    "FunctionTrajectory",
    "SampledTrajectory",
    "Trajectory",
    "circle",
    "doorway",
    "from_csv",
    "lemniscate",
    "library_trajectory",
    "line",
    "load_trajectory",
    "paper",
    "to_csv",
]

_FORMATION_DIM = len(FORMATION_LABELS)  # the library trajectories are of the formation task

CSV_COLUMNS = ("t", *FORMATION_LABELS)
"""Header of a trajectory CSV file: ``t,x,y,z,d,theta,phi``."""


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


def _start(h0: npt.ArrayLike) -> npt.NDArray[np.float64]:
    h0 = as_array("h0", h0, (_FORMATION_DIM,))
    if h0[3] <= 0.0:
        raise InvalidParameterError(f"h0[3] = d must be > 0 (the tools' distance [m]); got {h0[3]}")
    return h0


def _minimum_jerk(s: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Time scaling 10s³ − 15s⁴ + 6s⁵ on s ∈ [0, 1] (held outside): starts and stops at rest."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


def _translated(h0: npt.NDArray[np.float64], offset_xyz: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(K, 6) formations: the point of interest at h0 + offset (K, 3), the shape of h0."""
    samples = np.repeat(h0[None, :], offset_xyz.shape[0], axis=0)
    samples[:, :3] += offset_xyz
    return samples


def circle(
    h0: npt.ArrayLike, radius: float = 0.2, period: float = 40.0, duration: float | None = None
) -> Trajectory:
    """The point of interest on a horizontal circle through h0, counter-clockwise, shape held.

    x = x0 + r (cos Ωt − 1), y = y0 + r sin Ωt, Ω = 2π / period: speed 2πr / period [m/s].

    Args:
        h0: (6,) start formation.
        radius: r [m].
        period: time of one lap [s]; make it short for a trajectory too fast for the platform.
        duration: natural length [s] (default one lap; the circle goes on after it).

    Raises:
        InvalidArrayError: ``h0`` not a finite (6,) vector.
        InvalidParameterError: a non-positive parameter or d ≤ 0 in ``h0``.
    """
    h0 = _start(h0)
    radius = positive_finite("radius", radius)
    period = positive_finite("period", period)
    rate = 2.0 * math.pi / period  # Ω [rad/s]

    def function(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        offset = np.stack([radius * (np.cos(rate * t) - 1.0), radius * np.sin(rate * t), 0.0 * t], axis=1)
        return _translated(h0, offset)

    return FunctionTrajectory(
        "circle",
        function,
        period if duration is None else duration,
        {"h0": h0.tolist(), "radius": radius, "period": period, "speed": radius * rate},
    )


def lemniscate(
    h0: npt.ArrayLike, size: float = 0.25, period: float = 40.0, duration: float | None = None
) -> Trajectory:
    """The point of interest on a horizontal figure-eight (lemniscate of Gerono) through h0.

    x = x0 + a sin Ωt, y = y0 + (a/2) sin 2Ωt, Ω = 2π / period: peak speed √2 a Ω [m/s] at h0.

    Args:
        h0: (6,) start formation (the crossing point of the eight).
        size: a, half the length of the eight [m].
        period: time of one full eight [s].
        duration: natural length [s] (default one period; the eight goes on after it).

    Raises:
        InvalidArrayError: ``h0`` not a finite (6,) vector.
        InvalidParameterError: a non-positive parameter or d ≤ 0 in ``h0``.
    """
    h0 = _start(h0)
    size = positive_finite("size", size)
    period = positive_finite("period", period)
    rate = 2.0 * math.pi / period

    def function(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        offset = np.stack([size * np.sin(rate * t), 0.5 * size * np.sin(2.0 * rate * t), 0.0 * t], axis=1)
        return _translated(h0, offset)

    return FunctionTrajectory(
        "lemniscate",
        function,
        period if duration is None else duration,
        {"h0": h0.tolist(), "size": size, "period": period, "peak_speed": math.sqrt(2.0) * size * rate},
    )


def line(
    h0: npt.ArrayLike,
    displacement: npt.ArrayLike = (1.0, 0.0, 0.0),
    speed: float = 0.1,
    duration: float | None = None,
) -> Trajectory:
    """The point of interest along a straight line from h0 at constant speed, then holding.

    c(t) = c0 + min(t / t_end, 1) · Δ with t_end = ‖Δ‖ / speed; shape held.

    Args:
        h0: (6,) start formation.
        displacement: Δ (3,) from the start to the end of the line [m].
        speed: speed along the line [m/s]; e.g. 1.0 is faster than the youBot platform can go.
        duration: natural length [s] (default t_end + 2 s to settle at the end).

    Raises:
        InvalidArrayError: ``h0`` or ``displacement`` malformed.
        InvalidParameterError: a non-positive parameter, Δ = 0 or d ≤ 0 in ``h0``.
    """
    h0 = _start(h0)
    displacement = as_array("displacement", displacement, (3,))
    speed = positive_finite("speed", speed)
    length = float(np.linalg.norm(displacement))
    if length == 0.0:
        raise InvalidParameterError("displacement must be a non-zero (3,) vector [m]; got (0, 0, 0)")
    t_end = length / speed

    def function(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return _translated(h0, np.clip(t / t_end, 0.0, 1.0)[:, None] * displacement[None, :])

    return FunctionTrajectory(
        "line",
        function,
        t_end + 2.0 if duration is None else duration,
        {"h0": h0.tolist(), "displacement": displacement.tolist(), "speed": speed},
    )


PAPER_START_OFFSET = (0.02, -0.02, 0.015, 0.0, 0.02, 0.03)
"""Default offset [m, m, m, m, rad, rad] of the paper scenario's start from h0."""


def paper(
    h0: npt.ArrayLike,
    duration: float = 30.0,
    length: float = 1.5,
    lateral: float = 0.3,
    lift: float = 0.08,
    start_offset: npt.ArrayLike = PAPER_START_OFFSET,
) -> Trajectory:
    """The Section 4 scenario: the object carried forward along an S-curve, up and down, shape held.

    With s(t) the minimum-jerk scaling of t / duration (at rest at both ends),

        x = x0 + L s,   y = y0 + A sin 2πs,   z = z0 + H sin πs,   (d, θ, φ) = (d0, θ0, φ0),

    all offset by ``start_offset`` so that the robot, starting at the home configuration (whose
    formation is h0), starts with an error that decays asymptotically, as in Figs. 5–6. The
    default peak speed is about 0.12 m/s, well within the youBot's reach.

    Args:
        h0: (6,) the home configuration's formation.
        duration: time to travel the path [s]; the trajectory holds its end afterwards.
        length: L, forward travel along x [m].
        lateral: A, amplitude of the S along y [m].
        lift: H, height of the rise along z [m].
        start_offset: (6,) hd(0) − h0 [m, m, m, m, rad, rad]; zeros to start without error.

    Raises:
        InvalidArrayError: ``h0`` or ``start_offset`` malformed.
        InvalidParameterError: non-positive duration/length or d ≤ 0 in ``h0``.
    """
    h0 = _start(h0)
    duration = positive_finite("duration", duration)
    length = positive_finite("length", length)
    lateral = float(as_array("lateral", lateral, ()))
    lift = float(as_array("lift", lift, ()))
    start = h0 + as_array("start_offset", start_offset, (_FORMATION_DIM,))
    if start[3] <= 0.0:
        raise InvalidParameterError(f"h0[3] + start_offset[3] = d must be > 0; got {start[3]}")

    def function(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        s = _minimum_jerk(t / duration)
        offset = np.stack([length * s, lateral * np.sin(2 * math.pi * s), lift * np.sin(math.pi * s)], axis=1)
        return _translated(start, offset)

    return FunctionTrajectory(
        "paper",
        function,
        duration,
        {
            "h0": h0.tolist(),
            "length": length,
            "lateral": lateral,
            "lift": lift,
            "start_offset": (start - h0).tolist(),
        },
    )


def doorway(
    h0: npt.ArrayLike, duration: float = 30.0, length: float = 1.6, turn: float = 0.5 * math.pi
) -> Trajectory:
    """Through a doorway: the object carried sideways (+y) and turned lengthwise on the way.

    With s(t) the minimum-jerk scaling of t / duration,

        y = y0 + L s,   φ = φ0 + turn · s₃(3s),   (x, z, d, θ) = (x0, z0, d0, θ0),

    s₃ the same scaling, so the object's azimuth φ turns by ``turn`` (its axis from across the
    direction of travel to along it) over the first third of the way, before the door of the
    bundled scene ``doorway`` (a wall across y = 1 m, :mod:`dualmm.scene.obstacles`), and is held through it.
    Starts from h0 without error.

    Args:
        h0: (6,) the home configuration's formation.
        duration: time to travel the path [s]; the trajectory holds its end afterwards.
        length: L, travel along y [m].
        turn: change of the azimuth φ [rad].

    Raises:
        InvalidArrayError: ``h0`` malformed.
        InvalidParameterError: non-positive duration or length, a non-finite turn, d ≤ 0 in ``h0``.
    """
    h0 = _start(h0)
    duration = positive_finite("duration", duration)
    length = positive_finite("length", length)
    turn = float(as_array("turn", turn, ()))

    def function(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        s = _minimum_jerk(t / duration)
        samples = _translated(h0, np.stack([0.0 * s, length * s, 0.0 * s], axis=1))
        samples[:, 5] += turn * _minimum_jerk(3.0 * s)
        return samples

    return FunctionTrajectory(
        "doorway", function, duration, {"h0": h0.tolist(), "length": length, "turn": turn}
    )


LIBRARY: dict[str, Callable[..., Trajectory]] = {
    "paper": paper,
    "circle": circle,
    "lemniscate": lemniscate,
    "line": line,
    "doorway": doorway,
}
"""The library trajectories by name; each takes the start formation h0 (6,) first."""


def library_trajectory(name: str, h0: npt.ArrayLike, **parameters: Any) -> Trajectory:
    """The library trajectory ``name`` starting from ``h0`` (6,), with optional parameters.

    Raises:
        InvalidParameterError: unknown name (the message lists the library), or bad parameters.
    """
    if name not in LIBRARY:
        raise InvalidParameterError(
            f"unknown trajectory {name!r}; the library has: {', '.join(LIBRARY)} (or give a .csv file)"
        )
    return LIBRARY[name](h0, **parameters)


def load_trajectory(spec: str | Path, h0: npt.ArrayLike) -> Trajectory:
    """A library trajectory by name, or a CSV file when ``spec`` ends in ``.csv`` or is a file.

    Raises:
        InvalidParameterError: unknown library name.
        TrajectoryFileError: a CSV file that cannot be read.
    """
    spec_text = str(spec)
    if spec_text.lower().endswith(".csv") or Path(spec_text).is_file():
        return from_csv(spec_text)
    return library_trajectory(spec_text, h0)


# --- CSV files -------------------------------------------------------------------------------


def from_csv(
    path: str | Path, extra_columns: Sequence[str] = (), extra_angle_columns: Sequence[str] = ()
) -> SampledTrajectory:
    """Read a trajectory from a CSV file with header ``t,x,y,z,d,theta,phi`` (any column order).

    Units are SI [s, m, m, m, m, rad, rad]; t must be strictly increasing; blank lines and lines
    starting with ``#`` are skipped. Samples are joined by a natural cubic spline
    (:class:`SampledTrajectory`).

    Args:
        path: the file.
        extra_columns: further columns the file may have (rows of a stacked task, by label, e.g.
            ``twist``); those present become rows after the formation's, in this order, and the
            trajectory's ``parameters["columns"]`` then names every row.
        extra_angle_columns: those of ``extra_columns`` that are angles [rad] (wrapped).

    Raises:
        TrajectoryFileError: the file is missing or unreadable, a column is missing or unknown, a
            value is not a finite number, d ≤ 0, t does not increase, or there are fewer than 2
            rows; the message names the file, the line and the problem.
    """
    path = Path(path)
    if not path.exists():
        raise TrajectoryFileError(f"{path}: no such trajectory file")
    text = read_user_text(  # utf-8-sig: a spreadsheet's byte-order mark
        path, what="trajectory CSV", max_bytes=MAX_TABLE_BYTES, error=TrajectoryFileError
    )
    try:
        lines = [
            (number, row) for number, row in enumerate(csv.reader(io.StringIO(text, newline="")), start=1)
        ]
    except csv.Error as exc:
        raise TrajectoryFileError(f"{path}: cannot read the trajectory file: {exc}") from exc
    lines = [
        (n, row) for n, row in lines if any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
    ]
    if not lines:
        raise TrajectoryFileError(f"{path}: empty file; expected the header {','.join(CSV_COLUMNS)}")
    header_line, header = lines[0]
    header = [name.strip().lower() for name in header]
    extras = [name for name in extra_columns if name.lower() in header]
    columns = (*CSV_COLUMNS, *extras)
    missing = [name for name in CSV_COLUMNS if name not in header]
    unknown = [
        name for name in header if name not in CSV_COLUMNS and name not in map(str.lower, extra_columns)
    ]
    duplicated = sorted({name for name in header if header.count(name) > 1})
    problems = (("missing column", missing), ("unknown column", unknown), ("repeated column", duplicated))
    for problem, names in problems:
        if names:
            raise TrajectoryFileError(
                f"{path}, line {header_line}: {problem}{'s' if len(names) > 1 else ''} "
                f"{', '.join(map(repr, names))}; the header must be {','.join(CSV_COLUMNS)}"
                + (f" and any of {','.join(extra_columns)}" if extra_columns else "")
            )
    order = [header.index(name.lower()) for name in columns]
    rows = np.empty((len(lines) - 1, len(columns)))
    numbers: list[int] = []
    for r, (number, row) in enumerate(lines[1:]):
        if len(row) != len(header):
            raise TrajectoryFileError(f"{path}, line {number}: {len(row)} values; expected {len(header)}")
        for c, column in enumerate(order):
            text = row[column].strip()
            try:
                value = parse_number(text)
            except ValueError:
                raise TrajectoryFileError(
                    f"{path}, line {number}: column {columns[c]!r} is not a number: {text!r}"
                ) from None
            if not math.isfinite(value):
                raise TrajectoryFileError(f"{path}, line {number}: column {columns[c]!r} is {text!r}")
            rows[r, c] = value
        if rows[r, 4] <= 0.0:
            raise TrajectoryFileError(f"{path}, line {number}: d must be > 0 [m]; got {rows[r, 4]}")
        if r > 0 and rows[r, 0] <= rows[r - 1, 0]:
            raise TrajectoryFileError(
                f"{path}, line {number}: t must be strictly increasing; got t={rows[r, 0]} "
                f"after t={rows[r - 1, 0]} (line {numbers[-1]})"
            )
        numbers.append(number)
    if rows.shape[0] < 2:
        raise TrajectoryFileError(f"{path}: {rows.shape[0]} data row(s); a trajectory needs at least 2")
    if rows[-1, 0] <= 0.0:
        raise TrajectoryFileError(
            f"{path}, line {numbers[-1]}: the last t must be > 0 [s]; got {rows[-1, 0]}"
        )
    if not extras:
        return SampledTrajectory(rows[:, 0], rows[:, 1:], name=path.stem)
    angle_rows = (
        *FORMATION_ANGLE_ROWS,
        *(_FORMATION_DIM + i for i, n in enumerate(extras) if n in extra_angle_columns),
    )
    trajectory = SampledTrajectory(rows[:, 0], rows[:, 1:], name=path.stem, angle_rows=angle_rows)
    trajectory.parameters["columns"] = list(columns[1:])
    return trajectory


def to_csv(trajectory: Trajectory, path: str | Path, times: npt.ArrayLike | None = None) -> Path:
    """Write ``trajectory`` sampled at ``times`` to a CSV file that :func:`from_csv` reads back.

    Args:
        trajectory: any trajectory.
        path: file to write.
        times: (N,) sample times [s]; default the samples of a :class:`SampledTrajectory`, else
            every 0.05 s over [0, duration].

    Returns:
        The path written. Values are written with 17 significant digits (exact round trip).

    Raises:
        InvalidArrayError: ``times`` malformed.
        OutputError: the file cannot be written (it is replaced atomically: a failure leaves the
            previous file as it was).
    """
    if times is None:
        if isinstance(trajectory, SampledTrajectory):
            times = trajectory.times
        else:
            times = np.linspace(0.0, trajectory.duration, round(trajectory.duration / 0.05) + 1)
    times = as_array("times", times, (None,))
    table = np.column_stack([times, trajectory.sample(times)])
    path = Path(path)
    with atomic_open(path, "wb") as stream:
        np.savetxt(stream, table, delimiter=",", header=",".join(CSV_COLUMNS), comments="", fmt="%.17g")
    return path
