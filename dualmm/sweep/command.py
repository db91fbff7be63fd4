"""dualmm sweep: a grid of closed-loop runs with Monte Carlo draws, on Dask.

    dualmm sweep --gains 0.5,0.7,0.9 --periods 0.01,0.02 --solvers min_norm,qp --out out/sweep
    dualmm sweep --trajectories paper,circle --samples 20 --seed 1 --q0-noise 0.05 --noise 1e-4
    dualmm sweep --scheduler tcp://scheduler-host:8786 --samples 500 --duration 10

Writes DIR/sweep.csv (and sweep.parquet with pyarrow), DIR/heatmap.png, DIR/summary.json and
DIR/manifest.json, all at once (dualmm.core.atomic.OutputFolder): the folder never mixes two sweeps.
Exit status: 0 every run has its row (stopped runs included); 1 the cluster could not be used,
or some task failed on it (its row says why); 2 bad arguments, reported as one line on stderr
before any cluster is started; 4 an output file could not be written (disk full, no
permission; the file is named and the folder keeps its previous files); 130 interrupted (Ctrl-C
cancels the pending runs, writes the finished ones and closes the cluster).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..core.atomic import OutputFolder, output_errors
from ..errors import ClusterError, InvalidParameterError, OutputError
from .metrics import METRICS, REDUCTION_NAMES
from .options import LIBRARY, command_values, grid_values

if TYPE_CHECKING:
    from .grid import SweepGrid

__all__ = ["DESCRIPTION", "HELP", "add_arguments", "grid_from_args", "run"]

HELP = "run a grid of closed-loop simulations (gains × periods × solvers × trajectories × draws) on Dask"

DESCRIPTION = __doc__
"""The command's description for ``--help`` (examples and exit status)."""

PROG = "dualmm"

OUTPUTS = ("sweep.csv", "sweep.parquet", "heatmap.png", "summary.json")
"""The files a sweep writes into its folder."""

