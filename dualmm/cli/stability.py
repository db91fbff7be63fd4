"""``dualmm stability``: the law's stability region on the robot, measured beside the linear theory.

    dualmm stability --gains 0.1,0.3,0.5,0.7,0.9 --periods 0.02,0.05 --delays 0,1,2,5 --out out/stability

For each (gain W = w I, period T0, measurement delay d) the robot holds a step of its formation
(``dualmm.batch.stability_map.STEP``) for ``--steps`` periods (all cells of one period in one
batched call, ``dualmm.simulate_batch``); writes DIR/stability.csv (gain, period, delay, converged,
theory_stable, error_growth, spectral_radius, final_error, max_error, status) and DIR/stability.png
(the measured region over the theory's boundary w = 1 − 2 sin(π/(4d + 2)), docs/DESIGN.md §4b).

With ``--noise STD,...`` also DIR/noise.csv and DIR/noise.png: the steady error std under white
measurement noise of each std, over ``--noise-runs`` seeded runs holding h0 on the ideal plant at
W = ``--noise-gain`` I and the first period, for each delay stable at that gain, beside its closed
form (``dualmm.batch.noise_map``). ``--workers N`` (a local Dask cluster on 127.0.0.1) or
``--scheduler ADDRESS`` runs the batches on Dask, one task per block of runs.
Exit status: 0 written; 1 the cluster could not be used; 2 bad arguments; 4 an output file could not
be written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import InvalidParameterError
from ..sweep.options import MAX_LOCAL_WORKERS, check_scheduler_address, parse_list
from .arguments import UsageError, check_output_folder
from .names import MAX_DELAY_STEPS, MAX_NOISE_STD, MIN_PERIOD

__all__ = ["DESCRIPTION", "FORMATTER", "HELP", "OUTPUTS", "add_arguments", "run"]

HELP = "measure the law's stability region (gain × period × delay) on the robot beside the linear theory"

DESCRIPTION = __doc__

FORMATTER = argparse.RawDescriptionHelpFormatter

OUTPUTS = ("stability.csv", "stability.png", "noise.csv", "noise.png")

PLANTS = ("actuated", "ideal", "linear")
"""``dualmm.batch.stability_map.PLANTS``."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``stability`` to ``parser``."""
    parser.add_argument(
        "--gains", default="0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9,0.95", metavar="W,...",
        help="gains w in (0, 1), W = w I (default: 0.1 … 0.95)",
    )  # fmt: skip
    parser.add_argument("--periods", default="0.02,0.05,0.1", metavar="T0,...", help="periods T0 [s]")
    parser.add_argument("--delays", default="0,1,2,5", metavar="D,...", help="measurement delays [periods]")
    parser.add_argument("--steps", type=int, default=400, help="periods per cell (default: 400)")
    parser.add_argument("--plant", choices=PLANTS, default="actuated", help="plant (default: actuated)")
    parser.add_argument("--threads", type=int, default=None, help="threads (default: every core)")
    parser.add_argument("--out", type=Path, default=Path("out/stability"), help="output folder")
    parser.add_argument(
        "--noise", default=None, metavar="STD,...", help="also the noise figure at these noise stds [m, rad]"
    )
    parser.add_argument("--noise-gain", type=float, default=0.6, help="the noise figure's w (default: 0.6)")
    parser.add_argument(
        "--noise-runs", type=int, default=1000, help="seeded runs a noise std (default: 1000)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (default: on a terminal)")
    parser.add_argument(
        "--workers", type=int, default=None, help="a local Dask cluster of N worker processes"
    )
    parser.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:PORT", help="an existing Dask cluster"
    )


def _values(text: str, option: str, kind: type, low: float, high: float | None) -> list:  # type: ignore[type-arg]
    """The list ``text`` of ``option`` as the sweep reads its lists (:func:`parse_list`: no empty item,
    numbers of ``kind``, finite), each within [low, high]."""
    try:
        values = list(parse_list(option, text, kind))
    except InvalidParameterError as exc:
        raise UsageError(str(exc)) from None
    if not values or any(not (low <= v and (high is None or v <= high)) for v in values):
        bound = f"[{low:g}, {high:g}]" if high is not None else f"≥ {low:g}"
        raise UsageError(f"{option} must be values in {bound}; got {text!r}")
    return values


