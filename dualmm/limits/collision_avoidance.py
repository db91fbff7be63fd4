"""Collision avoidance as velocity-damper rows on v: the arms, the platform, the carried object, the scene.

For each checked pair (i, j) of bodies (:class:`~dualmm.scene.collision_model.CollisionModel`), coal gives
the distance d (signed: < 0 in penetration), the witness points p_i on body i and p_j on body j,
and the unit normal n from i to j. As the bodies move, ḋ = n · (ṗ_j − ṗ_i) with ṗ the velocity of
the witness point fixed to its body, so with J_b(p) the (3, nv) translational Jacobian of the point
p of body b (world-aligned, with respect to v) and u_b the velocity of a moving obstacle:

    ḋ = n · (J_j(p_j) − J_i(p_i)) v + n · (u_j − u_i).

The velocity damper (Faverjon & Tournassoud 1987; the NEO controller of Haviland & Corke 2021,
mink's ``CollisionAvoidanceLimit``) bounds the approach speed, for every pair closer than the
influence distance d_i:

    n · (J_j(p_j) − J_i(p_i)) v  ≥  −ξ (d − d_s) / (d_i − d_s) − n · (u_j − u_i)

- d_s, the safety distance [m]: the approach speed falls to 0 there, and a pair closer than d_s
  is pushed apart (the right side turns positive);
- d_i, the influence distance [m]: pairs farther away give no row;
- ξ, the gain [m/s]: the largest approach speed allowed at d_i. The bound is a first-order
  system on d: d − d_s decays no faster than exp(−t/τ), τ = (d_i − d_s)/ξ.

Per period T0 = dt the linearised distance after the step is d + T0 ḋ ≥ d_s + (1 − T0 ξ/(d_i − d_s))
(d − d_s): d_s holds to first order as long as T0 ξ/(d_i − d_s) ≤ 1, so the rate ξ/(d_i − d_s) is
capped at 1/T0 (at most the whole margin in one period, mink's ``gain = 1``). Defaults
d_i = 0.10 m, d_s = 0.02 m, ξ = 0.10 m/s (τ = 0.8 s; at most 0.1 m/s towards an obstacle at d_i,
about the speed of the paper scenario's object). The rows use d_s' = d_s + δ in place of d_s, with
a margin δ = 1 mm for the second-order terms of a period's motion (the rows are first order: the
platform turning while it slides along an obstacle brought d 1.7e-6 m below a bare d_s on the
pillar scene).

Point Jacobians. A robot body on joint k: with Pinocchio's world-frame joint Jacobians
[Jv; Jω] (6, nv) (``data.J``, the velocity of the point at the world origin; the planar root's
columns are [u_l, u_m, ω] in the platform frame), the point p moves at Σ_c (Jv_c + Jω_c × p) over
the columns c of joint k and the joints before it, so n · J(p) = Σ_c [n; p × n] · [Jv_c; Jω_c].
The carried object: n · ċ + ((p − c) × n) · ω with its [ċ; ω] Jacobian about its centre c
(:meth:`~dualmm.scene.carried_object.CarriedObject.motion_jacobian`). Scene bodies: 0 (their motion
enters through u). All rows are assembled in one compiled call
(:func:`~dualmm.limits._collision_kernels.damper_rows`).

Broad phase and narrow phase. One compiled pass bounds every pair's distance from below in closed
form (bounding spheres, core capsules, and separating directions of the exact shapes:
:mod:`~dualmm.limits._collision_kernels`); a pair can be closer than d_i only if its bound is below
d_i + ε (ε = :data:`BROAD_PHASE_SLACK` plus the GJK tolerance, above the bounds' rounding and
coal's error), and only those pairs reach coal (``pinocchio.computeDistance``). The GJK warm start
Pinocchio turns on is switched off (``enable_cached_gjk_guess``): each distance then depends on
the two placements alone, not on the pairs computed before it (with it, a cylinder pair's normal
moved by up to 5e-2 with the order of the calls). Pairs closer than d_i become rows, the same as
from every pair's coal distance (tested). The placements and the distance results are read as
arrays over the C++ memory (:mod:`~dualmm.limits._collision_buffers`) by the compiled calls. The
rows are hard constraints: the tracking task is what yields (the qp solver's least-squares cost),
and rows that contradict each other leave the qp solver's recovery to relax them by the least
amount (status ``"recovered"``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.bounds import VelocityBounds
from ..core.checks import positive_finite
from ..errors import InvalidParameterError
from ..kinematics.configuration import Configuration
from ..scene.carried_object import CarriedObject
from ..scene.collision_model import PAIR_CLASSES, CollisionModel
from ..scene.obstacles import Scene
from ._collision_buffers import PlacementTable, ResultTable
from ._collision_kernels import (
    BODY_COLUMNS,
    BOX,
    CAPSULE,
    CYLINDER,
    OBJECT_BODY,
    ROBOT_BODY,
    SCENE_BODY,
    SPHERE,
    body_row,
    collision_candidates,
    damper_rows,
)
from .limit import Limit

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = [
    "BROAD_PHASE_SLACK",
    "DEFAULT_GAIN",
    "DEFAULT_GJK_TOLERANCE",
    "DEFAULT_INFLUENCE_DISTANCE",
    "DEFAULT_MARGIN",
    "DEFAULT_SAFETY_DISTANCE",
    "ActivePairs",
    "CollisionAvoidanceLimit",
]

DEFAULT_INFLUENCE_DISTANCE = 0.10
"""d_i [m]: pairs closer than this give a velocity-damper row."""

DEFAULT_SAFETY_DISTANCE = 0.02
"""d_s [m]: the distance every pair keeps."""

DEFAULT_GAIN = 0.10
"""ξ [m/s]: the largest approach speed at d_i (τ = (d_i − d_s)/ξ = 0.8 s with the defaults)."""

DEFAULT_MARGIN = 1e-3
"""δ [m]: the rows aim at d_s + δ, so that the second-order terms of one period's motion (the rows
are first order; e.g. the platform turning while it slides along an obstacle) do not take d below
d_s."""

DEFAULT_GJK_TOLERANCE = 1e-6
"""coal's GJK tolerance for the distances [m] (coal's default): pairs of curved shapes (cylinders)
are computed to about this, far inside the margin δ; pairs with an analytic solution (spheres,
capsules, boxes against spheres) are exact whatever it is."""

BROAD_PHASE_SLACK = 1e-6
"""[m] with the GJK tolerance, the broad phase's slack ε: a pair reaches coal unless the lower bound
of its distance is at least d_i + ε (the bounds' rounding is ~1e-15 m; coal's distances are
within the GJK tolerance of the exact ones)."""


@dataclass(frozen=True)
class ActivePairs:
    """The pairs that gave rows at the last :meth:`CollisionAvoidanceLimit.compute`, row by row.

    Attributes:
        pairs: (m,) int, the pair index in the collision model (``first``, ``second``, ``pair_class``).
        distances: (m,) signed distance d [m].
        normals: (m, 3) unit normal n from the first body to the second (world frame).
        points: (m, 2, 3) witness points on the first and on the second body [m] (world frame).
    """

    pairs: npt.NDArray[np.int64]
    distances: npt.NDArray[np.float64]
    normals: npt.NDArray[np.float64]
    points: npt.NDArray[np.float64]


class CollisionAvoidanceLimit(Limit):
    """Velocity-damper rows keeping every checked pair at least d_s apart (module docstring).

    Args:
        robot: the robot (its URDF collision geometries).
        scene: the obstacles, or None.
        carried_object: the object between the tools, or None.
        pairs: the pair classes to check, from :data:`~dualmm.scene.collision_model.PAIR_CLASSES`.
        exclude: more pairs to leave out, pairs of names (geometry, link, obstacle,
            ``carried_object`` or a group: ``arm1``, ``arm2``, ``platform``, ``object``, ``scene``).
        influence_distance: d_i [m] > d_s.
        safety_distance: d_s [m] ≥ 0.
        gain: ξ [m/s] > 0.
        margin: δ [m] ≥ 0, d_s + δ < d_i: the rows aim at d_s + δ (second-order terms).
        gjk_tolerance: coal's GJK tolerance [m] > 0.

    Attributes:
        collision_model: the bodies and pairs.
        geometry_data: the bodies' world placements (``oMg``) at the last :meth:`compute`.
        time: the run's clock [s] (moving obstacles): 0 after :meth:`reset`, advanced by the period
            of the last :meth:`compute` at each :meth:`update`; set it to evaluate another instant.

    Raises:
        InvalidParameterError: distances or gain out of range; as :class:`CollisionModel`.
        UnknownFrameError: a name in ``exclude`` that is no body, link or group.
    """

    def __init__(
        self,
        robot: Robot,
        scene: Scene | None = None,
        carried_object: CarriedObject | None = None,
        pairs: Iterable[str] = PAIR_CLASSES,
        exclude: Iterable[Sequence[str]] = (),
        influence_distance: float = DEFAULT_INFLUENCE_DISTANCE,
        safety_distance: float = DEFAULT_SAFETY_DISTANCE,
        gain: float = DEFAULT_GAIN,
        margin: float = DEFAULT_MARGIN,
        gjk_tolerance: float = DEFAULT_GJK_TOLERANCE,
    ) -> None:
        self.influence_distance = positive_finite("influence_distance", influence_distance)
        self.safety_distance = float(safety_distance)
        if not 0.0 <= self.safety_distance < self.influence_distance:
            raise InvalidParameterError(
                f"safety_distance must be in [0, influence_distance = {self.influence_distance}) m; "
                f"got {safety_distance!r}"
            )
        self.gain = positive_finite("gain", gain)
        self.margin = float(margin)
        if not 0.0 <= self.margin < self.influence_distance - self.safety_distance:
            raise InvalidParameterError(
                f"margin must be in [0, influence_distance − safety_distance) m; got {margin!r}"
            )
        self._target = self.safety_distance + self.margin  # [m] the distance the rows keep
        self.collision_model = model = CollisionModel(robot, scene, carried_object, pairs, exclude)
        self.robot = robot
        geometry_model = model.geometry_model
        self.geometry_data = geometry_data = pin.GeometryData(geometry_model)
        tolerance = positive_finite("gjk_tolerance", gjk_tolerance)
        for request in geometry_data.distanceRequests:
            request.gjk_tolerance = tolerance
            request.enable_signed_distance = True
            with warnings.catch_warnings():  # coal deprecates the flag Pinocchio sets
                warnings.simplefilter("ignore", DeprecationWarning)
                request.enable_cached_gjk_guess = False  # each distance from the placements alone
        self._cutoff = self.influence_distance + BROAD_PHASE_SLACK + tolerance
        placements = [geometry_data.oMg[k] for k in range(geometry_model.ngeoms)]  # held in place
        self._placements = PlacementTable(placements)
        self._results = ResultTable(
            [geometry_data.distanceResults[k] for k in range(len(model.first))],
            lambda: _first_distance(robot, model, geometry_data),
        )
        self._bodies = _broad_phase_bodies(geometry_model)
        self._bounds = np.empty(len(model.first))  # the broad phase's lower bounds [m]
        self._candidates = np.empty(len(model.first), dtype=np.int64)
        self._object = (  # the carried object, its body index and its row of the placements
            None
            if carried_object is None or model.object_index is None
            else (carried_object, model.object_index, self._placements.array[model.object_index])
        )
        self._kind = np.where(model.group == "scene", SCENE_BODY, ROBOT_BODY).astype(np.int64)
        if model.object_index is not None:
            self._kind[model.object_index] = OBJECT_BODY
        self._support = _supports(robot)[model.joint]  # (G, nv): the columns of v moving each body
        self._upper = np.full(robot.nv, np.inf)  # no box of its own: the other limits bound v
        self._lower = -self._upper
        self._no_upper = np.full(len(model.first), np.inf)  # the rows' upper bounds, sliced
        for array in (self._lower, self._upper, self._no_upper):
            array.setflags(write=False)
        self.time = 0.0
        self._last_dt = 0.0
        self._rows = (np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 3, 3)))  # of `active`

    def __repr__(self) -> str:
        return (
            f"CollisionAvoidanceLimit({self.collision_model!r}, "
            f"influence_distance={self.influence_distance}, safety_distance={self.safety_distance}, "
            f"gain={self.gain})"
        )

    def reset(self, v0: npt.NDArray[np.float64]) -> None:
        """Start of a run: the clock back to 0."""
        self.time = 0.0

    def update(self, v_applied: npt.NDArray[np.float64]) -> None:
        """After a period: the clock advances by the period of the last :meth:`compute`."""
        self.time += self._last_dt

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        """Rows n · (J_j(p_j) − J_i(p_i)) v ≥ −min(ξ/(d_i − d_s'), 1/dt)(d − d_s') − n · (u_j − u_i),
        d_s' = d_s + δ, for every pair closer than d_i; no box (±inf: the robot's joint and platform
        limits bound v).

        Args:
            configuration: the robot's kinematics (joint placements and Jacobians computed).
            dt: the control period T0 [s] > 0.

        Raises:
            InvalidParameterError: dt not finite and > 0.
            SingularFormationError: a carried object and the tools coincide.
        """
        if not 0.0 < dt < math.inf:  # NaN fails too
            raise InvalidParameterError(f"dt must be a finite number > 0 [s]; got {dt!r}")
        self._last_dt = dt
        model, influence = self.collision_model, self.influence_distance
        count = self._broad_phase(configuration)
        candidates = self._candidates[:count].tolist()
        geometry_model, geometry_data = model.geometry_model, self.geometry_data
        for k in candidates:  # coal, into geometry_data.distanceResults[k]
            pin.computeDistance(geometry_model, geometry_data, k)
        results = self._results
        results.pull(candidates)
        A, lower = np.empty((count, configuration.model.nv)), np.empty(count)
        pairs, distances, witness = np.empty(count, dtype=np.int64), np.empty(count), np.empty((count, 3, 3))
        m = damper_rows(
            results.array,
            *results.columns,
            self._candidates,
            count,
            influence,
            model.first,
            model.second,
            self._kind,
            self._support,
            configuration.data.J,  # world-frame joint Jacobians, computed by the Configuration
            configuration.p_tools,
            configuration.J_tools,
            min(self.gain / (influence - self._target), 1.0 / dt),  # the rate [1/s]
            self._target,
            A,
            lower,
            pairs,
            distances,
            witness,
        )
        A, lower = A[:m], lower[:m]
        if model.moving_indices:  # − n · (u_j − u_i), u the obstacles' velocities
            for r, k in enumerate(pairs[:m].tolist()):
                u = model.body_velocity(int(model.second[k]), self.time)
                u = u - model.body_velocity(int(model.first[k]), self.time)
                lower[r] -= float(witness[r, 0] @ u)
        self._rows = (pairs[:m], distances[:m], witness[:m])
        return VelocityBounds(self._lower, self._upper, A, lower, self._no_upper[:m])

    @property
    def active(self) -> ActivePairs:
        """The pairs of the rows of the last :meth:`compute`, row by row."""
        indices, distances, witness = self._rows
        return ActivePairs(indices, distances, witness[:, 0], witness[:, 1:])

    def lower_bounds(self, configuration: Configuration) -> npt.NDArray[np.float64]:
        """(P,) the broad phase's lower bound of each pair's signed distance [m] at this
        configuration (module docstring; at least d_i for the pairs it leaves out, whose bound it
        may not refine), the bodies placed at :attr:`time`.

        Raises:
            SingularFormationError: a carried object and the tools coincide.
        """
        self._broad_phase(configuration)
        return self._bounds.copy()

    def _broad_phase(self, configuration: Configuration) -> int:
        """Place every body (``geometry_data.oMg``) and list the pairs that can be closer than d_i
        (``_candidates``, ascending); their number."""
        model, placements = self.collision_model, self._placements
        model.place(configuration.data, self.geometry_data, None, self.time)  # the robot, moving obstacles
        placements.pull()
        if self._object is not None:
            carried, index, frame = self._object
            carried.placement_into(configuration.p_tools, frame)
            placements.push(index)
        return int(
            collision_candidates(
                placements.array,
                self._bodies,
                model.first,
                model.second,
                self._cutoff,
                self._bounds,
                self._candidates,
            )
        )


def _broad_phase_bodies(geometry_model: pin.GeometryModel) -> npt.NDArray[np.float64]:
    """(G, BODY_COLUMNS) the bodies of the broad phase (:func:`~._collision_kernels.body_row`), each
    in its geometry's frame: spheres, capsules, cylinders and boxes as they are; any other
    geometry by the sphere about its local bounding box (unbounded: a candidate for every pair)."""
    rows = []
    for obj in geometry_model.geometryObjects:
        geometry = obj.geometry
        if isinstance(geometry, coal.Sphere):
            rows.append(body_row(SPHERE, (geometry.radius, 0.0, 0.0)))
        elif isinstance(geometry, (coal.Capsule, coal.Cylinder)):
            shape = CAPSULE if isinstance(geometry, coal.Capsule) else CYLINDER
            rows.append(body_row(shape, (geometry.radius, geometry.halfLength, 0.0)))
        elif isinstance(geometry, coal.Box):
            hx, hy, hz = (float(h) for h in geometry.halfSide)
            rows.append(body_row(BOX, (hx, hy, hz)))
        else:
            geometry.computeLocalAABB()
            cx, cy, cz = (float(c) for c in geometry.aabb_center)
            radius = float(geometry.aabb_radius)
            if not all(math.isfinite(value) for value in (cx, cy, cz, radius)):
                cx, cy, cz, radius = 0.0, 0.0, 0.0, math.inf  # unbounded (a half-space): always a candidate
            rows.append(body_row(SPHERE, (radius, 0.0, 0.0), (cx, cy, cz)))
    return np.array(rows, dtype=np.float64).reshape(len(rows), BODY_COLUMNS)


def _first_distance(robot: Robot, model: CollisionModel, geometry_data: pin.GeometryData) -> None:
    """The distance of pair 0 with the robot at its neutral configuration, into
    ``geometry_data.distanceResults[0]`` (to check how the results are laid out)."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, pin.neutral(robot.model))
    model.place(data, geometry_data, None)
    pin.computeDistance(model.geometry_model, geometry_data, 0)


def _supports(robot: Robot) -> npt.NDArray[np.bool_]:
    """(njoints, nv) bool: row k marks the columns of v of joint k and of every joint before it in
    the kinematic tree (the velocities that move a body on joint k; none for the universe, 0)."""
    model = robot.model
    supports = np.zeros((model.njoints, model.nv), dtype=bool)
    for k in range(1, model.njoints):
        joint = model.joints[k]
        supports[k] = supports[model.parents[k]]
        supports[k, joint.idx_v : joint.idx_v + joint.nv] = True
    return supports
