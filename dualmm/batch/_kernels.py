"""The per-run summary of a batched run, compiled: what one row of :class:`~dualmm.batch.result.BatchResult`
holds, computed from the run's series before they are dropped.

Columns of ``row`` (dim task rows, :data:`COLUMNS`): final |e_i| (dim), max |e_i| (dim), the law's
largest residual max_k max_i |e_i(k+1) − w_i e_i(k)| (Eq. (8), the angle rows' difference
wrapped: :func:`dualmm.control.refinement.law_residual`), the largest |q̇_j| / q̇_max,j of the
joints, the largest |ω_w| / ω_max of the wheels (0 without a base), the largest position-limit
violation [rad or m] of the joints, the largest max_i |e_i(k)| over the second quarter of the steps
done and over the last quarter (their ratio measures the error's growth), max_i |e_i(0)|; e the task error
wrap(hd − h) (angle rows wrapped).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..core.angles import wrap
from ..core.compile import compiled

__all__ = ["columns", "summarize_into"]


def columns(dim: int) -> int:
    """The number of summary columns for a task of ``dim`` rows."""
    return 2 * dim + 7


@compiled
def summarize_into(
    done: int,
    Q: npt.NDArray[np.float64],
    V: npt.NDArray[np.float64],
    H: npt.NDArray[np.float64],
    HD: npt.NDArray[np.float64],
    angle_rows: npt.NDArray[np.int64],
    gains: npt.NDArray[np.float64],
    joint_q: npt.NDArray[np.int64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    max_speed: npt.NDArray[np.float64],
    wheel_matrix: npt.NDArray[np.float64],
    max_wheel_speed: float,
    row: npt.NDArray[np.float64],
) -> None:
    """The summary of the first ``done`` rows of a run (Q (K, nq), V (K, nv), H (K, dim), HD
    (K + 1, dim)) into ``row`` (:func:`columns`); NaN errors when no row was done."""
    dim = H.shape[1]
    row[:] = 0.0
    if done == 0:
        row[: 2 * dim] = math.nan
        return
    previous = np.empty(dim)
    residual = 0.0
    for k in range(done):
        for i in range(dim):
            e = HD[k, i] - H[k, i]
            angle = False
            for j in angle_rows:
                if j == i:
                    angle = True
            if angle:
                e = wrap(e)
            magnitude = abs(e)
            if done // 4 <= k < done // 2 and not magnitude <= row[2 * dim + 4]:
                row[2 * dim + 4] = magnitude
            if k >= done - done // 4 and not magnitude <= row[2 * dim + 5]:
                row[2 * dim + 5] = magnitude
            if k == 0 and not magnitude <= row[2 * dim + 6]:
                row[2 * dim + 6] = magnitude
            if not magnitude <= row[dim + i]:  # NaN propagates
                row[dim + i] = magnitude
            if k == done - 1:
                row[i] = magnitude
            if k > 0:
                r = e - gains[i] * previous[i]
                r = abs(wrap(r) if angle else r)
                if not r <= residual:
                    residual = r
            previous[i] = e
        for j in range(joint_q.shape[0]):
            ratio = abs(V[k, 3 + j]) / max_speed[j]
            if ratio > row[2 * dim + 1]:
                row[2 * dim + 1] = ratio
            value = Q[k, joint_q[j]]
            violation = max(lower[j] - value, value - upper[j])
            if violation > row[2 * dim + 3]:
                row[2 * dim + 3] = violation
        for w in range(wheel_matrix.shape[0]):
            speed = 0.0
            for c in range(3):
                speed += wheel_matrix[w, c] * V[k, c]
            ratio = abs(speed) / max_wheel_speed
            if ratio > row[2 * dim + 2]:
                row[2 * dim + 2] = ratio
    row[2 * dim] = residual
