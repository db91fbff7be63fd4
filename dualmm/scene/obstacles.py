"""The scene the robot moves through: obstacles (box, cylinder, sphere), fixed or moving, a URDF world.

Frames: every obstacle is placed in the world frame (z up, the floor at z = 0). A box is centred at
``position`` with full extents ``size`` along its own axes, turned by ``rpy`` (roll, pitch, yaw
about the fixed x, y, z axes, R = Rz(yaw) Ry(pitch) Rx(roll)); a cylinder stands along its own z
axis, ``length`` its full height, ``position`` its centre; a sphere is centred at ``position``.
A moving obstacle follows a path of its centre, ``position(t)`` read from a CSV file
(``t,x,y,z`` [s, m, m, m]) and joined linearly; it keeps its rotation.

A scene file (TOML) lists obstacles, and optionally a static URDF world::

    [[obstacle]]
    name = "pillar"
    shape = "cylinder"        # "box", "cylinder" or "sphere"
    radius = 0.1              # cylinder, sphere [m]
    length = 1.0              # cylinder: full height [m]
    position = [0.8, 0.25, 0.5]
    # size = [0.1, 2.0, 1.0]  # box: full extents [m]
    # rpy = [0.0, 0.0, 0.3]   # box, cylinder [rad]
    # motion = "pillar.csv"   # instead of position: the centre vs time

    [world]
    urdf = "room.urdf"        # every collision geometry of this URDF, at its neutral configuration

Relative file names are read from the scene file's folder. The bundled scenes (``pillar``,
``doorway``, see :data:`SCENES`) are placed on the paths of the library trajectories ``paper`` and
``doorway`` (:mod:`dualmm.trajectories`) from the youBot's home.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import as_array, choice, positive_finite
from ..core.run_limits import MAX_EXTENT
from ..core.user_files import read_user_toml
from ..errors import DualmmError, InvalidParameterError, SceneFileError
from .motion import ObstacleMotion

__all__ = [
    "MAX_BODIES",
    "SCENES",
    "SHAPES",
    "Obstacle",
    "ObstacleMotion",
    "Scene",
    "WorldGeometry",
    "load_scene",
]

MAX_BODIES = 256
"""Most bodies (obstacles and world geometries) a scene may hold: each is a distance check against
every robot part at every step, so a run's cost grows with their number."""

SHAPES = ("box", "cylinder", "sphere")
"""Obstacle shapes a scene can hold."""

SCENES_DIR = Path(str(resources.files("dualmm") / "scenes"))
SCENES = ("pillar", "doorway")
"""Bundled scenes, by name (``dualmm/scenes/<name>.toml``):

- ``pillar``: a cylinder (radius 0.1 m, 1 m high) on the path of the carried object in the paper
  scenario: tracking alone drives the object through it.
- ``doorway``: a wall across the path of the ``doorway`` trajectory with a 0.75 m opening,
  off-centre so that the nominal run scrapes the door frame with the platform.
"""

_OBSTACLE_KEYS = {
    "box": ("name", "shape", "size", "rpy", "position", "motion"),
    "cylinder": ("name", "shape", "radius", "length", "rpy", "position", "motion"),
    "sphere": ("name", "shape", "radius", "position", "motion"),
}
_REQUIRED_KEYS = {"box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",)}
_TOP_KEYS = ("obstacle", "world")
_WORLD_KEYS = ("urdf",)


