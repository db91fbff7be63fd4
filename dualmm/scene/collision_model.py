"""The collision bodies of a run and the pairs checked between them, sorted into pair classes.

Bodies: the robot's collision geometries (from its URDF), the carried object
(:class:`~dualmm.scene.carried_object.CarriedObject`, placed from the two tools) and the scene's
obstacles (:class:`~dualmm.scene.obstacles.Scene`), all in one Pinocchio ``GeometryModel``: robot geometries
first (same indices as ``robot.collision_model``), then the object, then the scene bodies, these
two attached to the universe (joint 0) and placed each instant by :meth:`CollisionModel.place`.

Each robot geometry belongs to a group by its parent joint: ``arm1`` / ``arm2`` (a joint of that
arm's chain, ``robot.arm_joints``) or ``platform`` (the planar root and any joint shared by the
arms). A pair of bodies falls in one of the :data:`PAIR_CLASSES`; pairs within one arm, within the
platform or within the scene are not checked. Excluded always: robot geometries on the same joint
or on joints adjacent in the kinematic tree (parent and child), and the object against the links
holding it (the links of the tool frames' parent joints: the grippers). A user excludes more with
``exclude``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import choice
from ..errors import InvalidParameterError, UnknownFrameError
from .carried_object import CarriedObject
from .obstacles import Scene

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["GROUPS", "PAIR_CLASSES", "CollisionModel"]

PAIR_CLASSES = (
    "arm-arm",
    "arm-platform",
    "object-arm",
    "object-platform",
    "object-scene",
    "platform-scene",
    "arm-scene",
)
"""Classes of checked pairs: the two arms against each other, an arm against the platform, the
carried object against an arm's links (less the gripper holding it) or the platform, and the
object, the platform or an arm against the scene."""

GROUPS = ("arm1", "arm2", "platform", "object", "scene")
"""Groups of bodies (also accepted as names in ``exclude``)."""

_CLASS_OF_GROUPS = {
    frozenset(("arm1", "arm2")): "arm-arm",
    frozenset(("arm1", "platform")): "arm-platform",
    frozenset(("arm2", "platform")): "arm-platform",
    frozenset(("object", "arm1")): "object-arm",
    frozenset(("object", "arm2")): "object-arm",
    frozenset(("object", "platform")): "object-platform",
    frozenset(("object", "scene")): "object-scene",
    frozenset(("platform", "scene")): "platform-scene",
    frozenset(("arm1", "scene")): "arm-scene",
    frozenset(("arm2", "scene")): "arm-scene",
}

OBJECT_NAME = "carried_object"
"""Name of the carried object's geometry."""


