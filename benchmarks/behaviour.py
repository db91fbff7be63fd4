"""Behaviour preserved across a refactor: run a fixed table of CLI scenarios, save or compare them.

    python benchmarks/behaviour.py save DIR        # run every scenario, keep DIR/<name>/result.npz
    python benchmarks/behaviour.py compare DIR     # run again, print max |Δ| of q, v, h, e per run

Each scenario is a ``dualmm simulate`` command line (``--no-plots --no-html``), so the table runs
through the same assembly a user's run does, whatever the package's inside looks like. The too-fast
line (1 m/s, the wheels allow 0.475 m/s) is a CSV trajectory written next to the saved runs.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

FAST_LINE = "fast_line.csv"

SCENARIOS: dict[str, list[str]] = {
    "default": [],
    "ideal_min_norm": ["--plant", "ideal"],
    "ideal_qp": ["--plant", "ideal", "--solver", "qp"],
    "circle_qp": ["--trajectory", "circle", "--solver", "qp"],
    "pr2_line": ["--robot", "pr2", "--trajectory", "line"],
    "fast_line_min_norm": ["--trajectory", FAST_LINE, "--duration", "8"],
    "fast_line_qp": ["--trajectory", FAST_LINE, "--duration", "8", "--solver", "qp"],
    "damped_euler": ["--solver", "damped", "--integrator", "euler"],
    "weighted_paper": ["--solver", "weighted", "--angles", "paper"],
    "noise_delay_stuck": ["--noise", "1e-3", "--delay-steps", "2", "--stuck-joint", "arm1_joint2"],
    "noise_delay_stuck_qp": [
        "--noise", "1e-3", "--delay-steps", "2", "--stuck-joint", "arm1_joint2", "--solver", "qp",
    ],
    "refine2": ["--refine", "2"],
    "refine2_ideal": ["--refine", "2", "--plant", "ideal"],
    "twist": ["--task", "formation+twist"],
    "twist_qp": ["--task", "formation+twist", "--solver", "qp"],
    "youbot5_object_pose_qp": ["--robot", "youbot5", "--task", "object-pose", "--solver", "qp"],
    "pillar_qp": ["--scene", "pillar", "--solver", "qp"],
    "doorway_qp": ["--trajectory", "doorway", "--scene", "doorway", "--solver", "qp"],
    "mujoco_youbot5": [
        "--plant", "mujoco", "--robot", "youbot5", "--task", "object-pose", "--solver", "qp",
        "--duration", "5",
    ],
    "mujoco_weld": ["--plant", "mujoco", "--duration", "5"],
}  # fmt: skip


def _fast_line(folder: Path) -> Path:
    """The 1 m/s line from the youBot's home formation, as a CSV (written once, then reused)."""
    path = folder / FAST_LINE
    if not path.exists():
        import dualmm

        robot = dualmm.load_robot()
        h0, _ = dualmm.Formation(robot).task(robot.home)
        trajectory = dualmm.line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0, duration=8.0)
        dualmm.to_csv(trajectory, path)
    return path


def _run(name: str, folder: Path, out: Path) -> Path:
    args = [str(folder / a) if a == FAST_LINE else a for a in SCENARIOS[name]]
    command = [
        sys.executable,
        "-m",
        "dualmm",
        "simulate",
        *args,
        "--no-plots",
        "--no-html",
        "--out",
        str(out),
    ]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode not in (0, 1, 3):
        raise SystemExit(f"{name}: exit {done.returncode}\n{done.stderr}")
    return out / "result.npz"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("mode", choices=["save", "compare"])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--only", nargs="*", default=None, help="scenario names (default: all)")
    args = parser.parse_args(argv)
    folder: Path = args.folder
    folder.mkdir(parents=True, exist_ok=True)
    _fast_line(folder)
    names = args.only or list(SCENARIOS)
    worst = 0.0
    for name in names:
        target = folder / name if args.mode == "save" else folder / "compare" / name
        path = _run(name, folder, target)
        if args.mode == "save":
            print(f"{name}: saved {path}")
            continue
        with (
            np.load(folder / name / "result.npz", allow_pickle=False) as before,
            np.load(path, allow_pickle=False) as after,
        ):
            diffs = {}
            for key in ("q", "v", "h", "e"):
                a, b = before[key], after[key]
                diffs[key] = np.inf if a.shape != b.shape else float(np.max(np.abs(a - b), initial=0.0))
            status = str(before["status"]) if "status" in before else ""
            line = ", ".join(f"{k} {d:.1e}" for k, d in diffs.items())
            print(f"{name:28s} {line} {status}")
            worst = max(worst, *diffs.values())
    if args.mode == "compare":
        print(f"largest difference: {worst:.3e}")


if __name__ == "__main__":
    main()
