"""The command line answers at once: ``--help``, ``--version`` and argument errors import nothing
heavy, and cost at most 5× ``python -c pass`` (measured in the same test, CPU time)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import threading

import pytest
from cli_process import ROOT

from dualmm.cli import names

HEAVY = ("numpy", "numba", "pinocchio", "matplotlib", "meshcat", "dask", "distributed", "mujoco", "coal")

FAST_COMMANDS = [
    ["--help"],
    ["--version"],
    ["simulate", "--help"],
    ["simulate", "--bad-flag"],
    ["simulate", "--period", "-1"],
    ["simulate", "--gains", "1.5"],
    ["simulate", "--solver", "nope"],
    ["view", "--speed", "0"],
    ["formation", "--angles", "nope"],
    ["sweep", "--help"],
    ["sweep", "--bad-flag"],
    ["sweep", "--workers", "abc"],
    ["sweep", "--gains", "0.5,1.5"],
    ["sweep", "--trajectories", "spiral"],
    ["sweep", "--samples", "0"],
    ["sweep", "--metric", "speed"],
    ["nope"],
]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


_PROBE = """
import importlib.util, resource, sys
# the package's own __init__ is not run (it belongs to the package's layering): the command
# line alone is measured, as it runs once ``import dualmm`` is lazy
spec = importlib.util.spec_from_file_location(
    "dualmm", {init!r}, submodule_search_locations=[{folder!r}]
)
sys.modules["dualmm"] = importlib.util.module_from_spec(spec)
from dualmm.cli import main
try:
    status = main(sys.argv[1:])
except SystemExit as exc:
    status = exc.code
heavy = sorted(name for name in {heavy!r} if name in sys.modules)
usage = resource.getrusage(resource.RUSAGE_SELF)
print("HEAVY=" + ",".join(heavy), "CPU=%r" % (usage.ru_utime + usage.ru_stime), file=sys.stderr)
"""


def _probe(argv: list[str]) -> tuple[set[str], str]:
    """The heavy modules ``dualmm ARGV`` imports (dualmm/__init__.py not run), and its stderr."""
    code = _PROBE.format(heavy=HEAVY, init=str(ROOT / "dualmm" / "__init__.py"), folder=str(ROOT / "dualmm"))
    run = subprocess.run(
        [sys.executable, "-c", code, *argv], capture_output=True, text=True, env=_env(), timeout=120
    )
    line = [line for line in run.stderr.splitlines() if line.startswith("HEAVY=")][-1]
    heavy = set(filter(None, line.split()[0].removeprefix("HEAVY=").split(",")))
    return heavy, run.stderr


@pytest.mark.parametrize("argv", FAST_COMMANDS, ids=" ".join)
def test_help_version_and_argument_errors_import_nothing_heavy(argv):
    heavy, stderr = _probe(argv)
    assert not heavy, f"dualmm {' '.join(argv)} imported {sorted(heavy)}"
    assert "Traceback" not in stderr
    assert "dualmm: error:" in stderr or argv[-1] in ("--help", "--version")


def test_a_valid_command_does_import_the_library():
    """The probe sees heavy imports when there are some (the test above can fail)."""
    heavy, _ = _probe(["formation"])
    assert {"numpy", "pinocchio"} <= heavy


@pytest.mark.parametrize(
    "argv",
    [["--help"], ["simulate", "--bad-flag"], ["simulate", "--period", "0"], ["sweep", "--workers", "abc"]],
)
def test_the_command_line_alone_costs_at_most_five_times_python_doing_nothing(argv):
    """Minima of interleaved repeats of the probe (the command line without dualmm/__init__.py): each
    side's least disturbed measurement, as the benchmarks quote (another test process compiling on
    the other core inflates a short process's CPU time unevenly)."""
    code = _PROBE.format(heavy=HEAVY, init=str(ROOT / "dualmm" / "__init__.py"), folder=str(ROOT / "dualmm"))
    baseline, command = [], []
    for _ in range(5):
        baseline.append(_cpu_of([sys.executable, "-c", "pass"]))
        command.append(_cpu_of([sys.executable, "-c", code, *argv]))
    ratio = min(command) / max(min(baseline), 1e-3)
    assert ratio <= 5.0, f"dualmm {' '.join(argv)}: {ratio:.1f} × python -c pass"


