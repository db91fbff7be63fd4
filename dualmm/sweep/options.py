"""The sweep's options and their checks, without the library: a bad value is refused before numpy,
numba or Pinocchio are imported, by the same functions whether it came from the command line or
from Python.

:data:`GRID_OPTIONS` is one row per option that fills a field of :class:`~dualmm.sweep.grid.SweepGrid`:
its flag, the field, whether it takes comma-separated values (an *axis* of the grid) or one value,
the kind of each value and its check. ``dualmm sweep`` reads the text of every option with
:func:`grid_values` (which also checks the values); :class:`~dualmm.sweep.grid.SweepGrid` calls
:func:`check_grid` on its own fields, so the command line and the API refuse the same things
with the same messages. What needs the library — a CSV trajectory's contents, whether the longest
run fits in memory — the grid checks after these. :func:`command_values` reads the options that
only the command has (the heat map's metric and reduction, the cluster).

To add an option: its ``add_argument`` in :mod:`dualmm.sweep.command`, its field in ``SweepGrid``
(and ``RunSpec``), and one :class:`Option` row here with a check (the functions below, or a new
one); ``tests/test_sweep_options.py`` keeps the three in step.

The bounds are plain copies of the library's (:mod:`dualmm.core.run_limits`, the solvers', the
trajectories' and the formation's names), so that this module imports nothing heavy;
``tests/test_cli_fast.py`` checks that each equals the library's own.
"""

from __future__ import annotations

import argparse
import math
import numbers
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.user_files import MAX_TABLE_BYTES, check_regular_file
from ..errors import InvalidParameterError, TrajectoryFileError
from .metrics import METRICS, REDUCTION_NAMES

__all__ = [
    "ANGLE_CONVENTIONS",
    "GRID_OPTIONS",
    "INTEGRATORS",
    "LIBRARY",
    "MAX_DELAY_STEPS",
    "MAX_LOCAL_WORKERS",
    "MAX_NOISE_STD",
    "MAX_REFINE",
    "MAX_SEED",
    "MAX_SWEEP_RUNS",
    "MIN_PERIOD",
    "PLANTS",
    "SOLVERS",
    "Option",
    "check_grid",
    "check_scheduler_address",
    "command_values",
    "grid_size",
    "grid_values",
    "is_csv_trajectory",
    "parse_list",
]

LIBRARY = ("paper", "circle", "lemniscate", "line", "doorway")
"""``dualmm.trajectories.LIBRARY``: the library trajectories' names."""

SOLVERS = ("min_norm", "damped", "weighted", "qp")
"""``dualmm.solvers.SOLVERS``: the solvers' names."""

ANGLE_CONVENTIONS = ("spherical", "paper")
"""``dualmm.tasks.formation.ANGLE_CONVENTIONS``."""

INTEGRATORS = ("lie", "euler")
"""The state updates: ``lie`` (exact on SE(2)) or ``euler`` (the paper's Eq. (5))."""

PLANTS = ("actuated", "ideal")
"""The plants a sweep runs on (MuJoCo is not offered: a sweep's runs are the kinematic loop's)."""

MIN_PERIOD = 1e-6
MAX_NOISE_STD = 10.0
MAX_DELAY_STEPS = 1_000_000
MAX_REFINE = 20
MAX_SEED = 2**63 - 1
MAX_SWEEP_RUNS = 1_000_000
MAX_LOCAL_WORKERS = 256
"""``dualmm.core.run_limits``' bounds (T0 [s], noise std [m, rad], delay [periods], corrections per
period, seed, runs of a sweep, local workers)."""

_SCHEDULER_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


# --- the checks of one value ------------------------------------------------------------------
# Each takes the option's flag and the value and returns None, or raises InvalidParameterError
# naming the flag, the value and what is expected. Numbers are Python or numpy numbers (numpy
# registers its scalars with ``numbers``); bools, strings and other objects are refused, never
# converted.


def _real(flag: str, value: Any, expected: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"{flag} must be {expected}; got {value!r}")
    return float(value)


def positive_finite(flag: str, value: Any) -> None:
    """A finite number > 0."""
    number = _real(flag, value, "a finite number > 0")
    if not math.isfinite(number) or number <= 0.0:
        raise InvalidParameterError(f"{flag} must be a finite number > 0; got {value!r}")


