"""The verdict on a run: did it complete, track its trajectory and respect the robot's limits.

From a summary (:meth:`dualmm.results.result.Result.summary`, with its ``limits`` section from
:mod:`dualmm.results.limits_report`):

* ``completed``: the run went to the end of its duration;
* ``tracked``: completed, and every row's final error |e| is at most its tolerance
  (:data:`TRACKING_TOLERANCE` by the row's unit: 1 cm for lengths, 0.05 rad for angles — on the
  order of a mobile manipulator's placement accuracy, so that a run still converging from a
  small start error tracks and a run that misses its target by far does not);
* ``respected``: no position or speed limit was exceeded by the command or by the motion;
* ``collision_free``: through a scene, every pair kept the safety distance (the summary's
  ``collisions``, :mod:`dualmm.results.collision_run`); None for a run without a scene;
* ``within_stress``: the object's stress limits held (:mod:`dualmm.results.stress`; the summary's
  ``stress``, its broken checks in ``overstressed``); None for a run without stress limits;
* ``exit_status`` (the command line's): :data:`EXIT_SUCCESS` 0 when all three hold,
  :data:`EXIT_STOPPED` 1 when the run stopped early, :data:`EXIT_INTERRUPTED` 130 when Ctrl-C
  ended it, :data:`EXIT_NOT_HONEST` 3 when it completed but did not track, broke a position or
  speed limit, did not keep the safety distance, or overstressed the object. (2 is bad input, 4
  an output that could not be written.)

Acceleration limits saturated by the actuators give a warning (:func:`limit_warnings`), not a
failing verdict.
"""

from __future__ import annotations

from typing import Any

from .limits_report import HARD_KINDS, KINDS
from .stress import overstressed

__all__ = [
    "DEFAULT_TRACKING_TOLERANCE",
    "EXIT_INTERRUPTED",
    "EXIT_NOT_HONEST",
    "EXIT_STOPPED",
    "EXIT_SUCCESS",
    "TRACKING_TOLERANCE",
    "format_verdict",
    "limit_warnings",
    "verdict",
    "verdict_columns",
]

TRACKING_TOLERANCE = {"m": 1e-2, "rad": 5e-2}
"""Largest final |e| of a row that tracked, by the row's unit: 1 cm, 0.05 rad (2.9°)."""

DEFAULT_TRACKING_TOLERANCE = 1e-2
"""The tolerance of a row of another unit."""

EXIT_SUCCESS, EXIT_STOPPED, EXIT_NOT_HONEST, EXIT_INTERRUPTED = 0, 1, 3, 130


def verdict(summary: dict[str, Any]) -> dict[str, Any]:
    """``completed``, ``tracked``, ``respected``, ``collision_free`` (bools; the last None without
    a scene), ``exit_status`` (0, 1, 3 or 130), the
    rows that did not track (``untracked``: label → final |e|), the kinds of limit broken
    (``broken``), and ``tolerance`` (label → tolerance)."""
    completed = summary.get("status") == "completed"
    labels = list((summary.get("parameters") or {}).get("task", {}).get("labels") or [])
    units = list((summary.get("parameters") or {}).get("task", {}).get("units") or [])
    unit_of = dict(zip(labels, units))
    final = summary.get("final_error") or {}
    tolerance = {
        label: TRACKING_TOLERANCE.get(unit_of.get(label, ""), DEFAULT_TRACKING_TOLERANCE) for label in final
    }
    untracked = {label: value for label, value in final.items() if value is None or value > tolerance[label]}
    tracked = completed and bool(final) and not untracked
    limits = summary.get("limits") or {}
    broken = [kind for kind in HARD_KINDS if not (limits.get(kind) or {}).get("respected", True)]
    respected = bool(limits.get("respected", True))
    collisions = summary.get("collisions")
    collision_free = None if collisions is None else all(entry["kept"] for entry in collisions.values())
    stress = summary.get("stress")
    broken_stress = overstressed(stress)
    within_stress = None if stress is None else not broken_stress
    if summary.get("status") == "interrupted":
        exit_status = EXIT_INTERRUPTED
    elif not completed:
        exit_status = EXIT_STOPPED
    elif tracked and respected and collision_free is not False and within_stress is not False:
        exit_status = EXIT_SUCCESS
    else:
        exit_status = EXIT_NOT_HONEST
    return {
        "completed": completed,
        "tracked": tracked,
        "respected": respected,
        "collision_free": collision_free,
        "within_stress": within_stress,
        "overstressed": broken_stress,
        "exit_status": exit_status,
        "untracked": untracked,
        "broken": broken,
        "tolerance": tolerance,
    }


