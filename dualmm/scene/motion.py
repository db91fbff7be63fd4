"""An obstacle's motion: positions over time from a ``t,x,y,z`` CSV file, joined linearly."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..core.checks import as_array
from ..core.user_files import MAX_TABLE_BYTES, parse_number, read_user_text
from ..errors import InvalidArrayError, SceneFileError

__all__ = ["ObstacleMotion"]

_MOTION_COLUMNS = ("t", "x", "y", "z")


@dataclass(frozen=True)
class ObstacleMotion:
    """The centre of a moving obstacle against time, joined linearly, held before and after.

    Attributes:
        t: (N,) sample times [s], strictly increasing, N ≥ 2.
        positions: (N, 3) centre at each sample [m], world frame.

    Raises:
        InvalidArrayError: shapes that do not match, non-finite values, t not increasing.
    """

    t: npt.NDArray[np.float64]
    positions: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        t = as_array("t", self.t, (None,))
        positions = as_array("positions", self.positions, (t.shape[0], 3))
        if t.shape[0] < 2:
            raise InvalidArrayError(f"a motion needs at least 2 samples; got {t.shape[0]}")
        if np.any(np.diff(t) <= 0.0):
            i = int(np.argmax(np.diff(t) <= 0.0)) + 1
            raise InvalidArrayError(f"t must be strictly increasing; got t[{i}]={t[i]} after {t[i - 1]}")
        for array in (t, positions):
            array.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "positions", positions)

    def position(self, t: float) -> npt.NDArray[np.float64]:
        """(3,) centre at time t [m] (the first / last sample outside [t_0, t_N])."""
        return np.array([np.interp(t, self.t, self.positions[:, i]) for i in range(3)])

    def velocity(self, t: float) -> npt.NDArray[np.float64]:
        """(3,) velocity of the centre at time t [m/s]: the slope of the segment holding t (0 outside)."""
        if t < self.t[0] or t >= self.t[-1]:
            return np.zeros(3)
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        return (self.positions[k + 1] - self.positions[k]) / (self.t[k + 1] - self.t[k])

    @classmethod
    def from_csv(cls, path: str | Path) -> ObstacleMotion:
        """Read a motion from a CSV file with the header ``t,x,y,z`` (any order) [s, m, m, m].

        Blank lines and lines starting with ``#`` are skipped.

        Raises:
            SceneFileError: missing or unreadable file, a column missing or unknown, a value that
                is not a finite number, t not strictly increasing, fewer than 2 rows; the message
                names the file and the line.
        """
        path = Path(path)
        text = read_user_text(
            path, what="motion file (CSV, header t,x,y,z)", max_bytes=MAX_TABLE_BYTES, error=SceneFileError
        )
        try:
            rows = [
                (n, row)
                for n, row in enumerate(csv.reader(io.StringIO(text, newline="")), start=1)
                if any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
            ]
        except csv.Error as exc:
            raise SceneFileError(f"{path}: cannot read the motion file: {exc}") from exc
        if not rows:
            raise SceneFileError(f"{path}: empty motion file; expected the header t,x,y,z")
        header = [name.strip().lower() for name in rows[0][1]]
        if sorted(header) != sorted(_MOTION_COLUMNS):
            raise SceneFileError(f"{path}, line {rows[0][0]}: the header must be t,x,y,z; got {header}")
        order = [header.index(name) for name in _MOTION_COLUMNS]
        table = np.empty((len(rows) - 1, 4))
        for r, (n, row) in enumerate(rows[1:]):
            try:
                table[r] = [parse_number(row[c]) for c in order]
            except (ValueError, IndexError):
                raise SceneFileError(f"{path}, line {n}: expected 4 numbers t,x,y,z; got {row}") from None
            if not np.isfinite(table[r]).all():
                raise SceneFileError(f"{path}, line {n}: values must be finite; got {row}")
        try:
            return cls(table[:, 0], table[:, 1:])
        except InvalidArrayError as exc:
            raise SceneFileError(f"{path}: {exc}") from exc
