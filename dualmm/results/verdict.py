"""The verdict on a run: did it complete, and which of its checks failed.

From a summary (:meth:`dualmm.results.result.Result.summary`, with its ``limits`` section from
:mod:`dualmm.results.limits_report`), :func:`verdict` runs every check of :data:`CHECKS` — a list
of named :class:`Check` s, each reading the summary into fields of the verdict and saying what went
wrong — and gives the exit status and the one-line verdict from them. The line
(:func:`format_verdict`), ``summary["verdict"]`` and the command line's exit status are thus one
computation. The checks:

* ``tracked``: every row's final error |e| is at most its tolerance
  (:data:`TRACKING_TOLERANCE` by the row's unit: 1 cm for lengths, 0.05 rad for angles — on the
  order of a mobile manipulator's placement accuracy, so that a run still converging from a
  small start error tracks and a run that misses its target by far does not);
* ``respected``: no position or speed limit was exceeded by the command or by the motion;
* ``collision_free``: through a scene, every pair kept the safety distance (the summary's
  ``collisions``, :mod:`dualmm.results.collision_run`); None for a run without a scene;
* ``within_stress``: the object's stress limits held (:mod:`dualmm.results.stress`; the summary's
  ``stress``, its broken checks in ``overstressed``); None for a run without stress limits;
* ``grasp_held``: a run whose task has priority levels (the grasp rows at level 0,
  :class:`~dualmm.tasks.TaskStack`) met level 0 at every period (no solver status ``"relaxed"`` in
  the K − 1 commands sent: the summary's ``priorities``); None for a run without levels;
* ``torques_held``: with a payload, every limited joint's quasi-static torque (gravity and the
  payload) stayed within its limit along the run, the joints whose limit the robot's own weight
  already exceeds in that model left out (a counterbalanced arm: PR2's shoulders); the summary's
  ``torque_margins`` (:mod:`dualmm.results.torque_margins`, which the command line records for every
  run); None for a run without them or without a payload.

``completed``: the run went to the end of its duration. ``exit_status`` (the command line's):
:data:`EXIT_SUCCESS` 0 when it completed and no check failed, :data:`EXIT_STOPPED` 1 when the run
stopped early, :data:`EXIT_INTERRUPTED` 130 when Ctrl-C ended it, :data:`EXIT_NOT_HONEST` 3 when it
completed but a check failed (2 is bad input, 4 an output that could not be written).

An acceleration beyond its limit gives a warning (:func:`limit_warnings`), not a failing verdict:
the limit is the robot's velocity loop's (its ramp), which the actuated plant models by saturating
the command (``saturated by the actuators``) and the ideal and MuJoCo plants do not (``not
saturated``: the plant applied it, where the real robot's loop would have ramped). Every failed
check has its warning line (:func:`limit_warnings`, :func:`tracking_warning`,
:func:`check_warnings`). Another check is one more :class:`Check` appended to :data:`CHECKS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..solvers.priorities import RELAXED
from .limits_report import HARD_KINDS, KINDS
from .stress import overstressed

__all__ = [
    "CHECKS",
    "DEFAULT_TRACKING_TOLERANCE",
    "EXIT_INTERRUPTED",
    "EXIT_NOT_HONEST",
    "EXIT_STOPPED",
    "EXIT_SUCCESS",
    "TRACKING_TOLERANCE",
    "Check",
    "check_warnings",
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

Summary = dict[str, Any]


@dataclass(frozen=True)
class Check:
    """One named check of the verdict.

    Attributes:
        name: the verdict's key for it (True passed, False failed, None not applicable).
        evaluate: summary → fields of the verdict, ``name`` among them (with any detail the
            problem text needs).
        problem: verdict → what went wrong, for the line (called only when ``name`` is False).
        passed: the words of the ``ok`` line when it passed (e.g. ``"tracked"``).
    """

    name: str
    evaluate: Callable[[Summary], dict[str, Any]]
    problem: Callable[[dict[str, Any]], str]
    passed: str


def _tracking(summary: Summary) -> dict[str, Any]:
    task = (summary.get("parameters") or {}).get("task", {})
    unit_of = dict(zip(list(task.get("labels") or []), list(task.get("units") or [])))
    final = summary.get("final_error") or {}
    tolerance = {
        label: TRACKING_TOLERANCE.get(unit_of.get(label, ""), DEFAULT_TRACKING_TOLERANCE) for label in final
    }
    untracked = {label: value for label, value in final.items() if value is None or value > tolerance[label]}
    completed = summary.get("status") == "completed"
    return {
        "tracked": completed and bool(final) and not untracked,
        "untracked": untracked,
        "tolerance": tolerance,
    }


def _limits(summary: Summary) -> dict[str, Any]:
    limits = summary.get("limits") or {}
    broken = [kind for kind in HARD_KINDS if not (limits.get(kind) or {}).get("respected", True)]
    return {"respected": bool(limits.get("respected", True)), "broken": broken}


def _collisions(summary: Summary) -> dict[str, Any]:
    collisions = summary.get("collisions")
    if collisions is None:
        return {"collision_free": None}
    near = {name: entry.get("min_distance") for name, entry in collisions.items() if not entry["kept"]}
    return {"collision_free": not near, "too_close": near}


def _grasp(summary: Summary) -> dict[str, Any]:
    levels = (summary.get("parameters") or {}).get("task", {}).get("levels")
    if not levels or len(levels) < 2:
        return {"grasp_held": None}
    priorities = summary.get("priorities")
    detail = (priorities or {}).get("relaxed")
    if priorities is None:  # a summary without its priorities section: every row's status
        relaxed = int((summary.get("solver_status") or {}).get(RELAXED, 0))
    else:  # the periods whose command was sent (the last state's never is)
        relaxed = 0 if detail is None else int(detail["steps"])
    return {"grasp_held": relaxed == 0, "relaxed_steps": relaxed, "relaxed": detail}


def _too_close(outcome: dict[str, Any]) -> str:
    near = outcome.get("too_close") or {}
    shown = ", ".join(f"{name} {d:.3g} m" if d is not None else name for name, d in near.items())
    return f"did not keep the safety distance ({shown})"


def _grasp_problem(outcome: dict[str, Any]) -> str:
    worst = outcome.get("relaxed") or {}
    detail = f"; level {worst['level']} residual up to {worst['residual']:.3g}" if "residual" in worst else ""
    return f"did not hold the grasp (level 0 relaxed in {outcome.get('relaxed_steps', 0)} steps{detail})"


def _torques(summary: Summary) -> dict[str, Any]:
    margins = summary.get("torque_margins")
    if margins is None or not margins.get("payload"):
        return {"torques_held": None}
    over = {
        name: joint
        for name, joint in (margins.get("joints") or {}).items()
        if joint["margin"] < 0.0 and joint.get("unloaded_margin", 0.0) >= 0.0
    }
    return {"torques_held": not over, "overloaded": over, "payload": margins.get("payload")}


def _torque_problem(outcome: dict[str, Any]) -> str:
    shown = ", ".join(
        f"{name} {_above(joint['peak'], joint['limit'])} N·m at t = {joint['time']:g} s"
        for name, joint in (outcome.get("overloaded") or {}).items()
    )
    return f"overloaded its joints (static torque with a {outcome.get('payload', 0):g} kg payload: {shown})"


def _stress(summary: Summary) -> dict[str, Any]:
    stress = summary.get("stress")
    broken = overstressed(stress)
    return {"within_stress": None if stress is None else not broken, "overstressed": broken}


def _stress_problem(outcome: dict[str, Any]) -> str:
    broken = outcome.get("overstressed") or {}
    shown = ", ".join(
        f"{name.removeprefix('max_').replace('_', ' ')} {what}" for name, what in broken.items()
    )
    return f"overstressed the object ({shown})"


CHECKS: list[Check] = [
    Check(
        "tracked",
        _tracking,
        lambda outcome: f"did not track (final |e|: {_untracked_rows(outcome)})",
        "tracked",
    ),
    Check(
        "respected",
        _limits,
        lambda outcome: (
            "broke its limits (" + ", ".join(k.replace("_", " ") for k in outcome.get("broken", [])) + ")"
        ),
        "position and speed limits respected",
    ),
    Check("collision_free", _collisions, _too_close, "safety distance kept"),
    Check("within_stress", _stress, _stress_problem, "stress limits kept"),
    Check("grasp_held", _grasp, _grasp_problem, "grasp held"),
    Check("torques_held", _torques, _torque_problem, "joint torques within limits"),
]
"""The checks of :func:`verdict`, in the order the line names them."""


def verdict(summary: Summary, checks: list[Check] | None = None) -> dict[str, Any]:
    """``completed``, each check's field (``tracked``, ``respected``, ``collision_free``,
    ``within_stress``, ``grasp_held``: True, False or None where it does not apply) with its
    details (``untracked``: label → final |e|, ``tolerance``, ``broken``: kinds of limit broken,
    ...), ``exit_status`` (0, 1, 3 or 130) and ``line``, the one-line verdict (:func:`format_verdict`)."""
    completed = summary.get("status") == "completed"
    outcome: dict[str, Any] = {"completed": completed}
    used = CHECKS if checks is None else checks
    for check in used:
        outcome.update(check.evaluate(summary))
    failed = any(outcome.get(check.name) is False for check in used)
    if summary.get("status") == "interrupted":
        outcome["exit_status"] = EXIT_INTERRUPTED
    elif not completed:
        outcome["exit_status"] = EXIT_STOPPED
    else:
        outcome["exit_status"] = EXIT_NOT_HONEST if failed else EXIT_SUCCESS
    outcome["line"] = format_verdict(outcome, checks)
    return outcome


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
                what = f"{_shown_above(worst['value'], worst['limit'])} {unit} > limit {worst['limit']:.3g}"
            parts.append(
                f"{side} {what} ({worst['where']}, t = {worst['t']:.3g} s; {worst['steps']} "
                f"period{'' if worst['steps'] == 1 else 's'} from "
                f"t = {worst['first_exceeded']:.3g} s)"
            )
        applied = report.get("applied")
        held = applied is None or applied["steps"] == 0
        saturated = (
            ""
            if kind in HARD_KINDS
            else (
                " (saturated by the actuators)"
                if held
                else " (not saturated: this plant applied it; the robot's velocity loop would ramp it)"
            )
        )
        lines.append(f"{kind.replace('_', ' ')}{saturated}: " + "; ".join(parts))
    return lines


def _above(value: float, limit: float) -> str:
    """``value > limit`` with as many digits as it takes to show the difference (never 0.01 > 0.01)."""
    return f"{_shown_above(value, limit)} > {limit:g}"


def _shown_above(value: float, limit: float) -> str:
    """``value`` (> limit) to 3 significant digits, or as many more as it takes to show it above."""
    for digits in range(3, 18):
        shown, bound = f"{value:.{digits}g}", f"{limit:.{digits}g}"
        if float(shown) > float(bound) or digits == 17:
            return shown
    raise AssertionError("unreachable")  # pragma: no cover


def _untracked_rows(outcome: dict[str, Any]) -> str:
    return ", ".join(
        f"{label} {_above(value, outcome['tolerance'][label])}" if value is not None else f"{label} undefined"
        for label, value in outcome["untracked"].items()
    )


WARNED_APART = ("tracked", "respected", "collision_free")
"""The checks whose failure has a warning of its own (:func:`tracking_warning`, :func:`limit_warnings`,
the collision line of the command line); :func:`check_warnings` words the others."""


def check_warnings(outcome: dict[str, Any], checks: list[Check] | None = None) -> list[str]:
    """The warning line of each failed check not in :data:`WARNED_APART` (its problem, as the verdict
    words it), e.g. ``overstressed the object (grasp shear 0.111 m > 0.05 m)``."""
    used = CHECKS if checks is None else checks
    return [
        check.problem(outcome)
        for check in used
        if check.name not in WARNED_APART and outcome.get(check.name) is False
    ]


def tracking_warning(outcome: dict[str, Any]) -> str | None:
    """The warning line of a completed run that did not track (None if it tracked or stopped):
    ``did not track: final |e| z 0.0103 > 0.01 (tolerance: 1 cm, 0.05 rad)``."""
    if not outcome["completed"] or outcome["tracked"]:
        return None
    return f"did not track: final |e| {_untracked_rows(outcome)} (tolerances: 0.01 m, 0.05 rad)"


def format_verdict(outcome: dict[str, Any], checks: list[Check] | None = None) -> str:
    """One line: ``verdict: ok (completed, tracked, …; exit status 0)`` or what went wrong, each
    failed check of ``checks`` (default :data:`CHECKS`) in order, from the fields of ``outcome``
    (:func:`verdict`; a check whose field is missing is not named)."""
    if not outcome["completed"]:
        return f"verdict: did not complete (exit status {outcome['exit_status']})"
    used = CHECKS if checks is None else checks
    problems = [check.problem(outcome) for check in used if outcome.get(check.name) is False]
    if not problems:
        passed = [check.passed for check in used if outcome.get(check.name) is True]
        return f"verdict: ok (completed, {', '.join(passed)}; exit status {outcome['exit_status']})"
    return f"verdict: completed but {' and '.join(problems)} (exit status {outcome['exit_status']})"
