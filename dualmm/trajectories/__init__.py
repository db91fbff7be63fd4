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

from .base import FunctionTrajectory, SampledTrajectory, Trajectory
from .files import CSV_COLUMNS, from_csv, to_csv
from .library import (
    LIBRARY,
    PAPER_START_OFFSET,
    circle,
    doorway,
    lemniscate,
    library_trajectory,
    line,
    load_trajectory,
    paper,
)

__all__ = [
    "CSV_COLUMNS",
    "LIBRARY",
    "PAPER_START_OFFSET",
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