def _cpu_of(command: list[str], times: int = 5) -> float:
    """CPU time [s] of ``times`` runs of a child process (user + system, from their rusage): several
    runs a measurement, so that the clock's ticks (≈ 10 ms) do not decide the ratio."""
    before = os.times()
    for _ in range(times):
        subprocess.run(command, capture_output=True, env=_env(), timeout=120)
    after = os.times()
    return (after.children_user - before.children_user) + (after.children_system - before.children_system)


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["--version"],
        ["simulate", "--bad-flag"],
        ["simulate", "--period", "0"],
        ["sweep", "--workers", "abc"],
        ["sweep", "--gains", "0.5,1.5"],
    ],
)
def test_fast_answers_cost_at_most_five_times_python_doing_nothing(argv):
    """Minima of interleaved repeats (each side's least disturbed, as above): dualmm ARGV ≤ 5 × python
    -c pass (≈ 0.25 s of CPU)."""
    baseline, command = [], []
    for _ in range(5):
        baseline.append(_cpu_of([sys.executable, "-c", "pass"]))
        command.append(_cpu_of([sys.executable, "-m", "dualmm", *argv]))
    ratio = min(command) / max(min(baseline), 1e-3)
    assert ratio <= 5.0, f"dualmm {' '.join(argv)}: {ratio:.1f} × python -c pass"


def test_the_parser_names_are_the_library_names():
    from dualmm import solvers, tasks
    from dualmm.core import run_limits
    from dualmm.loop import simulation
    from dualmm.plants import mujoco_model
    from dualmm.results import result
    from dualmm.robots import bundled
    from dualmm.scene import carried_object
    from dualmm.sweep import command
    from dualmm.tasks import formation
    from dualmm.trajectories import LIBRARY

    assert names.LIBRARY == tuple(LIBRARY)
    assert names.SOLVERS == tuple(solvers.SOLVERS)
    assert names.ANGLE_CONVENTIONS == tuple(formation.ANGLE_CONVENTIONS)
    assert names.FORMATION_DIM == len(formation.FORMATION_LABELS)
    assert names.NAMED_TASKS == dict(tasks.NAMED_TASKS)
    assert names.TASK_PRIORITIES == dict(tasks.TASK_PRIORITIES)
    assert (names.DEFAULT_PERIOD, names.DEFAULT_GAINS) == (
        simulation.DEFAULT_PERIOD,
        simulation.DEFAULT_GAINS,
    )
    assert names.MIN_PERIOD == run_limits.MIN_PERIOD
    assert names.MAX_NOISE_STD == run_limits.MAX_NOISE_STD
    assert names.MAX_DELAY_STEPS == run_limits.MAX_DELAY_STEPS
    assert names.MAX_REFINE == run_limits.MAX_REFINE
    assert names.MAX_SEED == run_limits.MAX_SEED
    assert names.DEFAULT_OBJECT_RADIUS == carried_object.DEFAULT_OBJECT_RADIUS
    assert names.RESULT_MAX_BYTES == result.RESULT_MAX_BYTES
    assert names.BUNDLED_ROBOTS == tuple(bundled.BUNDLED_ROBOTS)
    assert names.GRASPS == tuple(mujoco_model.GRASPS)
    from dualmm.cli import sweep

    assert sweep.HELP == command.HELP
    from dualmm.sweep import metrics, options, output

    assert metrics.REDUCTION_NAMES == tuple(output.REDUCTIONS)
    assert options.MAX_SWEEP_RUNS == run_limits.MAX_SWEEP_RUNS
    assert options.MAX_LOCAL_WORKERS == run_limits.MAX_LOCAL_WORKERS
    assert set(options.PLANTS) <= set(names.PLANTS)
    assert [
        name.removeprefix("final_error_") for name in metrics.METRICS if name.startswith("final_error_")
    ] == list(formation.FORMATION_LABELS)


def test_every_subcommand_builds_and_a_new_one_registers_in_one_line():
    from dualmm.cli import COMMANDS, build_parser

    required = {"simulate": ["--out", "x"], "sweep": ["--out", "x"], "export": ["out", "--rosbag2", "bag"]}
    parser = build_parser()
    for name in COMMANDS:
        args = parser.parse_args([name, *required.get(name, [])])
        assert callable(args.run)


class _Terminal(io.StringIO):
    def __init__(self, terminal: bool) -> None:
        super().__init__()
        self.terminal = terminal

    def isatty(self) -> bool:
        return self.terminal


def test_a_wait_prints_one_notice_line_on_a_terminal_only():
    from dualmm.cli.notice import notice

    terminal, log = _Terminal(True), _Terminal(False)
    for stream in (terminal, log):
        with notice("drawing the figures", after=0.0, stream=stream):
            for _ in range(1000):  # until the timer has fired (on a terminal)
                if terminal.getvalue() or stream is log:
                    break
                threading.Event().wait(0.01)
    assert terminal.getvalue() == "dualmm: drawing the figures ...\n"
    assert log.getvalue() == ""
    quick = _Terminal(True)
    with notice("drawing the figures", after=600.0, stream=quick):
        pass
    assert quick.getvalue() == ""
