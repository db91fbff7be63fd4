"""The MuJoCo plant per control period against its ``mj_step`` calls alone (issue 24).

Per control period (T0 = 0.05 s, 50 MuJoCo steps of 1 ms), process CPU time, side by side in one
process (interleaved repeats, medians):

- ``mj_step``: ``mujoco.mj_step(model, data, nstep=50)`` on a copy of the plant's state: the
  physics alone, what no plant can undercut;
- ``plant_step``: ``MujocoPlant.step`` with a constant command (the platform driving and turning,
  every arm joint moving): its checks, the 50 substeps with the platform servo turned by the
  heading (the compiled control callback), the final ``mj_forward``, the configuration read back
  and the period's record.

Two models: the 4-DOF youBot with the welded bar (11 DOF) and the 5-DOF youBot (13 DOF). The goal:
``plant_step`` ≤ 1.5 × ``mj_step``.

    python benchmarks/mujoco_plant.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

import numpy as np

GOAL = 1.5
"""Issue 24: a control period of the MuJoCo plant ≤ 1.5× its mj_step calls alone."""

PERIOD = 0.05


def _case(robot_name: str, periods: int, repeat: int) -> dict[str, Any]:
    import mujoco

    from dualmm.plants.mujoco import MujocoPlant
    from dualmm.robots.bundled import BUNDLED_ROBOTS
    from dualmm.robots.loading import load_robot

    path, _ = BUNDLED_ROBOTS[robot_name]
    robot = load_robot(path)  # a bundled URDF gets its home
    plant = MujocoPlant()
    plant.reset(robot, robot.home, PERIOD)
    model = plant.mujoco_model.model
    substeps = round(PERIOD / plant.options.timestep)
    command = np.zeros(robot.nv)
    command[:3] = 0.05, 0.02, 0.05
    command[3:] = 0.02 * np.where(np.arange(robot.nv - 3) % 2 == 0, 1.0, -1.0)
    state = {"q": robot.home.copy()}
    bare = mujoco.MjData(model)
    mujoco.mj_copyData(bare, model, plant.data)

    def plant_step() -> None:
        for _ in range(periods):
            state["q"], _ = plant.step(state["q"], command, PERIOD)

    def mj_step() -> None:
        for _ in range(periods):
            mujoco.mj_step(model, bare, nstep=substeps)

    contenders = {"mj_step": mj_step, "plant_step": plant_step}
    samples: dict[str, list[float]] = {name: [] for name in contenders}
    for function in contenders.values():
        function()  # warm-up: the callback's compilation, the first allocations
    for _ in range(repeat):
        for name, function in contenders.items():
            start = time.process_time()
            function()
            samples[name].append((time.process_time() - start) / periods * 1e6)
    medians = {name: statistics.median(values) for name, values in samples.items()}
    return {
        "robot": robot_name,
        "substeps": substeps,
        "periods_per_repeat": periods,
        "per_period_us_median": medians,
        "per_period_us_min": {name: min(values) for name, values in samples.items()},
        "plant_over_mj_step": medians["plant_step"] / medians["mj_step"],
    }


def run(periods: int, repeat: int) -> dict[str, Any]:
    """Both models (module docstring); ``plant_over_mj_step`` the larger of their two ratios."""
    cases = {name: _case(name, periods, repeat) for name in ("youbot", "youbot5")}
    return {
        "cases": cases,
        "plant_over_mj_step": max(case["plant_over_mj_step"] for case in cases.values()),
        "goal": GOAL,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    print(json.dumps(run(20 if args.quick else 100, 3 if args.quick else 15), indent=2))


if __name__ == "__main__":
    main()
