"""Run every dualmm benchmark in one process: print a table, write JSON and a plot.

    python benchmarks/run.py              # the full run (4–6 min on 2 cores), in benchmarks/results/
    python benchmarks/run.py --quick      # the smoke run CI executes (< 1 min), into a temporary folder
    python benchmarks/run.py --out DIR    # write DIR/latest.json and DIR/latest.png instead
    python benchmarks/run.py --update-readme  # the full run, then README.md's figures from it

A quick run never writes to benchmarks/results/ (the committed full-run figures): without --out it
writes to a new temporary folder, whose name it prints.

Sections (see each module's docstring): ``accuracy`` (Pinocchio vs analytic vs finite differences),
``jacobians`` (per-configuration speed), ``control_step`` (one period per solver vs the bare
Pinocchio calls), ``peer_pink`` (the same robot and tool frames through pink + daqp), ``refinement``
(the Gauss–Newton corrections of issue 18 against the plain step), ``composed_loop`` (the default
run's generated loop per step against the bare Pinocchio calls, process CPU time; the full run also
its cold compile and warm load in child processes),
``simulation`` (``simulate`` throughput and cost vs length), ``collision`` (the qp step with the
collision rows vs without, through the pillar scene), ``mujoco_plant`` (a control period of the
MuJoCo plant vs its ``mj_step`` calls alone, issue 24), ``sweep`` (runs/s serial vs Dask
clusters, the overhead per task) and ``first_run`` (the warm default ``dualmm simulate`` with its
figures and replay, CPU of the process tree, and its phases). Speeds are per call, the minimum over
repeats (the median is in the JSON), and compared as ratios measured side by side.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

BENCHMARKS = Path(__file__).resolve().parent
REPOSITORY = BENCHMARKS.parent
sys.path.insert(0, str(REPOSITORY))  # benchmark the working tree, not an installed dualmm

import accuracy  # noqa: E402
import batch_dask  # noqa: E402
import batch_throughput  # noqa: E402
import collision  # noqa: E402
import composed_loop  # noqa: E402
import control_step  # noqa: E402
import first_run  # noqa: E402
import hosted_runs  # noqa: E402
import jacobians  # noqa: E402
import mujoco_plant  # noqa: E402
import peer_pink  # noqa: E402
import readme_figures  # noqa: E402
import refinement  # noqa: E402
import report  # noqa: E402
import simulation_throughput  # noqa: E402
import sweep_throughput  # noqa: E402

from dualmm.robots.loading import load_robot  # noqa: E402

SIZES = {
    "full": {
        "accuracy": 10_000,
        "jacobians": 10_000,
        "control_steps": 600,  # the paper scenario: 30 s at T0 = 0.05 s
        "simulation_lengths": (500, 1000, 2000, 4000),
        "repeat": 15,
        "composed_loop_repeat": composed_loop.REPEATS,
        "simulation_repeat": 5,
    },
    "quick": {
        "accuracy": 200,
        "jacobians": 500,
        "control_steps": 100,
        "simulation_lengths": (100, 200, 400),
        "repeat": 3,
        "composed_loop_repeat": 3,
        "simulation_repeat": 2,
    },
}
"""How much work each section does, for the full and the quick run."""


def environment() -> dict[str, Any]:
    """The machine, the versions and the date of a run."""
    from importlib.metadata import version

    import daqp  # noqa: F401  (version through importlib.metadata)
    import numpy
    import pink
    import pinocchio

    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        names = [
            line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines() if "model name" in line
        ]
        cpu = names[0] if names else cpu
    try:
        commit = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=REPOSITORY,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {
        "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "pinocchio": pinocchio.__version__,
        "pink": pink.__version__,
        "daqp": version("daqp"),
        "qpsolvers": version("qpsolvers"),
        "git_commit": commit,
    }


def run(quick: bool) -> dict[str, Any]:
    """Every section, in one process."""
    sizes = SIZES["quick" if quick else "full"]
    robot = load_robot()
    repeat = sizes["repeat"]
    results: dict[str, Any] = {"mode": "quick" if quick else "full", "environment": environment()}
    stages = (
        ("accuracy", lambda: accuracy.run(robot, sizes["accuracy"])),
        ("jacobians", lambda: jacobians.run(robot, sizes["jacobians"], repeat)),
        ("control_step", lambda: control_step.run(robot, sizes["control_steps"], repeat)),
        ("peer_pink", lambda: peer_pink.run(robot, sizes["control_steps"], repeat)),
        ("refinement", lambda: refinement.run(robot, sizes["control_steps"], repeat)),
        (
            "simulation",
            lambda: simulation_throughput.run(robot, sizes["simulation_lengths"], sizes["simulation_repeat"]),
        ),
        ("collision", lambda: collision.run(robot, sizes["control_steps"], repeat)),
        (
            "composed_loop",
            lambda: composed_loop.run(
                robot, composed_loop.PAPER_STEPS, sizes["composed_loop_repeat"], cold=not quick
            ),
        ),
        (
            "hosted_runs",
            lambda: hosted_runs.measure(2 if quick else 5, 2.0 if quick else None, list(report.HOSTED_GOALS)),
        ),
        ("mujoco_plant", lambda: mujoco_plant.run(20 if quick else 100, repeat)),
        ("sweep", lambda: sweep_throughput.run(quick)),
        ("first_run", lambda: first_run.run(quick)),
        ("batch", lambda: batch_throughput.run(robot, (1, 10, 100) if quick else (1, 10, 100, 10_000))),
        ("batch_dask", lambda: batch_dask.run(robot, 200 if quick else 8000, 1 if quick else 3)),
    )
    for name, stage in stages:
        print(f"… {name}", file=sys.stderr, flush=True)
        results[name] = stage()
    results["goals"] = report.goals(results)
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short smoke run (what CI executes)")
    parser.add_argument(
        "--out",
        type=Path,
        help="folder for latest.json and latest.png (default: benchmarks/results/ for the full run, a new "
        "temporary folder for --quick)",
    )
    parser.add_argument(
        "--update-readme",
        action="store_true",
        help="rewrite README.md's benchmark figures from this run (a full run only)",
    )
    args = parser.parse_args(argv)
    if args.update_readme and args.quick:
        parser.error("--update-readme takes a full run's figures, not --quick's")
    if args.out is None:
        args.out = (
            Path(tempfile.mkdtemp(prefix="dualmm-benchmarks-")) if args.quick else BENCHMARKS / "results"
        )
    elif args.quick and args.out.resolve() == (BENCHMARKS / "results").resolve():
        parser.error("--quick does not write to benchmarks/results/ (the full run's figures)")
    results = run(args.quick)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "latest.json").write_text(json.dumps(results, indent=2) + "\n")
    report.plot(results, args.out / "latest.png")
    print(report.table(results))
    print(f"\nwrote {args.out / 'latest.json'} and {args.out / 'latest.png'}")
    if args.update_readme:
        readme_figures.update_readme(results)
        print(f"rewrote the benchmark figures of {readme_figures.README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
