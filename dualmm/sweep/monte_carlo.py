"""``dualmm sweep --monte-carlo N``: the sweep's grid, N seeded draws a cell, on the batched engine.

Every cell (trajectory × solver × period × gain × noise × delay) gets N runs, all the runs of one
trajectory and solver in one :func:`dualmm.batch.simulate_batch` call (no Dask, no process per run):
run i of a cell has the noise seed ``seed · 10⁶ + its index`` and an initial offset δ drawn from
``default_rng(seed)``: the platform's [x, y] [m] and heading [rad] in its own frame ~ N(0, platform_noise²),
every arm joint ~ N(0, q0_noise²) [rad], applied as q0 = home ⊕ δ. Writes DIR/runs.parquet (one row
per run: the batch's table with trajectory, solver and sample) and DIR/summary.json (runs, steps,
wall_time, steps_per_second, threads, completed, stopped, converged, host_reruns: the runs the
compiled loop handed to the host, run again through ``simulate``, :mod:`dualmm.batch.host_runs`).

With ``--model-error`` (:func:`model_error_spread`) each run's plant moves a robot drawn from the spread
about the mean (:class:`dualmm.model.model_error.ModelErrorSpread`, from the same generator after
the offsets): runs.parquet's errors are the true ones and it has a column per varied parameter;
DIR/mismatch.png draws the final true error against each (:func:`dualmm.plots.mismatch.plot_mismatch`).
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..core.atomic import OutputFolder
from ..errors import InvalidParameterError
from .grid import SweepGrid

__all__ = ["OUTPUTS", "SOLVERS", "run_monte_carlo"]

OUTPUTS = ("runs.parquet", "summary.json", "mismatch.png")

SOLVERS = ("min_norm", "weighted", "damped", "qp")
"""The solvers the batched engine composes (qp under the default limits)."""


def model_error_spread(robot: Any, text: str) -> tuple[Any, Any]:
    """``--model-error``'s (mean ModelError or None, ModelErrorSpread or None): a TOML file
    (:func:`dualmm.model.model_error.read_model_error_file`) or ``NAME=STD,...`` spreads about the
    nominal robot, one std for every entry of the field.

    Raises:
        InvalidParameterError: an unreadable file, an unknown name, a malformed or out-of-range std.
    """
    from ..model.model_error import FIELDS, ModelErrorSpread, read_model_error_file

    if "=" not in text:
        return read_model_error_file(robot, text)
    spreads: dict[str, float] = {}
    for item in text.split(","):
        name, _, value = item.partition("=")
        name = name.strip()
        if name not in FIELDS or name in spreads:
            raise InvalidParameterError(
                f"--model-error: {name!r} is not a model error (or is given twice); expected NAME=STD of "
                f"{', '.join(FIELDS)}, or a TOML file"
            )
        try:
            spreads[name] = float(value)
        except ValueError:
            raise InvalidParameterError(f"--model-error: {item!r}: the std must be a number") from None
    return None, ModelErrorSpread.of(robot, spreads, source="--model-error")


def run_monte_carlo(
    grid: SweepGrid,
    draws: int,
    out: Path,
    threads: int | None = None,
    *,
    model_error: str | None = None,
    mismatch_figure: Any = None,
) -> dict[str, Any]:
    """Run the grid with ``draws`` runs a cell; write the files; return the summary.
    ``model_error``: ``--model-error``'s text (:func:`model_error_spread`); ``mismatch_figure``:
    table → Figure of mismatch.png (written when some run's model varies).

    Raises:
        InvalidParameterError: a solver the batched engine does not compose, refines ≠ 0, draws < 1,
            a bad ``--model-error``.
    """
    if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
        raise InvalidParameterError(f"--monte-carlo must be an integer ≥ 1; got {draws!r}")
    if set(grid.solvers) - set(SOLVERS):
        raise InvalidParameterError(
            f"--monte-carlo runs the solvers {', '.join(SOLVERS)}; got {grid.solvers}"
        )
    if set(grid.refines) != {0}:
        raise InvalidParameterError(
            f"--monte-carlo runs without refinement (--refines 0); got {grid.refines}"
        )
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..batch import Variations, simulate_batch
    from ..control.controller import NumericalMethodsController
    from ..robots.loading import load_robot
    from ..tasks import check_angles
    from ..tasks.formation import Formation
    from ..trajectories import load_trajectory

    robot = load_robot(visuals=False)
    h0 = Formation(robot, check_angles(grid.angles)).coordinates(robot.home)
    cells = list(itertools.product(grid.periods, grid.gains, grid.noises, grid.delays))
    n = len(cells) * draws
    rng = np.random.default_rng(grid.seed)
    offset = np.zeros((n, robot.nv))
    offset[:, :3] = grid.platform_noise * rng.standard_normal((n, 3))
    offset[:, 3:] = grid.q0_noise * rng.standard_normal((n, robot.nv - 3))
    mean, spread = (None, None) if model_error is None else model_error_spread(robot, model_error)
    mismatch: dict[str, Any] = {} if mean is None else {"model_error": mean}
    if spread is not None:
        mismatch = spread.draw(n, rng)
    period, gain, noise, delay = (np.repeat([cell[i] for cell in cells], draws) for i in range(4))
    tables, steps, wall_time, used_threads = [], 0, 0.0, 1
    for trajectory_name, solver in itertools.product(grid.trajectories, grid.solvers):
        trajectory = load_trajectory(trajectory_name, h0)
        variations = Variations.of(
            n, dim=6, nv=robot.nv, gains=gain, period=period, noise=noise, delay_steps=delay.astype(np.int64),
            seed=grid.seed * 1_000_000 + np.arange(n), offset=offset, **mismatch,
        )  # fmt: skip
        controller = NumericalMethodsController(float(period[0]), float(gain[0]), solver=solver)
        result = simulate_batch(
            robot, controller, trajectory, variations, duration=grid.duration, plant=grid.plant,
            angles=grid.angles, integrator=grid.integrator, threads=threads,  # type: ignore[arg-type]
        )  # fmt: skip
        columns = dict(result.columns)
        columns.update(trajectory=np.full(n, trajectory_name), solver=np.full(n, solver))
        columns["sample"] = np.tile(np.arange(draws), len(cells))
        tables.append(pa.table(columns))
        steps, wall_time, used_threads = steps + result.steps, wall_time + result.wall_time, result.threads
    table = pa.concat_tables(tables)
    completed = int(np.sum(np.asarray(table.column("status")) == "completed"))
    summary = {
        "runs": table.num_rows,
        "steps": int(steps),
        "wall_time": float(wall_time),
        "steps_per_second": float(steps / wall_time) if wall_time > 0 else None,
        "threads": int(used_threads),
        "completed": completed,
        "stopped": table.num_rows - completed,
        "converged": int(np.sum(np.asarray(table.column("converged")))),
        "host_reruns": int(np.sum(np.asarray(table.column("host_step")) >= 0)),
        "engine": "dualmm.batch.simulate_batch",
    }
    described = mean if spread is None else spread.mean  # the means the runs were drawn about
    if described is not None:
        summary["model_error"] = {
            "mean": described.record(),
            "std": None if spread is None else {k: np.asarray(v).tolist() for k, v in spread.std.items()},
        }
    with OutputFolder(out, OUTPUTS, command="sweep --monte-carlo") as stage:
        pq.write_table(table, stage / "runs.parquet")
        if mismatch_figure is not None and spread is not None and spread.varies:
            figure = mismatch_figure(
                table.to_pydict(), title=f"{robot.name}: final true error, {table.num_rows} runs"
            )
            figure.savefig(stage / "mismatch.png")
        (stage / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary
