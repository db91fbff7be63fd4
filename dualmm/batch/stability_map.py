"""The law's stability region measured on the robot, beside the linear theory's (issue 25).

One cell per (W = w I, T0, d): a step of the desired formation (``STEP``, held constant) from the
robot's home, ``steps`` periods of the closed loop with a measurement delay of d periods, on the
actuated or the ideal plant through :func:`~dualmm.batch.blocks.simulate_blocks` (all cells of a
period in one batch, here or on a Dask cluster), or on the linearised plant
(:class:`dualmm.plants.LinearPlant`, one
:func:`dualmm.simulate` per cell: where the theory is exact). Each cell's row: ``converged`` (the
batch's criterion: completed, the last quarter's error ≤ 0.1 × the initial one), the measured
``error_growth`` per period, and the theory's ``theory_stable`` and ``spectral_radius``
(:mod:`dualmm.control.stability`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..control.controller import NumericalMethodsController
from ..control.stability import is_stable, minimum_stable_gain, spectral_radius
from ..errors import InvalidParameterError
from ..loop.simulation import simulate
from ..model.robot import Robot
from ..plants import LinearPlant
from ..tasks import FormationTask
from ..tasks.formation import Formation
from ..trajectories import SampledTrajectory
from ._kernels import columns, summarize_into
from .blocks import simulate_blocks
from .columns import CONVERGED
from .variations import Variations

__all__ = ["COLUMNS", "PLANTS", "STEP", "measured_boundary", "stability_table"]

STEP = (0.02, -0.01, 0.01, 0.005, 0.02, -0.02)
"""The held step of the desired formation from h0 [m, m, m, m, rad, rad]."""

PLANTS = ("actuated", "ideal", "linear")

COLUMNS = ("gain", "period", "delay", "converged", "theory_stable", "error_growth", "spectral_radius",
           "final_error", "max_error", "status")  # fmt: skip
"""stability.csv's columns, in order."""


def stability_table(
    robot: Robot,
    gains: Sequence[float],
    periods: Sequence[float],
    delays: Sequence[int],
    *,
    steps: int = 400,
    plant: str = "actuated",
    threads: int | None = None,
    client: Any = None,
    progress: bool | None = None,
) -> dict[str, np.ndarray]:
    """The (gain, period, delay) grid's rows (:data:`COLUMNS`), gains fastest; the batched cells
    through :func:`~dualmm.batch.blocks.simulate_blocks` (on ``client``'s Dask cluster when given,
    with a progress bar per block on a terminal or when ``progress``).

    Raises:
        InvalidParameterError: an empty grid, a plant not in :data:`PLANTS`, steps < 8.
    """
    gains, periods = [float(g) for g in np.ravel(gains)], [float(t) for t in np.ravel(periods)]
    delays = [int(d) for d in np.ravel(delays)]  # sequences or arrays
    if not gains or not periods or not delays:
        raise InvalidParameterError("the stability grid needs at least one gain, one period and one delay")
    if plant not in PLANTS:
        raise InvalidParameterError(f"plant must be one of {', '.join(PLANTS)}; got {plant!r}")
    if steps < 8:
        raise InvalidParameterError(f"steps must be ≥ 8 (four windows of two steps); got {steps!r}")
    grid = np.array([(g, p, d) for d in delays for p in periods for g in gains], dtype=np.float64)
    gain, period, delay = grid[:, 0], grid[:, 1], grid[:, 2].astype(np.int64)
    h0 = Formation(robot).coordinates(robot.home)
    target = h0 + np.array(STEP)
    trajectory = SampledTrajectory([0.0, 1e6], [target, target])
    if plant == "linear":
        measured = _linear(robot, trajectory, gain, period, delay, steps)
    else:
        measured = _batched(robot, trajectory, gain, period, delay, steps, plant, threads, client, progress)
    theory_stable = np.array([is_stable(g, int(d)) for g, d in zip(gain, delay, strict=True)])
    radius = np.array([spectral_radius(g, int(d)) for g, d in zip(gain, delay, strict=True)])
    table = {"gain": gain, "period": period, "delay": delay, **measured}
    table.update(theory_stable=theory_stable, spectral_radius=radius)
    return {name: np.asarray(table[name]) for name in COLUMNS}


