"""What each perturbation costs the default run's composed loop, alone: noise, the delay, the stuck
joint, and the three together (issue 22: ≤ 1.1× the same run without).

The default run's loop (``composed_loop._default_run``: paper scenario, actuated plant, min_norm) is
composed five times, with no perturbation, with each of :data:`composed_loop.PERTURBATION`'s three
alone, and with all three; the five loops run their 600 steps interleaved (``--repeats`` rounds) and
the per-step CPU medians are printed with their ratios to the loop without perturbation. A delay
also changes the run (the law sees h and J of d periods ago), so its figure is the delay's
bookkeeping and the other run's steps together.

    python benchmarks/perturbation_parts.py
    python benchmarks/perturbation_parts.py --repeats 400
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import composed_loop

from dualmm.robots.loading import load_robot


def _variants() -> dict[str, tuple[Any, int, int | None]]:
    noise = np.full(6, composed_loop.PERTURBATION["noise"])
    delay = int(composed_loop.PERTURBATION["delay_steps"])
    return {
        "none": (None, 0, None),
        "noise": (noise, 0, None),
        "delay": (None, delay, None),
        "stuck joint": (None, 0, composed_loop.STUCK_INDEX),
        "all three": (noise, delay, composed_loop.STUCK_INDEX),
    }


def measure(repeats: int) -> dict[str, float]:
    """Per variant: the median CPU µs per step of its composed loop over ``repeats`` interleaved runs."""
    robot = load_robot(visuals=False)
    loops = {
        name: composed_loop._default_run(robot, composed_loop.PAPER_STEPS, parts=parts)[0]
        for name, parts in _variants().items()
    }
    samples: dict[str, list[float]] = {name: [] for name in loops}
    for _ in range(repeats):
        for name, composed in loops.items():
            rows = composed.Q.shape[0] - 1
            started = time.process_time()
            composed.loop.run(0, rows, *composed.arguments)
            samples[name].append((time.process_time() - started) / rows)
    return {name: 1e6 * statistics.median(values) for name, values in samples.items()}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=200, help="interleaved rounds (default 200)")
    figures = measure(parser.parse_args().repeats)
    base = figures["none"]
    for name, micro in figures.items():
        print(f"{name:12s} {micro:.3f} µs a step  ×{micro / base:.3f}")


if __name__ == "__main__":
    main()
