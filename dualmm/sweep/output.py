"""What a sweep writes: the table (``sweep.csv``, ``sweep.parquet``), the heat map, ``summary.json``.

The table has one row per run, sorted by run index, and the same columns for every run (NaN —
an empty CSV cell — where a value does not exist, e.g. the errors of a run that could not
start). The heat map shows one metric over the gains × periods grid, one panel per solver, each
cell reduced over the other axes (trajectories, noises, delays, refinements, samples) by a stated reduction
of the runs where the metric is defined.
"""

from __future__ import annotations

import csv
import json
import math
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from ..core.atomic import atomic_open, write_text
from ..results.result import _jsonable  # NaN/inf → None, numpy → Python: strict JSON
from .grid import SweepGrid
from .task import METRICS

__all__ = [
    "REDUCTIONS",
    "columns",
    "metric_cells",
    "plot_heat_map",
    "read_csv",
    "save_heat_map",
    "sweep_summary",
    "write_csv",
    "write_parquet",
    "write_summary",
]

REDUCTIONS: dict[str, Callable[[Sequence[float]], Any]] = {
    "median": np.median,
    "mean": np.mean,
    "min": np.min,
    "max": np.max,
}
"""How a heat-map cell reduces the metric over its runs."""

_LAST_COLUMNS = ("wall_time", "worker")
_DPI = 120


def columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Every column of ``rows``, in the order first met, ``wall_time`` and ``worker`` last."""
    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    return [name for name in names if name not in _LAST_COLUMNS] + [n for n in _LAST_COLUMNS if n in names]


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write ``rows`` as CSV: floats in full precision (``repr``), NaN and None as empty cells.

    Raises:
        OutputError: the file cannot be written (it is replaced atomically).
    """
    path = Path(path)
    names = columns(rows)
    with atomic_open(path, "w", encoding="utf-8", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(names)
        for row in rows:
            writer.writerow([_cell(row.get(name)) for name in names])
    return path


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a table written by :func:`write_csv`, typed per column.

    A column whose cells are all ``True``/``False`` is bool, all integers int, all numbers
    float (an empty cell NaN); any other column is text (an empty cell "").
    """
    with Path(path).open(newline="", encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    names = list(rows[0]) if rows else []
    convert = {name: _column_type([row[name] for row in rows]) for name in names}
    return [{name: convert[name](row[name]) for name in names} for row in rows]


def write_parquet(rows: Sequence[dict[str, Any]], path: str | Path) -> Path | None:
    """Write ``rows`` as Parquet if pyarrow is importable; returns the path, or None without pyarrow.

    Raises:
        OutputError: the file cannot be written (it is replaced atomically).
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    names = columns(rows)
    table = pa.Table.from_pylist([{name: row.get(name) for name in names} for row in rows])
    with atomic_open(Path(path), "wb") as stream:
        pq.write_table(table, stream)
    return Path(path)


def metric_cells(
    rows: Sequence[dict[str, Any]], grid: SweepGrid, metric: str, reduction: str = "median"
) -> list[dict[str, Any]]:
    """The heat map's cells: ``reduction`` of ``metric`` for each (solver, period, gain).

    Returns:
        One dict per cell, in the grid's order: ``solver``, ``period``, ``gain``, ``value``
        (NaN if the metric is defined for none of its runs), ``runs`` (runs in the cell) and
        ``defined`` (runs where the metric is a finite number).
    """
    reduce = REDUCTIONS[reduction]
    groups: dict[tuple[str, float, float], list[float]] = {}
    counts: Counter[tuple[str, float, float]] = Counter()
    for row in rows:
        key = (row["solver"], row["period"], row["gain"])
        counts[key] += 1
        value = _float(row.get(metric))
        if math.isfinite(value):
            groups.setdefault(key, []).append(value)
    cells = []
    for solver in grid.solvers:
        for period in grid.periods:
            for gain in grid.gains:
                key = (solver, float(period), float(gain))
                values = groups.get(key, [])
                cells.append(
                    {
                        "solver": solver,
                        "period": float(period),
                        "gain": float(gain),
                        "value": float(reduce(values)) if values else math.nan,
                        "runs": counts[key],
                        "defined": len(values),
                    }
                )
    return cells


def plot_heat_map(
    rows: Sequence[dict[str, Any]], grid: SweepGrid, metric: str, reduction: str = "median"
) -> Figure:
    """The metric over gains (columns) × periods (rows), one panel per solver.

    Each cell is annotated with its value and, when some runs do not define the metric (a run
    that stopped, or never converged), with ``k/n`` the runs that do; an empty cell defines
    none. A logarithmic colour scale is used when the values are positive and span over two
    decades.
    """
    cells = metric_cells(rows, grid, metric, reduction)
    gains, periods = list(grid.gains), list(grid.periods)
    values = np.array([cell["value"] for cell in cells]).reshape(len(grid.solvers), len(periods), len(gains))
    finite = values[np.isfinite(values)]
    norm = None
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 100:
        norm = LogNorm(vmin=finite.min(), vmax=finite.max())
    limits = {} if norm is not None or not finite.size else {"vmin": finite.min(), "vmax": finite.max()}
    panels = len(grid.solvers)
    width = 1.5 + panels * (1.0 + 0.8 * len(gains))
    figure = Figure(figsize=(width, 2.0 + 0.5 * len(periods)), dpi=_DPI, layout="constrained")
    axes = figure.subplots(1, panels, squeeze=False)[0]
    image = None
    per_panel = len(periods) * len(gains)
    for p, (ax, solver) in enumerate(zip(axes, grid.solvers)):
        image = ax.imshow(np.ma.masked_invalid(values[p]), norm=norm, aspect="auto", origin="lower", **limits)
        ax.set_xticks(range(len(gains)), [f"{g:g}" for g in gains])
        ax.set_yticks(range(len(periods)), [f"{t:g}" for t in periods])
        ax.set_xlabel("gain W")
        ax.set_ylabel("period T0 [s]" if p == 0 else "")
        ax.set_title(solver, fontsize=10)
        ax.set_facecolor("lightgrey")
        for cell in cells[p * per_panel : (p + 1) * per_panel]:
            i, j = periods.index(cell["period"]), gains.index(cell["gain"])
            defined = math.isfinite(cell["value"])
            text = f"{cell['value']:.3g}" if defined else "—"
            if cell["defined"] < cell["runs"]:
                text += f"\n{cell['defined']}/{cell['runs']}"
            bright = defined and image.norm(cell["value"]) > 0.6  # viridis is light at the top
            ax.text(
                j,
                i,
                text,
                ha="center",
                va="center",
                fontsize=8,
                color="white" if defined and not bright else "black",
            )
    if image is not None and finite.size:
        unit = METRICS.get(metric, "")
        figure.colorbar(image, ax=list(axes), label=f"{metric} [{unit}]" if unit else metric)
    per_cell = len(rows) // max(1, len(cells))
    figure.suptitle(
        f"{metric}: {reduction} over the {per_cell} run(s) of each cell\n"
        "(trajectories × noises × delays × refines × samples; k/n: runs that define it)",
        fontsize=9,
    )
    return figure


def sweep_summary(
    grid: SweepGrid,
    outcome: Any,
    metric: str,
    reduction: str,
    files: Sequence[Path],
) -> dict[str, Any]:
    """The content of ``summary.json``: grid, counts, cluster, timing, the heat map's cells."""
    rows = outcome.rows
    statuses = Counter(row["status"] for row in rows)
    return _jsonable(
        {
            "format": "dualmm.sweep/1",
            "grid": grid.as_dict(),
            "runs": len(rows),
            "runs_planned": len(grid.runs()),
            "interrupted": bool(getattr(outcome, "interrupted", False)),
            "status": dict(sorted(statuses.items())),
            "converged": sum(row.get("converged") is True for row in rows),
            "task_failures": list(outcome.task_failures),
            "cluster": outcome.cluster,
            "scheduler": outcome.scheduler,
            "workers": list(outcome.workers),
            "rows_per_worker": outcome.rows_per_worker,
            "wall_time": outcome.wall_time,
            "runs_per_second": len(rows) / outcome.wall_time if outcome.wall_time > 0 else None,
            "batching": dict(getattr(outcome, "batching", {})),
            "metric": {
                "name": metric,
                "reduction": reduction,
                "over": ["trajectories", "noises", "delays", "refines", "samples"],
                "cells": metric_cells(rows, grid, metric, reduction),
            },
            "files": [path.name for path in files],
        }
    )


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def _column_type(cells: list[str]) -> Any:
    """The function that reads the cells of one CSV column (see :func:`read_csv`)."""
    filled = [cell for cell in cells if cell != ""]
    if filled and all(cell in ("True", "False") for cell in filled):
        return lambda cell: cell == "True"
    if filled and len(filled) == len(cells) and all(_is_int(cell) for cell in filled):
        return int
    if filled and all(_is_float(cell) for cell in filled):
        return lambda cell: math.nan if cell == "" else float(cell)
    return str


def _is_int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _float(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def write_summary(summary: dict[str, Any], path: str | Path) -> Path:
    """Write ``summary`` as indented strict JSON, atomically.

    Raises:
        OutputError: the file cannot be written.
    """
    return write_text(path, json.dumps(summary, indent=2, allow_nan=False) + "\n")


def save_heat_map(figure: Figure, path: str | Path) -> Path:
    """Write the heat map ``figure`` as a PNG, atomically; returns the path.

    Raises:
        OutputError: the file cannot be written.
    """
    with atomic_open(Path(path), "wb") as stream:
        figure.savefig(stream, format="png")
    return Path(path)
