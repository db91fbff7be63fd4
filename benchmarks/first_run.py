"""The warm default run: ``dualmm simulate`` with its figures and HTML replay, CPU time of the
whole process tree (issue 27: ≤ 4 s), beside the same run without outputs and ``python -c pass``,
and where the time goes, phase by phase, in one fresh process.

    python benchmarks/first_run.py            # 3 interleaved repeats after a warm-up run
    python benchmarks/first_run.py --quick    # 1 repeat

Each repeat runs each command once, in turn (interleaved, so that a change of the machine's load
weighs on all of them alike); CPU time is user + system of the child and its children
(``os.times``), the median over repeats is the figure. The numba cache is the one this process
uses (``NUMBA_CACHE_DIR``, else dualmm's per-user folder), filled by the untimed warm-up run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

REPOSITORY = Path(__file__).resolve().parents[1]
GOAL_CPU = 4.0
"""Issue 27: the warm default run with figures and replay, at most this many seconds of CPU."""

COMMANDS = {
    "python -c pass": ["-c", "pass"],
    "dualmm simulate (figures + replay)": ["-m", "dualmm", "simulate", "--out", "{out}/default"],
    "dualmm simulate --no-plots --no-html": [
        "-m",
        "dualmm",
        "simulate",
        "--no-plots",
        "--no-html",
        "--out",
        "{out}/bare",
    ],
}


def _env() -> dict[str, str]:
    path = os.pathsep.join(filter(None, [str(REPOSITORY), os.environ.get("PYTHONPATH", "")]))
    return {**os.environ, "PYTHONPATH": path}


def _cpu_of(arguments: list[str]) -> float:
    """CPU time [s] (user + system) of one child process and its children."""
    before = os.times()
    subprocess.run([sys.executable, *arguments], capture_output=True, env=_env(), check=True, timeout=600)
    after = os.times()
    return (after.children_user - before.children_user) + (after.children_system - before.children_system)


def phases(out: Path) -> dict[str, float]:
    """CPU time [s] of each phase of a warm default run in this (fresh) process, in the CLI's order:
    the run without outputs, matplotlib's import, the figures, the viewer's import, the replay."""

    def cpu() -> float:
        times = os.times()
        return times.user + times.system + times.children_user + times.children_system

    marks = [("start", cpu())]
    from dualmm.cli import main

    main(["simulate", "--no-plots", "--no-html", "--out", str(out)])
    marks.append(("run without outputs (imports, robot, loop, result, summary)", cpu()))
    from dualmm.results.result import Result
    from dualmm.robots.loading import load_robot

    robot, result = load_robot(), Result.load(out / "result.npz")
    marks.append(("reload the robot and the result", cpu()))
    from dualmm.plots import save_figures

    marks.append(("import matplotlib and dualmm.plots", cpu()))
    figures = save_figures(result, robot, out)
    marks.append((f"the {len(figures)} figures", cpu()))
    from dualmm.cli.simulate_run import save_replay
    from dualmm.viewer import Visualizer  # noqa: F401

    marks.append(("import the viewer (meshcat, pinocchio.visualize)", cpu()))
    save_replay(result, robot, out / "replay.html")
    marks.append(("the replay (scene, 300 keyframes, HTML)", cpu()))
    return {name: round(mark - previous, 4) for (_, previous), (name, mark) in itertools.pairwise(marks)}


def run(quick: bool = False) -> dict[str, Any]:
    """The section ``first_run`` of ``run.py``: medians [s], the goal, the phases."""
    repeats = 1 if quick else 3
    with tempfile.TemporaryDirectory(prefix="dualmm-first-run-") as folder:
        commands = {name: [a.format(out=folder) for a in args] for name, args in COMMANDS.items()}
        _cpu_of(commands["dualmm simulate (figures + replay)"])  # warm-up: the numba cache filled
        samples: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(repeats):
            for name, arguments in commands.items():
                samples[name].append(_cpu_of(arguments))
        child = subprocess.run(
            [sys.executable, __file__, "--phases", str(Path(folder) / "phases")],
            capture_output=True,
            text=True,
            env=_env(),
            check=True,
            timeout=600,
        )
    median = {name: statistics.median(values) for name, values in samples.items()}
    return {
        "repeats": repeats,
        "cpu_s": samples,
        "median_cpu_s": median,
        "default_run_cpu_s": median["dualmm simulate (figures + replay)"],
        "goal_cpu_s": GOAL_CPU,
        "phases_cpu_s": json.loads(child.stdout.splitlines()[-1]),
        "load_average": os.getloadavg(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repeat")
    parser.add_argument("--phases", type=Path, metavar="DIR", help=argparse.SUPPRESS)  # the child's part
    args = parser.parse_args(argv)
    if args.phases is not None:
        sys.path.insert(0, str(REPOSITORY))
        print(json.dumps(phases(args.phases)))
        return 0
    figures = run(args.quick)
    for name, value in figures["median_cpu_s"].items():
        print(f"{name:40s} {value:6.2f} s CPU (median of {figures['repeats']})")
    print(f"goal: the warm default run ≤ {GOAL_CPU:g} s CPU")
    for name, value in figures["phases_cpu_s"].items():
        print(f"  {name:60s} {value:6.3f} s")
    print(f"load average {figures['load_average']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
