"""The viewer imports Pinocchio's MeshcatVisualizer without loading trimesh for viser's sake."""

from __future__ import annotations

import subprocess
import sys
from importlib.util import find_spec

_PROBE = """
import sys
import dualmm.viewer.visualizer as visualizer
loaded = "trimesh" in sys.modules
import pinocchio.visualize
import trimesh  # still importable afterwards
same = visualizer.MeshcatVisualizer is pinocchio.visualize.MeshcatVisualizer
print(loaded, same, bool(trimesh.__version__))
"""


def test_the_viewer_leaves_trimesh_unloaded_and_importable_where_viser_is_missing() -> None:
    """Without viser (not a dependency) trimesh stays unloaded; with it, the plain import loads it."""
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, check=True).stdout
    assert out.split() == [str(find_spec("viser") is not None), "True", "True"]


def test_an_already_imported_trimesh_is_left_alone() -> None:
    probe = "import sys, trimesh\nimport dualmm.viewer.visualizer\nprint(sys.modules['trimesh'] is trimesh)"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["True"]