def _batched(
    robot, trajectory, gain, period, delay, steps, plant, threads, client, progress
) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """Every cell of one period in one batch: duration = steps periods."""
    out = {name: np.empty(gain.shape[0]) for name in ("error_growth", "final_error", "max_error")}
    out["converged"] = np.zeros(gain.shape[0], dtype=bool)
    out["status"] = np.empty(gain.shape[0], dtype="<U9")
    for value in np.unique(period):
        cells = np.flatnonzero(period == value)
        variations = Variations.of(
            len(cells), dim=6, nv=robot.nv, gains=gain[cells], period=value, delay_steps=delay[cells]
        )
        controller = NumericalMethodsController(float(value), 0.5)
        result = simulate_blocks(
            robot, controller, trajectory, variations, duration=(steps - 1) * float(value), plant=plant,
            threads=threads, client=client, progress=progress,
        )  # fmt: skip
        table = result.columns
        labels = FormationTask(robot).labels
        out["error_growth"][cells] = table["error_growth"]
        out["final_error"][cells] = np.max([table[f"final_error_{label}"] for label in labels], axis=0)
        out["max_error"][cells] = np.max([table[f"max_error_{label}"] for label in labels], axis=0)
        out["converged"][cells] = table["converged"]
        out["status"][cells] = table["status"]
    return out


def _linear(robot, trajectory, gain, period, delay, steps) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """Each cell on the linearised plant through simulate, summarised by the batch's own kernel."""
    n = gain.shape[0]
    out: dict[str, Any] = {name: np.empty(n) for name in ("error_growth", "final_error", "max_error")}
    out["converged"], out["status"] = np.zeros(n, dtype=bool), np.empty(n, dtype="<U9")
    task = FormationTask(robot)
    angle_rows = np.array(task.angle_rows, dtype=np.int64)
    lower, upper, max_speed = robot.joint_limits()
    wheels = np.zeros((0, 3)) if robot.base is None else np.array(robot.base.matrix, dtype=np.float64)
    max_wheel = np.inf if robot.base is None else float(robot.base.max_wheel_speed)
    for i in range(n):
        linear = LinearPlant(task)
        run = simulate(
            robot, NumericalMethodsController(float(period[i]), float(gain[i])), trajectory,
            duration=(steps - 1) * float(period[i]), task=linear.task, plant=linear,
            delay_steps=int(delay[i]), progress=False,
        )  # fmt: skip
        row = np.empty(columns(6))
        rows = len(run.t)
        hd = np.vstack([run.hd, run.hd[-1:]])
        summarize_into(
            rows, run.q, run.v, run.h, hd, angle_rows, np.full(6, gain[i]),
            robot.joint_q_indices.astype(np.int64), lower, upper, max_speed, wheels, max_wheel, row,
        )  # fmt: skip
        early, late, initial = row[16], row[17], row[18]
        span = rows - 2 * (rows // 4)
        with np.errstate(divide="ignore", invalid="ignore"):
            out["error_growth"][i] = (late / early) ** (1.0 / span)
        out["final_error"][i], out["max_error"][i] = row[:6].max(), row[6:12].max()
        out["converged"][i] = run.status == "completed" and late <= CONVERGED * initial
        out["status"][i] = run.status
    return out


def measured_boundary(table: dict[str, np.ndarray], delay: int, period: float) -> float:
    """The smallest gain of the grid from which every larger gain converged at (delay, period), NaN
    when the largest did not; with :func:`dualmm.control.stability.minimum_stable_gain` the theory's."""
    cells = (table["delay"] == delay) & np.isclose(table["period"], period)
    gains, converged = table["gain"][cells], table["converged"][cells]
    order = np.argsort(gains)
    gains, converged = gains[order], converged[order]
    boundary = np.nan
    for g, ok in zip(gains[::-1], converged[::-1], strict=True):
        if not ok:
            break
        boundary = g
    return float(boundary)


def theory_boundary(delay: int) -> float:
    """:func:`dualmm.control.stability.minimum_stable_gain`, for the figure."""
    return minimum_stable_gain(delay)