class Obstacle:
    """A box, cylinder or sphere in the world, fixed or moving.

    Args:
        name: a name, unique in its scene.
        shape: ``"box"``, ``"cylinder"`` or ``"sphere"``.
        position: (3,) centre [m] (world frame); None when ``motion`` gives it.
        size: box only: (3,) full extents along its own x, y, z [m], each > 0.
        radius: cylinder and sphere: radius [m] > 0.
        length: cylinder only: full height along its own z [m] > 0.
        rpy: (3,) roll, pitch, yaw [rad] of a box or cylinder (R = Rz Ry Rx).
        motion: the centre against time, instead of ``position``.

    Raises:
        InvalidParameterError: an unknown shape, a dimension missing, not > 0, or given to a shape
            that has none, both or neither of ``position`` and ``motion``.
        InvalidArrayError: position, size or rpy of the wrong shape or not finite.
    """

    def __init__(
        self,
        name: str,
        shape: str,
        position: npt.ArrayLike | None = None,
        *,
        size: npt.ArrayLike | None = None,
        radius: float | None = None,
        length: float | None = None,
        rpy: npt.ArrayLike = (0.0, 0.0, 0.0),
        motion: ObstacleMotion | None = None,
    ) -> None:
        if not isinstance(name, str) or not name:
            raise InvalidParameterError(f"an obstacle's name must be a non-empty string; got {name!r}")
        self.name = name
        self.shape = choice("shape", shape, SHAPES)
        given = {"size": size, "radius": radius, "length": length}
        for key, value in given.items():
            needed = key in _REQUIRED_KEYS[shape]
            if needed and value is None:
                raise InvalidParameterError(f"obstacle {name!r}: a {shape} needs {key!r}")
            if not needed and value is not None:
                raise InvalidParameterError(f"obstacle {name!r}: a {shape} has no {key!r}; got {value!r}")
        if shape == "sphere" and np.any(np.asarray(rpy, dtype=float) != 0.0):
            raise InvalidParameterError(f"obstacle {name!r}: a sphere has no 'rpy'")
        if (position is None) == (motion is None):
            raise InvalidParameterError(
                f"obstacle {name!r}: give either a position or a motion (the centre vs time), not "
                f"{'both' if position is not None else 'neither'}"
            )
        if motion is not None and not isinstance(motion, ObstacleMotion):
            raise InvalidParameterError(
                f"obstacle {name!r}: motion must be an ObstacleMotion; got {motion!r}"
            )
        self.motion = motion
        self.position = (
            as_array("position", position, (3,)) if position is not None else motion.position(motion.t[0])  # type: ignore[union-attr]
        )
        self.rotation = pin.rpy.rpyToMatrix(as_array("rpy", rpy, (3,)))  # (3, 3) world ← obstacle
        self.size = None if size is None else as_array("size", size, (3,))
        if self.size is not None and np.any(self.size <= 0.0):
            raise InvalidParameterError(f"obstacle {name!r}: size must be > 0 [m]; got {self.size.tolist()}")
        self.radius = None if radius is None else positive_finite("radius", radius)
        self.length = None if length is None else positive_finite("length", length)
        _check_extent(self)
        if self.shape == "box":
            self.geometry: coal.CollisionGeometry = coal.Box(*self.size)  # type: ignore[misc]
        elif self.shape == "cylinder":
            self.geometry = coal.Cylinder(self.radius, self.length)
        else:
            self.geometry = coal.Sphere(self.radius)

    def __repr__(self) -> str:
        where = "moving" if self.motion is not None else f"at {self.position.tolist()}"
        return f"Obstacle({self.name!r}, {self.shape!r}, {where})"

    @property
    def moving(self) -> bool:
        """Whether the obstacle follows a motion."""
        return self.motion is not None

    def position_at(self, t: float) -> npt.NDArray[np.float64]:
        """(3,) centre at time t [s], world frame [m]."""
        return self.position if self.motion is None else self.motion.position(t)

    def velocity_at(self, t: float) -> npt.NDArray[np.float64]:
        """(3,) velocity of the obstacle at time t [m/s] (it translates: every point has it)."""
        return np.zeros(3) if self.motion is None else self.motion.velocity(t)

    def placement(self, t: float = 0.0) -> pin.SE3:
        """World placement of the obstacle's geometry at time t [s]."""
        return pin.SE3(self.rotation, self.position_at(t))

    def vertical_extent(self, t: float = 0.0) -> tuple[float, float]:
        """(z_min, z_max) [m] of the obstacle at time t."""
        if self.shape == "box":
            half = float(np.abs(self.rotation[2]) @ (0.5 * self.size))  # type: ignore[operator]
        elif self.shape == "cylinder":
            tilt = abs(float(self.rotation[2, 2]))
            half = tilt * 0.5 * self.length + self.radius * math.sqrt(max(0.0, 1.0 - tilt * tilt))  # type: ignore[operator]
        else:
            half = self.radius  # type: ignore[assignment]
        z = float(self.position_at(t)[2])
        return z - half, z + half

    def footprint(self, t: float = 0.0, points: int = 48) -> npt.NDArray[np.float64]:
        """(N, 2) closed outline of the obstacle's projection on the floor (x, y) [m] at time t.

        A box or cylinder standing upright (its z axis vertical) projects exactly; a tilted one
        is outlined by the projection of its corners or of its two end circles' extreme points
        (their convex hull); a sphere by its equator.
        """
        centre = self.position_at(t)
        if self.shape == "box":
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            corners = centre + (signs * (0.5 * self.size)) @ self.rotation.T  # type: ignore[operator]
            return _convex_hull(corners[:, :2])
        angles = np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)
        circle = np.stack([np.cos(angles), np.sin(angles), np.zeros(points)], axis=1) * self.radius
        if self.shape == "sphere":
            return np.vstack([centre[:2] + circle[:, :2], centre[:2] + circle[:1, :2]])
        ends = [circle + [0.0, 0.0, z] for z in (-0.5 * self.length, 0.5 * self.length)]  # type: ignore[operator]
        outline = centre + np.concatenate(ends) @ self.rotation.T
        return _convex_hull(outline[:, :2])


