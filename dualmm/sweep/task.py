"""One sweep task: a :class:`~dualmm.sweep.grid.RunSpec` in, one flat row of the table out.

The task runs on a Dask worker (or in this process). The robot is loaded once per process
(:func:`worker_robot`, a module-level cache) and never travels with a task. A run that fails —
a singular task, an infeasible QP, a diverging state, a bad trajectory — is a row with its
``status`` and ``reason``, never an exception: only a bug or a lost worker makes a task fail.
"""

from __future__ import annotations

import functools
import math
import time
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control.controller import NumericalMethodsController
from ..errors import DualmmError
from ..loop.simulation import simulate
from ..model.robot import Robot
from ..plants import ActuatedPlant, IdealPlant
from ..results.verdict import verdict_columns
from ..robots.loading import load_robot
from ..tasks.formation import Formation, check_angles
from ..tasks.formation_task import FORMATION_ANGLE_ROWS, FORMATION_LABELS
from ..trajectories import Trajectory, load_trajectory
from .grid import RunSpec
from .metrics import METRICS

__all__ = [
    "METRICS",
    "STATUSES",
    "convergence_time",
    "run_one",
    "run_trajectory",
    "start_configuration",
    "worker_robot",
]

STATUSES = ("completed", "stopped", "error")
"""A row's status: the run went to its end, the simulation stopped it (see ``reason``), or it
could not start (a :class:`~dualmm.errors.DualmmError` before the loop, see ``reason``)."""

_SEED_STREAM_Q0 = 0  # sub-streams of SeedSequence([seed, sample, stream])
_SEED_STREAM_NOISE = 1


