"""``dualmm sweep``: the options and the run are :mod:`dualmm.sweep.command`'s (Dask is imported
only when a sweep executes); this module registers them without importing them until the command
line names ``sweep``."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["FORMATTER", "HELP", "add_arguments", "run"]

HELP = "run a grid of closed-loop simulations (gains × periods × solvers × trajectories × draws) on Dask"
"""``dualmm.sweep.command.HELP``."""

FORMATTER = argparse.RawDescriptionHelpFormatter


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``sweep`` to ``parser`` (and its description)."""
    from ..sweep import command

    parser.description = command.DESCRIPTION
    command.add_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run ``dualmm sweep`` with the parsed options; returns the exit status."""
    from ..sweep import command

    figure: Any = None
    if getattr(args, "model_error", None) is not None:  # the figure of a Monte Carlo model mismatch
        from ..plots.mismatch import plot_mismatch

        figure = plot_mismatch
    return command.run(args, mismatch_figure=figure)