def verdict_columns(summary: dict[str, Any] | None) -> dict[str, Any]:
    """The verdict as flat table columns (``sweep.csv``): ``tracked``, ``respected``,
    ``exit_status`` and ``respected_KIND`` for each kind of :data:`~dualmm.results.limits_report.KINDS`.
    None (a run that could not start): tracked and respected False, exit status 2."""
    if summary is None:
        return {"tracked": False, "respected": False, "exit_status": 2} | {
            f"respected_{k}": False for k in KINDS
        }
    outcome = summary.get("verdict") or verdict(summary)
    limits = summary.get("limits") or {}
    columns = {key: outcome[key] for key in ("tracked", "respected", "exit_status")}
    for kind in KINDS:
        columns[f"respected_{kind}"] = bool((limits.get(kind) or {}).get("respected", True))
    return columns


def limit_warnings(summary: dict[str, Any]) -> list[str]:
    """One line per kind of limit exceeded or saturated, e.g. ``wheel speed: commanded 66.7
    rad/s > limit 10 (front_left, t = 0.05 s; 120 periods from t = 0 s); applied within``."""
    limits = summary.get("limits") or {}
    lines = []
    for kind in KINDS:
        report = limits.get(kind) or {}
        if report.get("respected", True):
            continue
        parts = []
        for side in ("commanded", "applied"):
            worst = report.get(side)
            if worst is None:
                continue
            unit = report.get("unit", "")
            if kind == "platform_speed":
                unit = "rad/s" if worst["where"] == "omega" else "m/s"
            if worst["steps"] == 0:
                parts.append(f"{side} within")
                continue
            if kind == "joint_position":
                what = (
                    f"{worst['value']:.3g} {unit}, {worst['excess']:.3g} {unit} past the limit "
                    f"{worst['limit']:.3g}"
                )
            else:
                what = f"{worst['value']:.3g} {unit} > limit {worst['limit']:.3g}"
            parts.append(
                f"{side} {what} ({worst['where']}, t = {worst['t']:.3g} s; {worst['steps']} periods from "
                f"t = {worst['first_exceeded']:.3g} s)"
            )
        applied = report.get("applied")
        held = applied is None or applied["steps"] == 0
        saturated = (
            "" if kind in HARD_KINDS else (" (saturated by the actuators)" if held else " (not saturated)")
        )
        lines.append(f"{kind.replace('_', ' ')}{saturated}: " + "; ".join(parts))
    return lines


def _above(value: float, limit: float) -> str:
    """``value > limit`` with as many digits as it takes to show the difference (never 0.01 > 0.01)."""
    for digits in range(3, 18):
        shown, bound = f"{value:.{digits}g}", f"{limit:.{digits}g}"
        if float(shown) > float(bound) or digits == 17:
            return f"{shown} > {limit:g}"
    raise AssertionError("unreachable")  # pragma: no cover


def _untracked_rows(outcome: dict[str, Any]) -> str:
    return ", ".join(
        f"{label} {_above(value, outcome['tolerance'][label])}" if value is not None else f"{label} undefined"
        for label, value in outcome["untracked"].items()
    )


def tracking_warning(outcome: dict[str, Any]) -> str | None:
    """The warning line of a completed run that did not track (None if it tracked or stopped):
    ``did not track: final |e| z 0.0103 > 0.01 (tolerance: 1 cm, 0.05 rad)``."""
    if not outcome["completed"] or outcome["tracked"]:
        return None
    return f"did not track: final |e| {_untracked_rows(outcome)} (tolerances: 0.01 m, 0.05 rad)"


def format_verdict(outcome: dict[str, Any]) -> str:
    """One line: ``verdict: ok (completed, tracked, limits respected)`` or what went wrong."""
    if not outcome["completed"]:
        return f"verdict: did not complete (exit status {outcome['exit_status']})"
    problems = []
    if not outcome["tracked"]:
        problems.append(f"did not track (final |e|: {_untracked_rows(outcome)})")
    if not outcome["respected"]:
        problems.append(
            "broke its limits (" + ", ".join(k.replace("_", " ") for k in outcome["broken"]) + ")"
        )
    if outcome.get("overstressed"):
        problems.append(
            "overstressed the object ("
            + ", ".join(
                f"{name.removeprefix('max_').replace('_', ' ')} {what}"
                for name, what in outcome["overstressed"].items()
            )
            + ")"
        )
    if not problems:
        return "verdict: ok (completed, tracked, position and speed limits respected; exit status 0)"
    return f"verdict: completed but {' and '.join(problems)} (exit status {outcome['exit_status']})"
