"""The largest internal force and moment of a run: the summary of a physics plant's grasp records."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["INTERNAL_SERIES", "internal_peaks"]

INTERNAL_SERIES = ("internal_force", "internal_moment")
"""The records a run must hold, (K, 3) each, for :func:`internal_peaks` to summarise it."""


def internal_peaks(
    extras: Mapping[str, npt.NDArray[Any]], t: npt.NDArray[np.float64]
) -> dict[str, float | None] | None:
    """The peaks of a run's internal wrench (:mod:`dualmm.plants.internal_wrench`), or None without one.

    Args:
        extras: a result's extra series; summarised when it holds ``internal_force`` and
            ``internal_moment`` (K, 3) [N], [N·m], world frame, and, if present, the scalar series
            ``internal_squeeze``, ``internal_twist``, ``internal_shear``, ``internal_bending`` (K,).
        t: (K,) the times of the rows [s].

    Returns:
        ``peak_force`` = max_k ‖f_I(k)‖ [N] and ``peak_moment`` = max_k ‖m_I(k)‖ [N·m], the times
        they happen (``peak_force_time``, ``peak_moment_time`` [s]); ``peak_squeeze`` and
        ``peak_twist``, the signed value of largest magnitude (squeeze > 0: compression) [N],
        [N·m]; ``peak_shear``, ``peak_bending``, the largest magnitudes [N], [N·m]. A series that
        is absent gives None. None when the run has no internal-wrench records or no rows.
    """
    if not all(name in extras for name in INTERNAL_SERIES) or len(t) == 0:
        return None
    force = np.linalg.norm(np.asarray(extras["internal_force"], dtype=np.float64), axis=1)
    moment = np.linalg.norm(np.asarray(extras["internal_moment"], dtype=np.float64), axis=1)
    peaks: dict[str, float | None] = {
        "peak_force": float(force.max()),
        "peak_force_time": float(t[int(force.argmax())]),
        "peak_moment": float(moment.max()),
        "peak_moment_time": float(t[int(moment.argmax())]),
    }
    for name in ("squeeze", "twist"):
        series = extras.get(f"internal_{name}")
        signed = None if series is None else np.asarray(series, dtype=np.float64)
        peaks[f"peak_{name}"] = None if signed is None else float(signed[int(np.abs(signed).argmax())])
    for name in ("shear", "bending"):
        series = extras.get(f"internal_{name}")
        peaks[f"peak_{name}"] = None if series is None else float(np.abs(series).max())
    return peaks