def non_negative(flag: str, value: Any, maximum: float | None = None) -> None:
    """A finite number ≥ 0 and (if given) ≤ ``maximum``."""
    expected = "a finite number ≥ 0" + ("" if maximum is None else f" and ≤ {maximum:g}")
    number = _real(flag, value, expected)
    if not math.isfinite(number) or number < 0.0 or (maximum is not None and number > maximum):
        raise InvalidParameterError(f"{flag} must be {expected}; got {value!r}")


def integer(flag: str, value: Any, minimum: int, maximum: int | None = None) -> None:
    """An integer (not a bool, not a float such as 2.0) in [minimum, maximum]."""
    expected = f"an integer ≥ {minimum}" + ("" if maximum is None else f" and ≤ {maximum}")
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidParameterError(f"{flag} must be {expected}; got {value!r}")
    number = int(value)
    if number < minimum or (maximum is not None and number > maximum):
        raise InvalidParameterError(f"{flag} must be {expected}; got {value!r}")


def choice(flag: str, value: Any, options: Iterable[str]) -> None:
    """One of ``options``."""
    options = tuple(options)
    if not isinstance(value, str) or value not in options:
        raise InvalidParameterError(f"{flag} must be one of {', '.join(map(repr, options))}; got {value!r}")


def gain(flag: str, value: Any) -> None:
    """W, strictly in (0, 1): the error shrinks by W every period (Eq. (10))."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 < float(value) < 1.0:
        raise InvalidParameterError(f"{flag} must be numbers strictly between 0 and 1; got {value!r}")


def period(flag: str, value: Any) -> None:
    """T0 [s]: finite and ≥ :data:`MIN_PERIOD` (``dualmm.core.run_limits.check_period``)."""
    positive_finite(flag, value)
    if float(value) < MIN_PERIOD:
        raise InvalidParameterError(
            f"{flag} must be a period of at least {MIN_PERIOD:g} s (dualmm.core.run_limits.MIN_PERIOD); "
            f"got {value!r}"
        )


def solver(flag: str, value: Any) -> None:
    """A solver's name."""
    if value not in SOLVERS:
        raise InvalidParameterError(
            f"{flag}: unknown solver {value!r}; the solvers are: {', '.join(SOLVERS)}"
        )


def is_csv_trajectory(trajectory: str) -> bool:
    """Whether a sweep trajectory names a CSV file (a ``.csv`` name, or an existing regular file)
    rather than a library trajectory: the rule of :func:`dualmm.trajectories.load_trajectory`,
    which reads the runs' trajectories."""
    return trajectory.lower().endswith(".csv") or Path(trajectory).is_file()


def trajectory(flag: str, value: Any) -> None:
    """A library trajectory's name, or a CSV file that exists and is a regular file (its contents
    are read by the grid, with :func:`dualmm.trajectories.from_csv`)."""
    if not isinstance(value, str):
        raise InvalidParameterError(f"{flag} must be trajectory names or CSV files; got {value!r}")
    if is_csv_trajectory(value):
        if not Path(value).exists():
            raise TrajectoryFileError(f"{value}: no such trajectory file ({flag})")
        check_regular_file(value, what="trajectory CSV", max_bytes=MAX_TABLE_BYTES, error=TrajectoryFileError)
    elif value not in LIBRARY:
        if Path(value).exists():  # a folder or a device: say what it is
            check_regular_file(
                value, what="trajectory CSV", max_bytes=MAX_TABLE_BYTES, error=TrajectoryFileError
            )
        raise InvalidParameterError(
            f"{flag}: unknown trajectory {value!r}; the library has: {', '.join(LIBRARY)} "
            "(or give a .csv file)"
        )


def _bounded(check: Callable[..., None], *bounds: Any) -> Callable[[str, Any], None]:
    return lambda flag, value: check(flag, value, *bounds)


# --- the options ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Option:
    """One option that fills a :class:`~dualmm.sweep.grid.SweepGrid` field.

    Attributes:
        flag: the command line's option (``"--noise"``); its text is ``args.<dest>`` (the flag
            without dashes, ``-`` read as ``_``).
        field: the ``SweepGrid`` field it fills (``"noises"``).
        kind: the type of each value: ``float``, ``int`` or ``str``.
        check: ``check(flag, value)`` of each value; raises :class:`InvalidParameterError`.
        axis: comma-separated values, every one a point of the grid (a tuple field), rather than one
            value.
        optional: the field may be None (the option not given: the run's own default).
    """

    flag: str
    field: str
    kind: type
    check: Callable[[str, Any], None]
    axis: bool = False
    optional: bool = False

    @property
    def dest(self) -> str:
        """The option's attribute in the parsed arguments."""
        return self.flag.lstrip("-").replace("-", "_")


