"""``dualmm export``: a saved run in another format, a rosbag2 (MCAP) log
(:mod:`dualmm.io.rosbag2`); the options are :mod:`dualmm.io.rosbag2_cli`'s."""

from __future__ import annotations

import argparse

from ..io.rosbag2_cli import EXPORT_DESCRIPTION, EXPORT_HELP, add_export_arguments, run_export

__all__ = ["DESCRIPTION", "HELP", "add_arguments", "run"]

HELP = EXPORT_HELP
DESCRIPTION = EXPORT_DESCRIPTION


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``export`` to ``parser``."""
    add_export_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run ``dualmm export`` with the parsed options; returns the exit status."""
    return run_export(args)
