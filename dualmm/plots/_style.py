"""What every figure of :mod:`dualmm.plots` shares: resolution, colours, legend placement, the
time axes, the math labels and the layout.

The layout is fixed margins [in] around the grid of axes (:func:`place_axes`), widened on the
right to hold the legends drawn outside the axes, rather than matplotlib's constrained layout or
``bbox_inches="tight"``: both measure every artist in an extra pass before the figure is drawn,
a third of the time of a run's figures (``benchmarks/first_run.py`` measures them).
"""

from __future__ import annotations

import math
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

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

MARGINS = {"left": 1.0, "right": 0.25, "bottom": 0.55, "top": 0.45, "wspace": 1.05, "hspace": 0.3}
"""The margins [in] of :func:`place_axes`: room for the y tick labels and label on the left, the
x label at the bottom, a title at the top, between columns (the right column's y labels) and
between rows (the shared time axis has no tick labels between them)."""

_LEGEND_GAP = 0.12
"""Room [in] between the axes and a legend drawn outside them, and after it."""

_SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def new_figure(width: float, height: float) -> Figure:
    """A figure of ``width`` × ``height`` [in] at :data:`DPI`, with the Agg canvas that measures
    its legends (:func:`place_axes`) and draws its file (no pyplot, nothing kept open)."""
    figure = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(figure)
    return figure


def place_axes(figure: Figure, **margins: float) -> None:
    """Place the grid of axes of ``figure`` with fixed margins [in] (:data:`MARGINS`, each
    overridable by keyword), the right one widened to hold the widest legend drawn outside the
    axes (:data:`LEGEND_OUTSIDE`). Call it once every legend is made."""
    inches = {**MARGINS, **margins}
    width, height = figure.get_size_inches()
    renderer = figure.canvas.get_renderer()  # type: ignore[attr-defined]  # the Agg canvas
    right = inches["right"]
    for ax in figure.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        extent = legend.get_window_extent(renderer)
        if extent.x0 >= ax.get_window_extent(renderer).x1:  # drawn outside the axes, on the right
            right = max(right, extent.width / DPI + 2 * _LEGEND_GAP)
    grid = figure.axes[0].get_gridspec()
    rows, columns = (1, 1) if grid is None else grid.get_geometry()
    left, bottom, top = inches["left"], inches["bottom"], inches["top"]
    cell_width = (width - left - right - (columns - 1) * inches["wspace"]) / columns
    cell_height = (height - bottom - top - (rows - 1) * inches["hspace"]) / rows
    figure.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        bottom=bottom / height,
        top=1.0 - top / height,
        wspace=inches["wspace"] / cell_width,
        hspace=inches["hspace"] / cell_height,
    )


def tex(label: str) -> str:
    """A row label as math text: ``theta`` → ``\\theta``."""
    return "\\" + label if label in ("theta", "phi", "psi", "omega") else label


def time_axes(figure: Figure, rows: int) -> list[Any]:
    axes = figure.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.4)
    axes[-1].set_xlabel("t [s]")
    return list(axes)


def log_scale(ax: Any) -> None:
    """A log y axis whose decades read 10⁻⁶ in plain text: matplotlib's default labels are math
    text, each parsed by pyparsing (the largest cost of drawing a log axis)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(FuncFormatter(_decade))


def _decade(value: float, position: Any = None) -> str:
    """``10ⁿ`` for a power of ten, else the value in the shortest form."""
    if value > 0.0:
        exponent = round(math.log10(value))
        if math.isclose(value, 10.0**exponent, rel_tol=1e-9):
            return "1" if exponent == 0 else "10" + str(exponent).translate(_SUPERSCRIPTS)
    return f"{value:g}"
