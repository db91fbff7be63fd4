"""A kernel inlined into the generated loop against the same kernel called out of line, in one process.

    python benchmarks/out_of_line.py frames_into            # the default run's loop
    python benchmarks/out_of_line.py constant_bounds_into,joint_position_bounds_into --solver qp

The composed loop of the default run (``composed_loop._default_run``: paper scenario, actuated
plant; ``--solver qp``: the qp under the default limits) is generated again with one kernel imported
from a module written here, where it is decorated ``inline="never"`` (compiled once, called by every
loop that imports it). Both loops run the same 600 steps on the same arrays, interleaved
(``--repeats`` rounds, alternating which goes first); printed: the twin's compilation CPU, whether
the two give the same bits (Q, V) and the per-step CPU medians and minima, and their ratio.
"""

from __future__ import annotations

import argparse
import importlib
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from composed_loop import PAPER_STEPS, _default_run, _qp_states

from dualmm.loop import generated
from dualmm.robots.loading import load_robot

KERNELS = {
    "frames_into": "dualmm.kinematics.compiled",
    "formation_into": "dualmm.tasks._formation_kernels",
    "actuated_step_into": "dualmm.plants.actuated",
    "certified_minimum_norm": "dualmm.solvers._kernels",
    "constant_bounds_into": "dualmm.limits.kernel_limit",
    "joint_position_bounds_into": "dualmm.limits.joint_position",
    "joint_acceleration_bounds_into": "dualmm.limits.joint_acceleration",
    "joint_acceleration_update_into": "dualmm.limits.joint_acceleration",
    "wheel_acceleration_bounds_into": "dualmm.limits.wheel_acceleration",
    "wheel_acceleration_update_into": "dualmm.limits.wheel_acceleration",
    "quadprog": "dualmm.solvers._daqp_kernel",
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kernels", help="one or more of " + ", ".join(sorted(KERNELS)) + ", comma-separated")
    parser.add_argument("--solver", default="min_norm")
    parser.add_argument("--repeats", type=int, default=40)
    args = parser.parse_args(argv)
    kernels = [name.strip() for name in args.kernels.split(",")]
    unknown = [name for name in kernels if name not in KERNELS]
    if unknown:
        raise SystemExit(f"unknown kernels {unknown}; choose from {sorted(KERNELS)}")
    args.kernel = ",".join(kernels)
    composed, Q = _default_run(load_robot(visuals=False), PAPER_STEPS, args.solver)
    source = composed.loop.path.read_text(encoding="utf-8")
    twin_folder = Path(tempfile.mkdtemp(prefix="dualmm-out-of-line-"))
    lines = ["import numba"]
    for kernel in kernels:
        lines += [
            f"from {KERNELS[kernel]} import {kernel} as _{kernel}",
            f'{kernel} = numba.njit(error_model="numpy", inline="never", nogil=True)(_{kernel}.py_func)',
        ]
    (twin_folder / "dualmm_out_of_line.py").write_text("\n".join(lines) + "\n", encoding="utf-8")
    sys.path.insert(0, str(twin_folder))
    importlib.invalidate_caches()
    twin_source = source
    for module in sorted({KERNELS[kernel] for kernel in kernels}):
        pattern = re.compile(rf"^from {re.escape(module)} import (.*)$", re.M)
        match = pattern.search(twin_source)
        names = [] if match is None else [name.strip() for name in match.group(1).split(",")]
        moved = [kernel for kernel in kernels if KERNELS[kernel] == module]
        if any(kernel not in names for kernel in moved):
            raise SystemExit(f"the loop does not import {moved} from {module}")
        others = ", ".join(name for name in names if name not in moved)
        replacement = f"from dualmm_out_of_line import {', '.join(moved)}" + (
            f"\nfrom {module} import {others}" if others else ""
        )
        twin_source = pattern.sub(lambda _, text=replacement: text, twin_source, count=1)
    modules = sorted(set(re.findall(r"^from (dualmm\.[\w.]*) import", source, re.M)))
    twin = generated.load(twin_source, modules)
    rows, arguments = Q.shape[0], composed.arguments
    rewind = _qp_states(composed) if args.solver == "qp" else (lambda: None)

    def run(loop: generated.GeneratedLoop) -> tuple[np.ndarray, np.ndarray]:
        rewind()
        loop.run(0, rows, *arguments)
        return composed.Q.copy(), composed.V.copy()

    started = time.process_time()
    run(twin)
    compile_s = time.process_time() - started
    same = all(np.array_equal(a, b) for a, b in zip(run(composed.loop), run(twin), strict=True))
    loops = {"inlined": composed.loop, "out of line": twin}
    samples: dict[str, list[float]] = {name: [] for name in loops}
    for repeat in range(args.repeats):
        order = list(loops) if repeat % 2 == 0 else list(loops)[::-1]
        for name in order:
            rewind()
            start = time.process_time_ns()
            loops[name].run(0, rows, *arguments)
            samples[name].append((time.process_time_ns() - start) / rows / 1e3)
    print(f"{args.kernel} ({args.solver}): out of line, compiled in {compile_s:.2f} s CPU, same bits {same}")
    for name, values in samples.items():
        print(f"  {name:12s} median {statistics.median(values):.4f} µs, min {min(values):.4f} µs a step")
    median = statistics.median(samples["out of line"]) / statistics.median(samples["inlined"])
    minimum = min(samples["out of line"]) / min(samples["inlined"])
    print(f"  out of line / inlined: median {median:.3f}, min {minimum:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