@dataclass(frozen=True)
class WorldGeometry:
    """One fixed collision geometry of a scene's URDF world.

    Attributes:
        name: the geometry's name in the URDF model.
        geometry: its coal geometry (a primitive or a mesh).
        fixed_placement: its world placement.
        mesh_path: the mesh file of a mesh geometry ("" for a primitive), for drawing.
        mesh_scale: (3,) the mesh's scale.
    """

    name: str
    geometry: coal.CollisionGeometry
    fixed_placement: pin.SE3
    mesh_path: str = ""
    mesh_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    moving: bool = field(default=False, init=False)

    def placement(self, t: float = 0.0) -> pin.SE3:
        """World placement (fixed: the same at every t)."""
        return self.fixed_placement

    def velocity_at(self, t: float) -> npt.NDArray[np.float64]:
        """(3,) zeros: the world does not move."""
        return np.zeros(3)


class Scene:
    """Obstacles and an optional static URDF world.

    Args:
        obstacles: the obstacles; names must be unique.
        world_urdf: a URDF file whose collision geometries (at the neutral configuration of its
            joints, root fixed at the world origin) are fixed obstacles, or None.
        name: the scene's name (a bundled scene's or its file's stem).
        package_dirs: where ``package://`` mesh paths of the world URDF are looked up.
        source: what :func:`load_scene` read it from (a bundled name or a file's absolute path),
            None for a scene built in code: what a run records to draw the scene again.

    Attributes:
        obstacles: tuple of :class:`Obstacle`.
        world: tuple of :class:`WorldGeometry` (empty without a world URDF).
        bodies: obstacles then world geometries: everything the robot must keep clear of.

    Raises:
        InvalidParameterError: an obstacle that is not an :class:`Obstacle`, or a repeated name.
        SceneFileError: a world URDF that Pinocchio cannot read.
    """

    def __init__(
        self,
        obstacles: Iterable[Obstacle] = (),
        world_urdf: str | Path | None = None,
        name: str = "scene",
        package_dirs: Sequence[str | Path] = (),
        source: str | None = None,
    ) -> None:
        self.name = name
        self.source = source
        self.obstacles = tuple(obstacles)
        for obstacle in self.obstacles:
            if not isinstance(obstacle, Obstacle):
                raise InvalidParameterError(f"a scene holds Obstacle objects; got {obstacle!r}")
        self.world_urdf = None if world_urdf is None else Path(world_urdf)
        self.world = () if self.world_urdf is None else _world_geometries(self.world_urdf, package_dirs)
        self.bodies: tuple[Obstacle | WorldGeometry, ...] = (*self.obstacles, *self.world)
        names = [body.name for body in self.bodies]
        if len(self.bodies) > MAX_BODIES:
            raise InvalidParameterError(
                f"scene {name!r} has {len(self.bodies)} bodies (obstacles and world geometries); a scene "
                f"holds at most {MAX_BODIES} (every body is a distance check against every robot part "
                "at every step): merge far or small obstacles into fewer, larger ones"
            )
        counts = Counter(names)
        repeated = sorted(n for n, count in counts.items() if count > 1)
        if repeated:
            raise InvalidParameterError(
                f"scene {name!r}: obstacle names must be unique; repeated: {repeated}"
            )

    def __repr__(self) -> str:
        return f"Scene({self.name!r}, {len(self.obstacles)} obstacles, {len(self.world)} world geometries)"

    @property
    def moving(self) -> bool:
        """Whether an obstacle moves (the scene then depends on time)."""
        return any(obstacle.moving for obstacle in self.obstacles)


