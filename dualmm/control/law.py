"""The law of Eq. (7)–(10): the task velocity b that makes the error contract by W each period.

    b = (wrap(hd(k+1) − h(k)) − W e(k)) / T0,   e(k) = wrap(hd(k) − h(k)),

the task's angle rows wrapped to (−π, π] (DESIGN.md §4). With h⁺ = h(q ⊕ T0 v) in place of h(k) in
the first difference the same formula is the residual of the discrete law over T0, which the
refinement drives to zero. The controller (:mod:`dualmm.control.controller`) and the refinement
(:mod:`dualmm.control.refinement`) both call these kernels.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..core.angles import wrap
from ..core.compile import compiled

__all__ = [
    "checked_task_velocity",
    "law_error_term_into",
    "law_from_error_into",
    "law_velocity_kernel",
    "task_velocity",
    "task_velocity_kernel",
]


@compiled
def law_velocity_kernel(
    h: npt.NDArray[np.float64],
    h_next: npt.NDArray[np.float64],
    hd_now: npt.NDArray[np.float64],
    hd_next: npt.NDArray[np.float64],
    angle_rows: npt.NDArray[np.int64],
    period: float,
    gains_over_period: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
) -> None:
    """b = wrap(hd(k+1) − h⁺)/T0 − (W/T0) wrap(hd(k) − h) (m,) into ``b``, rows ``angle_rows`` wrapped
    (no allocation: a compiled loop calls it every step): :func:`law_error_term_into`, then
    :func:`law_from_error_into` in place."""
    law_error_term_into(h, hd_now, angle_rows, gains_over_period, b)
    law_from_error_into(h_next, hd_next, angle_rows, period, b, b)


@compiled
def law_error_term_into(
    h: npt.NDArray[np.float64],
    hd_now: npt.NDArray[np.float64],
    angle_rows: npt.NDArray[np.int64],
    gains_over_period: npt.NDArray[np.float64],
    c: npt.NDArray[np.float64],
) -> None:
    """c = (W/T0) wrap(hd(k) − h(k)) (m,) [task units/s] into ``c``: the law's term that a period's
    refinement keeps for all its corrections (the measured error e(k) does not change with v)."""
    for i in range(h.shape[0]):
        error = hd_now[i] - h[i]  # e_i(k)
        for j in angle_rows:
            if j == i:
                error = wrap(error)
        c[i] = gains_over_period[i] * error


@compiled
def law_from_error_into(
    h_next: npt.NDArray[np.float64],
    hd_next: npt.NDArray[np.float64],
    angle_rows: npt.NDArray[np.int64],
    period: float,
    c: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
) -> None:
    """b = wrap(hd(k+1) − h⁺)/T0 − c (m,) into ``b`` from the error term c of
    :func:`law_error_term_into` (``b`` may be ``c``: each row reads its c before writing it)."""
    for i in range(h_next.shape[0]):  # hd(k+1) − h⁺, wrapped on the angle rows
        difference = hd_next[i] - h_next[i]
        for j in angle_rows:
            if j == i:
                difference = wrap(difference)
        b[i] = difference / period - c[i]


@compiled
def task_velocity_kernel(
    h: npt.NDArray[np.float64],
    hd_now: npt.NDArray[np.float64],
    hd_next: npt.NDArray[np.float64],
    angle_rows: npt.NDArray[np.int64],
    period: float,
    gains_over_period: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
) -> None:
    """b = wrap(hd(k+1) − h)/T0 − (W/T0) wrap(hd(k) − h) (m,) of Eq. (10) into ``b``: the law's
    residual velocity at v = 0 (:func:`law_velocity_kernel` with h⁺ = h)."""
    law_velocity_kernel(h, h, hd_now, hd_next, angle_rows, period, gains_over_period, b)


@compiled
def checked_task_velocity(
    h: npt.NDArray[np.float64],
    hd_now: npt.NDArray[np.float64],
    hd_next: npt.NDArray[np.float64],
    angle_rows: npt.NDArray[np.int64],
    period: float,
    gains_over_period: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
) -> int:
    """b of Eq. (10) into ``b`` (:func:`task_velocity_kernel`) after checking that h, hd(k),
    hd(k+1) are finite: 0, or 1, 2, 3 for the first of them that is not (b then unset)."""
    for code, vector in ((1, h), (2, hd_now), (3, hd_next)):
        for i in range(vector.shape[0]):
            if not math.isfinite(vector[i]):
                return code
    task_velocity_kernel(h, hd_now, hd_next, angle_rows, period, gains_over_period, b)
    return 0


def task_velocity(
    h: npt.NDArray[np.float64],
    hd_now: npt.NDArray[np.float64],
    hd_next: npt.NDArray[np.float64],
    angle_rows: npt.NDArray[np.int64],
    period: float,
    gains_over_period: npt.NDArray[np.float64],
    h_next: npt.NDArray[np.float64] | None = None,
) -> npt.NDArray[np.float64]:
    """b (m,) of Eq. (10) from float64 h, hd(k), hd(k+1) (m,) (non-finite inputs give a non-finite b).

    With ``h_next`` = h(q ⊕ T0 v) (m,), the residual of the discrete law over T0,
    r/T0 = (wrap(hd(k+1) − h⁺) − W e(k))/T0, of which Eq. (10)'s b is the value at v = 0 (h⁺ = h).
    """
    b = np.empty(h.shape[0])
    law_velocity_kernel(
        h, h if h_next is None else h_next, hd_now, hd_next, angle_rows, period, gains_over_period, b
    )
    return b
