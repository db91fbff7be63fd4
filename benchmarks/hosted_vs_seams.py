"""The host stages in the one driver against the loop of seams they replaced, side by side in one process.

Issue 22, item 1 removed ``SeamSteps`` (``dualmm/loop/steps.py`` at main ``bc776dc``): the runs that
do not compile whole now run every step through their host stages (:mod:`dualmm.loop.host_stages`)
in the one driver. This benchmark takes ``SeamSteps`` (and its ``PerStep``) from a commit of the
repository (``git show``), and runs each case of :mod:`hosted_runs` both ways on the same tree,
interleaved, after checking the two give the same q and v bit for bit; printed per case: process CPU
time per step [µs] of each (minimum and median of ``repeat``) and new/old.

    python benchmarks/hosted_vs_seams.py [--commit bc776dc] [--repeat 7]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from hosted_runs import CASES

REPOSITORY = Path(__file__).resolve().parent.parent


def _old_steps(commit: str) -> Any:
    """The module ``dualmm/loop/steps.py`` of ``commit`` (its relative imports made absolute)."""
    folder = Path(tempfile.mkdtemp(prefix="dualmm-seams-"))
    for name in ("steps", "per_step"):
        source = subprocess.run(
            ["git", "-C", str(REPOSITORY), "show", f"{commit}:dualmm/loop/{name}.py"],
            check=True, capture_output=True, text=True,
        ).stdout  # fmt: skip
        source = re.sub(r"from \.\.([a-z_.]*) import", r"from dualmm.\1 import", source)
        source = source.replace("from .per_step import", "from old_per_step import")
        source = source.replace("from .perturbation import", "from dualmm.loop.perturbation import")
        (folder / f"old_{name}.py").write_text(source)
    sys.path.insert(0, str(folder))
    import old_steps  # type: ignore[import-not-found]

    return old_steps


def _assembled(argv: list[str]) -> tuple[Any, ...]:
    from dualmm.cli import build_parser
    from dualmm.cli.scenario import simulate_inputs

    args = build_parser().parse_args(["simulate", *argv])
    robot, controller, trajectory, task, plant, q0, limits = simulate_inputs(args)
    return robot, controller, trajectory, q0, task, plant, limits, args


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--commit", default="bc776dc", help="where SeamSteps is taken from")
    parser.add_argument("--repeat", type=int, default=7)
    options = parser.parse_args()
    old_steps = _old_steps(options.commit)
    from dualmm.loop import simulation

    compose = simulation.compose

    def seams(**run: Any) -> Any:  # the old loop of seams on the driver's own series and objects
        driver = compose(**run)
        state = run["host"].state
        steps = old_steps.SeamSteps(
            run["robot"], run["task"], run["controller"], driver.host.stages[-1].limits, run["plant"],
            state.Q, state.V, state.H, state.HD, state.P, state.statuses, run["period"],
            "euler" if run["perturbation"].predict_euler else "lie", None, 0, 0,
            None, perturbation=run["perturbation"],
        )  # fmt: skip
        steps.compiled, steps.plan = driver.compiled, driver.plan
        return steps

    def timed(argv: list[str], old: bool) -> tuple[float, Any]:
        robot, controller, trajectory, q0, task, plant, limits, args = _assembled(argv)
        simulation.compose = seams if old else compose  # type: ignore[assignment]
        try:
            started = time.process_time()
            result = simulation.simulate(
                robot, controller, trajectory, q0=q0, task=task, integrator=args.integrator,
                angles=args.angles, plant=plant, limits=limits,
            )  # fmt: skip
            return (time.process_time() - started) / len(result.t), result
        finally:
            simulation.compose = compose

    out = {}
    for name, argv in CASES.items():
        (_, a), (_, b) = timed(argv, True), timed(argv, False)
        if not (np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)):
            raise SystemExit(f"{name}: the host stages and the loop of seams differ")
        samples: dict[str, list[float]] = {"seams": [], "host_stages": []}
        for _ in range(options.repeat):
            for which in samples:
                samples[which].append(1e6 * timed(argv, which == "seams")[0])
        out[name] = {w: {"min_us": min(s), "median_us": statistics.median(s)} for w, s in samples.items()}
        out[name]["median_ratio"] = out[name]["host_stages"]["median_us"] / out[name]["seams"]["median_us"]
        print(name, json.dumps(out[name]), flush=True)


if __name__ == "__main__":
    main()
