"""The names a sweep's options show (the heat map's metrics and reductions), as plain data: the
``sweep`` parser imports nothing heavy, so its argument errors answer at once."""

from __future__ import annotations

__all__ = ["METRICS", "REDUCTION_NAMES"]

_ERROR_UNITS = {"x": "m", "y": "m", "z": "m", "d": "m", "theta": "rad", "phi": "rad"}  # the formation's rows

METRICS: dict[str, str] = {
    "convergence_time": "s",
    **{f"final_error_{label}": unit for label, unit in _ERROR_UNITS.items()},
    **{f"max_error_{label}": unit for label, unit in _ERROR_UNITS.items()},
    "max_speed_u_l": "m/s",
    "max_speed_u_m": "m/s",
    "max_speed_omega": "rad/s",
    "max_speed_wheel": "rad/s",
    "max_joint_speed": "rad/s",
    "margin_joint_position": "rad",
    "margin_joint_speed": "rad/s",
    "margin_wheel_speed": "rad/s",
    "margin_platform_speed": "m/s or rad/s",
    "max_law_residual": "m or rad",
    "steps": "",
    "wall_time": "s",
}
"""Numeric columns of every row that a heat map can show, with their units (per-joint columns
come in addition)."""

REDUCTION_NAMES = ("median", "mean", "min", "max")
"""``dualmm.sweep.output.REDUCTIONS``' names: how a heat-map cell reduces the metric over its runs."""
