"""Reading a ``result.npz`` back without trusting it: its metadata, series and extras checked against
what :class:`~dualmm.results.result.Result` writes (the archive itself through
:mod:`dualmm.results._npz`), each refusal a :class:`~dualmm.errors.ResultFileError` naming the
file, the entry, what it holds and what was expected.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..errors import ResultFileError

__all__ = [
    "ARRAYS",
    "FORMAT",
    "RESERVED_NAMES",
    "STATUSES",
    "check_limits",
    "check_task",
    "read_extras",
    "read_metadata",
    "read_series",
]

ARRAYS = ("t", "q", "v", "h", "hd", "e", "wheels", "joints", "solver_status")
"""Names of the time series of a :class:`~dualmm.results.result.Result`, all with K rows."""

FORMAT = "dualmm.result/3"
"""The format written by :meth:`~dualmm.results.result.Result.save`."""

_READABLE_FORMATS = ("dualmm.result/1", "dualmm.result/2", FORMAT)

STATUSES = {
    "completed": "the run went to the end of its duration",
    "stopped": "a step failed (singular task, infeasible problem, non-finite state); see reason",
    "interrupted": "stopped by the user (Ctrl-C, KeyboardInterrupt) after the recorded steps",
}
"""Every run status, with its meaning."""

RESERVED_NAMES = frozenset({*ARRAYS, "metadata", "allow_pickle"})
"""Names an extra series may not have (the standard series' and the metadata's keys)."""


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_finite_number(value: Any) -> bool:
    return _is_number(value) and math.isfinite(value)


def _is_text_list(value: Any, length: int | None = None) -> bool:
    return (
        isinstance(value, list)
        and all(isinstance(item, str) for item in value)
        and (length is None or len(value) == length)
    )


def _is_number_list(value: Any, length: int | None = None, finite: bool = True) -> bool:
    test = _is_finite_number if finite else _is_number
    return (
        isinstance(value, list) and all(test(x) for x in value) and (length is None or len(value) == length)
    )


def _refuse(path: Path, where: str, value: Any, expected: str) -> ResultFileError:
    shown = repr(value)
    shown = shown if len(shown) <= 80 else shown[:77] + "..."
    return ResultFileError(f"{path}: field {where!r} of the result must be {expected}; got {shown}")


_PARAMETER_FIELDS: dict[str, tuple[Any, str]] = {
    "period": (lambda v: _is_finite_number(v) and v > 0, "a finite number > 0 [s]"),
    "duration": (lambda v: _is_finite_number(v) and v >= 0, "a finite number ≥ 0 [s]"),
    "gains": (lambda v: v is None or _is_number_list(v), "a list of numbers or null"),
    "solver": (lambda v: v is None or isinstance(v, str), "a solver name or null"),
    "angles": (lambda v: v is None or isinstance(v, str), "an angle convention name or null"),
    "integrator": (lambda v: isinstance(v, str), "an integrator name"),
    "trajectory": (
        lambda v: isinstance(v, dict) and isinstance(v.get("name", ""), str),
        "an object with a name",
    ),
    "robot": (lambda v: isinstance(v, dict), "an object"),
    "perturbations": (lambda v: isinstance(v, dict), "an object"),
    "q0": (lambda v: _is_number_list(v), "a list of finite numbers"),
    "task": (lambda v: isinstance(v, dict), "an object"),
    "controller": (lambda v: isinstance(v, str), "a text"),
    "plant": (lambda v: isinstance(v, str), "a text"),
    "limits": (lambda v: _is_text_list(v), "a list of texts"),
}
"""Types of the ``parameters`` fields a result may have (all optional: a Result built by hand
may have none)."""

_ROBOT_FIELDS: dict[str, tuple[Any, str]] = {
    "name": (lambda v: isinstance(v, str), "a name"),
    "urdf": (lambda v: isinstance(v, str), "a URDF path (text)"),
    "tools": (lambda v: _is_text_list(v, 2), "a list of 2 frame names"),
}


def read_metadata(path: Path, array: npt.NDArray[Any]) -> dict[str, Any]:
    """The metadata member, parsed and checked (``limits`` are checked by :func:`_check_limits`)."""
    if array.shape != () or array.dtype.kind != "U":
        raise _refuse(
            path, "metadata", f"an array of shape {array.shape} and dtype {array.dtype}", "a JSON text"
        )
    try:
        metadata = json.loads(str(array))
    except (ValueError, RecursionError) as exc:
        raise ResultFileError(f"{path}: the result's metadata is not valid JSON: {exc}") from exc
    if not isinstance(metadata, dict):
        raise _refuse(path, "metadata", metadata, "a JSON object")
    if metadata.get("format") not in _READABLE_FORMATS:
        raise ResultFileError(
            f"{path}: unknown result format {metadata.get('format')!r}; expected one of {_READABLE_FORMATS}"
        )
    checks: dict[str, tuple[Any, str]] = {
        "parameters": (lambda v: isinstance(v, dict), "an object"),
        "limits": (lambda v: isinstance(v, dict), "an object"),
        "status": (lambda v: isinstance(v, str) and v in STATUSES, f"one of {', '.join(STATUSES)}"),
        "reason": (lambda v: isinstance(v, str), "a text"),
        "wall_time": (lambda v: _is_finite_number(v) and v >= 0, "a finite number ≥ 0 [s]"),
        "extras": (
            lambda v: _is_text_list(v) and not set(v) & RESERVED_NAMES,
            "a list of series names other than the standard ones",
        ),
    }
    defaults = {
        "parameters": {},
        "limits": {},
        "status": "completed",
        "reason": "",
        "wall_time": 0.0,
        "extras": [],  # version 1: none
    }
    for name, (test, expected) in checks.items():
        metadata.setdefault(name, defaults[name])
        if not test(metadata[name]):
            raise _refuse(path, name, metadata[name], expected)
    parameters = metadata["parameters"]
    for name, (test, expected) in _PARAMETER_FIELDS.items():
        if name in parameters and not test(parameters[name]):
            raise _refuse(path, f"parameters.{name}", parameters[name], expected)
    for name, (test, expected) in _ROBOT_FIELDS.items():
        robot = parameters.get("robot", {})
        if name in robot and not test(robot[name]):
            raise _refuse(path, f"parameters.robot.{name}", robot[name], expected)
    return metadata


def check_limits(path: Path, limits: dict[str, Any], nv: int) -> None:
    """Check the ``limits`` fields against nv, in place turning null limits (files written before
    ±inf were kept) into ±inf."""
    joints = nv - 3
    if "joint_names" in limits and not _is_text_list(limits["joint_names"], joints):
        raise _refuse(path, "limits.joint_names", limits["joint_names"], f"a list of {joints} joint names")
    for name, fill, length in (
        ("lower", -math.inf, joints),
        ("upper", math.inf, joints),
        ("max_speed", math.inf, joints),
        ("platform_speed", math.inf, 3),
    ):
        if name not in limits:
            continue
        values = limits[name]
        if isinstance(values, list):
            values = [fill if x is None else x for x in values]
        if not _is_number_list(values, length, finite=False) or any(math.isnan(x) for x in values):
            raise _refuse(path, f"limits.{name}", limits[name], f"a list of {length} numbers (±inf allowed)")
        limits[name] = [float(x) for x in values]
    wheel = limits.get("max_wheel_speed")
    if wheel is not None and not (_is_number(wheel) and wheel > 0):
        raise _refuse(path, "limits.max_wheel_speed", wheel, "a number > 0 or null")


def check_task(path: Path, parameters: dict[str, Any], dim: int) -> None:
    """Check ``parameters["task"]`` (version 2; absent in version 1: the formation) against the
    width ``dim`` of h: a name, ``dim`` labels and units, distinct angle rows in [0, dim)."""
    task = parameters.get("task")
    if task is None:
        return
    if not isinstance(task.get("name", ""), str):
        raise _refuse(path, "parameters.task.name", task["name"], "a task name")
    for name in ("labels", "units"):
        if name in task and not _is_text_list(task[name], dim):
            raise _refuse(
                path, f"parameters.task.{name}", task[name], f"a list of {dim} texts (h has {dim} rows)"
            )
    rows = task.get("angle_rows", [])
    if not (
        isinstance(rows, list)
        and all(isinstance(row, int) and not isinstance(row, bool) and 0 <= row < dim for row in rows)
        and len(set(rows)) == len(rows)
    ):
        raise _refuse(path, "parameters.task.angle_rows", rows, f"a list of distinct rows in [0, {dim})")
    levels = task.get("levels")
    if levels is not None and not (
        isinstance(levels, list)
        and all(isinstance(level, list) and level for level in levels)
        and sorted(row for level in levels for row in level if isinstance(row, int)) == list(range(dim))
    ):
        raise _refuse(
            path, "parameters.task.levels", levels, f"null or lists of rows splitting [0, {dim}), each once"
        )


def read_extras(
    path: Path, names: list[str], members: dict[str, npt.NDArray[Any]], rows: int
) -> dict[str, npt.NDArray[Any]]:
    """The extra series the metadata names, each present, of numbers (or text), with K rows."""
    extras = {}
    for name in names:
        if name not in members:
            raise ResultFileError(
                f"{path}: the metadata names an extra series {name!r} the file does not hold"
            )
        array = members[name]
        if array.dtype.kind not in "biufU":
            raise _refuse(
                path, f"extras.{name}", f"an array of dtype {array.dtype}", "an array of numbers or text"
            )
        if array.ndim == 0 or array.shape[0] != rows:
            raise _refuse(path, f"extras.{name}", f"an array of shape {array.shape}", f"{rows} rows (K, ...)")
        extras[name] = array
    return extras


def read_series(path: Path, arrays: dict[str, npt.NDArray[Any]]) -> dict[str, Any]:
    """The time series, checked: float (text for solver_status), K rows each, consistent widths,
    finite, times non-decreasing."""
    checked: dict[str, Any] = {}
    for name, array in arrays.items():
        kind = "U" if name == "solver_status" else "f"
        if array.dtype.kind != kind:
            expected = "text" if kind == "U" else "floats"
            raise _refuse(path, name, f"an array of dtype {array.dtype}", f"an array of {expected}")
        checked[name] = array if kind == "U" else array.astype(np.float64, copy=False)
    rows = checked["t"].shape[0] if checked["t"].ndim == 1 else -1
    v = checked["v"]
    nv = v.shape[1] if v.ndim == 2 else -1
    h = checked["h"]
    task_dim = h.shape[1] if h.ndim == 2 else -1
    q = checked["q"]
    nq = q.shape[1] if q.ndim == 2 else -1
    expected_shapes = {
        "t": (rows,),
        "q": (rows, nq),
        "v": (rows, nv),
        "h": (rows, task_dim),
        "hd": (rows, task_dim),
        "e": (rows, task_dim),
        "wheels": (rows, 4),
        "joints": (rows, nv - 3),
        "solver_status": (rows,),
    }
    if rows < 0 or nv < 3 or nq < 1 or task_dim < 1:
        raise ResultFileError(
            f"{path}: the result's series have inconsistent shapes: t {checked['t'].shape}, "
            f"q {q.shape}, v {v.shape}, h {h.shape}"
        )
    for name, shape in expected_shapes.items():
        if checked[name].shape != shape:
            raise _refuse(
                path, name, f"an array of shape {checked[name].shape}", f"an array of shape {shape}"
            )
        if name != "solver_status" and not np.all(np.isfinite(checked[name])):
            raise _refuse(path, name, "an array with NaN or inf entries", "finite")
    if rows > 1 and np.any(np.diff(checked["t"]) < 0.0):
        raise _refuse(path, "t", "times that decrease", "non-decreasing times")
    return checked
