"""The documented bounds of a run's options, and the memory a run needs before it is allocated.

A closed-loop run records K = round(duration / T0) + 1 rows of every series; a run whose rows
would not fit in the memory available is refused before anything is allocated, with the numbers
and what to change, instead of failing with a ``MemoryError`` (or swapping) hours later.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from ..errors import InvalidParameterError
from .checks import positive_finite

__all__ = [
    "ALWAYS_FITS",
    "MAX_DELAY_STEPS",
    "MAX_LOCAL_WORKERS",
    "MAX_NOISE_STD",
    "MAX_SEED",
    "MAX_SWEEP_RUNS",
    "MIN_PERIOD",
    "available_memory",
    "check_memory",
    "check_period",
    "check_run_size",
    "result_bytes",
    "run_bytes",
    "run_rows",
]

ALWAYS_FITS = 16e6
"""Bytes below which :func:`check_memory` does not read the system's memory figures: that much
fits wherever the interpreter and its libraries (over 100 MB) were loaded, and reading the figures
(``/proc/meminfo``, the cgroup's files) costs more than a short run itself."""

MIN_PERIOD = 1e-6
"""Shortest control period T0 [s] (1 MHz). Below it W/T0 and the speeds of Eq. (10) leave the
range where float64 arithmetic on them is meaningful (a subnormal T0 makes W/T0 infinite)."""

MAX_NOISE_STD = 10.0
"""Largest standard deviation of the measurement noise on h [m for x, y, z, d; rad for θ, φ].
Noise beyond the size of any formation (the tools are well under a metre apart; the angles wrap
at π) carries no information, and only drives the commanded speeds towards overflow."""

MAX_EXTENT = 1.0e4
"""Largest coordinate of a position in the world [m] (a start configuration's x, y, an obstacle's
centre) and largest dimension of an obstacle: a scene of 10 km. Beyond it the arithmetic on them
loses every digit (a start at x = 1e300 gave the tools' distance d = 0; coal gives an obstacle at
1e200 m no distance at all, a box of 1e308 m a NaN row)."""

MAX_DELAY_STEPS = 1_000_000
"""Longest measurement delay [periods]."""

MAX_REFINE = 20
"""Most Gauss–Newton corrections of a command per period (``refine``): two or three reach
round-off; each one more is a kinematics evaluation and a solve that cannot improve on it."""

MAX_SEED = 2**63 - 1
"""Largest seed of the noise and draw generators (seeds are integers in [0, 2⁶³ − 1], stored as
int64 in a sweep's table)."""

MAX_SWEEP_RUNS = 1_000_000
"""Most runs in one sweep (each run is a task on the cluster and a row of the table)."""

MAX_LOCAL_WORKERS = 256
"""Most worker processes of a sweep's local cluster."""

_STATUS_BYTES = 44  # one solver-status string, numpy '<U11'
_WORKING_COPIES = 2  # the summary's and the file writer's temporaries: about one more copy


def check_period(name: str, value: Any) -> float:
    """``value`` as a control period [s]: finite and ≥ :data:`MIN_PERIOD`.

    Raises:
        InvalidParameterError: not a number, not finite, or below :data:`MIN_PERIOD`.
    """
    period = positive_finite(name, value)
    if period < MIN_PERIOD:
        raise InvalidParameterError(
            f"{name} must be a period of at least {MIN_PERIOD:g} s (dualmm.core.run_limits.MIN_PERIOD); "
            f"got {value!r}"
        )
    return period


def run_rows(duration: float, period: float) -> float:
    """K = round(duration / period) + 1 (at least 2) as a float: ``inf`` when it overflows."""
    steps = duration / period
    return max(1.0, float(round(steps))) + 1.0 if math.isfinite(steps) else math.inf


def result_bytes(rows: float, nq: int, nv: int, task_dim: int = 6) -> float:
    """Bytes of the series of a Result of ``rows`` rows (t, q (nq), v (nv), h, hd, e (task_dim
    each), wheels (4), joints (nv − 3), solver status): its arrays in memory, and the
    uncompressed size of its ``result.npz``."""
    floats = 1 + nq + nv + 3 * task_dim + 4 + max(nv - 3, 0)
    return rows * (8.0 * floats + _STATUS_BYTES)


def run_bytes(rows: float, nq: int, nv: int, task_dim: int = 6) -> float:
    """Bytes a run of ``rows`` rows takes: its Result's series (:func:`result_bytes`) and about
    one more copy of them for the summary and the file writer."""
    return result_bytes(rows, nq, nv, task_dim) * _WORKING_COPIES


def available_memory() -> float | None:
    """Bytes this process can still allocate: the least of the system's available memory
    (``MemAvailable``), the room left under a cgroup memory limit and under ``RLIMIT_AS``;
    None if none of them can be read."""
    candidates = [
        _meminfo_available(),
        _cgroup_room(),
        _rlimit_room(),
    ]
    known = [value for value in candidates if value is not None]
    if not known:
        try:
            return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            return None
    return min(known)


def check_memory(needed: float, what: str, advice: str) -> None:
    """Refuse ``what`` if ``needed`` bytes exceed the memory available (not read for a need of at
    most :data:`ALWAYS_FITS`).

    Raises:
        InvalidParameterError: the message gives both amounts and ``advice`` (what to change).
    """
    if needed <= ALWAYS_FITS:  # False for NaN
        return
    available = available_memory()
    if not math.isfinite(needed) or (available is not None and needed > available):
        have = "an unknown amount" if available is None else _size(available)
        raise InvalidParameterError(
            f"{what} would need {_size(needed)} of memory; {have} available: {advice}"
        )


def check_run_size(duration: float, period: float, nq: int, nv: int, task_dim: int = 6) -> int:
    """The number of rows K of a run of ``duration`` [s] at ``period`` [s], after checking that its
    series fit in memory.

    Raises:
        InvalidParameterError: the run would not fit (the message says how much it needs).
    """
    rows = run_rows(duration, period)
    check_memory(
        run_bytes(rows, nq, nv, task_dim),
        f"a run of {duration:g} s at T0 = {period:g} s ({rows:.3g} rows)",
        "shorten the duration or lengthen the period",
    )
    return int(rows)


def _size(nbytes: float) -> str:
    if not math.isfinite(nbytes):
        return "more bytes than can be counted"
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes / 1e3:.3g} kB"


def _meminfo_available() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup_room() -> float | None:
    """Room left under the cgroup (v2, then v1) memory limit of this process, if there is one."""
    for limit_file, usage_file in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes"),
    ):
        try:
            limit = Path(limit_file).read_text().strip()
            if limit == "max":
                return None
            room = float(limit) - float(Path(usage_file).read_text().strip())
        except (OSError, ValueError):
            continue
        return room if float(limit) < 2**60 else None  # v1 reports "no limit" as a huge number
    return None


def _rlimit_room() -> float | None:
    try:
        import resource
    except ImportError:  # not on Windows
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY:
        return None
    try:
        used = float(Path("/proc/self/statm").read_text().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        used = 0.0
    return float(soft) - used
