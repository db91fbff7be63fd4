"""The record of a closed-loop run: its time series, its parameters, and a summary of them.

Row k of every array is the instant t_k = k·T0: the configuration q(k), the task value h(k) it
has (the formation by default), the desired hd(k), the error e(k) = wrap(hd(k) − h(k)), and the
velocity v(k) applied from t_k to t_k+1 — the last row: what the plant applies over one more
period from the final state under the command computed there (0 where the plant cannot take that
period), so every row of ``v`` (and of ``wheels`` and every speed of the summary) is an applied
velocity; the commands are ``v_command``. Plants and tasks may add series of their own (``extras``).

File format (``result.npz``, no pickle): the arrays of :data:`ARRAYS` and of ``extras`` under
their own names, and a JSON ``metadata`` entry. Version 3 (:data:`FORMAT`) has the applied
velocity on the last row of ``v`` and the task's priority ``levels`` in ``parameters["task"]``;
version 2 added ``extras`` and the task's rows in ``parameters["task"]`` (its last row of ``v``
the command computed at the last state); version 1 files (formation runs) load unchanged.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control.refinement import law_residual
from ..core.atomic import atomic_open, output_errors, write_text
from ..core.run_limits import available_memory
from ..errors import InvalidParameterError, ResultFileError
from ..plants.internal_peaks import internal_peaks
from ..solvers.priorities import RELAXED
from ..tasks.formation_task import FORMATION_ANGLE_ROWS, FORMATION_LABELS, FORMATION_UNITS
from ._npz import UnsafeArchive, read_npz
from .grasp import TOOL_RELATIVE_POSE, grasp_stress
from .limits_report import limit_values, limits_report
from .result_file import (
    ARRAYS,
    FORMAT,
    RESERVED_NAMES,
    STATUSES,
    check_limits,
    check_task,
    read_extras,
    read_metadata,
    read_series,
)
from .stress import stress_checks
from .verdict import verdict

__all__ = ["ARRAYS", "FORMAT", "RESULT_MAX_BYTES", "STATUSES", "Result"]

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
        v: (K, nv) velocities [u_l, u_m, ω, q̇...] applied, in the platform frame (Eq. (5));
            the last row as the module docstring says.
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
        clashes = sorted(set(self.extras) & RESERVED_NAMES)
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
        metadata = read_metadata(path, members["metadata"])
        arrays = read_series(path, {name: members[name] for name in ARRAYS})
        check_limits(path, metadata["limits"], arrays["v"].shape[1])
        check_task(path, metadata["parameters"], arrays["h"].shape[1])
        extras = read_extras(path, metadata["extras"], members, arrays["t"].shape[0])
        names = {f.name for f in fields(cls)} - {"extras"}
        return cls(**arrays, **{k: v for k, v in metadata.items() if k in names}, extras=extras)

    # -- summary --------------------------------------------------------------------------------

    def summary(self) -> dict[str, Any]:
        """Final and largest errors, largest speeds and limit margins of the run (JSON-ready).

        Keys: ``status``, ``reason``, ``steps``, ``duration`` [s], ``wall_time`` [s],
        ``steps_per_second``; ``solver_status`` (steps per solver status); ``final_error``
        and ``max_error`` (|e| per task row, by the task's labels: x, y, z, d [m], theta, phi
        [rad] for the formation);
        With a model mismatch (``extras["e_true"]``, :mod:`dualmm.loop.mismatch`) both are the TRUE
        task error's (hd − h_true; the verdict's ``tracked`` reads them) and ``believed_error``
        holds ``final`` and ``max`` of ``e``, the error the controller believed;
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
        max_i |e_i(k+1) − W_i e_i(k)| over the K − 1 periods, in the task rows' units; the series'
        last row is NaN — no period follows the last state — and is left out);
        ``internal`` (only for a run with an internal wrench, e.g. on the MuJoCo
        plant): ``peak_force`` [N], ``peak_moment`` [N·m], ``peak_squeeze``, ``peak_twist`` …
        (:func:`dualmm.plants.internal_peaks.internal_peaks`).
        ``priorities`` for a task with priority levels (:class:`~dualmm.tasks.TaskStack`): each
        level's rows, its largest law residual and ``relaxed`` (the steps whose level 0 the limits
        could not meet, level 0's largest residual over them; None when it held at every step).
        ``collisions`` for a run through a scene (per pair class ``min_distance`` [m], ``kept``:
        :mod:`dualmm.results.collision_run`); ``stress`` for a run given stress limits (per limit the
        peak, its time, its ratio to the limit, ``within``: :func:`dualmm.results.stress.stress_checks`);
        ``parameters``. Errors and speeds are None for an empty run.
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
        if "e_true" in self.extras:  # a model mismatch: the true error decides, the believed one beside
            summary["believed_error"] = {
                "final": dict(zip(self.labels, abs_e[-1])),
                "max": dict(zip(self.labels, abs_e.max(axis=0))),
            }
            abs_e = np.abs(np.asarray(self.extras["e_true"], dtype=np.float64))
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
        levels = self.task.get("levels")
        if levels:
            summary["priorities"] = self._priorities(levels)
        internal = internal_peaks(self.extras, self.t)
        if internal is not None:
            summary["internal"] = internal
        if "collisions" in self.limits:  # a run through a scene (dualmm.results.collision_run)
            summary["collisions"] = self.limits["collisions"]
        if "torque_margins" in self.limits:  # dualmm.results.torque_margins
            summary["torque_margins"] = self.limits["torque_margins"]
        stress = stress_checks(self.limits.get("stress_limits"), self.extras, self.t)
        if stress is not None:  # the object's limits (dualmm.results.stress)
            summary["stress"] = stress
        summary["limits"] = limits_report(self)
        summary["parameters"] = self.parameters
        summary["verdict"] = verdict(_jsonable(summary))
        return _jsonable(summary)

    def _priorities(self, levels: list[list[int]]) -> dict[str, Any]:
        """The ``priorities`` section of a run whose task has levels: each level's rows (labels),
        its largest law residual max_i∈level |e_i(k+1) − W_i e_i(k)| over the K − 1 periods, and the
        steps whose level 0 was relaxed (solver status ``"relaxed"``) with level 0's largest law
        residual over them (``relaxed``: None when level 0 held at every step)."""
        gains = np.broadcast_to(
            np.asarray(self.parameters.get("gains") or 1.0, dtype=np.float64), (len(self.labels),)
        )
        angle_rows = set(self.task.get("angle_rows") or [])
        per_level = []
        for rows in levels:
            inside = [i for i, row in enumerate(rows) if row in angle_rows]
            series = law_residual(self.e[:, rows], gains[rows], inside)[:-1]
            per_level.append(series)
        relaxed_rows = np.flatnonzero(np.asarray(self.solver_status)[:-1] == RELAXED)
        relaxed = None
        if len(relaxed_rows):
            relaxed = {
                "level": 0,
                "steps": len(relaxed_rows),
                "residual": float(per_level[0][relaxed_rows].max()),
                "first": float(self.t[relaxed_rows[0]]),
            }
        return {
            "levels": [[self.labels[row] for row in rows] for rows in levels],
            "max_law_residual": [float(series.max()) if series.size else None for series in per_level],
            "relaxed": relaxed,
        }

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
