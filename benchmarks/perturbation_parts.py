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
closed loop's own steps, not the ring. ``--ring-forms`` adds other forms of the ring
(:data:`RING_FORMS`); in session 11's slow host hours, 300 rounds in one process, a constant slot
(of the argument or of a local ring) read ×0.91–1.08 and a counted slot of a local ring
×1.065–1.13, J copied in and out ×1.02–1.13, but two runs minutes apart also gave the unchanged
loops ×0.93–1.35 (noise, all three): the spread between processes and hours exceeds these
differences, so compare them over several runs.

    python benchmarks/perturbation_parts.py
    python benchmarks/perturbation_parts.py --repeats 400
    python benchmarks/perturbation_parts.py --ring-forms   # and the ring's other forms (RING_FORMS)
"""

from __future__ import annotations

import argparse
import statistics
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import composed_loop

from dualmm.loop import compose, perturbation
from dualmm.loop.stages import Stage
from dualmm.robots.loading import load_robot

_COUNT = "read_slot = ring_slot\nring_slot = ring_slot + 1 if ring_slot < delay_steps else 0\n"

RING_ONLY = (None, f"seen = k\n{_COUNT}J_task = J_ring[read_slot]\nh = H[seen]\n", False)
"""``delay, ring only``: dualmm's ring stage before the task, then the ring's bookkeeping with the
slot just written read (:func:`_ring_stages`' form)."""

RING_FORMS: dict[str, tuple[str | None, str, bool]] = {
    "ring: argument, slot 0": ("J_task = J_ring[0]\n", "seen = k\nJ_task = J_ring[0]\nh = H[seen]\n", False),
    "ring: local, slot 0": ("J_task = J_local[0]\n", "seen = k\nJ_task = J_local[0]\nh = H[seen]\n", True),
    "ring: local, by slot": (
        "J_task = J_local[ring_slot]\n",
        f"seen = k\n{_COUNT}J_task = J_local[read_slot]\nh = H[seen]\n",
        True,
    ),
    "ring: copied in and out": (
        "",
        f"seen = k\n{_COUNT}copy_matrix_into(J_task, J_ring[read_slot])\n"
        "copy_matrix_into(J_ring[read_slot], J_task)\nh = H[seen]\n",
        False,
    ),
}
"""``--ring-forms``: other forms of the delay's ring on the run without delay (seen = k, the slot just
written read, so each is that run bit for bit, checked), as (the body before the task, the body
after it, whether the ring is allocated in the loop, ``J_local``, instead of the argument
``J_ring``): a constant slot of the argument, a constant or a counted slot of a local ring, and a
fixed J_task copied into the ring and back (what changes: whether the Jacobian's address changes
every step)."""


def _ring_stages(name: str, before_body: str | None, after_body: str, local: bool) -> Any:
    """:func:`dualmm.loop.perturbation.measurement_stages` (a delay without noise) with these bodies
    before and after the task (``before_body`` None: dualmm's own)."""

    def stages(
        perturbation_: perturbation.Perturbation, dim: int, nv: int
    ) -> tuple[list[Stage], list[Stage]]:
        before, after = perturbation.measurement_stages(perturbation_, dim, nv)
        ring, stage = before[0], after[0]
        setup = textwrap.dedent(ring.setup).strip("\n") + "\n"
        if local:
            setup += "J_local = np.empty((delay_steps + 1, H.shape[1], nv))\n"
        body = ring.body if before_body is None else before_body
        imports = (("dualmm.core.compile", ("copy_matrix_into",)),)
        return [Stage(f"{ring.name} ({name})", ring.imports, ring.arguments, setup, body)], [
            Stage(f"{stage.name} ({name})", imports, stage.arguments, stage.setup, after_body)
        ]

    return stages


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


def measure(repeats: int, ring_forms: bool = False) -> dict[str, float]:
    """Per variant: the median CPU µs per step of its composed loop over ``repeats`` interleaved runs
    (with ``ring_forms``, :data:`RING_FORMS` too)."""
    robot = load_robot(visuals=False)
    runs = {
        name: composed_loop._default_run(robot, composed_loop.PAPER_STEPS, parts=parts)
        for name, parts in _variants().items()
    }
    forms = {"delay, ring only": RING_ONLY, **(RING_FORMS if ring_forms else {})}
    for name, form in forms.items():
        compose.measurement_stages = _ring_stages(name, *form)
        try:
            runs[name] = composed_loop._default_run(
                robot, composed_loop.PAPER_STEPS, parts=_variants()["delay"]
            )
        finally:
            compose.measurement_stages = perturbation.measurement_stages
        if not np.array_equal(runs[name][1], runs["none"][1]):
            raise RuntimeError(f"the loop {name!r} is not the run without delay")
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
    parser.add_argument("--ring-forms", action="store_true", help="the ring's other forms too (RING_FORMS)")
    arguments = parser.parse_args()
    figures = measure(arguments.repeats, arguments.ring_forms)
    base = figures["none"]
    for name, micro in figures.items():
        print(f"{name:24s} {micro:.3f} µs a step  ×{micro / base:.3f}")


if __name__ == "__main__":
    main()
