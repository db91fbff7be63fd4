"""``dualmm view``: replay a saved run in Meshcat, or write its replay page."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

from .arguments import PROG, check_output_file, positive_number
from .names import RESULT_MAX_BYTES

__all__ = ["DESCRIPTION", "HELP", "add_arguments", "run"]

HELP = "replay a saved run in Meshcat, or write its replay HTML"

DESCRIPTION = (
    "Replay a result.npz written by 'dualmm simulate' in a Meshcat viewer (or, with "
    "--html, write a self-contained replay page). The robot is rebuilt from the robot spec the result "
    "records (a bundled robot by name, any other by its URDF text; tools, locked joints, base), so a "
    "run replays after the install moved. The file is checked before use: a regular file, its arrays "
    f"within {RESULT_MAX_BYTES / 2**30:g} GiB uncompressed, every field of the expected type and shape."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``view`` to ``parser``."""
    parser.add_argument(
        "result",
        type=Path,
        nargs="?",
        default=Path("out/result.npz"),
        metavar="RESULT",
        help="a result.npz, or a folder holding one (default: out/result.npz)",
    )
    parser.add_argument(
        "--html", type=Path, metavar="FILE", help="write the replay to this HTML file and exit"
    )
    parser.add_argument(
        "--speed",
        type=positive_number,
        default=1.0,
        metavar="X",
        help="playback speed of the live replay, a multiple of real time (default: 1.0)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``dualmm view`` with the parsed options; returns the exit status."""
    if args.html is not None:
        check_output_file(args.html, "--html")
    from ..results.result import Result
    from .simulate_run import save_replay

    path = args.result / "result.npz" if args.result.is_dir() else args.result
    result = Result.load(path)  # checked: "is not a dualmm result file" for anything else
    robot = _robot_of(result)
    if args.html is not None:
        print(f"wrote {save_replay(result, robot, args.html)}")
        return 0
    from ..viewer import view

    return int(view(result, robot, speed=args.speed))


def _robot_of(result: Any) -> Any:
    """The robot a result was computed with, rebuilt from the spec it records (a bundled robot by
    name, any other from the URDF text it carries), whatever install wrote it."""
    from ..robots.loading import load_robot_from_spec

    recorded = result.parameters.get("robot") or {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot_from_spec(recorded)
    for warning in caught:
        print(f"{PROG}: warning: {' '.join(str(warning.message).split())}", file=sys.stderr)
    return robot
