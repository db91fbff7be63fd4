"""The stability map: where the law converged on the robot, over the linear theory's boundary."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure

from ..control.stability import minimum_stable_gain
from ._style import DPI

__all__ = ["plot_stability_map"]


def plot_stability_map(table: Mapping[str, npt.NDArray[np.generic]], title: str = "") -> Figure:
    """One panel per delay d: each (W, T0) cell of ``table`` (:func:`dualmm.batch.stability_map.
    stability_table`) a green dot where the loop converged, a red cross where it did not; the
    theory's unstable region w ≤ 1 − 2 sin(π/(4d + 2)) shaded, its boundary a dashed line."""
    delays = sorted({int(d) for d in np.asarray(table["delay"])})
    figure = Figure(figsize=(3.4 * len(delays), 3.3), dpi=DPI, layout="constrained")
    axes = figure.subplots(1, len(delays), sharey=True, squeeze=False)[0]
    gains, periods = np.asarray(table["gain"], float), np.asarray(table["period"], float)
    converged, delay = np.asarray(table["converged"], bool), np.asarray(table["delay"])
    low, high = gains.min(), gains.max()
    margin = 0.05 * max(high - low, 0.1)
    for ax, d in zip(axes, delays, strict=True):
        cells = delay == d
        ok, bad = cells & converged, cells & ~converged
        ax.scatter(gains[ok], periods[ok], c="tab:green", marker="o", s=22, label="converged")
        ax.scatter(gains[bad], periods[bad], c="tab:red", marker="x", s=26, label="did not converge")
        boundary = minimum_stable_gain(d)
        if boundary > low - margin:
            ax.axvspan(low - margin, boundary, color="0.85", zorder=0, label="theory: unstable")
            ax.axvline(boundary, color="0.3", ls="--", lw=1.0, label=f"theory: w = {boundary:.3f}")
        ax.set_xlim(low - margin, high + margin)
        ax.set_title(f"delay d = {d} period{'s' if d != 1 else ''}", fontsize="medium")
        ax.set_xlabel("gain W = w I [-]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("period T0 [s]")
    axes[-1].legend(fontsize="x-small", loc="upper right")
    if title:
        figure.suptitle(title, fontsize="medium")
    return figure
