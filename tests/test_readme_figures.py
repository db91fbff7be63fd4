"""The README's benchmark figures are the committed full run's (``benchmarks/results/latest.json``),
written by ``benchmarks/readme_figures.py``: no speed figure in the README that the benchmark did
not measure."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]


def _module():
    spec = importlib.util.spec_from_file_location(
        "readme_figures", REPOSITORY / "benchmarks" / "readme_figures.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readme_figures_are_the_committed_runs():
    figures = _module()
    results = json.loads((REPOSITORY / "benchmarks" / "results" / "latest.json").read_text(encoding="utf-8"))
    block = figures.readme_block((REPOSITORY / "README.md").read_text(encoding="utf-8"))
    assert block is not None, "README.md has no benchmark figures block"
    assert block == figures.figures_text(results), "run: python benchmarks/readme_figures.py"
    assert results["mode"] == "full"


def test_update_readme_rewrites_only_the_block(tmp_path):
    figures = _module()
    readme = tmp_path / "README.md"
    readme.write_text(f"before\n{figures.START}\nold figures\n{figures.END}\nafter\n", encoding="utf-8")
    results = {
        "environment": {"date_utc": "D", "git_commit": "C", "machine": "M"},
        "first_run": {"default_run_cpu_s": 2.5},
    }
    figures.update_readme(results, readme)
    text = readme.read_text(encoding="utf-8")
    assert text.startswith("before\n") and text.endswith("after\n") and "old figures" not in text
    assert figures.readme_block(text) == figures.figures_text(results)
    assert "2.50 s of CPU" in text and "commit C" in text
