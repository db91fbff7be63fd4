"""The record of a closed-loop run: its time series, its parameters, and a summary of them.

Row k of every array is the instant t_k = k·T0: the configuration q(k), the task value h(k) it
has (the formation by default), the desired hd(k), the error e(k) = wrap(hd(k) − h(k)), and the
velocity v(k) applied from t_k to t_k+1 (the last row's v is the command computed at the last
state, not applied). Plants and tasks may add series of their own (``extras``).

File format (``result.npz``, no pickle): the arrays of :data:`ARRAYS` and of ``extras`` under
their own names, and a JSON ``metadata`` entry. Version 2 (:data:`FORMAT`) added ``extras`` and
the task's rows in ``parameters["task"]``; version 1 files (formation runs) load unchanged.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.atomic import atomic_open, output_errors, write_text
from ..core.run_limits import available_memory
from ..errors import InvalidParameterError, ResultFileError
from ..plants.internal_peaks import internal_peaks
from ..tasks.formation_task import FORMATION_ANGLE_ROWS, FORMATION_LABELS, FORMATION_UNITS
from ._npz import UnsafeArchive, read_npz
from .grasp import TOOL_RELATIVE_POSE, grasp_stress
from .limits_report import limit_values, limits_report
from .verdict import verdict

__all__ = ["ARRAYS", "FORMAT", "RESULT_MAX_BYTES", "STATUSES", "Result"]

ARRAYS = ("t", "q", "v", "h", "hd", "e", "wheels", "joints", "solver_status")
"""Names of the time series of a :class:`Result`, all with K rows."""

FORMAT = "dualmm.results.result/2"
"""The format written by :meth:`Result.save`."""

_READABLE_FORMATS = ("dualmm.results.result/1", FORMAT)

STATUSES = {
    "completed": "the run went to the end of its duration",
    "stopped": "a step failed (singular task, infeasible problem, non-finite state); see reason",
    "interrupted": "stopped by the user (Ctrl-C, KeyboardInterrupt) after the recorded steps",
}
"""Every run status, with its meaning."""

_RESERVED_NAMES = frozenset({*ARRAYS, "metadata", "allow_pickle"})
"""Names an extra series may not have (the standard series' and the metadata's keys)."""

_FORMATION_TASK = {
    "name": "FormationTask",
    "labels": list(FORMATION_LABELS),
    "units": list(FORMATION_UNITS),
    "angle_rows": list(FORMATION_ANGLE_ROWS),
}

RESULT_MAX_BYTES = 2**31
"""Default cap [bytes] on the uncompressed arrays of a result file :meth:`Result.load` reads
(2 GiB: about 4.5 million rows of the bundled youBot, 62 hours at T0 = 0.05 s). A file declaring
more is refused before anything is decompressed; pass ``max_bytes`` to read a larger one."""


@dataclass
class Result:
    """Time series and parameters of a simulation run (K rows, K − 1 integration steps).

    Attributes:
        t: (K,) times [s].
        q: (K, nq) configurations.
        v: (K, nv) velocities [u_l, u_m, ω, q̇...] applied, in the platform frame (Eq. (5)).
        h: (K, dim) task values (true, without measurement noise), e.g. the formation
            [m, m, m, m, rad, rad]; the rows are named in ``parameters["task"]``.
        hd: (K, dim) desired task values.
        e: (K, dim) tracking error wrap(hd − h).
        wheels: (K, 4) mecanum wheel speeds [rad/s] (FL, FR, RL, RR); zeros for a robot
            without a mecanum base.
        joints: (K, nv − 3) joint angles [rad] of every one-DOF joint, in the order of v[3:].
        solver_status: (K,) the solver's status at each step (``dualmm.solvers.STATUSES``;
            ``"halted"`` where a stopped run stopped).
        parameters: the run's settings: period, gains, solver, angles, integrator, trajectory,
            robot, perturbations, q0, and ``task`` (its name, ``labels``, ``units``,
            ``angle_rows``), JSON-serialisable.
        limits: joint names, lower/upper limits [rad], speed limits [rad/s], wheel-speed limit
            [rad/s] (None without a mecanum base), platform speed limits: what
            :meth:`summary` measures margins against.
        status: one of :data:`STATUSES`: ``"completed"``, ``"stopped"`` (a solve failed or the
            state left the finite) or ``"interrupted"`` (Ctrl-C).
        reason: why a stopped or interrupted run ended ("" when completed).
        wall_time: seconds the run took.
        extras: further (K, ·) time series by name, from the plant or the task (e.g. an internal
            force); empty by default.
    """

    t: npt.NDArray[np.float64]
    q: npt.NDArray[np.float64]
    v: npt.NDArray[np.float64]
    h: npt.NDArray[np.float64]
    hd: npt.NDArray[np.float64]
    e: npt.NDArray[np.float64]
    wheels: npt.NDArray[np.float64]
    joints: npt.NDArray[np.float64]
    solver_status: npt.NDArray[np.str_]
    parameters: dict[str, Any] = field(default_factory=dict)
    limits: dict[str, Any] = field(default_factory=dict)
    status: str = "completed"
    reason: str = ""
    wall_time: float = 0.0
    extras: dict[str, npt.NDArray[Any]] = field(default_factory=dict)

    @property
    def task(self) -> dict[str, Any]:
        """The task's name, ``labels``, ``units`` and ``angle_rows`` (the formation's for a
        version-1 file)."""
        return dict(self.parameters.get("task") or _FORMATION_TASK)

    @property
    def v_command(self) -> npt.NDArray[np.float64]:
        """(K, nv) the commanded velocities: ``extras["v_command"]`` when the plant recorded them
        (:class:`~dualmm.plants.ActuatedPlant`), else ``v`` (a plant that applies its command)."""
        return np.asarray(self.extras.get("v_command", self.v))

    @property
    def labels(self) -> tuple[str, ...]:
        """The names of the rows of h, hd and e."""
        return tuple(self.task["labels"])

    @property
    def steps(self) -> int:
        """Number of integration steps, K − 1 (0 for an empty run)."""
        return max(0, len(self.t) - 1)

    @property
    def completed(self) -> bool:
        """True if the run went to the end of its duration."""
        return self.status == "completed"

    # -- files ----------------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write the record to an ``.npz`` file (arrays + JSON metadata, no pickle); returns it.

        The file is replaced atomically (:func:`dualmm.core.atomic.atomic_open`): a failure leaves
        the previous file at ``path`` as it was. Infinite limits are stored as ±inf.

        Raises:
            InvalidParameterError: an extra series named like a standard one or ``metadata``.
            OutputError: the file cannot be written (disk full, no permission, ...).
        """
        path = Path(path)
        clashes = sorted(set(self.extras) & _RESERVED_NAMES)
        if clashes:
            raise InvalidParameterError(f"extras may not be named {clashes}: those names are taken")
        with output_errors(path.parent):
            path.parent.mkdir(parents=True, exist_ok=True)
        metadata = {
            "format": FORMAT,
            "extras": sorted(self.extras),
            "parameters": self.parameters,
            "limits": self.limits,
            "status": self.status,
            "reason": self.reason,
            "wall_time": self.wall_time,
        }
        arrays = {name: np.asarray(getattr(self, name)) for name in ARRAYS}
        arrays.update({name: np.asarray(value) for name, value in self.extras.items()})
        with atomic_open(path, "wb") as stream:
            metadata_array = np.array(json.dumps(_jsonable(metadata, finite_only=False)))
            # allow_pickle: numpy's default, named so that **arrays is not matched to it
            np.savez_compressed(stream, allow_pickle=True, metadata=metadata_array, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path, max_bytes: int = RESULT_MAX_BYTES) -> Result:
        """Read a record written by :meth:`save`, checking every field against the schema.

        Only a regular file is read (a FIFO or a device is refused without being opened for
        reading), its arrays' declared sizes are capped at ``max_bytes`` (and at the memory
        available) before anything is decompressed, and every metadata field and array is
        checked: types, shapes (K rows everywhere), finiteness, statuses.

        Args:
            path: the ``.npz`` file.
            max_bytes: cap on the uncompressed size of its arrays [bytes]
                (:data:`RESULT_MAX_BYTES`).

        Raises:
            ResultFileError: the file is missing, is not a dualmm result, is over the cap, or
                has a field of the wrong type or shape (the message names it).
        """
        path = Path(path)
        memory = available_memory()
        cap = int(max_bytes if memory is None else min(max_bytes, memory))
        try:
            members = read_npz(path, cap)
        except FileNotFoundError as exc:
            raise ResultFileError(f"no result file {path}") from exc
        except (UnsafeArchive, OSError) as exc:
            raise ResultFileError(
                f"{path} is not a dualmm result file (.npz from Result.save): {exc}"
            ) from exc
        missing = [name for name in ("metadata", *ARRAYS) if name not in members]
        if missing:
            raise ResultFileError(
                f"{path} is not a dualmm result file (.npz from Result.save): no {', '.join(missing)}"
            )
        metadata = _metadata(path, members["metadata"])
        arrays = _series(path, {name: members[name] for name in ARRAYS})
        _check_limits(path, metadata["limits"], arrays["v"].shape[1])
        _check_task(path, metadata["parameters"], arrays["h"].shape[1])
        extras = _extras(path, metadata["extras"], members, arrays["t"].shape[0])
        names = {f.name for f in fields(cls)} - {"extras"}
        return cls(**arrays, **{k: v for k, v in metadata.items() if k in names}, extras=extras)

    # -- summary --------------------------------------------------------------------------------

    def summary(self) -> dict[str, Any]:
        """Final and largest errors, largest speeds and limit margins of the run (JSON-ready).

        Keys: ``status``, ``reason``, ``steps``, ``duration`` [s], ``wall_time`` [s],
        ``steps_per_second``; ``solver_status`` (steps per solver status); ``final_error``
        and ``max_error`` (|e| per task row, by the task's labels: x, y, z, d [m], theta, phi
        [rad] for the formation);
        ``max_speed`` (|u_l|, |u_m| [m/s], |ω| [rad/s], each joint [rad/s], ``wheel``
        [rad/s]); ``margin`` — the smallest distance to each limit over the run, negative when
        it was broken: ``joint_position`` [rad] and ``joint_speed`` [rad/s] per joint,
        ``wheel_speed`` [rad/s] (None without wheels), ``platform_speed`` (u_l, u_m, ω);
        ``limits`` — per kind of limit the worst commanded and applied value against it, when
        it was first exceeded and for how many periods, and ``respected``
        (:func:`dualmm.results.limits_report.limits_report`); ``verdict`` — ``completed``, ``tracked``,
        ``respected``, ``exit_status`` (:func:`dualmm.results.verdict.verdict`);
        ``grasp_stress`` — the largest drift of the tools' relative pose from the start
        (:func:`dualmm.results.grasp.grasp_stress`: translation ``along`` and ``across`` the segment [m],
        ``rotation``, ``twist``, ``bending`` [rad]; None for a record without
        ``extras["tool_relative_pose"]``);
        ``max_law_residual`` (when ``extras`` has ``law_residual``: the largest
        max_i |e_i(k+1) − W_i e_i(k)| over the periods, in the task rows' units);
        ``internal`` (only for a run with an internal wrench, e.g. on the MuJoCo
        plant): ``peak_force`` [N], ``peak_moment`` [N·m], ``peak_squeeze``, ``peak_twist`` …
        (:func:`dualmm.plants.internal_peaks.internal_peaks`).
        ``collisions`` for a run through a scene (per pair class ``min_distance`` [m], ``kept``:
        :mod:`dualmm.results.collision_run`); ``parameters``. Errors and speeds are None for an empty run.
        """
        summary: dict[str, Any] = {
            "status": self.status,
            "reason": self.reason,
            "steps": self.steps,
            "duration": float(self.t[-1]) if len(self.t) else 0.0,
            "wall_time": self.wall_time,
            "steps_per_second": self.steps / self.wall_time if self.wall_time > 0 else None,
        }
        if len(self.t) == 0:
            summary.update(
                solver_status={},
                final_error=None,
                max_error=None,
                max_speed=None,
                margin=None,
                grasp_stress=None,
            )
            summary["limits"] = None
            summary["parameters"] = self.parameters
            summary["verdict"] = verdict(_jsonable(summary))
            return _jsonable(summary)
        abs_e = np.abs(self.e)
        names_found, counts = np.unique(self.solver_status, return_counts=True)
        summary["solver_status"] = dict(zip(names_found.tolist(), counts.tolist()))
        summary["final_error"] = dict(zip(self.labels, abs_e[-1]))
        summary["max_error"] = dict(zip(self.labels, abs_e.max(axis=0)))
        abs_v = np.abs(self.v).max(axis=0)
        names = self.limits.get("joint_names", [f"joint{i}" for i in range(self.v.shape[1] - 3)])
        summary["max_speed"] = {
            "u_l": abs_v[0],
            "u_m": abs_v[1],
            "omega": abs_v[2],
            **dict(zip(names, abs_v[3:])),
            "wheel": float(np.abs(self.wheels).max()),
        }
        margin: dict[str, Any] = {}
        if self.limits:
            lower = limit_values(self.limits["lower"], -np.inf)  # None (from JSON): unbounded
            upper = limit_values(self.limits["upper"], np.inf)
            position = np.minimum(self.joints - lower, upper - self.joints).min(axis=0)
            margin["joint_position"] = dict(zip(names, position))
            margin["joint_speed"] = dict(
                zip(names, limit_values(self.limits["max_speed"], np.inf) - abs_v[3:])
            )
            wheel_limit = self.limits.get("max_wheel_speed")
            margin["wheel_speed"] = (
                None if wheel_limit is None else wheel_limit - summary["max_speed"]["wheel"]
            )
            platform = limit_values(self.limits["platform_speed"], np.inf) - abs_v[:3]
            margin["platform_speed"] = dict(zip(("u_l", "u_m", "omega"), platform))
        summary["margin"] = margin
        pose = self.extras.get(TOOL_RELATIVE_POSE)
        summary["grasp_stress"] = None if pose is None else grasp_stress(pose)
        if "law_residual" in self.extras:  # the law e(k+1) = W e(k) (Eq. (8)), its worst period
            residual = np.asarray(self.extras["law_residual"], dtype=np.float64)
            finite = residual[np.isfinite(residual)]
            summary["max_law_residual"] = float(finite.max()) if finite.size else None
        internal = internal_peaks(self.extras, self.t)
        if internal is not None:
            summary["internal"] = internal
        if "collisions" in self.limits:  # a run through a scene (dualmm.results.collision_run)
            summary["collisions"] = self.limits["collisions"]
        summary["limits"] = limits_report(self)
        summary["parameters"] = self.parameters
        summary["verdict"] = verdict(_jsonable(summary))
        return _jsonable(summary)

    def save_summary(self, path: str | Path) -> Path:
        """Write :meth:`summary` as indented strict JSON (``summary.json``), atomically; returns
        the path.

        Raises:
            OutputError: the file cannot be written.
        """
        path = Path(path)
        with output_errors(path.parent):
            path.parent.mkdir(parents=True, exist_ok=True)
        return write_text(path, json.dumps(self.summary(), indent=2, allow_nan=False) + "\n")

    def __repr__(self) -> str:
        duration = float(self.t[-1]) if len(self.t) else 0.0
        return (
            f"Result({self.steps} steps, {duration:g} s, status={self.status!r}"
            + (f", reason={self.reason!r}" if self.reason else "")
            + ")"
        )


def _jsonable(value: Any, finite_only: bool = True) -> Any:
    """``value`` with numpy scalars/arrays turned into Python floats/lists; inf/NaN into None
    (strict JSON) unless ``finite_only`` is False (then kept, written as ``Infinity``)."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v, finite_only) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v, finite_only) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist(), finite_only)
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) or not finite_only else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


# -- the schema of a result file ------------------------------------------------------------------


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


def _metadata(path: Path, array: npt.NDArray[Any]) -> dict[str, Any]:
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
            lambda v: _is_text_list(v) and not set(v) & _RESERVED_NAMES,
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


def _check_limits(path: Path, limits: dict[str, Any], nv: int) -> None:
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


def _check_task(path: Path, parameters: dict[str, Any], dim: int) -> None:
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


def _extras(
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


def _series(path: Path, arrays: dict[str, npt.NDArray[Any]]) -> dict[str, Any]:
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
