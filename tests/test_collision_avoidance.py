"""Collision avoidance: bodies and pairs, damper rows against finite differences, closed loops with qp."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin
import pytest

from dualmm import NumericalMethodsController, paper, simulate
from dualmm.errors import InvalidParameterError, SingularFormationError, UnknownFrameError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import CollisionAvoidanceLimit, default_limits
from dualmm.limits._collision_buffers import PlacementTable, ResultTable
from dualmm.limits.collision_avoidance import DEFAULT_GJK_TOLERANCE
from dualmm.model.robot import Robot
from dualmm.results.collision_report import collision_distances, collision_report
from dualmm.results.result import Result
from dualmm.scene.carried_object import CarriedObject
from dualmm.scene.collision_model import PAIR_CLASSES, CollisionModel
from dualmm.scene.obstacles import Obstacle, ObstacleMotion, Scene, load_scene
from dualmm.solvers import VelocitySolution
from dualmm.tasks.formation import Formation
from dualmm.trajectories import FunctionTrajectory, Trajectory, doorway

PERIOD = 0.05
EXACT_SHAPES = {"Sphere", "Box", "Capsule"}  # coal's distance is exact for pairs of these (no GJK on curves)


def _object(robot: Robot) -> CarriedObject:
    return CarriedObject.between_tools(Configuration(robot, robot.home).p_tools)


def _test_scene() -> Scene:
    return Scene(
        [
            Obstacle("ball", "sphere", [0.15, 0.55, 0.3], radius=0.08),
            Obstacle("crate", "box", [-0.1, -0.45, 0.2], size=[0.3, 0.2, 0.4], rpy=[0.1, 0.2, 0.3]),
            Obstacle("post", "cylinder", [0.5, 0.3, 0.5], radius=0.05, length=1.0),
        ]
    )


def _distance(limit: CollisionAvoidanceLimit, robot: Robot, q: npt.NDArray[np.float64], pair: int) -> float:
    """The coal distance of one pair at q, computed afresh."""
    configuration = Configuration(robot, q)
    model = limit.collision_model
    geometry_data = pin.GeometryData(model.geometry_model)
    for request in geometry_data.distanceRequests:
        request.gjk_tolerance = 1e-12
    model.place(configuration.data, geometry_data, configuration.p_tools)
    return float(pin.computeDistance(model.geometry_model, geometry_data, pair).min_distance)


def _shape(model: CollisionModel, body: int) -> str:
    return type(model.geometry_model.geometryObjects[int(body)].geometry).__name__


def _random_rows(robot: Robot, limit: CollisionAvoidanceLimit, seed: int, configurations: int):
    """(q, row, pair, distance, normal, witness points) of every row at random configurations."""
    rng = np.random.default_rng(seed)
    for _ in range(configurations):
        q = robot.random_configuration(rng, position_range=0.25)
        bounds = limit.compute(Configuration(robot, q), PERIOD)
        active = limit.active
        for row, pair, d, n, points in zip(
            bounds.A, active.pairs, active.distances, active.normals, active.points
        ):
            yield q, row, int(pair), float(d), n, points


def test_damper_rows_match_finite_differences_of_the_distance(robot: Robot) -> None:
    """n · (J_j(p_j) − J_i(p_i)) v = d/dt d(q ⊕ t v), central differences on the manifold, for the
    pairs coal computes exactly (spheres, boxes, the capsule): every pair class, platform included."""
    limit = CollisionAvoidanceLimit(
        robot, _test_scene(), _object(robot), influence_distance=0.4, gjk_tolerance=1e-12
    )
    rng = np.random.default_rng(7)
    model, step, checked = limit.collision_model, 1e-6, set()
    worst = 0.0
    for q, row, pair, d, _, _ in _random_rows(robot, limit, seed=3, configurations=12):
        shapes = {_shape(model, model.first[pair]), _shape(model, model.second[pair])}
        if d < 0.01 or not shapes <= EXACT_SHAPES:
            continue
        v = rng.normal(size=robot.nv)
        plus = _distance(limit, robot, pin.integrate(robot.model, q, step * v), pair)
        minus = _distance(limit, robot, pin.integrate(robot.model, q, -step * v), pair)
        worst = max(worst, abs((plus - minus) / (2 * step) - row @ v))
        checked.add(model.pair_class[pair])
    assert worst < 1e-6
    assert checked == set(PAIR_CLASSES), f"pair classes not exercised: {set(PAIR_CLASSES) - checked}"


def test_damper_rows_are_the_normal_speed_of_the_witness_points_for_every_shape(robot: Robot) -> None:
    """For every pair, cylinders included (coal's GJK distance is only ~1e-6 accurate on curved
    shapes, too coarse for differences of the distance), the row is d/dt n · (p_j − p_i) with
    the witness points carried by their bodies: the point Jacobians of the joints, the planar
    platform and the object, against central differences of the placements."""
    limit = CollisionAvoidanceLimit(robot, _test_scene(), _object(robot), influence_distance=0.4)
    model = limit.collision_model
    rng = np.random.default_rng(11)
    step, worst, count = 1e-6, 0.0, 0
    for q, row, pair, d, normal, (p_i, p_j) in _random_rows(robot, limit, seed=5, configurations=6):
        if d < 0.005:
            continue
        configuration = Configuration(robot, q)
        placed = pin.GeometryData(model.geometry_model)
        model.place(configuration.data, placed, configuration.p_tools)
        i, j = int(model.first[pair]), int(model.second[pair])
        local_i, local_j = placed.oMg[i].actInv(p_i), placed.oMg[j].actInv(p_j)  # fixed to their bodies
        v = rng.normal(size=robot.nv)

        separations = []
        for sign in (1.0, -1.0):
            c = Configuration(robot, pin.integrate(robot.model, q, sign * step * v))
            data = pin.GeometryData(model.geometry_model)
            model.place(c.data, data, c.p_tools)
            separations.append(float(normal @ (data.oMg[j].act(local_j) - data.oMg[i].act(local_i))))
        worst = max(worst, abs((separations[0] - separations[1]) / (2 * step) - row @ v))
        count += 1
    assert count > 100
    assert worst < 1e-6


def test_platform_geometry_moves_with_the_planar_joint(robot: Robot) -> None:
    q = robot.configuration(x=0.7, y=-0.4, psi=2.5)
    configuration = Configuration(robot, q)
    model = CollisionModel(robot)
    geometry_data = pin.GeometryData(model.geometry_model)
    model.place(configuration.data, geometry_data, configuration.p_tools)
    box = model.names.index("base_link_0")
    rotation = pin.rpy.rpyToMatrix(0.0, 0.0, 2.5)
    np.testing.assert_allclose(geometry_data.oMg[box].translation, [0.7, -0.4, 0.0815], atol=1e-15)
    np.testing.assert_allclose(geometry_data.oMg[box].rotation, rotation, atol=1e-15)
    wheel = model.names.index("base_link_1")  # the wheel at (0.228, 0.158, 0.0475) in the platform frame
    np.testing.assert_allclose(
        geometry_data.oMg[wheel].translation, [0.7, -0.4, 0.0] + rotation @ [0.228, 0.158, 0.0475], atol=1e-15
    )


def test_carried_object_spans_the_tools_and_follows_them(robot: Robot) -> None:
    configuration = Configuration(robot, robot.configuration(arm1=[1.2, 1.0, -1.2, -0.3]))
    p1, p2 = configuration.p_tools
    carried = CarriedObject(length=0.3, radius=0.02)
    placement = carried.placement(configuration.p_tools)
    np.testing.assert_allclose(placement.translation, 0.5 * (p1 + p2), atol=1e-15)
    np.testing.assert_allclose(placement.rotation[:, 2], (p2 - p1) / np.linalg.norm(p2 - p1), atol=1e-15)
    np.testing.assert_allclose(placement.rotation.T @ placement.rotation, np.eye(3), atol=1e-15)
    assert placement.rotation[2, 1] == pytest.approx(0.0, abs=1e-15)  # y across e is horizontal
    at_home = _object(robot)
    assert at_home.length == pytest.approx(0.294, abs=1e-9)  # = 2a: the tools' distance at home
    with pytest.raises(SingularFormationError):
        carried.placement(np.zeros((2, 3)))
    with pytest.raises(InvalidParameterError, match=r"at least 0\.04 m long"):
        CarriedObject(length=0.03, radius=0.02)


def test_adjacent_links_and_the_holding_grippers_are_excluded(robot: Robot) -> None:
    model = CollisionModel(robot, carried_object=_object(robot))
    pairs = {(model.names[a], model.names[b]) for a, b in zip(model.first, model.second)}
    assert ("base_link_0", "arm1_link1_0") not in pairs  # link 1 on the platform: adjacent joints
    assert ("arm1_link2_0", "arm1_link3_0") not in pairs  # one arm: not a checked class
    assert ("base_link_0", "arm1_link2_0") in pairs  # two joints apart: checked
    held = [p for p in pairs if "carried_object" in p and ("arm1_link4" in p[0] or "arm2_link4" in p[0])]
    assert held == []
    assert ("arm1_link3_1", "carried_object") in pairs
    assert {model.pair_class[k] for k in range(len(model.first))} == {
        "arm-arm",
        "arm-platform",
        "object-arm",
        "object-platform",
    }


def test_user_exclusions_and_pair_classes_select_pairs(robot: Robot) -> None:
    everything = CollisionModel(robot, _test_scene(), _object(robot))
    fewer = CollisionModel(
        robot,
        _test_scene(),
        _object(robot),
        pairs=("arm-arm", "platform-scene"),
        exclude=[("arm1_link4", "arm2_link4"), ("platform", "ball")],
    )
    assert set(fewer.pair_class) == {"arm-arm", "platform-scene"}
    names = {(fewer.names[a], fewer.names[b]) for a, b in zip(fewer.first, fewer.second)}
    assert not any("arm1_link4" in a and "arm2_link4" in b for a, b in names)
    assert not any(b == "ball" for _, b in names)
    assert ("base_link_0", "crate") in names
    assert len(fewer.first) == np.sum(everything.pair_class == "arm-arm") - 25 + 2 * 7  # 5×5 gripper pairs
    with pytest.raises(UnknownFrameError, match=r"no body, link or group named 'arm3'.*arm1_link1"):
        CollisionModel(robot, exclude=[("arm3", "platform")])
    with pytest.raises(InvalidParameterError, match="pair class must be one of"):
        CollisionModel(robot, pairs=["arm-floor"])
    with pytest.raises(InvalidParameterError, match="pairs of names"):
        CollisionModel(robot, exclude=["arm1"])  # type: ignore[list-item]


def test_limit_parameters_are_checked(robot: Robot) -> None:
    with pytest.raises(InvalidParameterError, match="safety_distance"):
        CollisionAvoidanceLimit(robot, safety_distance=0.2, influence_distance=0.1)
    with pytest.raises(InvalidParameterError, match="gain"):
        CollisionAvoidanceLimit(robot, gain=0.0)
    with pytest.raises(InvalidParameterError, match="margin"):
        CollisionAvoidanceLimit(robot, margin=-1e-3)
    with pytest.raises(InvalidParameterError, match="dt"):
        CollisionAvoidanceLimit(robot).compute(Configuration(robot, robot.home), 0.0)


def test_damper_bound_is_the_first_order_approach_limit(robot: Robot) -> None:
    """lower = −min(ξ/(d_i − d_s'), 1/dt)(d − d_s') − n · u, d_s' = d_s + δ, u: a moving obstacle's speed."""
    configuration = Configuration(robot, robot.home)
    ball_at = np.array([0.0, 0.75, 0.3])  # 0.75 m left of the platform, beside the object
    motion = ObstacleMotion([0.0, 10.0], [ball_at, ball_at - [0.0, 1.0, 0.0]])  # 0.1 m/s towards -y
    moving = CollisionAvoidanceLimit(
        robot,
        Scene([Obstacle("ball", "sphere", radius=0.1, motion=motion)]),
        _object(robot),
        pairs=["object-scene"],
    )
    moving.reset(np.zeros(robot.nv))
    for _ in range(40):  # 2 s later the ball is 0.2 m closer: at y = 0.55
        moving.compute(configuration, PERIOD)
        moving.update(np.zeros(robot.nv))
    assert moving.time == pytest.approx(2.0)
    bounds = moving.compute(configuration, PERIOD)
    (pair,), (d,) = moving.active.pairs, moving.active.distances
    model = moving.collision_model
    data = pin.GeometryData(model.geometry_model)
    model.place(configuration.data, data, configuration.p_tools, 2.0)
    result = pin.computeDistance(model.geometry_model, data, int(pair))
    assert d == pytest.approx(result.min_distance, abs=1e-12)
    rate = 0.10 / (0.10 - 0.021)
    approach = result.normal @ np.array([0.0, -0.1, 0.0])  # the ball is the pair's second body: n · u_j
    assert bounds.linear_lower[0] == pytest.approx(-rate * (d - 0.021) - approach, abs=1e-12)
    assert bounds.linear_upper[0] == math.inf
    fast = CollisionAvoidanceLimit(robot, gain=100.0, pairs=["arm-platform"]).compute(configuration, PERIOD)
    slow_rate_bound = CollisionAvoidanceLimit(robot, pairs=["arm-platform"]).compute(configuration, PERIOD)
    # at most the whole margin in one period: rate capped at 1/dt
    np.testing.assert_allclose(
        fast.linear_lower / slow_rate_bound.linear_lower, (1 / PERIOD) / (0.10 / 0.079)
    )


# --- closed loops with the qp solver --------------------------------------------------------


class _Recording(NumericalMethodsController):
    """The qp controller, keeping each step's bounds violation (of the rows the solver was given)."""

    def __init__(self) -> None:
        super().__init__(PERIOD, 0.9, "qp")
        self.violations: list[float] = []

    def step(self, *args: Any) -> VelocitySolution:
        solution = super().step(*args)
        self.violations.append(solution.bounds_violation)
        return solution


def _run_qp(
    robot: Robot, trajectory: Trajectory, limit: CollisionAvoidanceLimit | None, duration: float
) -> tuple[Result, npt.NDArray[np.float64], list[float]]:
    """(result, error (K,), bounds violations (K,)): main's closed loop with the qp controller, the
    robot's default limits and the collision limit. The callers give the youBot without acceleration
    limits: a velocity-damper row may ask to slow faster than a·T0, and the qp then relaxes the rows
    by the least amount (status "recovered"), which these tests of the collision rows exclude."""
    controller = _Recording()
    limits = [*default_limits(robot), *([] if limit is None else [limit])]
    result = simulate(robot, controller, trajectory, duration=duration, limits=limits)
    assert result.status == "completed", result.reason
    assert set(result.solver_status) <= {"ok", "constrained"}, set(result.solver_status)
    return result, np.max(np.abs(result.e), axis=1), controller.violations


def test_bundled_pillar_and_doorway_lie_on_the_nominal_paths(robot: Robot) -> None:
    """Tracking alone (min_norm from home) collides: the paper run with the pillar, the doorway run
    with the door frame."""
    h0 = Formation(robot).coordinates(robot.home)
    carried = _object(robot)
    result = simulate(robot, NumericalMethodsController(PERIOD, 0.9), paper(h0))
    pillar = collision_report(robot, result.q, load_scene("pillar"), carried, t=result.t)
    assert pillar["object-scene"]["min_distance"] < -0.1  # the object passes through the pillar
    assert pillar["platform-scene"]["min_distance"] < 0.0 and pillar["arm-scene"]["min_distance"] < 0.0
    assert not pillar["object-scene"]["kept"] and 14.0 < pillar["object-scene"]["first_violation_time"] < 16.0
    result = simulate(robot, NumericalMethodsController(PERIOD, 0.9), doorway(h0))
    door = collision_report(robot, result.q, load_scene("doorway"), carried, t=result.t)
    assert -0.03 < door["platform-scene"]["min_distance"] < -0.01  # the platform scrapes the post
    assert door["platform-scene"]["pair"] == ["base_link_0", "door_right"]
    for name in ("arm-arm", "arm-platform", "object-arm", "object-platform"):  # no self-collision
        assert pillar[name]["kept"] and door[name]["kept"]


def test_qp_with_collision_rows_goes_round_the_pillar_and_rejoins_the_path(
    speed_limited_robot: Robot,
) -> None:
    robot = speed_limited_robot  # see _run_qp
    h0 = Formation(robot).coordinates(robot.home)
    scene, carried = load_scene("pillar"), _object(robot)
    limit = CollisionAvoidanceLimit(robot, scene, carried)
    result, errors, violations = _run_qp(robot, paper(h0), limit, duration=35.0)
    report = collision_report(robot, result.q, scene, carried, t=result.t)
    assert set(report) == set(PAIR_CLASSES)
    for name, entry in report.items():  # every pair ≥ d_s at every step, recomputed from q
        assert entry["kept"], (name, entry)
        assert entry["min_distance"] >= 0.02
    met = min(report[name]["min_distance"] for name in ("object-scene", "platform-scene", "arm-scene"))
    assert met < 0.025  # the robot met the pillar (at d_s), not avoided it by luck
    assert max(violations) < 1e-9  # no limit broken (box, wheels, collision rows)
    assert errors.max() > 0.1  # the tracking task yielded to go round
    passed = _time_passed(robot, result, scene, carried, limit.influence_distance)
    after = result.t >= passed + 5.0
    assert passed < 29.0 and np.all(errors[after] < 1e-6)  # rejoined the path within 5 s
    free, _, _ = _run_qp(robot, paper(h0), None, duration=35.0)  # the same run without the rows
    collided = collision_report(robot, free.q, scene, carried, t=free.t)
    assert collided["object-scene"]["min_distance"] < 0.0


def _time_passed(
    robot: Robot, result: Result, scene: Scene, carried: CarriedObject, influence: float
) -> float:
    """The last time [s] a robot or object body was within ``influence`` of an obstacle."""
    distances, model = collision_distances(robot, result.q, scene, carried, t=result.t)
    near_scene = distances[:, np.char.endswith(model.pair_class.astype(str), "-scene")] < influence
    return float(result.t[np.flatnonzero(near_scene.any(axis=1))[-1]])


def test_qp_with_collision_rows_keeps_the_platform_off_the_door_frame(speed_limited_robot: Robot) -> None:
    robot = speed_limited_robot  # see _run_qp
    h0 = Formation(robot).coordinates(robot.home)
    scene, carried = load_scene("doorway"), _object(robot)
    limit = CollisionAvoidanceLimit(robot, scene, carried)
    result, errors, violations = _run_qp(robot, doorway(h0), limit, duration=35.0)
    report = collision_report(robot, result.q, scene, carried, t=result.t)
    for name, entry in report.items():
        assert entry["kept"], (name, entry)
    assert report["platform-scene"]["min_distance"] < 0.03  # it met the post, at d_s
    assert report["platform-scene"]["pair"] == ["base_link_0", "door_right"]
    assert max(violations) < 1e-9
    free, free_errors, _ = _run_qp(robot, doorway(h0), None, duration=35.0)  # without the rows
    assert collision_report(robot, free.q, scene, carried)["platform-scene"]["min_distance"] < 0.0
    passed = _time_passed(robot, result, scene, carried, limit.influence_distance)
    after = result.t >= passed + 5.0  # back on the tracking of the run without obstacles
    assert after.any() and np.max(np.abs(errors[after] - free_errors[after])) < 1e-6


def test_arms_asked_to_cross_stop_at_the_safety_distance(speed_limited_robot: Robot) -> None:
    robot = speed_limited_robot  # see _run_qp
    h0 = Formation(robot).coordinates(robot.home)

    def closing(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        h = np.tile(h0, (len(t), 1))
        h[:, 3] = h0[3] + (0.05 - h0[3]) * np.clip(t / 8.0, 0.0, 1.0)  # d: 0.294 → 0.05 m in 8 s
        return h

    trajectory = FunctionTrajectory("closing", closing, 10.0)
    free, _, _ = _run_qp(robot, trajectory, None, duration=10.0)
    free_report = collision_report(robot, free.q, pairs=["arm-arm"])
    assert not free_report["arm-arm"]["kept"]  # without the rows the fingers meet (d = 0.05 m: they touch)
    assert free_report["arm-arm"]["min_distance"] < 0.0
    limit = CollisionAvoidanceLimit(robot, pairs=["arm-arm", "arm-platform"])
    result, errors, violations = _run_qp(robot, trajectory, limit, duration=10.0)
    report = collision_report(robot, result.q, pairs=["arm-arm", "arm-platform"])
    assert report["arm-arm"]["kept"] and report["arm-platform"]["kept"]
    assert report["arm-arm"]["min_distance"] < 0.025  # stopped at d_s, not before
    d_final = result.h[-1, 3]
    assert 0.06 < d_final < 0.08  # the fingers stop d_s apart: the tools 0.069 m apart instead of 0.05
    assert errors[-1] > 0.015
    assert max(violations) < 1e-9


def test_report_matches_the_distances_and_flags_the_first_violation(robot: Robot) -> None:
    c0 = Formation(robot).coordinates(robot.home)[:3]  # the object's centre at home
    scene = Scene([Obstacle("ball", "sphere", [c0[0], 0.9, c0[2]], radius=0.1)])
    y = np.array([0.0, 0.3, 0.45, 0.2])
    qs = np.array([robot.configuration(y=value) for value in y])  # the object nears the ball
    distances, _ = collision_distances(robot, qs, scene, _object(robot), pairs=["object-scene"])
    object_to_ball = 0.9 - (y + c0[1]) - 0.1 - 0.02  # along y, from the capsule's axis at y + c0_y
    np.testing.assert_allclose(distances[:, 0], object_to_ball, atol=1e-6)
    report = collision_report(
        robot, qs, scene, _object(robot), t=[0.0, 1.0, 2.0, 3.0], pairs=["object-scene"]
    )
    entry = report["object-scene"]
    assert entry["min_distance"] == pytest.approx(object_to_ball[2], abs=1e-6)
    assert (entry["step"], entry["time"], entry["kept"]) == (2, 2.0, False)
    assert (entry["first_violation_step"], entry["first_violation_time"]) == (2, 2.0)
    assert entry["pair"] == ["carried_object", "ball"]


def test_broad_phase_never_exceeds_the_distance_and_leaves_few_pairs(robot: Robot) -> None:
    """The broad phase's bound is a lower bound of every pair's coal distance (so no pair closer
    than d_i is skipped), and tight: on random configurations among boxes, cylinders and a ball,
    few pairs it leaves to coal are farther than d_i."""
    limit = CollisionAvoidanceLimit(robot, _test_scene(), _object(robot))
    rng = np.random.default_rng(2)
    qs = np.array([robot.random_configuration(rng, position_range=0.3) for _ in range(40)])
    distances, _ = collision_distances(robot, qs, _test_scene(), _object(robot))
    candidates = closer = 0
    for q, d in zip(qs, distances):
        bounds = limit.lower_bounds(Configuration(robot, q))
        assert np.all(bounds <= d + 1e-9)
        candidates += int(np.sum(bounds < limit.influence_distance))
        closer += int(np.sum(d < limit.influence_distance))
    assert closer > 100
    assert candidates < 1.25 * closer  # the pairs coal computes for nothing


def _pillar_states(robot: Robot, steps: int) -> npt.NDArray[np.float64]:
    """The configurations of the paper run round the pillar (qp, the default limits and the
    collision limit), as in benchmarks/collision.py."""
    limit = CollisionAvoidanceLimit(robot, load_scene("pillar"), _object(robot))
    controller = NumericalMethodsController(PERIOD, 0.9, "qp")
    trajectory = paper(Formation(robot).coordinates(robot.home))
    result = simulate(
        robot, controller, trajectory, duration=steps * PERIOD, limits=[*default_limits(robot), limit]
    )
    return result.q


def _all_pairs_rows(
    limit: CollisionAvoidanceLimit, robot: Robot, q: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], ...]:
    """(pairs, d, n, points, A, lower) of the pairs closer than d_i among every pair's coal
    distance (no broad phase), the rows from Pinocchio's joint Jacobians and the object's motion
    Jacobian: an independent computation of the limit's rows."""
    configuration = Configuration(robot, q)
    model = limit.collision_model
    placed = pin.GeometryData(model.geometry_model)
    model.place(configuration.data, placed, configuration.p_tools, limit.time)
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    request.gjk_tolerance = DEFAULT_GJK_TOLERANCE
    geometries = [obj.geometry for obj in model.geometry_model.geometryObjects]
    carried = model.carried_object
    rate = min(limit.gain / (limit.influence_distance - 0.021), 1.0 / PERIOD)
    pairs, d_rows, n_rows, p_rows, A, lower = [], [], [], [], [], []
    for k, (i, j) in enumerate(zip(model.first.tolist(), model.second.tolist())):
        result.clear()
        d = coal.distance(geometries[i], placed.oMg[i], geometries[j], placed.oMg[j], request, result)
        if d >= limit.influence_distance:
            continue
        n, points = result.normal.copy(), np.array([result.getNearestPoint1(), result.getNearestPoint2()])
        row = np.zeros(robot.nv)
        for body, point, sign in ((i, points[0], -1.0), (j, points[1], 1.0)):
            if model.group[body] == "scene":
                continue
            if body == model.object_index and carried is not None:
                J6, centre = carried.motion_jacobian(configuration.p_tools, configuration.J_tools)
                jacobian = J6[:3] - pin.skew(point - centre) @ J6[3:]
            else:
                joint = int(model.joint[body])
                J = pin.getJointJacobian(robot.model, configuration.data, joint, pin.LOCAL_WORLD_ALIGNED)
                origin = configuration.data.oMi[joint].translation
                jacobian = J[:3] - pin.skew(point - origin) @ J[3:]
            row += sign * n @ jacobian
        pairs.append(k)
        d_rows.append(d)
        n_rows.append(n)
        p_rows.append(points)
        A.append(row)
        lower.append(-rate * (d - 0.021))
    return tuple(
        np.array(values, dtype=float).reshape(len(pairs), *shape)
        for values, shape in (
            (pairs, ()),
            (d_rows, ()),
            (n_rows, (3,)),
            (p_rows, (2, 3)),
            (A, (robot.nv,)),
            (lower, ()),
        )
    )


def _rows_of_every_pair(
    limit: CollisionAvoidanceLimit, robot: Robot, qs: npt.NDArray[np.float64]
) -> npt.NDArray[np.int64]:
    """Assert, at each q, the limit's rows are those of :func:`_all_pairs_rows`; the pairs of all
    the rows checked."""
    checked = []
    for q in qs:
        bounds = limit.compute(Configuration(robot, q), PERIOD)
        active = limit.active
        pairs, d, n, points, A, lower = _all_pairs_rows(limit, robot, q)
        assert np.array_equal(active.pairs, pairs.astype(int))
        assert np.array_equal(active.distances, d)
        assert np.array_equal(active.normals, n)
        assert np.array_equal(active.points, points)
        np.testing.assert_allclose(bounds.A, A, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(bounds.linear_lower, lower, rtol=0.0, atol=1e-12)
        checked.extend(active.pairs.tolist())
    return np.array(checked, dtype=np.int64)


def test_rows_are_those_of_every_pairs_coal_distance(robot: Robot) -> None:
    """The broad phase loses no row: on the states of the pillar run and on random configurations
    among boxes, cylinders and a ball, the limit's pairs are exactly those of every pair's coal
    distance below d_i, their distances, normals and witness points the same bits (coal on the
    same placements), the rows equal to 1e-12 to the rows from Pinocchio's joint Jacobians."""
    rng = np.random.default_rng(4)
    pillar = CollisionAvoidanceLimit(robot, load_scene("pillar"), _object(robot))
    rows = _rows_of_every_pair(pillar, robot, _pillar_states(robot, 500)[::2])
    assert len(rows) > 4000 and set(pillar.collision_model.pair_class[rows]) == set(PAIR_CLASSES)
    scene = CollisionAvoidanceLimit(robot, _test_scene(), _object(robot))
    qs = np.array([robot.random_configuration(rng, position_range=0.3) for _ in range(60)])
    assert len(_rows_of_every_pair(scene, robot, qs)) > 1200


def test_rows_with_a_mesh_obstacle_are_those_of_every_pairs_coal_distance(
    robot: Robot, tmp_path: Path
) -> None:
    """A mesh of a world URDF (bounded in the broad phase by the sphere about its bounding box):
    the same rows as from every pair's coal distance."""
    corners = [(0.1, 0, 0), (-0.1, 0, 0), (0, 0.1, 0), (0, -0.1, 0), (0, 0, 0.15), (0, 0, -0.15)]
    facets = [(x, y, z) for x in (0, 1) for y in (2, 3) for z in (4, 5)]  # an octahedron
    mesh = tmp_path / "rock.stl"
    mesh.write_text(
        "solid rock\n"
        + "".join(
            "facet normal 0 0 0\nouter loop\n"
            + "".join("vertex {} {} {}\n".format(*corners[k]) for k in facet)
            + "endloop\nendfacet\n"
            for facet in facets
        )
        + "endsolid rock\n"
    )
    urdf = tmp_path / "room.urdf"
    urdf.write_text(
        '<robot name="room"><link name="rock"><collision><origin xyz="0.45 0.35 0.35"/>'
        f'<geometry><mesh filename="{mesh}"/></geometry></collision></link></robot>'
    )
    limit = CollisionAvoidanceLimit(robot, Scene(world_urdf=urdf), _object(robot), influence_distance=0.3)
    rock = limit.collision_model.names.index("rock_0")
    assert not isinstance(limit.collision_model.geometry_model.geometryObjects[rock].geometry, coal.ShapeBase)
    rng = np.random.default_rng(1)
    qs = np.array([robot.random_configuration(rng, position_range=0.2) for _ in range(40)])
    rows = _rows_of_every_pair(limit, robot, qs)
    assert np.sum(limit.collision_model.second[rows] == rock) > 100  # rows with the mesh


def test_placement_and_result_views_read_what_the_copies_read(robot: Robot) -> None:
    """The (G, 12) placements and the (R, 3, 3) witness points read over Pinocchio's and coal's
    memory are the values of the field-by-field copies; the placement table writes back."""
    configuration = Configuration(robot, robot.configuration(x=0.3, psi=0.7, arm1=[1.0, 0.5, -0.4, 0.2]))
    model = CollisionModel(robot, _test_scene(), _object(robot))
    data = pin.GeometryData(model.geometry_model)
    model.place(configuration.data, data, configuration.p_tools)
    placements = [data.oMg[k] for k in range(model.geometry_model.ngeoms)]
    shared, copied = PlacementTable(placements), PlacementTable(placements, shared=False)
    assert shared.shared and not copied.shared
    expected = np.array([np.concatenate((p.rotation.ravel(order="F"), p.translation)) for p in placements])
    assert np.array_equal(shared.array, expected) and np.array_equal(copied.array, expected)
    moved = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([1.0, 2.0, 3.0]))
    for table in (shared, copied):
        table.array[2, :9] = moved.rotation.ravel(order="F")
        table.array[2, 9:] = moved.translation
        table.push(2)
        assert np.array_equal(data.oMg[2].homogeneous, moved.homogeneous)
        data.oMg[2] = pin.SE3.Identity()
        table.pull()
        assert np.array_equal(table.array[2], np.concatenate((np.eye(3).ravel(), np.zeros(3))))

    configuration = Configuration(robot, robot.configuration(y=0.2, arm2=[-0.8, 0.7, -0.9, 0.4]))
    model.place(configuration.data, data, configuration.p_tools)
    results = [data.distanceResults[k] for k in range(len(model.first))]
    tables = (
        ResultTable(results, lambda: pin.computeDistance(model.geometry_model, data, 0)),
        ResultTable(results, lambda: pin.computeDistance(model.geometry_model, data, 0), shared=False),
    )
    assert tables[0].shared and not tables[1].shared
    pin.computeDistances(model.geometry_model, data)
    every = list(range(len(results)))
    expected = np.array(
        [
            [r.min_distance, *r.normal, *r.getNearestPoint1(), *r.getNearestPoint2()]
            for r in (data.distanceResults[k] for k in every)
        ]
    )
    for table in tables:
        table.pull(every)
        distance, normal = table.columns
        assert np.array_equal(table.array[:, distance], expected[:, 0])
        assert np.array_equal(table.array[:, normal : normal + 9], expected[:, 1:])


def test_limit_reading_copies_gives_the_rows_of_the_views(
    robot: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where the placements and results cannot be viewed (another memory layout), the limit copies
    them field by field: the same rows, bit for bit."""
    rng = np.random.default_rng(9)
    qs = [robot.random_configuration(rng, position_range=0.3) for _ in range(20)]
    viewing = CollisionAvoidanceLimit(robot, _test_scene(), _object(robot), influence_distance=0.3)
    monkeypatch.setattr(PlacementTable, "_view", lambda self: None)
    monkeypatch.setattr(ResultTable, "_view", lambda self, compute: None)
    copying = CollisionAvoidanceLimit(robot, _test_scene(), _object(robot), influence_distance=0.3)
    assert viewing._placements.shared and viewing._results.shared
    assert not (copying._placements.shared or copying._results.shared)
    rows = 0
    for q in qs:
        configuration = Configuration(robot, q)
        expected, got = viewing.compute(configuration, PERIOD), copying.compute(configuration, PERIOD)
        assert np.array_equal(expected.A, got.A) and np.array_equal(expected.linear_lower, got.linear_lower)
        assert np.array_equal(viewing.active.points, copying.active.points)
        rows += len(got.linear_lower)
    assert rows > 100


def test_readme_collision_example_runs() -> None:
    import ast
    import re
    import subprocess
    import sys
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = text[text.index("## Collision avoidance") :]
    code = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)  # type: ignore[union-attr]
    command = [sys.executable, "-c", code]
    run = subprocess.run(command, capture_output=True, text=True, timeout=300, check=True)
    printed = ast.literal_eval(run.stdout)  # the per-class minimum distances [m]
    assert min(printed.values()) >= 0.02  # every pair class kept d_s round the pillar
