"""The same scenario on several plants, drawn: tracking errors against internal stress
(the numbers: :func:`dualmm.results.plant_comparison.plant_comparison`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..errors import InvalidParameterError

__all__ = ["plot_plant_comparison"]


def plot_plant_comparison(results: Mapping[str, Any], title: str = "") -> Figure:
    """Three panels over time, one curve per run: ‖e_xyz‖ [m] (log scale), ‖f_I‖ [N], ‖m_I‖ [N·m].

    A run without an internal wrench (the kinematic plant) appears in the error panel only.

    Raises:
        InvalidParameterError: no results.
    """
    if not results:
        raise InvalidParameterError("plot_plant_comparison needs at least one result")
    figure = Figure(figsize=(12.0, 3.8), dpi=120, layout="constrained")
    ax_error, ax_force, ax_moment = figure.subplots(1, 3, sharex=True)
    for name, result in results.items():
        t = np.asarray(result.t)
        (line,) = ax_error.semilogy(t, np.linalg.norm(np.asarray(result.e)[:, :3], axis=1), label=name)
        extras = getattr(result, "extras", {})
        for ax, key in ((ax_force, "internal_force"), (ax_moment, "internal_moment")):
            if key in extras:
                ax.plot(t, np.linalg.norm(extras[key], axis=1), color=line.get_color(), label=name)
    labels = (
        "position error $\\|e_{xyz}\\|$ [m]",
        "internal force $\\|f_I\\|$ [N]",
        "internal moment $\\|m_I\\|$ [N·m]",
    )
    for ax, label in zip((ax_error, ax_force, ax_moment), labels):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.4)
    ax_error.legend(fontsize="small")
    if title:
        figure.suptitle(title)
    return figure
