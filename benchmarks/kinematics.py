"""The compiled kinematics (``dualmm.kinematics.compiled``) against Pinocchio, per call.

- ``bare_pinocchio``: ``computeJointJacobians``, ``updateFramePlacements`` and two
  ``getFrameJacobian(LOCAL_WORLD_ALIGNED)`` from Python: what a step of the loop of seams pays.
- ``kernel_in_compiled_loop``: ``frames_into`` called once per configuration inside one compiled
  loop (how a compiled closed loop calls it): the tools' p, R and 6 × nv Jacobians.
- ``wrapper_from_python``: ``CompiledKinematics.tools(q)`` (the check of q, new outputs, the kernel).

Then the kernel's numba compile time on a cold cache (a fresh ``NUMBA_CACHE_DIR`` in a child
process) and its load time from that cache (a second child process).

    python benchmarks/kinematics.py            # every robot, 10⁴ configurations × 15 repeats
    python benchmarks/kinematics.py --quick    # the 4-DOF youBot, fewer repeats
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from typing import Any

import numpy as np
import pinocchio as pin
from timing import compare, loop

from dualmm.core.compile import compiled
from dualmm.kinematics.compiled import CompiledKinematics, frames_into, kinematics_table
from dualmm.model.robot import Robot
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.examples import load_example_robot
from dualmm.robots.loading import load_robot


@compiled
def _kernel_loop(Q, joints, geometry, path, frame_joints, frame_geometry, placements, p, R, J) -> float:
    """frames_into at every row of Q (n, nq): a compiled loop's use of the kernel."""
    total = 0.0
    for n in range(Q.shape[0]):
        frames_into(Q[n], joints, geometry, path, frame_joints, frame_geometry, placements, p, R, J)
        total += p[0, 0] + J[1, 0, J.shape[2] - 1]
    return total


def _robots(quick: bool) -> dict[str, Robot]:
    robots = {"youbot": load_robot(visuals=False)}
    if not quick:
        robots["youbot5"] = load_robot(YOUBOT5_URDF, visuals=False)
        robots["pr2"] = load_example_robot("pr2")
        robots["baxter"] = load_example_robot("baxter")
    return robots


def run(robot: Robot, count: int, repeat: int, seed: int = 1) -> dict[str, Any]:
    """Per-configuration times [µs] of the three contenders over ``count`` random configurations."""
    rng = np.random.default_rng(seed)
    Q = np.array([robot.random_configuration(rng) for _ in range(count)])
    model, data = robot.model, robot.data
    frame1, frame2 = robot.tool_frame_ids
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def bare(i: int) -> None:
        pin.computeJointJacobians(model, data, Q[i])
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, frame1, world)
        pin.getFrameJacobian(model, data, frame2, world)

    table = kinematics_table(model, robot.tool_frame_ids)
    placements = table.workspace()
    p, R, J = np.empty((2, 3)), np.empty((2, 3, 3)), np.empty((2, 6, robot.nv))
    kinematics = CompiledKinematics(robot)
    timings = compare(
        {
            "bare_pinocchio": loop(bare, count),
            "kernel_in_compiled_loop": lambda: _kernel_loop(Q, *table.arrays, placements, p, R, J),
            "wrapper_from_python": loop(lambda i: kinematics.tools(Q[i]), count),
        },
        calls=count,
        repeat=repeat,
    )
    reference = timings["bare_pinocchio"].min_us
    return {
        "nq": robot.nq,
        "nv": robot.nv,
        "joints_on_the_tools_paths": f"{table.path.size} of {model.njoints - 1}",
        "configurations": count,
        "per_configuration_us": {name: t.as_dict() for name, t in timings.items()},
        "over_bare_pinocchio": {name: t.min_us / reference for name, t in timings.items()},
    }


_COMPILE = textwrap.dedent(
    """
    import time, numpy as np
    from dualmm.kinematics.compiled import frames_into, kinematics_table
    from dualmm.model.robot import load_robot
    robot = load_robot(visuals=False)
    table = kinematics_table(robot.model, robot.tool_frame_ids)
    p, R, J = np.empty((2, 3)), np.empty((2, 3, 3)), np.empty((2, 6, robot.nv))
    start = time.perf_counter()
    frames_into(robot.home, *table.arrays, table.workspace(), p, R, J)
    print(time.perf_counter() - start)
    """
)


def compile_times() -> dict[str, float]:
    """The kernel's first call [s] in a child process with an empty numba cache (compile and save),
    then in another with that cache (load)."""
    with tempfile.TemporaryDirectory() as cache:
        environment = {**os.environ, "NUMBA_CACHE_DIR": cache}
        times = [
            float(subprocess.run([sys.executable, "-c", _COMPILE], env=environment, check=True,
                                 capture_output=True, text=True).stdout)
            for _ in range(2)
        ]  # fmt: skip
    return {"cold_cache_first_call_s": times[0], "warm_cache_first_call_s": times[1]}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="the 4-DOF youBot only, 5 repeats")
    arguments = parser.parse_args()
    count, repeat = 10_000, 5 if arguments.quick else 15
    report = {name: run(robot, count, repeat) for name, robot in _robots(arguments.quick).items()}
    report["compile"] = compile_times()
    print(json.dumps(report, indent=2))
    for name, entry in report.items():
        if name == "compile":
            continue
        times = entry["per_configuration_us"]
        print(
            f"{name:8s} bare Pinocchio {times['bare_pinocchio']['min_us'] * 1e3:7.0f} ns   "
            f"kernel in a compiled loop {times['kernel_in_compiled_loop']['min_us'] * 1e3:6.0f} ns "
            f"({entry['over_bare_pinocchio']['kernel_in_compiled_loop']:.3f}×)   "
            f"wrapper from Python {times['wrapper_from_python']['min_us'] * 1e3:6.0f} ns"
        )
    print(
        f"compile (cold cache) {report['compile']['cold_cache_first_call_s']:.2f} s, "
        f"load (warm cache) {report['compile']['warm_cache_first_call_s']:.3f} s"
    )


if __name__ == "__main__":
    main()
