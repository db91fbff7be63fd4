"""The same scenario on several plants side by side: tracking errors against internal stress.

The paper evaluates its controller on the kinematic plant (v applied exactly), where the carried
object costs nothing. On a physics plant (:class:`~dualmm.plants.mujoco.MujocoPlant`) the two
grasps close a kinematic chain, and whatever the two arms disagree on becomes an internal force
and moment in the object (:mod:`dualmm.plants.internal_wrench`). These functions line up runs of
one scenario — e.g. kinematic vs MuJoCo, weld vs point grasp, 4- vs 5-DOF arms — by both measures
(:func:`dualmm.plots.plot_plant_comparison` draws them).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.checks import positive_finite
from ..errors import InvalidParameterError

__all__ = ["plant_comparison"]


def plant_comparison(results: Mapping[str, Any], settled_after: float) -> dict[str, dict[str, float | None]]:
    """Per run: the largest errors and the peak internal wrench.

    Args:
        results: name → result (``t`` (K,), ``e`` (K, ≥ 4) with the formation's rows first:
            x, y, z [m], d [m]; ``extras`` optional).
        settled_after: the time [s] from which the desired trajectory is at rest.

    Returns:
        name → ``max_position_error`` = max_k ‖e_xyz(k)‖ [m], ``settled_position_error`` (the same
        over t ≥ settled_after), ``max_distance_error`` = max_k |e_d(k)| [m], and ``peak_force``
        [N], ``peak_moment`` [N·m] of the internal wrench (None on a plant that records none, e.g.
        the kinematic one).

    Raises:
        InvalidParameterError: no results, or a run with no row at or after ``settled_after``.
    """
    settled_after = positive_finite("settled_after", settled_after)
    if not results:
        raise InvalidParameterError("plant_comparison needs at least one result")
    table: dict[str, dict[str, float | None]] = {}
    for name, result in results.items():
        t, e = np.asarray(result.t), np.asarray(result.e)
        rows = t >= settled_after
        if not rows.any():
            raise InvalidParameterError(
                f"run {name!r} ends at t = {t[-1]:g} s, before settled_after = {settled_after:g} s"
            )
        position = np.linalg.norm(e[:, :3], axis=1)
        extras = getattr(result, "extras", {})
        force, moment = extras.get("internal_force"), extras.get("internal_moment")
        table[name] = {
            "max_position_error": float(position.max()),
            "settled_position_error": float(position[rows].max()),
            "max_distance_error": float(np.abs(e[:, 3]).max()),
            "peak_force": None if force is None else float(np.linalg.norm(force, axis=1).max()),
            "peak_moment": None if moment is None else float(np.linalg.norm(moment, axis=1).max()),
        }
    return table
