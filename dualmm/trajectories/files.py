"""Trajectory CSV files: ``t,x,y,z,d,theta,phi`` (or any task's labels), read with every value
checked and written with 17 significant digits (an exact round trip)."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..core.atomic import atomic_open
from ..core.checks import as_array
from ..core.user_files import MAX_TABLE_BYTES, parse_number, read_user_text
from ..errors import TrajectoryFileError
from ..tasks.formation_task import FORMATION_ANGLE_ROWS, FORMATION_LABELS
from .base import SampledTrajectory, Trajectory

_FORMATION_DIM = len(FORMATION_LABELS)  # the formation task's rows, the default dim

__all__ = ["CSV_COLUMNS", "from_csv", "to_csv"]

CSV_COLUMNS = ("t", *FORMATION_LABELS)
"""Header of a trajectory CSV file: ``t,x,y,z,d,theta,phi``."""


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
