"""What every figure of :mod:`dualmm.plots` shares: resolution, colours, legend placement, the
time axes and the math labels."""

from __future__ import annotations

from typing import Any

from matplotlib.figure import Figure

DPI = 120
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
OBJECT_COLOR = "saddlebrown"
PLATFORM_MIN_FOOTPRINT = 0.04  # [m²]: a box drawn as the platform is at least 20 cm × 20 cm
DESIRED = {"color": "0.55", "lw": 5, "alpha": 0.45, "solid_capstyle": "round"}  # under the actual path
LEGEND_OUTSIDE = {
    "loc": "upper left",
    "bbox_to_anchor": (1.01, 1.0),
    "fontsize": "small",
    "borderaxespad": 0,
}
LOG_FLOOR = 1e-16  # |e| drawn on a log scale from here
OBSTACLE_COLOR = "0.45"  # grey outlines of the scene's obstacles


def tex(label: str) -> str:
    """A row label as math text: ``theta`` → ``\\theta``."""
    return "\\" + label if label in ("theta", "phi", "psi", "omega") else label


def time_axes(figure: Figure, rows: int) -> list[Any]:
    axes = figure.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.4)
    axes[-1].set_xlabel("t [s]")
    return list(axes)
