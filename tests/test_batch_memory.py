"""N = 10⁶ runs of 10 steps through simulate_blocks stay within the memory their table needs: measured
as the peak resident set (``resource.getrusage``) of a fresh Python process over its resident set just
before the call (``/proc/self/statm``), so nothing else of the test session counts."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

SCRIPT = r"""
import json, resource
import numpy as np
from dualmm.batch import Variations, simulate_blocks
from dualmm.batch.blocks import BLOCK_STEPS
from dualmm.control.controller import NumericalMethodsController
from dualmm.robots.loading import load_robot
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory

robot = load_robot(visuals=False)
h0 = Formation(robot).coordinates(robot.home)
trajectory = SampledTrajectory([0.0, 1.0], [h0, h0 + 0.01])
controller = NumericalMethodsController(0.05, 0.7)
small = Variations.of(2, dim=6, nv=robot.nv, gains=0.7, period=0.05)
simulate_blocks(robot, controller, trajectory, small, duration=0.45)  # compiled or loaded: not measured
n = 1_000_000
variations = Variations.of(n, dim=6, nv=robot.nv, gains=0.7, period=0.05)
with open("/proc/self/statm") as file:
    before = int(file.read().split()[1]) * resource.getpagesize()
batch = simulate_blocks(robot, controller, trajectory, variations, duration=0.45)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: kB
print(json.dumps({
    "before": before, "peak": peak, "runs": len(batch), "block_runs": BLOCK_STEPS // 10,
    "table_bytes": sum(column.nbytes for column in batch.columns.values()),
    "variations_bytes": sum(getattr(variations, name).nbytes for name in variations.__dataclass_fields__),
    "ten_steps": bool(np.all(batch.columns["steps"] == 10)), "series": len(batch.series),
}))
"""


@pytest.mark.slow
def test_a_million_runs_of_ten_steps_take_the_tables_memory_plus_one_block():
    """Bound: the table's bytes (every column, one row per run) + 2 × one planned block's share of the
    table and of the variations (the block's own table inside the engine and its copy of the rows) +
    50 MB for the allocator and the compiled call's per-thread arrays. Without the blocks (one engine
    call over all N runs) the engine's internal table and the summary columns it builds come on top:
    about 1.6 × the table."""
    completed = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=1800, check=False
    )
    assert completed.returncode == 0, completed.stderr
    figures = json.loads(completed.stdout.strip().splitlines()[-1])
    assert figures["runs"] == 1_000_000 and figures["ten_steps"] and figures["series"] == 0
    per_run = (figures["table_bytes"] + figures["variations_bytes"]) / figures["runs"]
    allowance = 2 * figures["block_runs"] * per_run + 50e6
    grown = figures["peak"] - figures["before"]
    assert grown <= figures["table_bytes"] + allowance, (grown, figures)
