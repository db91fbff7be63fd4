"""The collision verdict of a run: the smallest distance of every pair class, and whether d_s was kept.

Computed from the recorded configurations alone, independently of the controller: for every row of
q, Pinocchio's forward kinematics and geometry placements, the carried object placed from the two
tool frames, moving obstacles at the row's time, and ``coal.distance`` on every checked pair of
:class:`~dualmm.scene.collision_model.CollisionModel` (no broad phase, no influence distance).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import as_array, non_negative
from ..errors import InvalidArrayError, InvalidParameterError
from ..model.robot import Robot
from ..scene.carried_object import CarriedObject
from ..scene.collision_model import PAIR_CLASSES, CollisionModel
from ..scene.obstacles import Scene

__all__ = ["GJK_TOLERANCE", "collision_distances", "collision_report"]

GJK_TOLERANCE = 1e-10
"""coal GJK tolerance of the report [m] (coal's default 1e-6 would blur the verdict at d_s by as much)."""


def collision_distances(
    robot: Robot,
    q: npt.ArrayLike,
    scene: Scene | None = None,
    carried_object: CarriedObject | None = None,
    *,
    t: npt.ArrayLike | None = None,
    pairs: Iterable[str] = PAIR_CLASSES,
    exclude: Iterable[Sequence[str]] = (),
) -> tuple[npt.NDArray[np.float64], CollisionModel]:
    """(K, P) signed distance [m] of every checked pair at every row of q, and the model of the pairs.

    Args:
        robot: the robot that was run.
        q: (K, nq) recorded configurations (or one (nq,)).
        scene, carried_object: as given to the collision limit.
        t: (K,) time of each row [s]; needed when an obstacle moves.
        pairs, exclude: the pairs checked (:class:`~dualmm.scene.collision_model.CollisionModel`).

    Raises:
        InvalidArrayError: q or t malformed, or a row of q not a valid configuration.
        InvalidParameterError: a moving obstacle and no t; as CollisionModel.
    """
    model = CollisionModel(robot, scene, carried_object, pairs, exclude)
    q = np.atleast_2d(as_array("q", q, (None,) * np.ndim(q)))
    if q.ndim != 2:
        raise InvalidArrayError(f"q must be (K, nq) or (nq,); got shape {q.shape}")
    times = None if t is None else as_array("t", t, (q.shape[0],))
    if model.moving_indices and times is None:
        raise InvalidParameterError("the scene has moving obstacles: give t, the time of each row of q")
    data = robot.model.createData()
    geometry_data = pin.GeometryData(model.geometry_model)
    geometries = [obj.geometry for obj in model.geometry_model.geometryObjects]
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    request.enable_signed_distance = True
    request.gjk_tolerance = GJK_TOLERANCE
    distances = np.empty((q.shape[0], len(model.first)))
    for k, q_k in enumerate(q):
        pin.forwardKinematics(robot.model, data, robot.check_configuration(q_k))
        p_tools = np.array(
            [pin.updateFramePlacement(robot.model, data, f).translation for f in robot.tool_frame_ids]
        )
        model.place(data, geometry_data, p_tools, 0.0 if times is None else float(times[k]))
        placements = geometry_data.oMg
        for p, (a, b) in enumerate(zip(model.first.tolist(), model.second.tolist())):
            result.clear()
            distances[k, p] = coal.distance(
                geometries[a], placements[a], geometries[b], placements[b], request, result
            )
    return distances, model


def collision_report(
    robot: Robot,
    q: npt.ArrayLike,
    scene: Scene | None = None,
    carried_object: CarriedObject | None = None,
    *,
    t: npt.ArrayLike | None = None,
    safety_distance: float = 0.02,
    pairs: Iterable[str] = PAIR_CLASSES,
    exclude: Iterable[Sequence[str]] = (),
) -> dict[str, dict[str, Any]]:
    """The smallest distance of each pair class over a run, and whether it stayed ≥ d_s.

    Args:
        robot, q, scene, carried_object, t, pairs, exclude: as :func:`collision_distances`.
        safety_distance: d_s [m] ≥ 0.

    Returns:
        ``{pair_class: {...}}`` for every class with at least one pair, each with
        ``min_distance`` [m], ``kept`` (min_distance ≥ d_s), ``pair`` (the two bodies at the
        minimum), ``step`` (its row of q) and ``time`` [s] (None without t),
        ``first_violation_step`` / ``first_violation_time`` (the first row closer than d_s; None
        if kept), ``safety_distance`` [m]. JSON-serialisable.

    Raises:
        As :func:`collision_distances`; InvalidParameterError: safety_distance < 0 or not finite.
    """
    d_s = non_negative("safety_distance [m]", safety_distance)
    distances, model = collision_distances(robot, q, scene, carried_object, t=t, pairs=pairs, exclude=exclude)
    times = None if t is None else np.asarray(t, dtype=np.float64)
    report: dict[str, dict[str, Any]] = {}
    for pair_class in model.classes:
        columns = np.flatnonzero(model.pair_class == pair_class)
        per_step = distances[:, columns].min(axis=1)  # (K,)
        step = int(np.argmin(per_step))
        pair = int(columns[np.argmin(distances[step, columns])])
        violations = np.flatnonzero(per_step < d_s)
        first = int(violations[0]) if violations.size else None
        report[pair_class] = {
            "min_distance": float(per_step[step]),
            "kept": bool(per_step[step] >= d_s),
            "pair": [model.names[model.first[pair]], model.names[model.second[pair]]],
            "step": step,
            "time": None if times is None else float(times[step]),
            "first_violation_step": first,
            "first_violation_time": None if first is None or times is None else float(times[first]),
            "safety_distance": d_s,
        }
    return report
