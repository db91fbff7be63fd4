"""The notebooks run top to bottom in a fresh kernel, and their committed copies stay light.

Each notebook is executed with nbclient (cwd = notebooks/, a timeout per cell) against this
checkout of dualmm (its root is put first on the kernel's PYTHONPATH), so an error in any cell
fails the test. The committed copies hold light PNG outputs only: the fresh run must produce at
least the figures the committed copy shows, and no HTML (Meshcat replays) may be committed.
"""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

pytestmark = pytest.mark.slow  # every notebook in a fresh kernel

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
CELL_TIMEOUT = 180  # [s] per cell; every notebook takes well under a minute in all
MAX_COMMITTED_BYTES = 400_000  # per notebook: light PNGs only


def outputs_of(notebook: nbformat.NotebookNode, output_type: str | None = None) -> list:
    return [
        output
        for cell in notebook.cells
        if cell.cell_type == "code"
        for output in cell.outputs
        if output_type is None or output.output_type == output_type
    ]


def images_of(notebook: nbformat.NotebookNode) -> int:
    return sum("image/png" in output.get("data", {}) for output in outputs_of(notebook))


def test_the_notebooks_are_there_and_indexed():
    names = [path.name for path in NOTEBOOKS]
    assert names == [
        "01_paper_reproduction.ipynb",
        "02_jacobians.ipynb",
        "03_solvers_and_limits.ipynb",
        "04_other_robots.ipynb",
        "05_mujoco_internal_stress.ipynb",
        "06_object_pose.ipynb",
        "07_robustness.ipynb",
    ]
    index = (NOTEBOOK_DIR / "README.md").read_text(encoding="utf-8")
    for name in names:
        assert name in index, f"notebooks/README.md does not describe {name}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.stem)
def test_committed_notebook_is_light_and_holds_no_html(path):
    assert path.stat().st_size < MAX_COMMITTED_BYTES
    notebook = nbformat.read(path, as_version=4)
    nbformat.validate(notebook)
    for output in outputs_of(notebook):
        assert output.output_type != "error", f"{path.name} was committed with an error output"
        assert not {"text/html", "application/javascript"} & set(output.get("data", {})), (
            f"{path.name} holds an HTML/JS output: strip it before committing"
        )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.stem)
def test_notebook_runs_top_to_bottom_in_a_fresh_kernel(path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    monkeypatch.setenv("MPLBACKEND", "agg")
    committed = nbformat.read(path, as_version=4)
    notebook = nbformat.read(path, as_version=4)
    client = NotebookClient(
        notebook,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
    )
    client.execute()  # raises CellExecutionError, with the cell and its traceback, on any error
    assert outputs_of(notebook, "error") == []
    code_cells = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert all(cell.execution_count is not None for cell in code_cells)
    assert images_of(notebook) >= max(1, images_of(committed))
