"""What a run asked of the robot's limits and what the robot did: the ``limits`` section of a summary.

For each kind of limit (:data:`KINDS`) the report compares, over the K − 1 periods of a run
(row k: the period from t_k to t_k+1; the last row's command was never sent), two things:

* **commanded**: what the controller asked, v_c(k) (``result.v_command``): the joint positions
  its command would reach, q(k) + T0 q̇_c(k); its speeds; its accelerations (v_c(k) − v(k−1))/T0
  from the velocity v(k−1) actually applied before (v(−1) = 0);
* **applied**: what the robot did, v(k) (``result.v``) and the joint positions q(k) of every
  recorded state; accelerations (v(k) − v(k−1))/T0.

Each side gives the worst value against its limit: ``value`` (a joint angle [rad], or a speed
or acceleration magnitude), the ``limit`` it is held to (the bound nearest a joint angle),
``excess`` = value − limit for speeds and accelerations, the distance past the nearer bound for
positions (negative: the smallest margin left), ``where`` (the joint, wheel or platform
component) and ``t`` [s]; then ``first_exceeded`` [s] (None if never) and ``steps`` (how many
periods exceeded it by more than :data:`EXCEED_TOLERANCE`; for an acceleration, periods whose
change of speed exceeded a·T0 by more than it). A kind is ``respected`` when neither
side exceeded it. The report's ``respected`` considers only :data:`HARD_KINDS`: a commanded
acceleration beyond the motors' is saturated by them (reported, warned about), while a position
or speed limit exceeded means the run asked what the robot cannot do, or did what it must not.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["EXCEED_TOLERANCE", "HARD_KINDS", "KINDS", "UNITS", "limits_report"]

KINDS = (
    "joint_position",
    "joint_speed",
    "wheel_speed",
    "platform_speed",
    "joint_acceleration",
    "wheel_acceleration",
)
"""The kinds of limit a report covers."""

HARD_KINDS = KINDS[:4]
"""The kinds whose excess makes a run not respect its limits (the accelerations are saturated)."""

UNITS = {
    "joint_position": "rad",
    "joint_speed": "rad/s",
    "wheel_speed": "rad/s",
    "platform_speed": "m/s or rad/s",
    "joint_acceleration": "rad/s²",
    "wheel_acceleration": "rad/s²",
}
"""The unit of each kind's values (a prismatic joint's: m, m/s, m/s²)."""

EXCEED_TOLERANCE = 1e-9
"""A value exceeds its limit when it passes it by more than this (in the kind's unit)."""

_PLATFORM = ("u_l", "u_m", "omega")
_WHEELS = ("front_left", "front_right", "rear_left", "rear_right")


def limits_report(result: Any) -> dict[str, Any]:
    """The ``limits`` section of :meth:`dualmm.results.result.Result.summary` (module docstring).

    Args:
        result: a :class:`~dualmm.results.result.Result` (uses ``t``, ``v``, ``joints``, ``limits``,
            ``parameters["period"]`` and ``extras["v_command"]`` when the plant recorded it).

    Returns:
        ``{"respected": bool, "tolerance": EXCEED_TOLERANCE, KIND: {...} for KIND in KINDS}``;
        a kind the robot does not have (no wheels, no acceleration limit) has ``limited`` False,
        None for both sides and ``respected`` True.
    """
    limits = result.limits or {}
    t = np.asarray(result.t, dtype=np.float64)
    periods = max(0, len(t) - 1)
    v = np.asarray(result.v, dtype=np.float64)[:periods]
    v_command = np.asarray(result.extras.get("v_command", result.v), dtype=np.float64)[:periods]
    joints = np.asarray(result.joints, dtype=np.float64)
    period = float(result.parameters.get("period", t[1] - t[0] if len(t) > 1 else 1.0))
    names = list(limits.get("joint_names", [f"joint{i}" for i in range(v.shape[1] - 3)]))
    n_joints = len(names)
    previous = np.vstack([np.zeros((1, v.shape[1])), v[:-1]]) if periods else v

    report: dict[str, Any] = {"tolerance": EXCEED_TOLERANCE}
    lower = limit_values(limits.get("lower"), -np.inf, n_joints)
    upper = limit_values(limits.get("upper"), np.inf, n_joints)
    report["joint_position"] = _kind(
        "joint_position",
        names,
        t,
        commanded=_position_excess(joints[:periods] + period * v_command[:, 3:], lower, upper),
        applied=_position_excess(joints, lower, upper),
    )
    max_speed = limit_values(limits.get("max_speed"), np.inf, n_joints)
    report["joint_speed"] = _kind(
        "joint_speed", names, t, _speed(v_command[:, 3:], max_speed), _speed(v[:, 3:], max_speed)
    )
    wheel_matrix = limits.get("wheel_matrix")
    wheel_limit = limits.get("max_wheel_speed")
    wheel_limits = np.full(4, np.inf if wheel_limit is None else float(wheel_limit))
    wheels_of = None if wheel_matrix is None else np.asarray(wheel_matrix, dtype=np.float64)
    if wheel_limit is None:
        report["wheel_speed"] = _not_limited("wheel_speed")
    else:
        applied_wheels = np.asarray(result.wheels, dtype=np.float64)[:periods]
        commanded_wheels = applied_wheels if wheels_of is None else v_command[:, :3] @ wheels_of.T
        report["wheel_speed"] = _kind(
            "wheel_speed",
            list(_WHEELS),
            t,
            _speed(commanded_wheels, wheel_limits),
            _speed(applied_wheels, wheel_limits),
        )
    platform = limit_values(limits.get("platform_speed"), np.inf, 3)
    report["platform_speed"] = _kind(
        "platform_speed", list(_PLATFORM), t, _speed(v_command[:, :3], platform), _speed(v[:, :3], platform)
    )
    acceleration = limit_values(limits.get("joint_acceleration"), np.inf, n_joints)
    if not np.any(np.isfinite(acceleration)):
        report["joint_acceleration"] = _not_limited("joint_acceleration")
    else:
        report["joint_acceleration"] = _kind(
            "joint_acceleration",
            names,
            t,
            _speed((v_command[:, 3:] - previous[:, 3:]) / period, acceleration),
            _speed((v[:, 3:] - previous[:, 3:]) / period, acceleration),
            EXCEED_TOLERANCE / period,  # a change of speed 1e-9 beyond a·T0
        )
    wheel_acceleration = limits.get("wheel_acceleration")
    if wheel_acceleration is None or wheels_of is None:
        report["wheel_acceleration"] = _not_limited("wheel_acceleration")
    else:
        limit = np.full(4, float(wheel_acceleration))
        report["wheel_acceleration"] = _kind(
            "wheel_acceleration",
            list(_WHEELS),
            t,
            _speed((v_command[:, :3] - previous[:, :3]) @ wheels_of.T / period, limit),
            _speed((v[:, :3] - previous[:, :3]) @ wheels_of.T / period, limit),
            EXCEED_TOLERANCE / period,
        )
    report["respected"] = all(report[kind]["respected"] for kind in HARD_KINDS)
    return {"respected": report.pop("respected"), **report}


# (value, limit, excess) arrays, each (rows, n): what one side of one kind compares
_Comparison = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]


