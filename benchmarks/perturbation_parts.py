"""What each perturbation costs the default run's composed loop, alone: noise, the delay, the stuck
joint, and the three together (issue 22: ≤ 1.1× the same run without).

The default run's loop (``composed_loop._default_run``: paper scenario, actuated plant, min_norm) is
composed five times, with no perturbation, with each of :data:`composed_loop.PERTURBATION`'s three
alone, and with all three; the five loops run their 600 steps interleaved (``--repeats`` rounds) and
the per-step CPU medians are printed with their ratios to the loop without perturbation. A delay
also changes the run (the law sees h and J of d periods ago), so its figure is the delay's
bookkeeping and the other run's steps together. A sixth loop separates the two: ``delay, ring
only`` keeps the delay's ring of Jacobians, its slot counting and its h = H[seen] but with seen = k
(the measurement stage rewritten here, not dualmm's own), so it is the run without delay, bit for
bit (checked), with the delay's bookkeeping; measured on this host (session 10, three runs of 600
rounds): ring only ×1.01–1.03, the delayed run ×1.07–1.10, and the delayed run with J(j) copied into
a fixed workspace instead of read from the ring the same ×1.07–1.11: the cost is the delayed
closed loop's own steps, not the ring.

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

from dualmm.loop import compose, perturbation
from dualmm.loop.stages import Stage
from dualmm.robots.loading import load_robot

RING_ONLY = """
seen = k
read_slot = ring_slot
ring_slot = ring_slot + 1 if ring_slot < delay_steps else 0
J_task = J_ring[read_slot]
h = H[seen]
"""
"""The measurement stage of ``delay, ring only``: the ring's bookkeeping, the slot just written read."""


def _ring_only(
    perturbation_: perturbation.Perturbation, dim: int, nv: int
) -> tuple[list[Stage], list[Stage]]:
    """:func:`dualmm.loop.perturbation.measurement_stages` with the stage after the task's body
    :data:`RING_ONLY` (a delay without noise)."""
    before, after = perturbation.measurement_stages(perturbation_, dim, nv)
    stage = after[0]
    return before, [
        Stage(f"{stage.name} (ring only)", stage.imports, stage.arguments, stage.setup, RING_ONLY)
    ]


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
    runs = {
        name: composed_loop._default_run(robot, composed_loop.PAPER_STEPS, parts=parts)
        for name, parts in _variants().items()
    }
    compose.measurement_stages = _ring_only  # type: ignore[assignment]
    try:
        runs["delay, ring only"] = composed_loop._default_run(
            robot, composed_loop.PAPER_STEPS, parts=_variants()["delay"]
        )
    finally:
        compose.measurement_stages = perturbation.measurement_stages
    if not np.array_equal(runs["delay, ring only"][1], runs["none"][1]):
        raise RuntimeError("the ring-only loop is not the run without delay")
    loops = {name: composed for name, (composed, _) in runs.items()}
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
