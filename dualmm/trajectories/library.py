"""The formation library: hd(t) = [x, y, z, d, θ, φ](t) from a start formation ``h0`` (typically the
home configuration's, ``Formation(robot).coordinates(robot.home)``), the point of interest moved
along a circle, a lemniscate, a line, the paper's Section 4 path or the doorway path while the shape
(d, θ, φ) holds; :func:`load_trajectory` takes a name or a CSV file (:mod:`.files`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.checks import as_array, positive_finite
from ..errors import InvalidParameterError
from ..tasks.formation_task import FORMATION_LABELS
from .base import FunctionTrajectory, Trajectory
from .files import from_csv

__all__ = [
    "LIBRARY",
    "PAPER_START_OFFSET",
    "circle",
    "doorway",
    "lemniscate",
    "library_trajectory",
    "line",
    "load_trajectory",
    "paper",
]

_FORMATION_DIM = len(FORMATION_LABELS)  # the library trajectories are of the formation task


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