GRID_OPTIONS: tuple[Option, ...] = (
    Option("--gains", "gains", float, gain, axis=True),
    Option("--periods", "periods", float, period, axis=True),
    Option("--solvers", "solvers", str, solver, axis=True),
    Option("--trajectories", "trajectories", str, trajectory, axis=True),
    Option("--noise", "noises", float, _bounded(non_negative, MAX_NOISE_STD), axis=True),
    Option("--delay", "delays", int, _bounded(integer, 0, MAX_DELAY_STEPS), axis=True),
    Option("--refines", "refines", int, _bounded(integer, 0, MAX_REFINE), axis=True),
    Option("--samples", "samples", int, _bounded(integer, 1, MAX_SWEEP_RUNS)),
    Option("--seed", "seed", int, _bounded(integer, 0, MAX_SEED)),
    Option("--q0-noise", "q0_noise", float, _bounded(non_negative, MAX_NOISE_STD)),
    Option("--platform-noise", "platform_noise", float, _bounded(non_negative, MAX_NOISE_STD)),
    Option("--duration", "duration", float, positive_finite, optional=True),
    Option("--tol-position", "tol_position", float, positive_finite),
    Option("--tol-angle", "tol_angle", float, positive_finite),
    Option("--angles", "angles", str, _bounded(choice, ANGLE_CONVENTIONS)),
    Option("--integrator", "integrator", str, _bounded(choice, INTEGRATORS)),
    Option("--plant", "plant", str, _bounded(choice, PLANTS)),
)
"""Every option of the grid, in the order they are checked (the first bad one is reported)."""


def check_grid(values: Mapping[str, Any]) -> None:
    """Check the fields of a grid: every axis non-empty and without repeats, every value by its
    option's check, and at most :data:`MAX_SWEEP_RUNS` runs.

    Args:
        values: ``SweepGrid`` field → value (a tuple for an axis).

    Raises:
        InvalidParameterError: the first bad field; the message names the option, the value and
            what is expected (TrajectoryFileError for a missing or unreadable CSV trajectory).
    """
    for option in GRID_OPTIONS:
        value = values[option.field]
        if option.axis:
            if not value:
                raise InvalidParameterError(f"{option.flag} is empty; give at least one value")
            repeated = sorted({str(v) for v in value if value.count(v) > 1})
            if repeated:
                raise InvalidParameterError(
                    f"{option.flag} repeats {', '.join(repeated)}; give each value once"
                )
            for item in value:
                option.check(option.flag, item)
        elif not (option.optional and value is None):
            option.check(option.flag, value)
    size = grid_size(values)
    if size > MAX_SWEEP_RUNS:
        raise InvalidParameterError(
            f"the sweep has {size:,} runs (the product of the axes' lengths × --samples); "
            f"a sweep may have at most {MAX_SWEEP_RUNS:,}: split it"
        )


def grid_size(values: Mapping[str, Any]) -> int:
    """Number of runs of a grid: the product of its axes' lengths times ``samples``."""
    return math.prod(len(values[option.field]) for option in GRID_OPTIONS if option.axis) * values["samples"]


def grid_values(args: argparse.Namespace) -> dict[str, Any]:
    """The ``SweepGrid`` fields of the parsed options' text, checked by :func:`check_grid`.

    Raises:
        InvalidParameterError: a malformed or out-of-range option (see :func:`check_grid`).
    """
    values: dict[str, Any] = {}
    for option in GRID_OPTIONS:
        text = getattr(args, option.dest)
        if option.optional and text is None:
            values[option.field] = None
        elif option.axis:
            values[option.field] = parse_list(option.flag, text, option.kind)
        else:
            values[option.field] = _one(option.flag, text, option.kind)
    check_grid(values)
    return values