def load_scene(source: str | Path | Mapping[str, Any]) -> Scene:
    """A scene from a TOML file, a bundled scene's name (:data:`SCENES`), or the parsed TOML table.

    Raises:
        SceneFileError: no such file or bundled scene, invalid TOML, an unknown or missing key, a
            value of the wrong type or range; the message names the file, the obstacle and the key.
    """
    if isinstance(source, Mapping):
        return _scene_from_table(dict(source), Path.cwd(), "scene", "scene")
    path = Path(source)
    if not path.is_file():
        if str(source) in SCENES:
            path = SCENES_DIR / f"{source}.toml"
        else:
            raise SceneFileError(
                f"no scene file {str(source)!r}; give a TOML file or a bundled scene: {', '.join(SCENES)}"
            )
    table = read_user_toml(path, what="scene file (TOML)", error=SceneFileError)
    scene = _scene_from_table(table, path.parent, str(path), path.stem)
    scene.source = (
        str(source) if str(source) in SCENES and not Path(source).is_file() else str(path.resolve())
    )
    return scene


def _scene_from_table(table: dict[str, Any], folder: Path, where: str, name: str) -> Scene:
    _check_keys(table, _TOP_KEYS, where)
    entries = table.get("obstacle", [])
    if not isinstance(entries, list) or not all(isinstance(entry, dict) for entry in entries):
        raise SceneFileError(
            f"{where}: 'obstacle' must be an array of tables ([[obstacle]]); got {entries!r}"
        )
    if len(entries) > MAX_BODIES:
        raise SceneFileError(
            f"{where}: {len(entries)} obstacles; a scene holds at most {MAX_BODIES} (every obstacle is a "
            "distance check against every robot part at every step): merge far or small obstacles"
        )
    obstacles = [_obstacle_from_table(entry, i, folder, where) for i, entry in enumerate(entries)]
    world = table.get("world", {})
    if not isinstance(world, dict):
        raise SceneFileError(f"{where}: 'world' must be a table ([world]); got {world!r}")
    _check_keys(world, _WORLD_KEYS, f"{where}: [world]")
    urdf = world.get("urdf")
    if urdf is not None and not isinstance(urdf, str):
        raise SceneFileError(f"{where}: [world] key 'urdf' must be a file name; got {urdf!r}")
    try:
        return Scene(obstacles, None if urdf is None else folder / urdf, name=name)
    except DualmmError as exc:
        raise SceneFileError(f"{where}: {exc}") from exc


