"""Stress limits: what the carried object (or the grippers) can take, checked against a run's records.

Three limits, each optional (:class:`StressLimits`):

* ``max_internal_force`` [N]: on ‖f_I(k)‖, the internal force of the two grasp wrenches
  (:mod:`dualmm.plants.internal_wrench`; recorded by a physics plant, MuJoCo's);
* ``max_internal_moment`` [N·m]: on ‖m_I(k)‖, the internal moment;
* ``max_grasp_shear`` [m]: on the drift of tool 2's position across the object in tool 1's frame
  since the start (``across`` of :mod:`dualmm.results.grasp`), from the recorded tool poses: the
  kinematic plants' stand-in, what a rigid object would have to absorb.

A run records its limits in ``result.limits["stress_limits"]`` (:func:`record_stress_limits`);
:func:`stress_checks` turns them, with the run's series, into one check per limit given: the peak,
its time, its ratio to the limit (how close the run came), whether it stayed ``within``, and at the
peak the internal wrench's decomposition (squeeze [N] > 0 compression, shear [N], twist [N·m]).
The verdict (:mod:`dualmm.results.verdict`) fails a completed run that broke one (exit status 3).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.checks import positive_finite
from .grasp import TOOL_RELATIVE_POSE, grasp_deviation

__all__ = [
    "STRESS_UNITS",
    "StressLimits",
    "format_stress",
    "overstressed",
    "record_stress_limits",
    "stress_checks",
]

STRESS_UNITS = {"max_internal_force": "N", "max_internal_moment": "N·m", "max_grasp_shear": "m"}
"""Each limit's unit."""


@dataclass(frozen=True)
class StressLimits:
    """The largest internal force [N], internal moment [N·m] and grasp shear [m] a run may put into
    the object (module docstring); None: not limited.

    Raises:
        InvalidParameterError: a limit that is not finite and > 0.
    """

    max_internal_force: float | None = None
    max_internal_moment: float | None = None
    max_grasp_shear: float | None = None

    def __post_init__(self) -> None:
        for name in STRESS_UNITS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, positive_finite(name, value))

    @property
    def any(self) -> bool:
        """True if some limit is given."""
        return any(getattr(self, name) is not None for name in STRESS_UNITS)

    @classmethod
    def from_mapping(cls, record: Mapping[str, Any]) -> StressLimits:
        """The limits of a JSON record (:meth:`to_json`); unknown keys are ignored."""
        return cls(**{name: record.get(name) for name in STRESS_UNITS})

    def to_json(self) -> dict[str, float | None]:
        return asdict(self)


def record_stress_limits(result: Any, limits: StressLimits) -> None:
    """Keep ``limits`` with the run, a :class:`~dualmm.results.result.Result` (in its
    ``limits["stress_limits"]``), for its summary and verdict. (Typed ``Any``: the result module
    imports this one.)"""
    result.limits["stress_limits"] = limits.to_json()


def stress_checks(
    limits: Mapping[str, Any] | None, extras: Mapping[str, npt.NDArray[Any]], t: npt.NDArray[np.float64]
) -> dict[str, dict[str, Any]] | None:
    """One check per limit given (module docstring), or None without limits or rows.

    Args:
        limits: a :meth:`StressLimits.to_json` record (None: no limit).
        extras: the run's series: ``internal_force``, ``internal_moment`` (K, 3) and
            ``internal_squeeze``, ``internal_shear``, ``internal_twist`` (K,) of a physics plant;
            ``tool_relative_pose`` (K, 7).
        t: (K,) the rows' times [s].

    Returns:
        limit name → ``limit``, ``unit``, ``peak`` (None where the run has no such series: not
        measured, and then not ``within``), ``time`` [s], ``ratio`` = peak / limit, ``within``
        (peak ≤ limit), and for the internal wrench ``squeeze``, ``shear``, ``twist`` at the peak.
    """
    if not limits or len(t) == 0:
        return None
    given = StressLimits.from_mapping(limits)
    if not given.any:
        return None
    series: dict[str, npt.NDArray[np.float64]] = {}
    for name, key in (("max_internal_force", "internal_force"), ("max_internal_moment", "internal_moment")):
        if key in extras:
            series[name] = np.linalg.norm(np.asarray(extras[key], dtype=np.float64), axis=1)
    if TOOL_RELATIVE_POSE in extras:
        series["max_grasp_shear"] = grasp_deviation(extras[TOOL_RELATIVE_POSE])["across"]
    checks: dict[str, dict[str, Any]] = {}
    for name, unit in STRESS_UNITS.items():
        limit = getattr(given, name)
        if limit is None:
            continue
        values = series.get(name)
        check: dict[str, Any] = {"limit": limit, "unit": unit, "peak": None, "time": None, "ratio": None}
        if values is not None and values.size:
            row = int(np.argmax(values))
            peak = float(values[row])
            check.update(peak=peak, time=float(t[row]), ratio=peak / limit)
            if name != "max_grasp_shear":
                for part in ("squeeze", "shear", "twist"):
                    part_series = extras.get(f"internal_{part}")
                    check[part] = None if part_series is None else float(np.asarray(part_series)[row])
        check["within"] = check["peak"] is not None and check["peak"] <= limit
        checks[name] = check
    return checks


def overstressed(checks: Mapping[str, Mapping[str, Any]] | None) -> dict[str, str]:
    """The checks a run broke (the verdict's): limit name → ``45.6 N > 20 N at t = 12.3 s``, or
    ``not measured`` (a limit on a series this plant does not record is not a limit kept)."""
    broken = {}
    for name, check in (checks or {}).items():
        if check["within"]:
            continue
        if check["peak"] is None:
            broken[name] = "not measured"
        else:
            unit = check["unit"]
            broken[name] = (
                f"{check['peak']:.3g} {unit} > {check['limit']:g} {unit} at t = {check['time']:g} s"
            )
    return broken


def format_stress(checks: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """One line per check: ``internal force 45.6 N at t = 12.3 s (squeeze 3.1 N, shear 44.9 N, twist
    0.2 N·m): 228 % of the limit 20 N, EXCEEDED``."""
    lines = []
    for name, check in checks.items():
        what = name.removeprefix("max_").replace("_", " ")
        unit = check["unit"]
        if check["peak"] is None:
            lines.append(f"{what}: not measured by this plant (limit {check['limit']:g} {unit})")
            continue
        parts = [f"{what} {check['peak']:.3g} {unit} at t = {check['time']:g} s"]
        if "squeeze" in check:
            parts.append(
                "("
                + ", ".join(
                    f"{part} {check[part]:.3g} {'N·m' if part == 'twist' else 'N'}"
                    for part in ("squeeze", "shear", "twist")
                    if check.get(part) is not None
                )
                + ")"
            )
        state = "within" if check["within"] else "EXCEEDED"
        lines.append(
            " ".join(parts)
            + f": {100 * check['ratio']:.0f} % of the limit {check['limit']:g} {unit}, {state}"
        )
    return lines
