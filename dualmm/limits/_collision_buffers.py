"""numpy views of the C++ arrays the collision limit shares with Pinocchio and coal.

Reading a placement or a distance result from Python costs a conversion per field (each a new
numpy array); the broad phase and the damper rows read them all at once instead, from one array
over the C++ memory:

- :class:`PlacementTable`: the bodies' world placements ``geometry_data.oMg`` (an ``std::vector``
  of Pinocchio's SE3, 96 bytes each: the rotation column-major, then the translation) as one
  (G, 12) array;
- :class:`DistanceResults`: a pool of coal ``DistanceResult`` in one ``std::vector``, one per row,
  whose [normal; nearest point 1; nearest point 2] (nine doubles, contiguous in each result) are
  read as one (R, 9) array.

Each view is taken only when the addresses (and, for the results, the values after a distance)
show that layout; otherwise the same arrays are copied field by field, with the same values.
"""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

__all__ = ["DistanceResults", "PlacementTable"]

_DOUBLE = 8  # bytes


def _address(array: npt.NDArray[np.float64]) -> int:
    return int(array.__array_interface__["data"][0])


def _strided(first: npt.NDArray[np.float64], count: int, width: int, stride: int) -> npt.NDArray[np.float64]:
    """(count, width) array of the doubles from ``first``'s data, rows ``stride`` bytes apart."""
    return np.lib.stride_tricks.as_strided(first, shape=(count, width), strides=(stride, _DOUBLE))


class PlacementTable:
    """(G, 12) world placements, row k = [rotation column-major (9), translation (3)] of placement k.

    Args:
        placements: the placements, e.g. ``[geometry_data.oMg[k] for k in range(G)]``, held in place.
        shared: use the view when the layout allows it (False: always copy).

    Attributes:
        array: (G, 12) the table: a view of the placements' memory (``shared`` True), else a copy
            refreshed by :meth:`pull` and written back by :meth:`push`.
        shared: whether ``array`` is a view.
    """

    def __init__(self, placements: Sequence[pin.SE3], shared: bool = True) -> None:
        self._views = [(placement.rotation, placement.translation) for placement in placements]
        view = self._view() if shared else None
        self.shared = view is not None
        self.array = view if view is not None else np.empty((len(self._views), 12))
        self.pull()

    def _view(self) -> npt.NDArray[np.float64] | None:
        """The view, when every rotation is column-major and the placements lie 96 bytes apart,
        each translation 72 bytes after its rotation (an ``std::vector`` of SE3); else None."""
        start = _address(self._views[0][0])
        for k, (rotation, translation) in enumerate(self._views):
            if (
                rotation.strides != (_DOUBLE, 3 * _DOUBLE)
                or translation.strides != (_DOUBLE,)
                or _address(rotation) != start + 12 * _DOUBLE * k
                or _address(translation) != start + 12 * _DOUBLE * k + 9 * _DOUBLE
                or not (rotation.flags.writeable and translation.flags.writeable)
            ):
                return None
        return _strided(self._views[0][0], len(self._views), 12, 12 * _DOUBLE)

    def pull(self) -> None:
        """The table from the placements (nothing to do for a view)."""
        if not self.shared:
            for row, (rotation, translation) in zip(self.array, self._views):
                row[:9] = rotation.ravel(order="F")
                row[9:] = translation

    def push(self, index: int) -> None:
        """Placement ``index`` from its row of the table (nothing to do for a view)."""
        if not self.shared:
            rotation, translation = self._views[index]
            rotation[...] = self.array[index, :9].reshape(3, 3, order="F")
            translation[...] = self.array[index, 9:]


class DistanceResults:
    """A pool of coal distance results, and their normals and witness points as one array.

    Args:
        count: the number of results.
        shared: use the view when the layout allows it (False: always copy).

    Attributes:
        results: the ``count`` results (``coal.DistanceResult``), to pass to ``coal.distance``.
        shared: whether :meth:`witness` reads one view.
    """

    def __init__(self, count: int, shared: bool = True) -> None:
        self._vector = coal.StdVec_DistanceResult()
        for _ in range(max(count, 1)):
            self._vector.append(coal.DistanceResult())
        self.results = [self._vector[k] for k in range(len(self._vector))]  # references, in place
        self._view = self._witness_view() if shared else None
        self.shared = self._view is not None

    def _witness_view(self) -> npt.NDArray[np.float64] | None:
        """(count, 9) view of each result's normal and nearest points, when the normals lie one
        stride apart and the view reads what the accessors give after a distance; else None."""
        normals = [result.normal for result in self.results]
        start = _address(normals[0])
        stride = _address(normals[1]) - start if len(normals) > 1 else 0
        if any(n.strides != (_DOUBLE,) or _address(n) != start + stride * k for k, n in enumerate(normals)):
            return None
        view = _strided(normals[0], len(normals), 9, stride)
        sphere, box = coal.Sphere(0.1), coal.Box(0.2, 0.3, 0.4)
        request = coal.DistanceRequest()
        for k, result in enumerate(self.results):  # a distance with distinct normal and points
            offset = np.array([0.5, 0.2 + 1e-3 * k, 0.1])
            coal.distance(
                sphere, coal.Transform3s(), box, coal.Transform3s(np.eye(3), offset), request, result
            )
            read = np.concatenate((result.normal, result.getNearestPoint1(), result.getNearestPoint2()))
            if not np.array_equal(view[k], read):
                return None
            result.clear()
        return view

    def witness(self, count: int) -> npt.NDArray[np.float64]:
        """(count, 3, 3) copy of [normal; nearest point 1; nearest point 2] of the first ``count``
        results (world frame)."""
        if self._view is not None:
            return self._view[:count].reshape(count, 3, 3).copy()
        rows = [
            (result.normal, result.getNearestPoint1(), result.getNearestPoint2())
            for result in self.results[:count]
        ]
        return np.array(rows, dtype=np.float64).reshape(count, 3, 3)
