"""What the test suite compiles: a summary of the report tests/compile_report.py writes.

    NUMBA_CACHE_DIR=$(mktemp -d) DUALMM_COMPILE_REPORT=compiles.jsonl python -m pytest
    python benchmarks/suite_compiles.py compiles.jsonl          # the summary
    python benchmarks/suite_compiles.py compiles.jsonl --top 40

Printed: the total CPU seconds of the outermost numba compilations, the distinct generated loops
(``dualmm_loop_<h>``: a module keyed by its content) with their stages, compile CPU and the tests
that compiled them (on an empty cache a loop compiles once per install; a second entry for the same
module is a worker that compiled it before the lock was held, or a test that cleared the cache),
then the other compiled functions by total CPU.
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path
from typing import Any


def summary(path: Path, top: int = 25) -> str:
    """The report's summary as text (the module docstring)."""
    lines = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    loops: dict[str, dict[str, Any]] = {}
    kernels: collections.Counter[str] = collections.Counter()
    kernel_count: collections.Counter[str] = collections.Counter()
    total = 0.0
    for line in lines:
        for entry in line["compiled"]:
            total += entry["cpu_s"]
            if entry["module"].startswith("dualmm_loop_"):
                loop = loops.setdefault(
                    entry["module"], {"stages": entry["function"], "cpu_s": 0.0, "tests": []}
                )
                loop["cpu_s"] += entry["cpu_s"]
                loop["tests"].append(line["test"])
            else:
                name = f"{entry['module']}.{entry['function']}"
                kernels[name] += entry["cpu_s"]
                kernel_count[name] += 1
    loop_cpu = sum(loop["cpu_s"] for loop in loops.values())
    out = [
        f"{len(lines)} tests compiled something; {total:.1f} s CPU in all outermost compilations",
        f"{len(loops)} distinct generated loops, {loop_cpu:.1f} s CPU",
    ]
    for module, loop in sorted(loops.items(), key=lambda item: -item[1]["cpu_s"]):
        stages = loop["stages"].removeprefix("Stages: ")
        out.append(f"  {loop['cpu_s']:6.1f} s  {module}  {stages}")
        out.extend(f"           {test}" for test in loop["tests"][:3])
        if len(loop["tests"]) > 3:
            out.append(f"           … and {len(loop['tests']) - 3} more")
    out.append(f"other functions: {sum(kernels.values()):.1f} s CPU")
    for name, seconds in kernels.most_common(top):
        out.append(f"  {seconds:6.2f} s  ×{kernel_count[name]:<3d} {name}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path, help="the file DUALMM_COMPILE_REPORT named")
    parser.add_argument("--top", type=int, default=25, help="how many other functions to list")
    args = parser.parse_args(argv)
    print(summary(args.report, args.top))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
