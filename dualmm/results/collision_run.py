"""The collisions of a recorded run: the scene it went through, kept with the result, and its report.

A run through a scene records, for the command line's ``summary.json``, the viewer and Fig. 3:

- ``result.parameters["scene"]``: ``source`` (a bundled scene's name or a scene file's absolute
  path, what :func:`dualmm.scene.obstacles.load_scene` reads again), the carried object (``shape``,
  ``length``, ``radius`` [m]), ``collision_avoidance`` (whether the controller had the
  :class:`~dualmm.limits.CollisionAvoidanceLimit`) and ``safety_distance`` d_s [m];
- ``result.limits["collisions"]``: :func:`dualmm.results.collision_report.collision_report` of the recorded
  q, recomputed with coal (``summary()["collisions"][PAIR_CLASS]["min_distance"]`` [m], ``kept``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..errors import InvalidParameterError
from ..scene.carried_object import CarriedObject
from ..scene.obstacles import Scene, load_scene
from .collision_report import collision_report

if TYPE_CHECKING:
    from ..model.robot import Robot
    from .result import Result

__all__ = ["collisions_kept", "record_collisions", "recorded_scene"]


def record_collisions(
    result: Result,
    robot: Robot,
    scene: Scene,
    carried_object: CarriedObject | None,
    *,
    collision_avoidance: bool,
    safety_distance: float,
) -> dict[str, dict[str, Any]]:
    """Measure the run's distances (:func:`~dualmm.results.collision_report.collision_report` from its q and
    t) and keep them, with the scene's description, on ``result`` (module docstring); returns the
    report.

    Raises:
        InvalidParameterError: a scene built in code (no ``source``: a run can only record a scene
            read by :func:`~dualmm.scene.obstacles.load_scene`); as collision_report.
    """
    if scene.source is None:
        raise InvalidParameterError(
            f"scene {scene.name!r} was built in code: give a scene file or a bundled scene (load_scene) "
            "to record it with a run"
        )
    report = collision_report(
        robot, result.q, scene, carried_object, t=result.t, safety_distance=safety_distance
    )
    result.parameters["scene"] = {
        "source": scene.source,
        "object": None
        if carried_object is None
        else {
            "shape": carried_object.shape,
            "length": carried_object.length,
            "radius": carried_object.radius,
        },
        "collision_avoidance": bool(collision_avoidance),
        "safety_distance": float(safety_distance),
    }
    result.limits["collisions"] = report
    return report


def recorded_scene(parameters: dict[str, Any]) -> Scene | None:
    """The scene a run went through, read again from its parameters (None when it had none).

    Raises:
        SceneFileError: the recorded scene file is gone or no longer readable.
    """
    spec = parameters.get("scene")
    return None if not spec else load_scene(spec["source"])


def collisions_kept(result: Result) -> bool | None:
    """Whether every pair class kept d_s over the run; None for a run without a collision report."""
    report = result.limits.get("collisions")
    return None if report is None else all(entry["kept"] for entry in report.values())
