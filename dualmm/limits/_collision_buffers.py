"""numpy views of the C++ arrays the collision limit shares with Pinocchio and coal.

Reading a placement or a distance result from Python costs a conversion per field (each a new
numpy array); the broad phase and the damper rows read them all at once instead, from one array
over the C++ memory:

- :class:`PlacementTable`: the bodies' world placements ``geometry_data.oMg`` (an ``std::vector``
  of Pinocchio's SE3, 96 bytes each: the rotation column-major, then the translation) as one
  (G, 12) array;
- :class:`ResultTable`: the distance results ``geometry_data.distanceResults`` (an ``std::vector``
  of coal's ``DistanceResult``, one per pair), whose signed distance, normal and two nearest points
  (ten doubles, contiguous in each result) are read as one (P, ·) array.

Each view is taken only when the addresses (and, for the results, the values after a distance)
show that layout; otherwise the same arrays are copied field by field, with the same values.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

__all__ = ["PlacementTable", "ResultTable"]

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


class ResultTable:
    """Distance results (pinocchio ``geometry_data.distanceResults``, one per pair) as one array.

    Row k holds pair k's signed distance at ``columns[0]`` and its [normal; nearest point 1;
    nearest point 2] (nine doubles) from ``columns[1]`` on.

    Args:
        results: the results, e.g. ``[geometry_data.distanceResults[k] for k in range(P)]``, held
            in place.
        compute: computes result 0 (e.g. ``lambda: pinocchio.computeDistance(model, data, 0)``),
            to check the view against the accessors.
        shared: use the view when the layout allows it (False: always copy).

    Attributes:
        array: (P, ·) the table: a view of the results' memory (``shared`` True), else a copy of
            the rows :meth:`pull` reads.
        columns: (distance column, first normal column).
        shared: whether ``array`` is a view.
    """

    def __init__(
        self, results: Sequence[coal.DistanceResult], compute: Callable[[], object], shared: bool = True
    ) -> None:
        self._results = results
        view = self._view(compute) if shared and results else None
        self.shared = view is not None
        if view is not None:
            self.array, self.columns = view
        else:
            self.array, self.columns = np.empty((len(results), 10)), (0, 1)

    def _view(self, compute: Callable[[], object]) -> tuple[npt.NDArray[np.float64], tuple[int, int]] | None:
        """The view from each result's first exposed field (its cached GJK guess) to its second
        nearest point, when every result has the same layout at one stride and the view reads the
        accessors' values of a computed result; else None."""
        starts = [result.cached_gjk_guess for result in self._results]
        normals = [result.normal for result in self._results]
        origin = _address(starts[0])
        stride = _address(starts[1]) - origin if len(starts) > 1 else 0
        offset = _address(normals[0]) - origin  # [bytes] of the normal in a result
        if (
            offset < _DOUBLE
            or offset % _DOUBLE
            or any(array.strides != (_DOUBLE,) for array in (*starts, *normals))
        ):
            return None
        if any(
            _address(start) != origin + stride * k or _address(normal) != origin + stride * k + offset
            for k, (start, normal) in enumerate(zip(starts, normals))
        ):
            return None
        normal_column = offset // _DOUBLE
        view = _strided(starts[0], len(starts), normal_column + 9, stride)
        compute()
        result = self._results[0]
        expected = np.concatenate(
            ([result.min_distance], result.normal, result.getNearestPoint1(), result.getNearestPoint2())
        )
        if not np.array_equal(view[0, normal_column - 1 :], expected, equal_nan=True):
            return None
        return view, (normal_column - 1, normal_column)

    def pull(self, indices: Sequence[int]) -> None:
        """The rows ``indices`` of the table from their results (nothing to do for a view)."""
        if not self.shared:
            for k in indices:
                result = self._results[k]
                row = self.array[k]
                row[0] = result.min_distance
                row[1:4] = result.normal
                row[4:7] = result.getNearestPoint1()
                row[7:10] = result.getNearestPoint2()