EXIT_OUTPUT = 4
"""Exit status of an output file that could not be written."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``sweep`` options to ``parser``. Values are read as text and checked by :func:`run`."""
    grid = parser.add_argument_group("grid (comma-separated values; every combination is run)")
    grid.add_argument(
        "--gains",
        default="0.5,0.7,0.9",
        metavar="W,...",
        help="gains W, each in (0, 1), the same on all six task rows (default: 0.5,0.7,0.9)",
    )
    grid.add_argument(
        "--periods", default="0.01,0.02", metavar="T0,...", help="control periods T0 [s] (default: 0.01,0.02)"
    )
    grid.add_argument(
        "--solvers",
        default="min_norm",
        metavar="NAME,...",
        help="velocity solvers: min_norm, damped, weighted, qp (default: min_norm)",
    )
    grid.add_argument(
        "--trajectories",
        default="paper",
        metavar="NAME,...",
        help=f"library trajectories ({', '.join(LIBRARY)}) or CSV files readable by "
        "every worker (default: paper)",
    )
    grid.add_argument(
        "--noise",
        default="0",
        metavar="STD,...",
        help="measurement-noise standard deviations on h [m, rad] (default: 0)",
    )
    grid.add_argument(
        "--delay",
        "--delay-steps",
        dest="delay",
        default="0",
        metavar="STEPS,...",
        help="measurement delays [periods] (default: 0)",
    )
    grid.add_argument(
        "--refines",
        default="0",
        metavar="N,...",
        help="Gauss-Newton corrections of each command per period (see 'dualmm simulate --refine') "
        "(default: 0)",
    )
    draws = parser.add_argument_group("Monte Carlo draws (the same draws in every grid cell)")
    draws.add_argument("--samples", default="1", metavar="N", help="draws per grid cell (default: 1)")
    draws.add_argument("--seed", default="0", metavar="S", help="seed of the draws (default: 0)")
    draws.add_argument(
        "--q0-noise",
        default="0",
        metavar="RAD",
        help="std of the start offsets of every arm joint [rad] (default: 0)",
    )
    draws.add_argument(
        "--platform-noise",
        default="0",
        metavar="STD",
        help="std of the start offsets of the platform x, y [m] and heading [rad] (default: 0)",
    )
    runs = parser.add_argument_group("runs")
    runs.add_argument(
        "--duration",
        metavar="S",
        help="simulated time of each run [s] (default: the trajectory's own, 30 s for paper)",
    )
    runs.add_argument(
        "--tol-position",
        default="1e-3",
        metavar="M",
        help="convergence threshold on x, y, z, d [m] (default: 1e-3)",
    )
    runs.add_argument(
        "--tol-angle",
        default="1e-3",
        metavar="RAD",
        help="convergence threshold on theta, phi [rad] (default: 1e-3)",
    )
    runs.add_argument(
        "--angles",
        default="spherical",
        metavar="NAME",
        help="formation angles: spherical or paper (default: spherical)",
    )
    runs.add_argument(
        "--integrator",
        default="lie",
        metavar="NAME",
        help="state update: lie (exact on SE(2)) or euler (the paper's Eq. (5)) (default: lie)",
    )
    runs.add_argument(
        "--plant",
        default="actuated",
        metavar="NAME",
        help="actuated (the robot's speed, acceleration and position limits applied) or ideal (the paper's "
        "v_ref = v) (default: actuated)",
    )
    output = parser.add_argument_group("output")
    output.add_argument("--out", default="sweep", metavar="DIR", help="output folder (default: sweep)")
    output.add_argument(
        "--metric",
        default="convergence_time",
        metavar="COLUMN",
        help=f"column shown by the heat map: {', '.join(METRICS)} (default: convergence_time, "
        "the first time after which every |e| stays below its threshold)",
    )
    output.add_argument(
        "--reduce",
        default="median",
        metavar="HOW",
        help=f"reduction of each heat-map cell over trajectories, noises, delays, refines and draws: "
        f"{', '.join(REDUCTION_NAMES)} (default: median)",
    )
    output.add_argument("--no-progress", action="store_true", help="no progress bar (default: on a terminal)")
    batched = parser.add_argument_group("batched engine")
    batched.add_argument(
        "--monte-carlo",
        metavar="N",
        help="N seeded runs per grid cell on dualmm.simulate_batch (every core, one compiled call a block of "
        "runs; with --workers or --scheduler one Dask task a block, --batch-size runs); writes runs.parquet "
        "and summary.json; any solver (qp: the default limits), --refines 0",
    )
    batched.add_argument(
        "--threads", metavar="N", help="--monte-carlo: threads (default: every core; per worker on a cluster)"
    )
    batched.add_argument(
        "--model-error",
        metavar="FILE.toml|NAME=STD,...",
        help="--monte-carlo: each run's plant moves a robot drawn about the controller's model: a TOML "
        "file's [model_error] (means) and [model_error_std] (spreads), or spreads NAME=STD of joint_origin "
        "[m], encoder_offset [rad], wheel_radius, slip, tool_offset [m, rad] (every entry of the field). "
        "runs.parquet's errors are then the true ones, with a column per varied parameter; writes "
        "mismatch.png (final true error against each)",
    )
    batched.add_argument(
        "--keep-worst",
        metavar="K",
        help="--monte-carlo: also write worst.npz, the full series of the K runs with the largest error "
        "(run a second time; default: 0, none)",
    )
    batched.add_argument(
        "--worst-by",
        default="final",
        metavar="HOW",
        help="--keep-worst: rank by the final error (final) or the largest along the run (max) "
        "(default: final)",
    )
    cluster = parser.add_argument_group("cluster")
    cluster.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on this Dask scheduler's cluster (default: a local cluster, closed after the sweep)",
    )
    cluster.add_argument(
        "--workers",
        metavar="N",
        help="local cluster: worker processes (default: one per "
        "core); --scheduler: wait for at least N workers",
    )
    cluster.add_argument(
        "--batch-size",
        metavar="N",
        help="runs per Dask task (default: planned from a timed calibration run so that a task "
        "holds about 0.5 s of work and every worker gets at least 4 tasks)",
    )
    cluster.add_argument(
        "--progress-file",
        metavar="PATH",
        help='append one JSON line {"done", "total", "failed", "elapsed"} to PATH as each task '
        "finishes (progress without a terminal, e.g. tail -f PATH)",
    )


def grid_from_args(args: argparse.Namespace) -> SweepGrid:
    """The checked :class:`SweepGrid` of the parsed options.

    Raises:
        InvalidParameterError: a malformed or out-of-range option (also TrajectoryFileError for a
            bad CSV trajectory); the message names the option.
    """
    from .grid import SweepGrid

    return SweepGrid(**grid_values(args))


