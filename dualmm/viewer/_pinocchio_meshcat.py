"""Pinocchio's ``MeshcatVisualizer``, imported without the half second its viser backend costs.

``pinocchio.visualize`` imports every visualizer it ships. Its viser backend imports ``trimesh``
first and only then ``viser``, so where viser is not installed (it is not one of dualmm's
dependencies) the import fails after trimesh has loaded: about 0.5 s of CPU, an eighth of the warm
default ``dualmm simulate`` with its figures and replay (0.47–0.49 s of ``python -X importtime -c
"import pinocchio.visualize"``'s 0.73–0.83 s, session 15). In that case nothing can use trimesh's
import there, so for that one import ``sys.modules["trimesh"]`` is ``None``, which makes ``import
trimesh`` raise ``ImportError`` at once; the entry is removed afterwards, so a later ``import trimesh``
(yourdfpy's, a user's) loads it as usual. With viser installed, or trimesh or ``pinocchio.visualize``
already imported, it is the plain import.
"""

from __future__ import annotations

import sys
from importlib.util import find_spec
from typing import Any

__all__ = ["MeshcatVisualizer"]


def _meshcat_visualizer() -> Any:
    """``pinocchio.visualize.MeshcatVisualizer``, trimesh hidden while viser is missing (module docstring)."""
    hide = not ({"pinocchio.visualize", "trimesh"} & sys.modules.keys()) and find_spec("viser") is None
    if hide:
        sys.modules["trimesh"] = None  # type: ignore[assignment]
    try:
        from pinocchio.visualize import MeshcatVisualizer as visualizer
    finally:
        if hide and sys.modules.get("trimesh", ...) is None:
            del sys.modules["trimesh"]
    return visualizer


MeshcatVisualizer = _meshcat_visualizer()
