"""The benchmark suite's smoke run writes every section with finite figures, and its accuracy figures
meet the 1e-12 goal (correctness only: no figure of speed is asserted here)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # the benchmark suite

REPOSITORY = Path(__file__).resolve().parents[1]
SECTIONS = (
    "environment",
    "accuracy",
    "jacobians",
    "control_step",
    "peer_pink",
    "refinement",
    "simulation",
    "collision",
    "mujoco_plant",
    "goals",
)


def _numbers(value, path=""):
    """Every number in a JSON tree, with its path."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield path, value
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _numbers(item, f"{path}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _numbers(item, f"{path}[{i}]")


@pytest.fixture(scope="module")
def quick_results(tmp_path_factory):
    out = tmp_path_factory.mktemp("benchmarks")
    completed = subprocess.run(
        [sys.executable, str(REPOSITORY / "benchmarks" / "run.py"), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr
    assert "| goal | value | target | met |" in completed.stdout
    assert (out / "latest.png").stat().st_size > 10_000
    return json.loads((out / "latest.json").read_text())


def test_quick_run_writes_every_section_with_finite_numbers(quick_results):
    assert quick_results["mode"] == "quick"
    for section in SECTIONS:
        assert quick_results[section], section
    numbers = list(_numbers(quick_results))
    assert len(numbers) > 100
    bad = [(path, value) for path, value in numbers if not math.isfinite(value)]
    assert not bad
    timings = [value for path, value in numbers if path.endswith(("min_us", "median_us"))]
    assert timings and all(value > 0.0 for value in timings)


def test_pinocchio_and_analytic_agree_to_1e12_in_both_conventions(quick_results):
    accuracy = quick_results["accuracy"]
    for angles in ("spherical", "paper"):
        figures = accuracy[angles]
        assert figures["skipped_singular"] < accuracy["configurations"] // 10
        for key in ("J_rel", "h_abs"):
            assert 0.0 <= figures[key] <= 1e-12, (angles, key, figures[key])
        # absolute: 1e-12 times the largest entry (the angle rows grow near singular directions)
        assert figures["J_abs"] <= 1e-12 * max(1.0, figures["J_largest_entry"])
        # central differences with ε = 1e-6: truncation ε²·h'''/6 plus round-off ~1e-16/ε
        for key in ("fd_pinocchio_rel", "fd_analytic_rel"):
            assert 0.0 < figures[key] <= 1e-6, (angles, key, figures[key])


def test_compared_loops_do_the_same_work(quick_results):
    # the flat numpy floor runs the same min_norm loop: the same states to round-off
    assert quick_results["control_step"]["numpy_floor_max_deviation"] < 1e-9
    peer = quick_results["peer_pink"]
    assert peer["pink_final_tool_error_m"] < 0.01  # pink tracked the same tool path
    assert peer["qp_statuses_fast"].get("constrained", 0) > 0  # the fast scenario makes daqp run
    assert set(quick_results["simulation"]["status"].values()) == {"completed"}
    assert quick_results["peer_pink"]["over_pink"]["simulate_qp_fast"] > 0.0
    goals = {goal["name"]: goal for goal in quick_results["goals"]}
    assert all(goals[f"accuracy {a} {k}"]["met"] for a in ("spherical", "paper") for k in ("J_rel", "h_abs"))


def test_a_quick_run_refuses_to_overwrite_the_committed_results():
    completed = subprocess.run(
        [
            sys.executable,
            str(REPOSITORY / "benchmarks" / "run.py"),
            "--quick",
            "--out",
            str(REPOSITORY / "benchmarks" / "results"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert completed.returncode == 2
    assert "does not write to benchmarks/results/" in completed.stderr


def test_sweep_section_compares_serial_and_both_clusters_on_the_same_rows(quick_results):
    sweep = quick_results["sweep"]
    if "skipped" in sweep:
        pytest.skip(sweep["skipped"])
    assert sweep["max_deviation"] <= 1e-12  # every cluster row equals the serial row of its run
    modes = ("serial", "local_auto", "local_batch1", "external_auto", "external_batch1")
    assert set(sweep["median"]) == set(modes)
    assert sweep["median"]["local_batch1"]["tasks"] == sweep["runs"]  # one run per task
    assert sweep["median"]["external_auto"]["tasks"] < sweep["runs"]  # grouped
    assert all(sweep["median"][mode]["runs_per_second"] > 0.0 for mode in modes)