class CollisionModel:
    """All collision bodies (robot, carried object, scene) and the pairs to check.

    Args:
        robot: the robot; its ``collision_model`` is copied, not changed.
        scene: the obstacles, or None.
        carried_object: the object between the tools, or None.
        pairs: the pair classes to check (a subset of :data:`PAIR_CLASSES`).
        exclude: more pairs to leave out, each two names; a name is a geometry (``arm1_link2_0``),
            a link (``arm1_link2``: all its geometries), an obstacle, ``carried_object``, or a
            group of :data:`GROUPS`.

    Attributes:
        geometry_model: the Pinocchio ``GeometryModel`` of every body, with the selected collision
            pairs (``geometry_model.collisionPairs``, pair k ↔ ``pair_class[k]``).
        group: (G,) group of each body; link: (G,) its link (robot) or own name.
        joint: (G,) int, parent joint of each body (0 for the object and the scene).
        object_index: the object's body index, or None.
        scene_indices: body index of each ``scene.bodies`` entry.
        first, second: (P,) int, the bodies of each pair; pair_class: (P,) its class.

    Raises:
        InvalidParameterError: an unknown pair class, a scene or object of the wrong type, a scene
            body named like a robot geometry.
        UnknownFrameError: a name in ``exclude`` that is no body, link or group (the message lists them).
    """

    def __init__(
        self,
        robot: Robot,
        scene: Scene | None = None,
        carried_object: CarriedObject | None = None,
        pairs: Iterable[str] = PAIR_CLASSES,
        exclude: Iterable[Sequence[str]] = (),
    ) -> None:
        if scene is not None and not isinstance(scene, Scene):
            raise InvalidParameterError(f"scene must be a Scene or None; got {scene!r}")
        if carried_object is not None and not isinstance(carried_object, CarriedObject):
            raise InvalidParameterError(
                f"carried_object must be a CarriedObject or None; got {carried_object!r}"
            )
        self.robot, self.scene, self.carried_object = robot, scene, carried_object
        selected = {choice("pair class", name, PAIR_CLASSES) for name in pairs}
        model = robot.model
        geometry_model = robot.collision_model.copy()
        geometry_model.removeAllCollisionPairs()
        arm_joint_ids = [{model.getJointId(name) for name in arm} for arm in robot.arm_joints]
        holders = {model.frames[frame].parentJoint for frame in robot.tool_frame_ids}
        group, link = [], []
        for obj in geometry_model.geometryObjects:
            joint = obj.parentJoint
            group.append(
                "arm1" if joint in arm_joint_ids[0] else "arm2" if joint in arm_joint_ids[1] else "platform"
            )
            link.append(model.frames[obj.parentFrame].name)
        robot_names = {obj.name for obj in geometry_model.geometryObjects}
        self.object_index: int | None = None
        if carried_object is not None:
            self.object_index = geometry_model.addGeometryObject(
                pin.GeometryObject(OBJECT_NAME, 0, pin.SE3.Identity(), carried_object.geometry)
            )
            group.append("object")
            link.append(OBJECT_NAME)
        self.scene_indices: tuple[int, ...] = ()
        if scene is not None:
            clash = sorted(robot_names.intersection(body.name for body in scene.bodies))
            if clash:
                raise InvalidParameterError(f"scene bodies named like robot geometries: {clash}; rename them")
            self.scene_indices = tuple(
                geometry_model.addGeometryObject(
                    pin.GeometryObject(body.name, 0, body.placement(0.0), body.geometry)
                )
                for body in scene.bodies
            )
            group.extend("scene" for _ in scene.bodies)
            link.extend(body.name for body in scene.bodies)
        self.group, self.link = np.array(group), np.array(link)
        self.joint = np.array([obj.parentJoint for obj in geometry_model.geometryObjects], dtype=int)
        names = [obj.name for obj in geometry_model.geometryObjects]
        excluded = {
            frozenset((a, b))
            for first, second in (_exclusion(p) for p in exclude)
            for a in self._matching(first, names)
            for b in self._matching(second, names)
            if a != b
        }
        parents = [int(p) for p in model.parents]
        first, second, classes = [], [], []
        for a in range(len(names)):
            for b in range(a + 1, len(names)):
                pair_class = _CLASS_OF_GROUPS.get(frozenset((group[a], group[b])))
                if pair_class is None or pair_class not in selected or frozenset((a, b)) in excluded:
                    continue
                ja, jb = int(self.joint[a]), int(self.joint[b])
                robot_pair = group[a] not in ("object", "scene") and group[b] not in ("object", "scene")
                if robot_pair and (ja == jb or parents[ja] == jb or parents[jb] == ja):
                    continue  # adjacent in the kinematic tree
                if pair_class == "object-arm" and (ja in holders or jb in holders):
                    continue  # the gripper holding the object
                geometry_model.addCollisionPair(pin.CollisionPair(a, b))
                first.append(a)
                second.append(b)
                classes.append(pair_class)
        self.geometry_model = geometry_model
        self.names = tuple(names)
        self.first, self.second = np.array(first, dtype=int), np.array(second, dtype=int)
        self.pair_class = np.array(classes, dtype=object)
        self.moving_indices = tuple(
            index for index, body in zip(self.scene_indices, scene.bodies if scene else ()) if body.moving
        )

    def __repr__(self) -> str:
        counts = {name: int(np.sum(self.pair_class == name)) for name in PAIR_CLASSES}
        return f"CollisionModel({len(self.names)} bodies, pairs {counts})"

    @property
    def classes(self) -> tuple[str, ...]:
        """The pair classes with at least one pair, in the order of :data:`PAIR_CLASSES`."""
        return tuple(name for name in PAIR_CLASSES if np.any(self.pair_class == name))

    def place(
        self,
        data: pin.Data,
        geometry_data: pin.GeometryData,
        p_tools: npt.NDArray[np.float64] | None,
        t: float = 0.0,
    ) -> None:
        """Set ``geometry_data.oMg`` of every body: the robot's from ``data.oMi`` (forward kinematics
        done), the object's from the (2, 3) tool positions [m], moving obstacles' at time t [s]."""
        pin.updateGeometryPlacements(self.robot.model, data, self.geometry_model, geometry_data)
        if self.object_index is not None and self.carried_object is not None and p_tools is not None:
            geometry_data.oMg[self.object_index] = self.carried_object.placement(p_tools)
        if self.moving_indices and self.scene is not None:
            bodies = self.scene.bodies
            for index in self.moving_indices:
                geometry_data.oMg[index] = bodies[self.scene_indices.index(index)].placement(t)

    def body_velocity(self, index: int, t: float) -> npt.NDArray[np.float64]:
        """(3,) velocity [m/s] of a scene body at time t (0 for every other body and fixed obstacles)."""
        if self.scene is None or index not in self.moving_indices:
            return np.zeros(3)
        return self.scene.bodies[self.scene_indices.index(index)].velocity_at(t)

    def _matching(self, name: str, names: list[str]) -> list[int]:
        matches = [
            k
            for k, (own, link, group) in enumerate(zip(names, self.link, self.group))
            if name in (own, link, group)
        ]
        if not matches:
            known = sorted({*names, *self.link.tolist(), *self.group.tolist()})
            raise UnknownFrameError(
                f"exclude: no body, link or group named {name!r}; the names are: {', '.join(known)}"
            )
        return matches


def _exclusion(pair: Sequence[str]) -> tuple[str, str]:
    if isinstance(pair, str) or len(pair) != 2 or not all(isinstance(name, str) for name in pair):
        raise InvalidParameterError(
            f"exclude takes pairs of names, e.g. ('arm1_link4', 'arm2_link4'); got {pair!r}"
        )
    return pair[0], pair[1]
