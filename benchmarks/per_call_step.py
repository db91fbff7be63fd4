"""The public per-call min_norm step against the bare Pinocchio calls, in short interleaved chunks.

On a loaded machine a 600-step loop is rarely undisturbed, so here the step (``Formation.task(q)`` →
``controller.command`` → ``robot.integrate``) and the bare calls (:func:`jacobians.bare_pinocchio_calls`)
are timed on the min_norm loop's visited states in chunks of 50 calls, interleaved, ``rounds`` times;
per chunk the minimum and the median over the rounds, averaged over the chunks.

    python benchmarks/per_call_step.py [rounds]
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the working tree's dualmm

import numpy as np
from control_step import closed_loop, desired_formation
from dualmm.robots.loading import load_robot
from jacobians import bare_pinocchio_calls

from dualmm.control.controller import NumericalMethodsController
from dualmm.loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD
from dualmm.tasks.formation import Formation

STEPS, CHUNK = 600, 50


def main(rounds: int) -> None:
    robot = load_robot()
    hd = desired_formation(robot, STEPS)
    visited = closed_loop(robot, "min_norm", hd)().copy()
    bare = bare_pinocchio_calls(robot)
    formation = Formation(robot)
    controller = NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS)

    def step(i: int) -> np.ndarray:
        h, J = formation.task(visited[i])
        v = controller.command(h, J, hd[i], hd[i + 1])
        return robot.integrate(visited[i], v, DEFAULT_PERIOD)

    contenders = {"bare": lambda i: bare(visited[i]), "step": step}
    samples: dict[str, list[list[float]]] = {name: [[] for _ in range(STEPS // CHUNK)] for name in contenders}
    for function in contenders.values():
        for i in range(STEPS):
            function(i)
    for _ in range(rounds):
        for chunk, start in enumerate(range(0, STEPS, CHUNK)):
            for name, function in contenders.items():
                begin = time.perf_counter_ns()
                for i in range(start, start + CHUNK):
                    function(i)
                samples[name][chunk].append((time.perf_counter_ns() - begin) / CHUNK / 1e3)
    minimum = {name: float(np.mean([min(s) for s in chunks])) for name, chunks in samples.items()}
    median = {name: float(np.mean([np.median(s) for s in chunks])) for name, chunks in samples.items()}
    for name in contenders:
        print(f"{name:5s} min {minimum[name]:6.2f} µs  median {median[name]:6.2f} µs")
    print(
        f"step / bare: min {minimum['step'] / minimum['bare']:.2f}×, "
        f"median {median['step'] / median['bare']:.2f}×; load average {os.getloadavg()}"
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 30)