def run(args: argparse.Namespace, mismatch_figure: Any = None) -> int:
    """Run the sweep of the parsed options; returns the exit status (see the module docstring).
    ``mismatch_figure``: table → Figure of ``--monte-carlo --model-error``'s mismatch.png
    (:func:`dualmm.plots.mismatch.plot_mismatch`, which the command line passes).

    Every option is checked before a cluster is started; a bad one is one ``dualmm: error:``
    line on stderr and status 2.
    """
    try:  # the checks that need no library first: a bad value is refused at once
        values = grid_values(args)
        options = command_values(args)
        on_dask = options["monte_carlo"] is None or options["scheduler"] or options["workers"]
        if on_dask and importlib.util.find_spec("distributed") is None:
            raise InvalidParameterError(
                "dualmm sweep needs dask.distributed: pip install 'dualmm[sweep]' (in a clone of dualmm: "
                "pip install '.[sweep]')"
            )
        from .grid import SweepGrid  # the library: the CSV trajectories' contents, the memory

        grid = SweepGrid(**values)
    except ValueError as exc:  # InvalidParameterError, TrajectoryFileError
        return _fail(str(exc), 2)
    if options["monte_carlo"] is not None:  # the batched engine, here or on a cluster
        return _monte_carlo(
            grid, options, Path(args.out), False if args.no_progress else None, mismatch_figure
        )
    metric, reduction = options["metric"], options["reduction"]
    scheduler, workers, batch_size = options["scheduler"], options["workers"], options["batch_size"]
    from .output import (
        plot_heat_map,
        save_heat_map,
        sweep_summary,
        write_csv,
        write_parquet,
        write_summary,
    )

    out = Path(args.out)
    try:
        with output_errors(out):  # an unusable folder fails before the cluster starts
            out.mkdir(parents=True, exist_ok=True)
        if args.progress_file is not None:
            progress_path = Path(args.progress_file)
            with output_errors(progress_path):
                progress_path.write_text("", encoding="utf-8")  # writable, and empty
    except OutputError as exc:
        return _fail(str(exc), EXIT_OUTPUT)

    from .execute import dask_client, execute

    specs = grid.runs()
    progress = False if args.no_progress else None
    try:
        with dask_client(scheduler, workers) as client:
            outcome = execute(
                client,
                specs,
                progress=progress,
                cluster=scheduler or "local",
                batch_size=batch_size,
                progress_file=args.progress_file,
            )
    except ClusterError as exc:
        return _fail(str(exc), 1)
    except KeyboardInterrupt:  # before any run was submitted, or while the cluster closed
        print(f"{PROG}: interrupted: the runs were cancelled and the cluster closed", file=sys.stderr)
        return 130

    folder = OutputFolder(out, OUTPUTS, command="sweep")
    try:
        with folder as stage:
            files = [write_csv(outcome.rows, stage / "sweep.csv")]
            parquet = write_parquet(outcome.rows, stage / "sweep.parquet")
            if parquet is not None:
                files.append(parquet)
            files.append(
                save_heat_map(plot_heat_map(outcome.rows, grid, metric, reduction), stage / "heatmap.png")
            )
            summary = sweep_summary(grid, outcome, metric, reduction, files)
            files.append(write_summary(summary, stage / "summary.json"))
    except OutputError as exc:
        return _fail(f"{exc}; the {len(outcome.rows)} runs' table was not saved", EXIT_OUTPUT)
    files = folder.written

    if outcome.interrupted:
        print(
            f"{PROG}: interrupted: the {len(outcome.rows)} of {len(specs)} runs finished were written to "
            f"{out / 'sweep.csv'}; the rest were cancelled and the cluster closed",
            file=sys.stderr,
        )
        return 130
    statuses = ", ".join(f"{count} {status}" for status, count in summary["status"].items())
    print(
        f"{len(outcome.rows)} runs on {len(outcome.workers)} worker(s) ({outcome.cluster}) in "
        f"{outcome.wall_time:.3g} s, {summary['runs_per_second'] or 0:.3g} runs/s, "
        f"{outcome.batching['tasks']} tasks: {statuses}"
    )
    print("wrote " + ", ".join(str(path) for path in files))
    if outcome.task_failures:
        return _fail(
            f"{len(outcome.task_failures)} task(s) failed on the cluster: runs {outcome.task_failures}", 1
        )
    return 0


def _monte_carlo(
    grid: SweepGrid, options: dict[str, Any], out: Path, progress: bool | None, figure: Any
) -> int:
    """``--monte-carlo``: the grid on the batched engine (:mod:`dualmm.sweep.monte_carlo`), in this
    process or, with ``--workers``/``--scheduler``, one Dask task per block of runs."""
    from .monte_carlo import run_monte_carlo

    try:
        summary = run_monte_carlo(
            grid, options["monte_carlo"], out, options["threads"], scheduler=options["scheduler"],
            workers=options["workers"], block_runs=options["batch_size"], keep_worst=options["keep_worst"],
            worst_by=options["worst_by"], progress=progress, model_error=options["model_error"],
            mismatch_figure=figure,
        )  # fmt: skip
    except OutputError as exc:
        return _fail(str(exc), EXIT_OUTPUT)
    except ClusterError as exc:
        return _fail(str(exc), 1)
    except ValueError as exc:
        return _fail(str(exc), 2)
    print(
        f"{summary['runs']} runs, {summary['steps']} steps in {summary['wall_time']:.3g} s "
        f"({(summary['steps_per_second'] or 0) / 1e6:.3g} × 10⁶ steps/s, {summary['threads']} threads): "
        f"{summary['completed']} completed, {summary['converged']} converged"
        + (f" (Dask: {summary['cluster']})" if "cluster" in summary else "")
        + f"; wrote {out / 'runs.parquet'}, {out / 'summary.json'}"
        + (f", {out / 'worst.npz'}" if "worst_runs" in summary else "")
    )
    return 0


def _fail(message: str, status: int) -> int:
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    return status
