"""Timing primitives shared by every benchmark: warm-up, repeats, per-call nanoseconds.

The machine is shared and noisy, so a figure is never one timing: a loop of ``number`` calls is
timed ``repeat`` times with ``time.perf_counter_ns``, after ``warmup`` untimed calls, and the
minimum (least disturbed) and median per-call times are kept. Contenders compared by a ratio are
timed round-robin (:func:`compare`), so a slow spell of the machine hits all of them alike.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Timing:
    """Per-call wall time [µs] of one contender over its repeats."""

    min_us: float
    median_us: float
    repeats: int
    calls_per_repeat: int

    def as_dict(self) -> dict[str, float | int]:
        return {
            "min_us": self.min_us,
            "median_us": self.median_us,
            "repeats": self.repeats,
            "calls_per_repeat": self.calls_per_repeat,
        }


def _timing(samples_ns: list[float], calls: int) -> Timing:
    per_call_us = [sample / calls / 1e3 for sample in samples_ns]
    return Timing(min(per_call_us), statistics.median(per_call_us), len(per_call_us), calls)


def compare(
    contenders: Mapping[str, Callable[[], object]],
    calls: int | Mapping[str, int],
    repeat: int,
    warmup: int = 1,
) -> dict[str, Timing]:
    """Time each ``contender()`` — one call runs ``calls`` units of work — ``repeat`` times, round-robin.

    Args:
        contenders: name → a function doing ``calls[name]`` units of work (a loop of steps,
            a batch of configurations); its per-unit time is reported.
        calls: units of work per call, one number for all or one per contender.
        repeat: timed calls of each contender.
        warmup: untimed calls of each contender first (imports, caches, allocations).
    """
    units = {name: calls if isinstance(calls, int) else calls[name] for name in contenders}
    for function in contenders.values():
        for _ in range(warmup):
            function()
    samples: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(repeat):
        for name, function in contenders.items():
            start = time.perf_counter_ns()
            function()
            samples[name].append(time.perf_counter_ns() - start)
    return {name: _timing(samples[name], units[name]) for name in contenders}


def loop(function: Callable[[int], object], count: int) -> Callable[[], None]:
    """A contender calling ``function(i)`` for i in range(count)."""

    def run() -> None:
        for i in range(count):
            function(i)

    return run
