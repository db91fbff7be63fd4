"""``dualmm stability``: the law's stability region on the robot, measured beside the linear theory.

    dualmm stability --gains 0.1,0.3,0.5,0.7,0.9 --periods 0.02,0.05 --delays 0,1,2,5 --out out/stability

For each (gain W = w I, period T0, measurement delay d) the robot holds a step of its formation
(``dualmm.batch.stability_map.STEP``) for ``--steps`` periods (all cells of one period in one
batched call, ``dualmm.simulate_batch``); writes DIR/stability.csv (gain, period, delay, converged,
theory_stable, error_growth, spectral_radius, final_error, max_error, status) and DIR/stability.png
(the measured region over the theory's boundary w = 1 − 2 sin(π/(4d + 2)), docs/DESIGN.md §4b).
Exit status: 0 written; 2 bad arguments; 4 an output file could not be written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .arguments import UsageError, check_output_folder
from .names import MAX_DELAY_STEPS, MIN_PERIOD

__all__ = ["DESCRIPTION", "FORMATTER", "HELP", "OUTPUTS", "add_arguments", "run"]

HELP = "measure the law's stability region (gain × period × delay) on the robot beside the linear theory"

DESCRIPTION = __doc__

FORMATTER = argparse.RawDescriptionHelpFormatter

OUTPUTS = ("stability.csv", "stability.png")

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


def _values(text: str, option: str, kind: type, low: float, high: float | None) -> list:  # type: ignore[type-arg]
    try:
        values = [kind(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise UsageError(f"{option} must be a comma-separated list of numbers; got {text!r}") from None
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
    check_output_folder(args.out)
    import csv

    from ..batch.stability_map import COLUMNS, stability_table
    from ..core.atomic import OutputFolder
    from ..plots.stability import plot_stability_map
    from ..robots.loading import load_robot

    robot = load_robot(visuals=False)
    table = stability_table(
        robot, gains, periods, delays, steps=args.steps, plant=args.plant, threads=args.threads
    )
    with OutputFolder(args.out, outputs=OUTPUTS, command="stability") as stage:
        with open(stage / "stability.csv", "w", newline="") as file:
            writer = csv.writer(file)
            writer.writerow(COLUMNS)
            for i in range(len(table["gain"])):
                writer.writerow([_cell(table[name][i]) for name in COLUMNS])
        figure = plot_stability_map(table, title=f"{robot.name}, {args.plant} plant, {args.steps} periods")
        figure.savefig(stage / "stability.png")
    converged = int(table["converged"].sum())
    agree = int((table["converged"] == table["theory_stable"]).sum())
    print(
        f"{len(table['gain'])} cells: {converged} converged; measured = theory in {agree}; "
        f"wrote {args.out / 'stability.csv'} and {args.out / 'stability.png'}"
    )
    return 0


def _cell(value: object) -> object:
    import numpy as np

    if isinstance(value, (bool, np.bool_)):
        return str(bool(value)).lower()
    if isinstance(value, np.generic):
        return value.item()
    return value
