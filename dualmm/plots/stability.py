"""The stability map: where the law converged on the robot, over the linear theory's boundary."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure

from ..control.stability import minimum_stable_gain
from ._style import DPI

__all__ = ["plot_noise_response", "plot_stability_map"]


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


def plot_noise_response(table: Mapping[str, npt.NDArray[np.generic]], title: str = "") -> Figure:
    """The steady error std against the measurement noise std, log-log: each delay d's measured points
    (:func:`dualmm.batch.noise_map.noise_table`, the ensemble RMS over seeded runs) over the closed form's
    line (:func:`dualmm.control.stability.steady_error_std`, σ √((1 − w)/(1 + w)) for d = 0)."""
    figure = Figure(figsize=(5.2, 4.0), dpi=DPI, layout="constrained")
    ax = figure.subplots()
    noise, delay = np.asarray(table["noise"], float), np.asarray(table["delay"])
    measured, theory = np.asarray(table["measured_std"], float), np.asarray(table["theory_std"], float)
    for i, d in enumerate(sorted({int(value) for value in delay})):
        cells = delay == d
        order = np.argsort(noise[cells])
        color = f"C{i}"
        ax.plot(noise[cells][order], theory[cells][order], color=color, lw=1.2, label=f"closed form, d = {d}")
        ax.plot(noise[cells][order], measured[cells][order], "o", color=color, ms=5, mfc="none",
                label=f"measured, d = {d}")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("measurement noise std σ on h [m]")
    ax.set_ylabel("steady tracking error std [m]")
    gain, runs = float(np.asarray(table["gain"])[0]), int(np.asarray(table["runs"])[0])
    ax.set_title(title or f"W = {gain:g} I, {runs} seeded runs a point", fontsize="medium")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return figure
