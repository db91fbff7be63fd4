"""``dualmm sweep --monte-carlo N``: the sweep's grid, N seeded draws a cell, on the batched engine.

Every cell (trajectory × solver × period × gain × noise × delay) gets N runs, all the runs of one
trajectory and solver through one :func:`dualmm.batch.simulate_blocks` call (no process per run):
run i of a cell has the noise seed ``seed · 10⁶ + its index`` and an initial offset δ drawn from
``default_rng(seed)``: the platform's [x, y] [m] and heading [rad] in its own frame ~ N(0, platform_noise²),
every arm joint ~ N(0, q0_noise²) [rad], applied as q0 = home ⊕ δ. Writes DIR/runs.parquet (one row
per run: the batch's table with trajectory, solver and sample) and DIR/summary.json (runs, steps,
wall_time, steps_per_second, threads, completed, stopped, converged, host_reruns: the runs the
compiled loop handed to the host, run again through ``simulate``, :mod:`dualmm.batch.host_runs`).

The runs go through :func:`dualmm.batch.simulate_blocks` in blocks (``--batch-size`` runs, or about
10⁶ steps a block), with a progress bar of runs on stderr on a terminal (``--no-progress``: none). With
``--workers N`` (a local Dask cluster of N processes bound to 127.0.0.1) or ``--scheduler ADDRESS``
each block is one task on the cluster and the table is the same to the bit; ``summary.json``'s
``wall_time`` is then the time from the first task to the last result (each worker's first
compilation left out) and ``engine`` says where the runs ran. ``--keep-worst K`` (``--worst-by final``
or ``max``) also writes DIR/worst.npz: the full series of the K runs of the study with the largest
final (or maximum) error, run a second time (``runs``: their rows in runs.parquet; ``run<i>_t``,
``_q``, ``_v``, ``_h``, ``_hd``, ``_e`` for row i).

With ``--model-error`` (:func:`model_error_spread`) each run's plant moves a robot drawn from the spread
about the mean (:class:`dualmm.model.model_error.ModelErrorSpread`, from the same generator after
the offsets): runs.parquet's errors are the true ones and it has a column per varied parameter;
DIR/mismatch.png draws the final true error against each (:func:`dualmm.plots.mismatch.plot_mismatch`).
"""

from __future__ import annotations

import functools
import itertools
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..core.atomic import OutputFolder
from ..errors import InvalidParameterError
from .grid import SweepGrid

__all__ = ["OUTPUTS", "SOLVERS", "run_monte_carlo"]

