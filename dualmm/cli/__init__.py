"""The ``dualmm`` command: ``dualmm simulate`` runs an experiment and writes what it shows.

    dualmm simulate                        # the paper's Section 4 scenario, into out/
    dualmm simulate --trajectory circle --solver qp --out out/circle
    dualmm simulate --trajectory my_path.csv --period 0.01 --gains 0.8
    dualmm simulate --task formation+twist # hold the grasps' twist about the object too
    dualmm simulate --robot youbot5 --task object-pose --solver qp   # the full pose of both grasps
    dualmm view out/result.npz             # replay a saved run in Meshcat
    dualmm formation --robot my_robot.toml # h0 where the robot starts; --csv-template FILE
    dualmm sweep --gains 0.5,0.7,0.9       # a grid of runs on Dask (dualmm/sweep/)
    dualmm stability --delays 0,1,2,5      # the law's stability region beside its theory

Exit status (:data:`EXIT_STATUSES`): 0 success; 1 the run stopped early (a failed solve; its results
are still written); 2 bad arguments or input, reported as one ``dualmm: error: ...`` line on stderr;
3 the run completed but a check of its verdict failed (:mod:`dualmm.results.verdict`): it did not
track (a final error above 1 cm or 0.05 rad), broke a position or speed limit, overloaded a joint
with its payload, overstressed the object, did not hold the grasp or, through a ``--scene``, did not
keep the safety distance (one ``dualmm: warning:`` line per cause); 4 an output file could not be
written (disk full, no permission, ...: one ``dualmm: error:`` line naming the file; the output
folder keeps the previous run's files, untouched); 130 interrupted by Ctrl-C (``simulate`` writes
the steps done, marked ``interrupted``; ``sweep`` writes the runs finished); 141 the reader of
stdout went away (``dualmm ... | head``: nothing more is printed); 143 ended by SIGTERM, handled as
Ctrl-C.

The files of a run are written all at once (:class:`dualmm.core.atomic.OutputFolder`): the output
folder never mixes two runs, and ``manifest.json`` lists the files of the run that wrote it.

**Subcommands.** Each is one module of this package, named in :data:`COMMANDS`, with ``HELP`` (its
line in ``dualmm --help``), ``add_arguments(parser)`` and ``run(args) -> int``. A subcommand
module imports nothing heavy at its top (its ``run`` imports what it needs), and only the
subcommand named on the command line has its options built, so ``dualmm --help``, ``--version``
and every refusal of a bad argument answer without importing numpy, numba or Pinocchio. To add
a subcommand, add its module and one line to :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import Any

from ..errors import DualmmError, OutputError
from .arguments import (
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_OUTPUT,
    EXIT_STATUS_HELP,
    EXIT_STATUSES,
    EXIT_TERMINATED,
    EXIT_USAGE,
    PROG,
    Parser,
    Terminated,
    UsageError,
)
from .signals import interrupts

__all__ = [
    "COMMANDS",
    "EXIT_STATUSES",
    "SIMULATE_OUTPUTS",
    "build_parser",
    "format_summary",
    "main",
    "robot_from_args",
    "scenario_from_args",
    "start_from_args",
]

COMMANDS: dict[str, str] = {
    "simulate": "dualmm.cli.simulate",
    "view": "dualmm.cli.view",
    "formation": "dualmm.cli.formation",
    "sweep": "dualmm.cli.sweep",
    "stability": "dualmm.cli.stability",
    "export": "dualmm.cli.export",
}
"""Every subcommand and the module that defines it (``HELP``, ``add_arguments``, ``run``), in the
order ``dualmm --help`` lists them."""

_HEAVY = {  # names of the package's API whose modules import the library (PEP 562, below)
    "SIMULATE_OUTPUTS": "dualmm.cli.names",
    "format_summary": "dualmm.cli.simulate_run",
    "robot_from_args": "dualmm.cli.scenario",
    "scenario_from_args": "dualmm.cli.scenario",
    "start_from_args": "dualmm.cli.scenario",
}


def __getattr__(name: str) -> Any:
    if name in _HEAVY:
        return getattr(importlib.import_module(_HEAVY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def build_parser(only: str | None = None) -> Parser:
    """The ``dualmm`` parser and its subcommands.

    Args:
        only: build the options of this subcommand only (the others are listed with their help
            line); None builds every subcommand's options.
    """
    parser = Parser(
        prog=PROG,
        description="Cooperative control of a dual-arm mobile manipulator by numerical methods "
        "(the paper's Eq. (10)-(11) on a KUKA youBot with two arms).",
        epilog=f"{EXIT_STATUS_HELP} See '{PROG} COMMAND --help' for each command's options.",
    )
    parser.add_argument("--version", action=_VersionAction, help="show the version and exit")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        subparser = subparsers.add_parser(
            name,
            help=module.HELP,
            description=getattr(module, "DESCRIPTION", None),
            epilog=EXIT_STATUS_HELP,
            formatter_class=getattr(module, "FORMATTER", argparse.HelpFormatter),
        )
        if only is None or only == name:
            module.add_arguments(subparser)
            subparser.set_defaults(run=module.run)
    return parser


def _command_of(argv: Sequence[str]) -> str:
    """The subcommand ``argv`` names ('' if none: then no subcommand's options are needed)."""
    for token in argv:
        if not token.startswith("-"):
            return token if token in COMMANDS else ""
    return ""


class _VersionAction(argparse.Action):
    """``--version``: :data:`dualmm.core.version.__version__`, which pyproject.toml reads as the
    distribution's version (the one place it is written; no scan of the installed distributions)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, *args: Any) -> None:
        print(f"{parser.prog} {_version()}")
        parser.exit()


def _version() -> str:
    from ..core.version import __version__

    return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dualmm`` command with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    program = argv is None  # the dualmm command itself, not a call from Python
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        with interrupts(last=program):
            args = build_parser(_command_of(argv)).parse_args(argv)
            return int(args.run(args))
    except OutputError as exc:  # before DualmmError, its parent
        return _fail(str(exc), EXIT_OUTPUT)
    except (UsageError, DualmmError) as exc:
        return _fail(str(exc))
    except RecursionError:  # a hostile input nested beyond what a parser can follow
        return _fail(
            "an input is nested too deeply to be read (a TOML or JSON file with thousands of levels?)"
        )
    except MemoryError:
        return _fail("out of memory reading or running the input; give a smaller file or a shorter run")
    except BrokenPipeError:  # the reader of stdout went away (dualmm ... | head): nothing to say
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:  # reading an input (writes raise OutputError)
        return _fail(f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": "))
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    except KeyboardInterrupt as exc:  # Terminated too (SIGTERM)
        terminated = isinstance(exc, Terminated)
        print(f"{PROG}: {'terminated (SIGTERM)' if terminated else 'interrupted'}", file=sys.stderr)
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED


def _silence_stdout() -> None:
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _fail(message: str, status: int = EXIT_USAGE) -> int:
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    return status
