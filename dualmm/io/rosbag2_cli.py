"""The command line of the ROS 2 formats: ``--xacro-arg``, ``--rosbag2`` and ``dualmm export``.

:mod:`dualmm.cli` registers these with a line each (:func:`add_xacro_arguments` in the robot
options, :func:`add_rosbag2_option` in ``simulate``'s outputs, :func:`add_export_arguments` and
:func:`run_export` for the ``export`` command, :mod:`dualmm.cli.export`); the definitions and the
handlers live here.

    dualmm simulate --robot my_description/urdf/robot.urdf.xacro --xacro-arg prefix:=left_ \\
        --package-path ~/ws/src --rosbag2 out/bag
    dualmm export out --rosbag2 out_bag       # a saved run as a rosbag2 (MCAP)
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InvalidParameterError, XacroError
from ..model.xacro import parse_xacro_arg

if TYPE_CHECKING:
    from ..model.robot import Robot
    from ..results.result import Result

__all__ = [
    "EXPORT_DESCRIPTION",
    "EXPORT_HELP",
    "add_export_arguments",
    "add_rosbag2_option",
    "add_xacro_arguments",
    "check_bag_folder",
    "run_export",
    "write_rosbag2",
    "xacro_args_from",
]


def _xacro_arg(text: str) -> tuple[str, str]:
    try:
        return parse_xacro_arg(text)
    except XacroError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_xacro_arguments(group: Any) -> None:
    """``--xacro-arg NAME:=VALUE`` (repeatable) in the robot options."""
    group.add_argument(
        "--xacro-arg",
        action="append",
        type=_xacro_arg,
        default=[],
        metavar="NAME:=VALUE",
        help="with --robot FILE.xacro (or a robot file whose urdf is one): a xacro argument, as "
        "'xacro FILE NAME:=VALUE' takes it (repeatable; overrides the robot file's [xacro.args])",
    )


def xacro_args_from(args: argparse.Namespace) -> dict[str, str] | None:
    """The ``--xacro-arg`` values by name (the last of a name wins); None when none was given.

    Raises:
        InvalidParameterError: ``--xacro-arg`` with a ``--robot`` that is neither a ``.xacro`` nor a
            ``.toml`` robot file (it would be ignored).
    """
    pairs = getattr(args, "xacro_arg", None) or []
    robot = str(getattr(args, "robot", ""))
    if pairs and not robot.lower().endswith((".xacro", ".toml")):
        raise InvalidParameterError(
            f"--xacro-arg is for a xacro robot (--robot FILE.xacro, or a robot file whose urdf is one); "
            f"got --robot {robot}"
        )
    return dict(pairs) or None


def _bag_folder(text: str) -> Path:
    """A ``--rosbag2`` folder, refused at once (before a run) when ``rosbags`` is missing."""
    try:
        import rosbags.rosbag2  # noqa: F401
    except ImportError:
        raise argparse.ArgumentTypeError(
            "writing a rosbag2 needs the 'rosbags' package: pip install 'dualmm[ros]'"
        ) from None
    return Path(text)


def check_bag_folder(bag: Path, run_folder: Path, option: str) -> None:
    """Refuse, before anything runs or is written, a ``--rosbag2`` folder that is the run's own folder
    ``run_folder`` (``option`` names it: the bag's files would replace the run's) or an existing file.

    Raises:
        InvalidParameterError: either (exit status 2).
    """
    if bag.exists() and not bag.is_dir():
        raise InvalidParameterError(f"--rosbag2 {bag} is a file, not a folder; give a folder for the bag")
    if bag.resolve() == run_folder.resolve():
        raise InvalidParameterError(
            f"--rosbag2 {bag} is the run's folder ({option} {run_folder}): its files would be replaced; "
            f"give the bag a folder of its own (e.g. --rosbag2 {run_folder / 'bag'})"
        )


def add_rosbag2_option(group: Any) -> None:
    """``--rosbag2 DIR`` in ``simulate``'s output options."""
    group.add_argument(
        "--rosbag2",
        type=_bag_folder,
        metavar="DIR",
        help="also write the run as a rosbag2 folder (MCAP storage, ROS 2 messages, sim time; see the "
        "README's topics) for ros2 bag, RViz and Foxglove (needs 'pip install dualmm[ros]')",
    )


def write_rosbag2(result: Result, robot: Robot, out: Path) -> Path:
    """``simulate --rosbag2 OUT``: the run as a rosbag2 folder (:func:`dualmm.io.rosbag2.write_rosbag2`)."""
    from .rosbag2 import write_rosbag2 as write

    return write(result, robot, out)


EXPORT_HELP = "write a saved run in another format: a rosbag2 (MCAP) log"
"""``dualmm export``'s line in ``dualmm --help``."""

EXPORT_DESCRIPTION = (
    "Write the run saved in RUN (a result.npz, or the folder holding one) as a rosbag2 folder "
    "(--rosbag2 DIR): an MCAP file and its metadata.yaml that 'ros2 bag info/play', RViz and Foxglove "
    "open, stamped with the run's simulated time (/clock). The robot is rebuilt from the spec the "
    "result records (no package needed), the scene from its file. The folder is written at once: a "
    "failure leaves it as it was."
)


def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``dualmm export``."""
    parser.add_argument(
        "run_dir", type=Path, metavar="RUN", help="a result.npz written by 'dualmm simulate', or its folder"
    )
    parser.add_argument(
        "--rosbag2", type=_bag_folder, required=True, metavar="DIR", help="the rosbag2 folder to write"
    )


def run_export(args: argparse.Namespace) -> int:
    """``dualmm export RUN --rosbag2 DIR``: exit status 0 once the folder is written."""
    from .rosbag2 import export_run

    run_folder = args.run_dir if args.run_dir.is_dir() else args.run_dir.parent
    check_bag_folder(args.rosbag2, run_folder, "RUN")
    print(f"wrote {export_run(args.run_dir, args.rosbag2)}")
    return 0