def command_values(args: argparse.Namespace) -> dict[str, Any]:
    """The options only ``dualmm sweep`` has, checked: ``metric`` and ``reduction`` (the heat
    map's), ``scheduler`` (None: a local cluster), ``workers`` and ``batch_size`` (None: planned),
    ``monte_carlo`` (runs per cell on the batched engine, or None: the Dask sweep), ``threads``
    (the batched engine's, None: every core), ``keep_worst`` and ``worst_by`` (the Monte Carlo
    study's worst runs whose series are written: 0 none; "final" or "max" error), ``model_error``
    (``--model-error``'s text, read by :func:`dualmm.sweep.monte_carlo.model_error_spread`; only with
    ``--monte-carlo``).

    Raises:
        InvalidParameterError: the first bad option.
    """
    choice("--metric", args.metric, METRICS)
    choice("--reduce", args.reduce, REDUCTION_NAMES)
    scheduler = None if args.scheduler is None else check_scheduler_address(args.scheduler)
    workers = None if args.workers is None else _one("--workers", args.workers, int)
    if workers is not None:
        integer("--workers", workers, 1, MAX_LOCAL_WORKERS if scheduler is None else None)
    batch_size = None if args.batch_size is None else _one("--batch-size", args.batch_size, int)
    if batch_size is not None and batch_size < 1:
        raise InvalidParameterError(f"--batch-size must be an integer ≥ 1; got {args.batch_size!r}")
    draws = None if args.monte_carlo is None else _one("--monte-carlo", args.monte_carlo, int)
    if draws is not None:
        integer("--monte-carlo", draws, 1, MAX_SWEEP_RUNS)
    model_error = getattr(args, "model_error", None)
    if model_error is not None and draws is None:
        raise InvalidParameterError("--model-error runs on the batched engine: give --monte-carlo N too")
    threads = None if args.threads is None else _one("--threads", args.threads, int)
    if threads is not None:
        integer("--threads", threads, 1, MAX_LOCAL_WORKERS)
    keep_worst = 0 if args.keep_worst is None else _one("--keep-worst", args.keep_worst, int)
    integer("--keep-worst", keep_worst, 0, MAX_SWEEP_RUNS)
    choice("--worst-by", args.worst_by, ("final", "max"))
    if (keep_worst or args.worst_by != "final") and draws is None:
        raise InvalidParameterError("--keep-worst and --worst-by go with --monte-carlo N")
    return {
        "metric": args.metric,
        "reduction": args.reduce,
        "scheduler": scheduler,
        "workers": workers,
        "batch_size": batch_size,
        "monte_carlo": draws,
        "threads": threads,
        "model_error": model_error,
        "keep_worst": keep_worst,
        "worst_by": args.worst_by,
    }


def parse_list(name: str, text: str, kind: type = float) -> tuple[Any, ...]:
    """The comma-separated values of option ``name`` (``"0.5,0.7"`` → ``(0.5, 0.7)``).

    Args:
        name: the option, for the message (``"--gains"``).
        text: the option's text.
        kind: ``float``, ``int`` or ``str``.

    Raises:
        InvalidParameterError: an empty list, an empty item, or an item that is not a ``kind``.
    """
    items = [item.strip() for item in str(text).split(",")]
    if not any(items):
        raise InvalidParameterError(
            f"{name} is empty; give comma-separated values, e.g. {name} {_EXAMPLES[kind]}"
        )
    if not all(items):
        raise InvalidParameterError(f"{name} has an empty item in {text!r}; separate values by single commas")
    if kind is str:
        return tuple(items)
    values = []
    for item in items:
        try:
            value = kind(item)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise InvalidParameterError(f"{name}: {item!r} is not {what} (in {text!r})") from None
        if kind is float and not math.isfinite(value):
            raise InvalidParameterError(f"{name}: {item!r} is not a finite number (in {text!r})")
        values.append(value)
    return tuple(values)


def check_scheduler_address(address: str) -> str:
    """``address`` if it reads ``tcp://HOST:PORT`` (or ``tls://``) with 1 ≤ PORT ≤ 65535.

    Raises:
        InvalidParameterError: any other form.
    """
    match = _SCHEDULER_ADDRESS.match(address)
    if match is None or not 1 <= int(match.group(3)) <= 65535:
        raise InvalidParameterError(
            f"--scheduler must be a Dask scheduler address tcp://HOST:PORT (port 1-65535); got {address!r}"
        )
    return address


def _one(name: str, text: str, kind: type) -> Any:
    values = parse_list(name, text, kind)
    if len(values) != 1:
        raise InvalidParameterError(f"{name} takes one value; got {text!r}")
    return values[0]


_EXAMPLES = {float: "0.5,0.7,0.9", int: "0,1,2", str: "paper,circle"}