def _obstacle_from_table(entry: dict[str, Any], index: int, folder: Path, where: str) -> Obstacle:
    label = f"{where}: obstacle {index + 1}" + (f" ({entry['name']!r})" if "name" in entry else "")
    for key in ("name", "shape"):
        if key not in entry:
            raise SceneFileError(f"{label}: missing key {key!r}")
    shape = entry["shape"]
    if shape not in SHAPES:
        raise SceneFileError(
            f"{label}: key 'shape' must be one of {', '.join(map(repr, SHAPES))}; got {shape!r}"
        )
    _check_keys(entry, _OBSTACLE_KEYS[shape], f"{label} ({shape})")
    for key in _REQUIRED_KEYS[shape]:
        if key not in entry:
            raise SceneFileError(
                f"{label}: missing key {key!r} (a {shape} needs {', '.join(_REQUIRED_KEYS[shape])})"
            )
    if ("position" in entry) == ("motion" in entry):
        raise SceneFileError(f"{label}: give exactly one of the keys 'position' and 'motion'")
    for key in ("size", "rpy", "position"):
        if key in entry and not _is_vector3(entry[key]):
            raise SceneFileError(f"{label}: key {key!r} must be 3 numbers; got {entry[key]!r}")
    for key in ("radius", "length"):
        if key in entry and (not _is_number(entry[key]) or not entry[key] > 0 or math.isinf(entry[key])):
            raise SceneFileError(f"{label}: key {key!r} must be a number > 0 [m]; got {entry[key]!r}")
    if "size" in entry and not all(value > 0 for value in entry["size"]):
        raise SceneFileError(f"{label}: key 'size' must be 3 numbers > 0 [m]; got {entry['size']!r}")
    if not isinstance(entry["name"], str) or not entry["name"]:
        raise SceneFileError(f"{label}: key 'name' must be a non-empty string; got {entry['name']!r}")
    motion = None
    if "motion" in entry:
        if not isinstance(entry["motion"], str):
            raise SceneFileError(f"{label}: key 'motion' must be a CSV file name; got {entry['motion']!r}")
        try:
            motion = ObstacleMotion.from_csv(folder / entry["motion"])
        except SceneFileError as exc:
            raise SceneFileError(f"{label}: key 'motion': {exc}") from exc
    try:
        return Obstacle(
            entry["name"],
            shape,
            entry.get("position"),
            size=entry.get("size"),
            radius=entry.get("radius"),
            length=entry.get("length"),
            rpy=entry.get("rpy", (0.0, 0.0, 0.0)),
            motion=motion,
        )
    except DualmmError as exc:  # values the checks above let through (e.g. NaN)
        raise SceneFileError(f"{label}: {exc}") from exc


def _check_keys(table: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    unknown = [key for key in table if key not in allowed]
    if unknown:
        raise SceneFileError(
            f"{where}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
            f"expected {', '.join(map(repr, allowed))}"
        )


def _check_extent(obstacle: Obstacle) -> None:
    """Refuse an obstacle whose centre (every sample of its motion) or a dimension exceeds
    :data:`MAX_EXTENT`."""
    centres = obstacle.position[None, :] if obstacle.motion is None else obstacle.motion.positions
    farthest = float(np.max(np.abs(centres)))
    if farthest > MAX_EXTENT:
        raise InvalidParameterError(
            f"obstacle {obstacle.name!r}: its centre must stay within {MAX_EXTENT:g} m of the origin on "
            f"each axis; got a coordinate of {farthest:g} m"
        )
    dimensions = [value for value in (obstacle.radius, obstacle.length) if value is not None]
    if obstacle.size is not None:
        dimensions += obstacle.size.tolist()
    if dimensions and max(dimensions) > MAX_EXTENT:
        raise InvalidParameterError(
            f"obstacle {obstacle.name!r}: its dimensions must be at most {MAX_EXTENT:g} m; got "
            f"{max(dimensions):g} m"
        )


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_vector3(value: Any) -> bool:
    return isinstance(value, list) and len(value) == 3 and all(_is_number(v) for v in value)


def _world_geometries(path: Path, package_dirs: Sequence[str | Path]) -> tuple[WorldGeometry, ...]:
    """The collision geometries of a URDF, placed at its neutral configuration (root fixed at the origin)."""
    if not path.is_file():
        raise SceneFileError(f"world URDF not found: {path}")
    try:
        model = pin.buildModelFromUrdf(str(path))
        geometry_model = pin.buildGeomFromUrdf(
            model, str(path), pin.GeometryType.COLLISION, package_dirs=[str(d) for d in package_dirs]
        )
    except (RuntimeError, ValueError) as exc:
        raise SceneFileError(f"Pinocchio cannot read the world URDF {path}: {exc}") from exc
    data, geometry_data = model.createData(), pin.GeometryData(geometry_model)
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateGeometryPlacements(model, data, geometry_model, geometry_data)
    return tuple(
        WorldGeometry(
            obj.name, obj.geometry, geometry_data.oMg[k].copy(), obj.meshPath, tuple(obj.meshScale.tolist())
        )
        for k, obj in enumerate(geometry_model.geometryObjects)
    )


def _convex_hull(points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(M + 1, 2) closed convex hull of (N, 2) points, counter-clockwise."""
    from scipy.spatial import ConvexHull  # imported on first use: scipy is slow to import

    vertices = ConvexHull(points).vertices  # counter-clockwise in 2-D
    return points[np.append(vertices, vertices[0])]
