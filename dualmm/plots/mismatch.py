"""The final true task error against each model-mismatch parameter of a batch of runs."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure

from ..batch.mismatch import mismatch_unit
from ..errors import InvalidParameterError
from ..model.model_error import FIELDS
from ._style import DPI

__all__ = ["MAX_PANELS", "mismatch_parameters", "plot_mismatch"]

MAX_PANELS = 12
"""At most this many parameters drawn: those whose values correlate most with the error."""

_LENGTH_ROWS, _ANGLE_ROWS = ("x", "y", "z", "d"), ("theta", "phi")
"""The formation's rows [m] and [rad] (the batch table's ``final_error_<row>`` columns)."""


def mismatch_parameters(table: Mapping[str, npt.NDArray[np.generic]]) -> list[str]:
    """The mismatch columns of a batch table (:func:`dualmm.batch.mismatch.mismatch_parameter_columns`)
    whose values differ between runs, in the table's order."""
    names = [name for name in table if name.startswith(FIELDS)]
    return [name for name in names if np.ptp(np.asarray(table[name], dtype=np.float64)) > 0.0]


def plot_mismatch(table: Mapping[str, npt.NDArray[np.generic]], title: str = "") -> Figure:
    """One panel per varied mismatch parameter (at most :data:`MAX_PANELS`, ranked by the
    largest |Pearson correlation| with either error): each run of ``table`` (a batch's, the true
    errors with a mismatch: :func:`dualmm.simulate_batch`) a dot at (the parameter, max_i |e_i| over
    x, y, z, d at the end [m]), and a cross at the final max |e_i| over θ, φ [rad] on the right axis.

    Raises:
        InvalidParameterError: a table without a varied mismatch parameter.
    """
    length = np.max([np.asarray(table[f"final_error_{r}"], dtype=np.float64) for r in _LENGTH_ROWS], axis=0)
    angle = np.max([np.asarray(table[f"final_error_{r}"], dtype=np.float64) for r in _ANGLE_ROWS], axis=0)
    names = mismatch_parameters(table)
    if not names:
        raise InvalidParameterError(
            "the table has no model-mismatch parameter that varies between runs; expected a batch drawn "
            "with a model error spread (Variations.monte_carlo(model_error=...))"
        )
    finite = np.isfinite(length) & np.isfinite(angle)

    def strength(name: str) -> float:
        x = np.asarray(table[name], dtype=np.float64)[finite]
        scores = [abs(np.corrcoef(x, y[finite])[0, 1]) for y in (length, angle) if np.ptp(y[finite]) > 0]
        return float(np.nan_to_num(max(scores, default=0.0)))

    shown = sorted(names, key=strength, reverse=True)[:MAX_PANELS] if len(names) > MAX_PANELS else names
    columns = min(4, len(shown))
    rows = -(-len(shown) // columns)
    figure = Figure(figsize=(3.3 * columns, 2.8 * rows), dpi=DPI, layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    twins = []
    for ax, name in zip(axes, shown):
        x = np.asarray(table[name], dtype=np.float64)
        ax.scatter(x, length, s=9, c="tab:blue", alpha=0.6, label="position rows x, y, z, d [m]")
        ax.set_xlabel(f"{name} [{mismatch_unit(name)}]", fontsize="small")
        ax.set_ylabel("final true max |e| [m]", color="tab:blue", fontsize="small")
        ax.grid(True, alpha=0.3)
        twin = ax.twinx()
        twins.append(twin)
        twin.scatter(x, angle, s=9, c="tab:orange", marker="x", alpha=0.6, label="angle rows θ, φ [rad]")
        twin.set_ylabel("final true max |e| [rad]", color="tab:orange", fontsize="small")
    for ax in axes[len(shown) :]:
        ax.set_visible(False)
    handles = [*axes[0].get_legend_handles_labels()[0], *twins[0].get_legend_handles_labels()[0]]
    figure.legend(
        handles, [h.get_label() for h in handles], loc="outside lower center", ncols=2, fontsize="small"
    )
    runs = len(length)
    more = (
        f"; the {len(shown)} of {len(names)} parameters most correlated with the error"
        if len(shown) < len(names)
        else ""
    )
    heading = title or f"final true task error against the model mismatch ({runs} runs)"
    figure.suptitle(heading + more, fontsize="medium")
    return figure