def run(args: argparse.Namespace) -> int:
    """Run ``dualmm stability`` with the parsed options; returns the exit status."""
    gains = _values(args.gains, "--gains", float, 1e-9, 1 - 1e-9)
    periods = _values(args.periods, "--periods", float, MIN_PERIOD, None)
    delays = _values(args.delays, "--delays", int, 0, MAX_DELAY_STEPS)
    if args.steps < 8:
        raise UsageError(f"--steps must be ≥ 8; got {args.steps}")
    noises = None if args.noise is None else _values(args.noise, "--noise", float, 1e-12, MAX_NOISE_STD)
    if not 0.0 < args.noise_gain < 1.0:
        raise UsageError(f"--noise-gain must be in (0, 1); got {args.noise_gain}")
    if args.noise_runs < 2:
        raise UsageError(f"--noise-runs must be ≥ 2; got {args.noise_runs}")
    if args.workers is not None and not 1 <= args.workers <= MAX_LOCAL_WORKERS:
        raise UsageError(f"--workers must be in [1, {MAX_LOCAL_WORKERS}]; got {args.workers}")
    if args.scheduler is not None:
        try:
            check_scheduler_address(args.scheduler)
        except InvalidParameterError as exc:
            raise UsageError(str(exc)) from None
    check_output_folder(args.out)
    if args.workers is None and args.scheduler is None:
        return _write(args, gains, periods, delays, noises, None)
    import sys

    from ..errors import ClusterError
    from ..sweep.execute import dask_client

    try:
        with dask_client(args.scheduler, args.workers) as client:
            return _write(args, gains, periods, delays, noises, client)
    except ClusterError as exc:
        print(f"dualmm: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1


def _write(
    args: argparse.Namespace,
    gains: list[float],
    periods: list[float],
    delays: list[int],
    noises: list[float] | None,
    client: Any,
) -> int:
    """The tables and figures into ``args.out``; the summary line."""
    import csv

    from ..batch.noise_map import NOISE_COLUMNS, noise_table
    from ..batch.stability_map import COLUMNS, stability_table
    from ..core.atomic import OutputFolder
    from ..plots.stability import plot_noise_response, plot_stability_map
    from ..robots.loading import load_robot

    robot = load_robot(visuals=False)
    progress = False if args.no_progress else None
    table = stability_table(
        robot, gains, periods, delays, steps=args.steps, plant=args.plant, threads=args.threads,
        client=client, progress=progress,
    )  # fmt: skip
    noise = None
    if noises is not None:
        noise = noise_table(
            robot, noises, delays, gain=args.noise_gain, period=periods[0], runs=args.noise_runs,
            steps=args.steps, client=client, progress=progress,
        )  # fmt: skip
    with OutputFolder(args.out, outputs=OUTPUTS, command="stability") as stage:
        for name, columns, rows in (("stability", COLUMNS, table), ("noise", NOISE_COLUMNS, noise)):
            if rows is None:
                continue
            with open(stage / f"{name}.csv", "w", newline="") as file:
                writer = csv.writer(file)
                writer.writerow(columns)
                for i in range(len(rows[columns[0]])):
                    writer.writerow([_cell(rows[column][i]) for column in columns])
        figure = plot_stability_map(table, title=f"{robot.name}, {args.plant} plant, {args.steps} periods")
        figure.savefig(stage / "stability.png")
        if noise is not None:
            plot_noise_response(noise).savefig(stage / "noise.png")
    import numpy as np

    converged = int(table["converged"].sum())
    agree = int((table["converged"] == table["theory_stable"]).sum())
    wrote = [args.out / "stability.csv", args.out / "stability.png"]
    if noise is not None:
        wrote += [args.out / "noise.csv", args.out / "noise.png"]
        worst = float(np.max(np.abs(noise["ratio"] - 1.0)))
        print(f"noise: {len(noise['noise'])} points, measured / closed form within {100 * worst:.1f} %")
    print(
        f"{len(table['gain'])} cells: {converged} converged; measured = theory in {agree}; "
        f"wrote {', '.join(str(path) for path in wrote)}"
    )
    return 0


def _cell(value: object) -> object:
    import numpy as np

    if isinstance(value, (bool, np.bool_)):
        return str(bool(value)).lower()
    if isinstance(value, np.generic):
        return value.item()
    return value
