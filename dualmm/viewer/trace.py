"""A polyline that grows as the robot moves, drawn in Meshcat in chunks.

Meshcat cannot append to a line: a change re-sends the whole geometry. The path is therefore cut
into chunks of at most ``chunk`` segments, each its own scene node ``<node>/cNNNN``; growing the
path re-sends only the last chunk, so one step costs O(chunk) whatever the path's length. Chunk j
holds points j·L … (j+1)·L (consecutive chunks share their end point, so the line is unbroken).
"""

from __future__ import annotations

import math

import meshcat
import meshcat.geometry as mg
import numpy as np
import numpy.typing as npt

from ..core.checks import as_array

__all__ = ["TracedPath"]


class TracedPath:
    """A path of 3-D points of which the first ``shown`` are drawn.

    Args:
        node: the Meshcat node that holds the chunks.
        color: line colour, 0xRRGGBB.
        chunk: segments per chunk (L).
    """

    def __init__(self, node: meshcat.Visualizer, color: int, chunk: int = 64) -> None:
        self.node = node
        self.material = mg.LineBasicMaterial(color=color)
        self.chunk = int(chunk)
        self._points = np.empty((0, 3))  # (n, 3) [m], world frame
        self.shown = 0

    @property
    def points(self) -> npt.NDArray[np.float64]:
        """(n, 3) every point the path holds, drawn or not."""
        return self._points

    def chunk_count(self, count: int) -> int:
        """Number of chunks that drawing ``count`` points takes."""
        return math.ceil(max(count - 1, 0) / self.chunk)

    def chunk_name(self, j: int) -> str:
        """Name of chunk j under :attr:`node`."""
        return f"c{j:04d}"

    def chunk_start(self, j: int) -> int:
        """Index of the first point of chunk j."""
        return j * self.chunk

    def set_points(self, points: npt.ArrayLike) -> None:
        """Replace the path by ``points`` (n, 3) and erase it from the scene (nothing drawn)."""
        self._points = as_array("points", points, (None, 3)).copy()
        self.node.delete()
        self.shown = 0

    def append(self, point: npt.ArrayLike) -> None:
        """Add ``point`` (3,) at the end and draw the whole path."""
        self._points = np.vstack([self._points, as_array("point", point, (3,))])
        self.show(len(self._points))

    def show(self, count: int) -> None:
        """Draw the first ``count`` points (clipped to the path's length); re-sends only the
        chunks that change."""
        count = min(max(int(count), 0), len(self._points))
        old, new = self.chunk_count(self.shown), self.chunk_count(count)
        for j in range(new, old):
            self.node[self.chunk_name(j)].delete()
        first = max(min(old, new) - 1, 0)  # chunks before the last common one are full in both
        if first < min(old, new) and self._chunk_end(first, self.shown) == self._chunk_end(first, count):
            first += 1
        for j in range(first, new):
            start = self.chunk_start(j)
            stop = self._chunk_end(j, count) + 1
            points = self._points[start:stop].T.astype(np.float32)  # (3, m)
            self.node[self.chunk_name(j)].set_object(mg.Line(mg.PointsGeometry(points), self.material))
        self.shown = count

    def _chunk_end(self, j: int, count: int) -> int:
        """Index of the last point of chunk j when ``count`` points are drawn."""
        return min(self.chunk_start(j) + self.chunk, count - 1)
