"""Meshcat views of a run: live in the browser, animated, or a self-contained HTML replay.

Every server listens on 127.0.0.1 only, on free ports, and ends with its parent.
"""

from __future__ import annotations

from .live import LiveView, live_callback, view
from .obstacles import SceneDrawing
from .server import LoopbackServer, ViewerServerError
from .trace import TracedPath
from .visualizer import COLORS, ResultLike, Visualizer

__all__ = [
    "COLORS",
    "LiveView",
    "LoopbackServer",
    "ResultLike",
    "SceneDrawing",
    "TracedPath",
    "ViewerServerError",
    "Visualizer",
    "live_callback",
    "view",
]
