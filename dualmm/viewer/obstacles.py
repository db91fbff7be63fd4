"""The scene's obstacles in Meshcat: one node per body under ``/meshcat/dualmm/scene``.

Primitives (box, cylinder, sphere, capsule) and the meshes of a URDF world are drawn by
Pinocchio's ``MeshcatVisualizer`` from a geometry model of the scene's bodies (attached to the
world); moving obstacles are placed at a time t on the live viewer or on a frame of an animation.
"""

from __future__ import annotations

import contextlib
import io
from typing import Any

import numpy as np
import pinocchio as pin

from ..scene.obstacles import Scene
from ._pinocchio_meshcat import MeshcatVisualizer

__all__ = ["OBSTACLE_COLOR", "SCENE_ROOT", "SceneDrawing"]

SCENE_ROOT = "dualmm/scene"
"""Meshcat node holding the scene's bodies."""

OBSTACLE_COLOR = (0.45, 0.48, 0.52, 0.7)
"""RGBA in [0, 1] of the obstacles: translucent grey, so that the robot shows behind them."""


class SceneDrawing:
    """A scene drawn into a Meshcat viewer.

    Args:
        viewer: the ``meshcat.Visualizer`` to draw into.
        scene: the obstacles (and URDF world) to draw.
        root: the node under which each body gets its own node.

    Attributes:
        nodes: the Meshcat node of each ``scene.bodies`` entry.
    """

    def __init__(self, viewer: Any, scene: Scene, root: str = SCENE_ROOT) -> None:
        self.scene = scene
        geometry_model = pin.GeometryModel()
        for body in scene.bodies:
            obj = pin.GeometryObject(body.name, 0, body.placement(0.0), body.geometry)
            mesh_path = getattr(body, "mesh_path", "")
            if mesh_path:
                obj.meshPath, obj.meshScale = mesh_path, np.asarray(body.mesh_scale)  # type: ignore[union-attr]
            obj.meshColor = np.array(OBSTACLE_COLOR)
            geometry_model.addGeometryObject(obj)
        self._drawing = MeshcatVisualizer(pin.Model(), None, geometry_model)
        with contextlib.redirect_stdout(io.StringIO()):
            self._drawing.initViewer(viewer=viewer)
        self._drawing.loadViewerModel(rootNodeName=root)
        self.nodes = [
            self._drawing.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            for obj in geometry_model.geometryObjects
        ]
        self.place(viewer, 0.0, everything=True)

    def place(self, target: Any, t: float, everything: bool = False) -> None:
        """Set the placements at time t [s] on ``target``: the viewer, or a frame of an animation.

        Only moving obstacles are sent unless ``everything``.
        """
        for node, body in zip(self.nodes, self.scene.bodies):
            if everything or body.moving:
                target[node].set_transform(body.placement(t).homogeneous)