def _speed(values: npt.NDArray[np.float64], limit: npt.NDArray[np.float64]) -> _Comparison:
    magnitude = np.abs(values)
    limits = np.broadcast_to(limit, magnitude.shape)
    return magnitude, limits, magnitude - limits


def _position_excess(
    angles: npt.NDArray[np.float64], lower: npt.NDArray[np.float64], upper: npt.NDArray[np.float64]
) -> _Comparison:
    """Each angle, the bound it is nearer to (or past), and its distance past that bound."""
    above, below = angles - upper, lower - angles
    nearer_upper = above >= below
    excess = np.where(nearer_upper, above, below)
    excess = np.where(np.isnan(excess), -np.inf, excess)  # a continuous joint (inf − inf)
    return angles, np.where(nearer_upper, upper, lower), excess


def _kind(
    kind: str,
    where: list[str],
    t: npt.NDArray[np.float64],
    commanded: _Comparison,
    applied: _Comparison,
    tolerance: float = EXCEED_TOLERANCE,
) -> dict[str, Any]:
    sides = {
        "commanded": _side(where, t, *commanded, tolerance),
        "applied": _side(where, t, *applied, tolerance),
    }
    return {
        "limited": True,
        "unit": UNITS[kind],
        **sides,
        "respected": all(side is None or side["steps"] == 0 for side in sides.values()),
    }


def _side(
    where: list[str],
    t: npt.NDArray[np.float64],
    value: npt.NDArray[np.float64],
    limit: npt.NDArray[np.float64],
    excess: npt.NDArray[np.float64],
    tolerance: float,
) -> dict[str, Any] | None:
    finite = np.isfinite(limit) & np.isfinite(excess)
    if value.size == 0 or not np.any(finite):
        return None
    excess = np.where(finite, excess, -np.inf)
    row, column = np.unravel_index(int(np.argmax(excess)), excess.shape)
    exceeded = np.any(excess > tolerance, axis=1)
    rows_exceeded = np.flatnonzero(exceeded)
    return {
        "value": float(value[row, column]),
        "limit": float(limit[row, column]),
        "excess": float(excess[row, column]),
        "where": where[column] if column < len(where) else str(column),
        "t": float(t[row]),
        "first_exceeded": float(t[rows_exceeded[0]]) if rows_exceeded.size else None,
        "steps": int(rows_exceeded.size),
    }


def _not_limited(kind: str) -> dict[str, Any]:
    return {"limited": False, "unit": UNITS[kind], "commanded": None, "applied": None, "respected": True}


def limit_values(values: Any, fill: float, size: int = 0) -> npt.NDArray[np.float64]:
    """A float array of recorded limits ``values`` (None entries, an infinite limit after JSON,
    become ``fill``; None or a scalar gives ``size`` copies)."""
    if values is None:
        return np.full(size, fill)
    if isinstance(values, (int, float)):
        return np.full(size, float(values))
    return np.array([fill if x is None else x for x in values], dtype=np.float64)