@functools.cache
def worker_robot() -> Robot:
    """The bundled dual-arm youBot, loaded once per process and kept (``cache_info()`` counts loads)."""
    return load_robot()


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Simulate one run of the grid and summarise it as one row.

    Returns:
        The row: the parameters of ``spec``; ``status``, ``reason``, ``steps``,
        ``converged`` and ``convergence_time`` [s] (NaN if it did not converge: a run that
        diverges completes with ``converged`` False and its large errors); ``final_error_*``
        and ``max_error_*`` per coordinate; ``max_speed_*`` (platform, each joint, ``wheel``)
        and ``max_joint_speed``;
        ``margin_*`` (each limit, and the smallest per kind); the verdict of the run's
        summary (:func:`dualmm.results.verdict.verdict_columns`: ``tracked``, ``respected``,
        ``exit_status``, ``respected_<kind>``); ``wall_time`` [s] and the
        ``worker`` address (``""`` outside a Dask worker). Missing values are NaN.
    """
    start = time.perf_counter()
    row: dict[str, Any] = spec.as_dict()
    try:
        robot = worker_robot()
        trajectory = run_trajectory(robot, spec)
        controller = NumericalMethodsController(
            spec.period, spec.gain, solver=spec.solver, refine=spec.refine
        )
        result = simulate(
            robot,
            controller,
            trajectory,
            q0=start_configuration(robot, spec),
            duration=spec.duration,
            integrator=spec.integrator,
            angles=spec.angles,
            noise=spec.noise,
            delay_steps=spec.delay,
            seed=_seed(spec, _SEED_STREAM_NOISE),
            plant=(ActuatedPlant if spec.plant == "actuated" else IdealPlant)(spec.integrator),
        )
    except DualmmError as exc:
        row.update(status="error", reason=f"{type(exc).__name__}: {exc}", steps=0)
        row.update(converged=False, convergence_time=math.nan)
        row.update(verdict_columns(None))
    else:
        summary = result.summary()
        row.update(status=summary["status"], reason=summary["reason"], steps=summary["steps"])
        converged_at = convergence_time(
            result.t, result.e, spec.tol_position, spec.tol_angle, result.completed
        )
        row.update(converged=not math.isnan(converged_at), convergence_time=converged_at)
        row.update(_flatten(summary))
        row.update(verdict_columns(summary))
    row["wall_time"] = time.perf_counter() - start
    row["worker"] = _worker_address()
    return row


def run_trajectory(robot: Robot, spec: RunSpec) -> Trajectory:
    """hd(t) of ``spec``: its CSV file, or its library trajectory starting at the formation of home.

    Raises:
        DualmmError: an unknown name or a file that cannot be read.
    """
    h0 = Formation(robot, check_angles(spec.angles)).coordinates(robot.home)
    return load_trajectory(spec.trajectory, h0)


def start_configuration(robot: Robot, spec: RunSpec) -> npt.NDArray[np.float64]:
    """q0 (nq,): the home configuration offset by draw ``spec.sample`` of the sweep.

    x, y += N(0, platform_noise²) [m], ψ += N(0, platform_noise²) [rad], every arm joint +=
    N(0, q0_noise²) [rad], clipped into its limits. The draw depends only on (seed, sample).
    """
    rng = np.random.default_rng(_seed(spec, _SEED_STREAM_Q0))
    x, y, psi, arm1, arm2 = robot.split(robot.home)
    dx, dy, dpsi = spec.platform_noise * rng.standard_normal(3)
    arm1 = arm1 + spec.q0_noise * rng.standard_normal(arm1.shape)
    arm2 = arm2 + spec.q0_noise * rng.standard_normal(arm2.shape)
    lower, upper, _ = robot.joint_limits()  # in the order of v[3:]
    for arm, indices in ((arm1, robot.arm_velocity_indices[0]), (arm2, robot.arm_velocity_indices[1])):
        np.clip(arm, lower[indices - 3], upper[indices - 3], out=arm)
    return robot.configuration(x=x + dx, y=y + dy, psi=psi + dpsi, arm1=arm1, arm2=arm2)


def convergence_time(
    t: npt.NDArray[np.float64],
    e: npt.NDArray[np.float64],
    tol_position: float,
    tol_angle: float,
    completed: bool = True,
) -> float:
    """The first time after which every |e| stays below its threshold until the end [s].

    Args:
        t: (K,) times [s].
        e: (K, 6) errors wrap(hd − h) [m, m, m, m, rad, rad].
        tol_position: threshold on rows x, y, z, d [m].
        tol_angle: threshold on rows θ, φ [rad].
        completed: False for a stopped run, which never converged.

    Returns:
        t[k] for the smallest k with |e(j)| < tol for all j ≥ k; NaN if the last sample is out of
        tolerance, the run is empty or it did not complete.
    """
    if not completed or len(t) == 0:
        return math.nan
    tolerance = np.full(len(FORMATION_LABELS), tol_position)
    tolerance[list(FORMATION_ANGLE_ROWS)] = tol_angle
    inside = np.all(np.abs(e) < tolerance, axis=1)  # (K,)
    if not inside[-1]:
        return math.nan
    outside = np.flatnonzero(~inside)
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def _seed(spec: RunSpec, stream: int) -> int:
    return int(np.random.SeedSequence([spec.seed, spec.sample, stream]).generate_state(1)[0])


def _flatten(summary: dict[str, Any]) -> dict[str, float]:
    """The numbers of :meth:`Result.summary` as flat columns, plus the smallest margin per kind."""
    columns: dict[str, float] = {}
    for group in ("final_error", "max_error", "max_speed"):
        for key, value in (summary.get(group) or {}).items():
            columns[f"{group}_{key}"] = _number(value)
    speeds = summary.get("max_speed") or {}
    joints = [v for k, v in speeds.items() if k not in ("u_l", "u_m", "omega", "wheel")]
    columns["max_joint_speed"] = _extreme(max, joints)
    for kind, value in (summary.get("margin") or {}).items():
        if isinstance(value, dict):
            for key, item in value.items():
                columns[f"margin_{kind}_{key}"] = _number(item)
            columns[f"margin_{kind}"] = _extreme(min, value.values())
        else:
            columns[f"margin_{kind}"] = _number(value)
    columns["max_law_residual"] = _number(summary.get("max_law_residual"))
    return columns


def _extreme(reduce: Any, values: Any) -> float:
    """``reduce`` (min or max) of the values that are numbers; NaN if none is."""
    numbers = [number for number in map(_number, values) if not math.isnan(number)]
    return reduce(numbers) if numbers else math.nan


def _number(value: Any) -> float:
    """A float column value: None (a missing or infinite value after JSON) is NaN."""
    return math.nan if value is None else float(value)


def _worker_address() -> str:
    try:
        from distributed import get_worker
    except ImportError:
        return ""
    try:
        return str(get_worker().address)
    except ValueError:  # not inside a Dask worker
        return ""