OUTPUTS = ("runs.parquet", "summary.json", "worst.npz", "mismatch.png")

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
    scheduler: str | None = None,
    workers: int | None = None,
    block_runs: int | None = None,
    keep_worst: int = 0,
    worst_by: str = "final",
    progress: bool | None = None,
    model_error: str | None = None,
    mismatch_figure: Any = None,
) -> dict[str, Any]:
    """Run the grid with ``draws`` runs a cell; write the files; return the summary.

    Args:
        threads: the engine's threads (per worker on a cluster; default every core, on a local
            cluster the cores shared among its workers).
        scheduler, workers: run the blocks on a Dask cluster (:func:`dualmm.sweep.execute.dask_client`);
            neither: in this process.
        block_runs: runs per block (None: planned, :func:`dualmm.batch.simulate_blocks`).
        keep_worst, worst_by: write the series of the ``keep_worst`` worst runs ("final" or "max" error).
        progress: a progress bar on stderr (None: on a terminal).
        model_error: ``--model-error``'s text (:func:`model_error_spread`).
        mismatch_figure: table → Figure of mismatch.png (written when some run's model varies).

    Raises:
        InvalidParameterError: a solver the batched engine does not compose, refines ≠ 0, draws < 1,
            keep_worst < 0, worst_by not "final" or "max", a bad ``--model-error``.
        ClusterError: the cluster cannot be reached or has no worker.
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
    if isinstance(keep_worst, bool) or not isinstance(keep_worst, int) or keep_worst < 0:
        raise InvalidParameterError(f"--keep-worst must be an integer ≥ 0; got {keep_worst!r}")
    if worst_by not in ("final", "max"):
        raise InvalidParameterError(f"--worst-by must be 'final' or 'max'; got {worst_by!r}")
    if scheduler is None and workers is None:
        return _study(grid, draws, out, threads, None, None, block_runs, keep_worst, worst_by, progress,
                      model_error, mismatch_figure)  # fmt: skip
    from .execute import dask_client

    if scheduler is None and threads is None:  # a local cluster: the cores shared among its workers
        threads = max(1, (os.cpu_count() or 1) // (workers or os.cpu_count() or 1))
    with dask_client(scheduler, workers) as client:
        cluster = scheduler or "local"
        return _study(grid, draws, out, threads, client, cluster, block_runs, keep_worst, worst_by, progress,
                      model_error, mismatch_figure)  # fmt: skip


def _study(
    grid: SweepGrid,
    draws: int,
    out: Path,
    threads: int | None,
    client: Any,
    cluster: str | None,
    block_runs: int | None,
    keep_worst: int,
    worst_by: str,
    progress: bool | None,
    model_error: str | None,
    mismatch_figure: Any,
) -> dict[str, Any]:
    """The study on ``client``'s cluster (None: here; ``cluster`` its name in the summary); the files
    written; the summary."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..batch import Variations, simulate_blocks
    from ..batch.blocks import worst_runs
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
    tables: list[Any] = []
    steps, wall_time, used_threads = 0, 0.0, 1
    candidates: dict[int, dict[str, Any]] = {}  # row of runs.parquet → series, each batch's worst
    keep = f"worst{'-max' if worst_by == 'max' else ''}:{keep_worst}" if keep_worst else ()
    for trajectory_name, solver in itertools.product(grid.trajectories, grid.solvers):
        trajectory = functools.partial(load_trajectory, trajectory_name, h0)  # built on each worker
        variations = Variations.of(
            n, dim=6, nv=robot.nv, gains=gain, period=period, noise=noise, delay_steps=delay.astype(np.int64),
            seed=grid.seed * 1_000_000 + np.arange(n), offset=offset, **mismatch,
        )  # fmt: skip
        controller = NumericalMethodsController(float(period[0]), float(gain[0]), solver=solver)
        result = simulate_blocks(
            robot, controller, trajectory, variations, keep=keep, block_runs=block_runs, client=client,
            progress=progress, duration=grid.duration, plant=grid.plant, angles=grid.angles,
            integrator=grid.integrator, threads=threads,
        )  # fmt: skip
        first_row = len(tables) * n
        candidates.update({first_row + run: kept for run, kept in result.series.items()})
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
        "engine": "dualmm.batch.simulate_blocks" + ("" if client is None else " on Dask"),
    }
    if cluster is not None:
        summary["cluster"] = cluster
    described = mean if spread is None else spread.mean  # the means the runs were drawn about
    if described is not None:
        summary["model_error"] = {
            "mean": described.record(),
            "std": None if spread is None else {k: np.asarray(v).tolist() for k, v in spread.std.items()},
        }
    worst: dict[str, Any] | None = None
    if keep_worst:  # the study's worst among each batch's worst (a superset of the study's)
        rows = np.array(sorted(candidates), dtype=np.int64)
        chosen = worst_runs({name: np.asarray(table.column(name))[rows] for name in table.column_names},
                            keep_worst, worst_by)  # fmt: skip
        worst = {"runs": rows[chosen]}
        for row in worst["runs"].tolist():
            worst.update({f"run{row}_{name}": value for name, value in candidates[row].items()})
        summary["worst_runs"] = worst["runs"].tolist()
    with OutputFolder(out, OUTPUTS, command="sweep --monte-carlo") as stage:
        pq.write_table(table, stage / "runs.parquet")
        if mismatch_figure is not None and spread is not None and spread.varies:
            figure = mismatch_figure(
                table.to_pydict(), title=f"{robot.name}: final true error, {table.num_rows} runs"
            )
            figure.savefig(stage / "mismatch.png")
        (stage / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        if worst is not None:
            np.savez(stage / "worst.npz", **worst)
    return summary
