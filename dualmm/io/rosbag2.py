"""A run written as a rosbag2 log (MCAP storage) that ``ros2 bag``, RViz and Foxglove open.

:func:`write_rosbag2` writes a :class:`~dualmm.result.Result` into a rosbag2 folder: one MCAP file
(chunked, indexed, with its summary) and ``metadata.yaml`` in rosbag2's format version 9 (what
``ros2 bag record`` writes since ROS 2 Jazzy), via ``rosbags`` (its writer, with the message
definitions of ROS 2 Jazzy as ros2 ships them). :func:`export_run` does it for a saved run folder
(``dualmm export RUN --rosbag2 OUT``).

**Time.** Simulated time: message k is stamped t_k (the run's ``t``, from 0 s), both as the log
time of the record and in every ``header.stamp``; ``/clock`` carries it for nodes with
``use_sim_time`` (``ros2 bag play --clock`` is then not needed). Times are integer nanoseconds,
``round(t_k · 1e9)``.

**Topics** (:data:`TOPICS`; frames per REP 105: ``odom`` is the world frame of the run, the
robot's root link, e.g. ``base_footprint`` or ``base_link``, moves in it):

- ``/clock`` (rosgraph_msgs/msg/Clock): t_k, every row.
- ``/joint_states`` (sensor_msgs/msg/JointState): every one-DOF joint of the model (the order of
  v[3:]) with the position [rad or m] and velocity [rad/s or m/s] applied (``Result.joints``,
  ``Result.v[:, 3:]``), then, for a mecanum base, the four wheels (``wheel_joint_fl``, ``_fr``,
  ``_bl``, ``_br``, the names of the youBot's description): velocity ``Result.wheels``, position
  its integral from 0 over the periods. ``effort`` is empty.
- ``/cmd_vel`` (geometry_msgs/msg/Twist): the platform command [u_l, u_m, ω] in the platform
  frame (REP 103: x forward, y left): ``linear.x`` = u_l, ``linear.y`` = u_m [m/s],
  ``angular.z`` = ω [rad/s] (``Result.v_command``, what the controller asked).
- ``/arm_velocity_controller/commands`` (std_msgs/msg/Float64MultiArray): the commanded joint
  speeds [rad/s], v_c[3:], in the order of ``/joint_states``' first names, as ros2_control's
  ``velocity_controllers/JointGroupVelocityController`` takes them (its ``joints`` parameter in
  that order); the layout has one dimension ``joints`` of that size.
- ``/tf`` (tf2_msgs/msg/TFMessage): ``odom`` → the root link (the planar joint's pose), every link
  moved by a joint from its parent link (what robot_state_publisher would publish: do not run one
  on this bag), ``odom`` → ``carried_object`` (its placement rule, :mod:`dualmm.carried_object`).
- ``/tf_static`` (same type, transient local): the links fixed to their parent (fixed or locked
  joints), and each tool frame dualmm added (``ToolFrame``: its parent link → the tool, the offset).
- ``/robot_description`` (std_msgs/msg/String, transient local, once at t_0): the URDF the run
  was computed with (a xacro's expansion).
- ``/task/h``, ``/task/hd``, ``/task/e`` (std_msgs/msg/Float64MultiArray): the task value, the
  desired value and the error wrap(hd − h), one row each; the layout's one dimension has the size
  of the task and the label ``"x[m],y[m],…,phi[rad]"``: each row's name and unit, in order. (A
  MultiArray keeps the vector one message that plots as ``.data[i]``; JointState would misname
  task rows as joints, and no standard message carries named values with units.)
- ``/scene_markers`` (visualization_msgs/msg/MarkerArray, every row): the obstacles of the run's
  scene at t_k (namespace ``obstacles``; a box is a CUBE, a cylinder a CYLINDER, a sphere a
  SPHERE) and the carried object (namespace ``carried_object``: a capsule as a cylinder and two
  spheres), in ``odom``. A run without a scene shows the object only: the capsule of the default
  radius from tool to tool at the start. A scene's URDF world (``[world]``) is not drawn.
- ``/diagnostics`` (diagnostic_msgs/msg/DiagnosticArray): at the time each kind of limit was first
  exceeded, its WARN status; at the last t, every kind's status (OK or WARN, with the worst
  commanded and applied values) and the verdict (``dualmm/verdict``: OK for exit status 0, ERROR for
  a run that stopped, WARN otherwise).

QoS (``offered_qos_profiles`` of the metadata and of each MCAP channel): reliable, volatile, keep
last 10 (rclcpp's default), except ``/clock`` (best effort, keep last 1: rclcpp's ClockQoS) and
``/tf_static``, ``/robot_description`` (reliable, transient local, keep last 1: what
``tf2_ros::StaticTransformBroadcaster`` and robot_state_publisher offer, so a late subscriber of
``ros2 bag play`` still gets them).

The bag folder is written at once (:class:`dualmm.atomic.OutputFolder`: ``metadata.yaml``,
``OUT.mcap`` and dualmm's ``manifest.json``); a failure leaves the folder as it was.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..atomic import OutputFolder
from ..carried_object import DEFAULT_OBJECT_RADIUS, CarriedObject, object_frame_into
from ..errors import InvalidParameterError, MissingDependencyError, OutputError
from ..limits_report import KINDS
from ..verdict import format_verdict, limit_warnings

if TYPE_CHECKING:
    from ..result import Result
    from ..robot import Robot
    from ..scene import Scene

__all__ = [
    "ARM_COMMAND_TOPIC",
    "METADATA_VERSION",
    "OBJECT_FRAME",
    "ODOM_FRAME",
    "ROS_DISTRO",
    "TOPICS",
    "WHEEL_JOINTS",
    "Topic",
    "export_run",
    "write_rosbag2",
]

ROS_DISTRO = "jazzy"
"""The ROS 2 distribution whose message definitions the bag carries."""

METADATA_VERSION: Literal[9] = 9
"""rosbag2's metadata format version written (that of ``ros2 bag record`` from Jazzy on)."""

ODOM_FRAME = "odom"
"""The world frame of a run (REP 105)."""

OBJECT_FRAME = "carried_object"
"""The frame of the carried object (its own z axis from tool 1 to tool 2)."""

ARM_COMMAND_TOPIC = "/arm_velocity_controller/commands"
"""Where a ros2_control JointGroupVelocityController named ``arm_velocity_controller`` listens."""

WHEEL_JOINTS = ("wheel_joint_fl", "wheel_joint_fr", "wheel_joint_bl", "wheel_joint_br")
"""Names of the four mecanum wheels in ``/joint_states`` (front-left, front-right, rear-left,
rear-right: the order of ``Result.wheels``)."""


@dataclass(frozen=True)
class Topic:
    """A topic of the bag: its name, ROS 2 type, QoS kind and what it carries."""

    name: str
    msgtype: str
    qos: str  # "default" | "latched" | "clock"
    meaning: str


TOPICS: dict[str, Topic] = {
    topic.name: topic
    for topic in (
        Topic("/clock", "rosgraph_msgs/msg/Clock", "clock", "simulated time t_k"),
        Topic("/robot_description", "std_msgs/msg/String", "latched", "the URDF"),
        Topic("/tf_static", "tf2_msgs/msg/TFMessage", "latched", "fixed links and tool frames"),
        Topic("/tf", "tf2_msgs/msg/TFMessage", "default", "odom → root link, moving links, carried object"),
        Topic("/joint_states", "sensor_msgs/msg/JointState", "default", "joint and wheel positions, speeds"),
        Topic("/cmd_vel", "geometry_msgs/msg/Twist", "default", "platform command [u_l, u_m, ω]"),
        Topic(ARM_COMMAND_TOPIC, "std_msgs/msg/Float64MultiArray", "default", "joint speed commands"),
        Topic("/task/h", "std_msgs/msg/Float64MultiArray", "default", "task value h"),
        Topic("/task/hd", "std_msgs/msg/Float64MultiArray", "default", "desired task value hd"),
        Topic("/task/e", "std_msgs/msg/Float64MultiArray", "default", "task error e = wrap(hd − h)"),
        Topic("/scene_markers", "visualization_msgs/msg/MarkerArray", "default", "obstacles, carried object"),
        Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "default", "limit warnings, verdict"),
    )
}
"""Every topic :func:`write_rosbag2` writes (the module docstring says what each holds)."""

_OBSTACLE_COLOR = (0.85, 0.35, 0.3, 0.6)
_OBJECT_COLOR = (0.2, 0.6, 1.0, 0.9)
_MOVABLE = ("revolute", "continuous", "prismatic")


def export_run(run: str | Path, out: str | Path) -> Path:
    """Write the saved run ``run`` (a ``result.npz`` or the folder holding it) as the rosbag2 folder
    ``out``; the robot is rebuilt from the spec the result records, the scene from its source.

    Raises:
        ResultFileError: no readable result file there.
        URDFError: the recorded robot no longer loads.
        SceneFileError: the recorded scene file is gone.
        OutputError, MissingDependencyError: as :func:`write_rosbag2`.
    """
    from ..collision_run import recorded_scene
    from ..result import Result
    from ..robot import load_robot_from_spec

    run = Path(run)
    result = Result.load(run / "result.npz" if run.is_dir() else run)
    robot = load_robot_from_spec(result.parameters.get("robot") or {}, visuals=False)
    return write_rosbag2(result, robot, out, scene=recorded_scene(result.parameters))


def write_rosbag2(result: Result, robot: Robot, out: str | Path, *, scene: Scene | None = None) -> Path:
    """Write ``result`` (computed with ``robot``) as the rosbag2 folder ``out`` (module docstring).

    Args:
        result: the run (at least one row).
        robot: its robot (the model, tools and URDF of ``/robot_description`` and ``/tf``).
        out: the bag folder (created; a previous bag there is replaced, all at once).
        scene: the obstacles it went through (default: read again from
            ``result.parameters["scene"]`` when it has one).

    Returns:
        The bag folder.

    Raises:
        InvalidParameterError: an empty run, a result whose q does not fit the robot, or an
            ``out`` without a folder name.
        OutputError: the folder cannot be written (nothing changed in it).
        MissingDependencyError: ``rosbags`` is not installed (``pip install 'dualmm[ros]'``).
    """
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise MissingDependencyError(
            "writing a rosbag2 needs the 'rosbags' package: pip install 'dualmm[ros]'"
        ) from exc
    if len(result.t) == 0:
        raise InvalidParameterError("the run has no recorded row: nothing to write to a rosbag2")
    if result.q.shape[1] != robot.nq:
        raise InvalidParameterError(
            f"the result's q has {result.q.shape[1]} columns; the robot {robot.name!r} has nq = {robot.nq}"
        )
    if scene is None and result.parameters.get("scene"):
        from ..collision_run import recorded_scene

        scene = recorded_scene(result.parameters)
    out = Path(out)
    name = out.absolute().name
    if not name:
        raise InvalidParameterError(f"--rosbag2 {out}: give a folder name for the bag")
    store = get_typestore(Stores.ROS2_JAZZY)
    messages = _Messages(store, result, robot, scene)
    folder = OutputFolder(out, ("metadata.yaml", f"{name}.mcap"), command="export rosbag2")
    with folder as stage:
        bag = stage / name
        writer = Writer(bag, version=METADATA_VERSION, storage_plugin=StoragePlugin.MCAP)
        try:
            writer.open()
            connections = {
                topic.name: writer.add_connection(
                    topic.name, topic.msgtype, typestore=store, offered_qos_profiles=[_qos(topic.qos)]
                )
                for topic in TOPICS.values()
            }
            for stamp, topic, message in messages:
                data = store.serialize_cdr(message, TOPICS[topic].msgtype)
                writer.write(connections[topic], stamp, data)
            writer.close()
        except OSError as exc:
            writer.abort()
            raise OutputError(
                f"cannot write the rosbag2 {out}: {exc}", exc.errno, exc.strerror, str(out)
            ) from exc
        for file in list(bag.iterdir()):
            os.replace(file, stage / file.name)
        bag.rmdir()
    return out


def _qos(kind: str) -> Any:
    """The rosbags Qos of a topic kind (module docstring: QoS)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    zero = QosTime(0, 0)  # rmw's "unspecified": the middleware's default (infinite)
    reliability = QosReliability.BEST_EFFORT if kind == "clock" else QosReliability.RELIABLE
    durability = QosDurability.TRANSIENT_LOCAL if kind == "latched" else QosDurability.VOLATILE
    depth = 10 if kind == "default" else 1
    return Qos(
        QosHistory.KEEP_LAST, depth, reliability, durability, zero, zero, QosLiveliness.AUTOMATIC, zero, False
    )


class _Messages:
    """The bag's messages in time order: (stamp [ns], topic, message)."""

    def __init__(self, store: Any, result: Result, robot: Robot, scene: Scene | None) -> None:
        self.store = store
        self.types = store.types
        self.result = result
        self.robot = robot
        self.scene = scene
        self.stamps = [round(float(t) * 1e9) for t in result.t]
        self.description = Path(robot.urdf_path).read_text(encoding="utf-8")
        self.links = _LinkTree(self.description, robot)
        recorded = (result.parameters.get("scene") or {}).get("object")
        self.object: CarriedObject | None = None
        p_tools = self._tool_positions(0)
        if recorded:
            self.object = CarriedObject(recorded["length"], recorded["radius"], recorded["shape"])
        elif np.linalg.norm(p_tools[1] - p_tools[0]) > 1e-9:
            self.object = CarriedObject.between_tools(p_tools, DEFAULT_OBJECT_RADIUS)

    def __iter__(self) -> Iterator[tuple[int, str, Any]]:
        result = self.result
        stamp0 = self.stamps[0]
        yield stamp0, "/robot_description", self.make("std_msgs/msg/String", data=self.description)
        yield stamp0, "/tf_static", self.make("tf2_msgs/msg/TFMessage", transforms=self.static_transforms())
        warnings_at = self._limit_warning_times()
        wheel_angles = self._wheel_angles()
        labels = _layout_label(result)
        commands = result.v_command
        for k, stamp in enumerate(self.stamps):
            header = self.header(stamp, "")
            yield stamp, "/clock", self.make("rosgraph_msgs/msg/Clock", clock=self.time(stamp))
            yield (
                stamp,
                "/tf",
                self.make("tf2_msgs/msg/TFMessage", transforms=self.moving_transforms(k, stamp)),
            )
            yield stamp, "/joint_states", self.joint_state(k, header, wheel_angles)
            yield stamp, "/cmd_vel", self.twist(commands[k, :3])
            yield stamp, ARM_COMMAND_TOPIC, self.array(commands[k, 3:], "joints")
            yield stamp, "/task/h", self.array(result.h[k], labels)
            yield stamp, "/task/hd", self.array(result.hd[k], labels)
            yield stamp, "/task/e", self.array(result.e[k], labels)
            yield stamp, "/scene_markers", self.markers(k, stamp)
            for t_warning, statuses in warnings_at:
                if self._row_of(t_warning) == k:
                    yield (
                        stamp,
                        "/diagnostics",
                        self.make(
                            "diagnostic_msgs/msg/DiagnosticArray",
                            header=self.header(stamp, ""),
                            status=statuses,
                        ),
                    )
        last = self.stamps[-1]
        yield (
            last,
            "/diagnostics",
            self.make(
                "diagnostic_msgs/msg/DiagnosticArray",
                header=self.header(last, ""),
                status=self.final_statuses(),
            ),
        )

    # -- building messages --------------------------------------------------------------------

    def make(self, msgtype: str, **values: Any) -> Any:
        """A message of ``msgtype`` with ``values``, every other field at its zero value."""
        return _default(self.store, msgtype, values)

    def time(self, stamp: int) -> Any:
        return self.make(
            "builtin_interfaces/msg/Time", sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000
        )

    def header(self, stamp: int, frame: str) -> Any:
        return self.make("std_msgs/msg/Header", stamp=self.time(stamp), frame_id=frame)

    def transform(self, stamp: int, parent: str, child: str, placement: pin.SE3) -> Any:
        quaternion = pin.Quaternion(placement.rotation)
        translation = placement.translation
        return self.make(
            "geometry_msgs/msg/TransformStamped",
            header=self.header(stamp, parent),
            child_frame_id=child,
            transform=self.make(
                "geometry_msgs/msg/Transform",
                translation=self.make(
                    "geometry_msgs/msg/Vector3", x=translation[0], y=translation[1], z=translation[2]
                ),
                rotation=self.make(
                    "geometry_msgs/msg/Quaternion",
                    x=quaternion.x,
                    y=quaternion.y,
                    z=quaternion.z,
                    w=quaternion.w,
                ),
            ),
        )

    def array(self, values: npt.NDArray[np.float64], label: str) -> Any:
        dimension = self.make(
            "std_msgs/msg/MultiArrayDimension", label=label, size=len(values), stride=len(values)
        )
        layout = self.make("std_msgs/msg/MultiArrayLayout", dim=[dimension], data_offset=0)
        return self.make(
            "std_msgs/msg/Float64MultiArray", layout=layout, data=np.array(values, dtype=np.float64)
        )

    def twist(self, platform: npt.NDArray[np.float64]) -> Any:
        vector = "geometry_msgs/msg/Vector3"
        return self.make(
            "geometry_msgs/msg/Twist",
            linear=self.make(vector, x=float(platform[0]), y=float(platform[1]), z=0.0),
            angular=self.make(vector, x=0.0, y=0.0, z=float(platform[2])),
        )

    def joint_state(self, k: int, header: Any, wheel_angles: npt.NDArray[np.float64] | None) -> Any:
        result = self.result
        names = list(result.limits.get("joint_names") or self.robot.joint_names)
        position = np.array(result.joints[k], dtype=np.float64)
        velocity = np.array(result.v[k, 3:], dtype=np.float64)
        if wheel_angles is not None:
            names += list(WHEEL_JOINTS)
            position = np.concatenate([position, wheel_angles[k]])
            velocity = np.concatenate([velocity, result.wheels[k]])
        return self.make(
            "sensor_msgs/msg/JointState",
            header=header,
            name=names,
            position=position,
            velocity=velocity,
            effort=np.zeros(0),
        )

    # -- frames -------------------------------------------------------------------------------

    def static_transforms(self) -> list[Any]:
        stamp = self.stamps[0]
        data = self.links.placements(self.result.q[0])
        return [
            self.transform(stamp, parent, child, placement)
            for parent, child, placement in self.links.static(data)
        ]

    def moving_transforms(self, k: int, stamp: int) -> list[Any]:
        data = self.links.placements(self.result.q[k])
        transforms = [
            self.transform(stamp, parent, child, placement)
            for parent, child, placement in self.links.moving(data)
        ]
        placement = self._object_placement(k)
        if placement is not None:
            transforms.append(self.transform(stamp, ODOM_FRAME, OBJECT_FRAME, placement))
        return transforms

    def _tool_positions(self, k: int) -> npt.NDArray[np.float64]:
        data = self.links.placements(self.result.q[k])
        return np.array([data.oMf[self.robot.frame_id(tool)].translation for tool in self.robot.tools])

    def _object_placement(self, k: int) -> pin.SE3 | None:
        frame = np.empty(12)
        if not object_frame_into(self._tool_positions(k), frame):
            return None  # the tools coincide: the object's axis is undefined
        return pin.SE3(frame[:9].reshape(3, 3, order="F"), frame[9:])

    # -- markers ------------------------------------------------------------------------------

    def markers(self, k: int, stamp: int) -> Any:
        t = float(self.result.t[k])
        header = self.header(stamp, ODOM_FRAME)
        markers = []
        if self.scene is not None:
            for i, obstacle in enumerate(self.scene.obstacles):
                kind, scale = _obstacle_shape(obstacle)
                markers.append(
                    self.marker(header, "obstacles", i, kind, obstacle.placement(t), scale, _OBSTACLE_COLOR)
                )
        placement = self._object_placement(k)
        if self.object is not None and placement is not None:
            markers += self.object_markers(header, placement)
        return self.make("visualization_msgs/msg/MarkerArray", markers=markers)

    def object_markers(self, header: Any, placement: pin.SE3) -> list[Any]:
        shape, length, radius = self.object.shape, self.object.length, self.object.radius  # type: ignore[union-attr]
        marker = self.types["visualization_msgs/msg/Marker"]
        if shape == "box":
            return [
                self.marker(
                    header,
                    OBJECT_FRAME,
                    0,
                    marker.CUBE,
                    placement,
                    (2 * radius, 2 * radius, length),
                    _OBJECT_COLOR,
                )
            ]
        body = length - 2 * radius if shape == "capsule" else length
        markers = [
            self.marker(
                header,
                OBJECT_FRAME,
                0,
                marker.CYLINDER,
                placement,
                (2 * radius, 2 * radius, max(body, 1e-6)),
                _OBJECT_COLOR,
            )
        ]
        if shape == "capsule":
            for i, sign in enumerate((-1.0, 1.0)):
                cap = placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, sign * max(body, 0.0) / 2]))
                markers.append(
                    self.marker(
                        header, OBJECT_FRAME, 1 + i, marker.SPHERE, cap, (2 * radius,) * 3, _OBJECT_COLOR
                    )
                )
        return markers

    def marker(
        self,
        header: Any,
        namespace: str,
        index: int,
        kind: int,
        placement: pin.SE3,
        scale: Sequence[float],
        color: Sequence[float],
    ) -> Any:
        quaternion = pin.Quaternion(placement.rotation)
        p = placement.translation
        pose = self.make(
            "geometry_msgs/msg/Pose",
            position=self.make("geometry_msgs/msg/Point", x=p[0], y=p[1], z=p[2]),
            orientation=self.make(
                "geometry_msgs/msg/Quaternion", x=quaternion.x, y=quaternion.y, z=quaternion.z, w=quaternion.w
            ),
        )
        return self.make(
            "visualization_msgs/msg/Marker",
            header=header,
            ns=namespace,
            id=index,
            type=kind,
            action=self.types["visualization_msgs/msg/Marker"].ADD,
            pose=pose,
            scale=self.make("geometry_msgs/msg/Vector3", x=scale[0], y=scale[1], z=scale[2]),
            color=self.make("std_msgs/msg/ColorRGBA", r=color[0], g=color[1], b=color[2], a=color[3]),
        )

    # -- diagnostics ----------------------------------------------------------------------------

    def _row_of(self, t: float) -> int:
        """The row whose time is t (the last one at or before it)."""
        return max(0, int(np.searchsorted(self.result.t, t, side="right")) - 1)

    def _limit_statuses(self) -> dict[str, Any]:
        summary = self.result.summary()
        self._summary = summary
        status = self.types["diagnostic_msgs/msg/DiagnosticStatus"]
        lines = limit_warnings(summary)  # "wheel speed: commanded …", "wheel acceleration (saturated …"
        statuses = {}
        for kind in KINDS:
            report = (summary.get("limits") or {}).get(kind)
            if not report:
                continue
            respected = bool(report.get("respected", True))
            prefix = kind.replace("_", " ")
            said = [line for line in lines if line.startswith((f"{prefix}:", f"{prefix} ("))]
            text = said[0] if said else "within the limit"
            values = [self.key_value("respected", str(respected).lower())]
            for side in ("commanded", "applied"):
                worst = report.get(side) or {}
                for key in ("value", "limit", "where", "t", "first_exceeded", "steps"):
                    if key in worst:
                        values.append(self.key_value(f"{side}.{key}", str(worst[key])))
            statuses[kind] = (
                self.make(
                    "diagnostic_msgs/msg/DiagnosticStatus",
                    level=status.OK if respected else status.WARN,
                    name=f"dualmm/limits/{kind}",
                    message=text,
                    hardware_id=self.robot.name,
                    values=values,
                ),
                report,
            )
        return statuses

    def _limit_warning_times(self) -> list[tuple[float, list[Any]]]:
        """(t first exceeded, [its WARN status]) per kind of limit exceeded, in time order."""
        self._statuses = self._limit_statuses()
        times = []
        for status, report in self._statuses.values():
            firsts = [
                side["first_exceeded"]
                for side in (report.get("commanded"), report.get("applied"))
                if side and side.get("first_exceeded") is not None
            ]
            if not report.get("respected", True) and firsts:
                times.append((float(min(firsts)), [status]))
        return sorted(times, key=lambda item: item[0])

    def final_statuses(self) -> list[Any]:
        status = self.types["diagnostic_msgs/msg/DiagnosticStatus"]
        outcome = self._summary["verdict"]
        level = (
            status.OK
            if outcome["exit_status"] == 0
            else status.ERROR
            if outcome["exit_status"] == 1
            else status.WARN
        )
        values = [
            self.key_value(
                key,
                str(outcome.get(key)).lower()
                if isinstance(outcome.get(key), bool)
                else str(outcome.get(key)),
            )
            for key in ("completed", "tracked", "respected", "collision_free", "exit_status")
        ]
        verdict = self.make(
            "diagnostic_msgs/msg/DiagnosticStatus",
            level=level,
            name="dualmm/verdict",
            message=format_verdict(outcome),
            hardware_id=self.robot.name,
            values=values,
        )
        return [entry[0] for entry in self._statuses.values()] + [verdict]

    def key_value(self, key: str, value: str) -> Any:
        return self.make("diagnostic_msgs/msg/KeyValue", key=key, value=value)

    # -- wheels ---------------------------------------------------------------------------------

    def _wheel_angles(self) -> npt.NDArray[np.float64] | None:
        """(K, 4) wheel angles [rad]: 0 at t_0, then the applied wheel speeds integrated over each
        period; None without a mecanum base."""
        if self.robot.base is None:
            return None
        wheels = np.asarray(self.result.wheels, dtype=np.float64)
        dt = np.diff(np.asarray(self.result.t, dtype=np.float64))
        angles = np.zeros_like(wheels)
        angles[1:] = np.cumsum(wheels[:-1] * dt[:, None], axis=0)
        return angles


def _layout_label(result: Result) -> str:
    """``"x[m],y[m],…"``: the task rows' names and units, in order."""
    task = result.task
    units = list(task.get("units") or [""] * len(result.labels))
    return ",".join(f"{label}[{unit}]" for label, unit in zip(result.labels, units))


def _obstacle_shape(obstacle: Any) -> tuple[int, tuple[float, float, float]]:
    """(Marker type, scale [m]) of an obstacle."""
    if obstacle.shape == "box":
        return 1, (float(obstacle.size[0]), float(obstacle.size[1]), float(obstacle.size[2]))
    if obstacle.shape == "cylinder":
        return 3, (2 * obstacle.radius, 2 * obstacle.radius, float(obstacle.length))
    return 2, (2 * obstacle.radius,) * 3


class _LinkTree:
    """The URDF's link tree as tf publishes it, from Pinocchio's placements of the links."""

    def __init__(self, description: str, robot: Robot) -> None:
        self.model = robot.model
        self.data = robot.model.createData()
        root = ET.fromstring(description)
        links = {link.get("name", "") for link in root.findall("link")}
        joints = []
        for joint in root.findall("joint"):
            parent_element, child_element = joint.find("parent"), joint.find("child")
            if parent_element is None or child_element is None:
                continue
            joints.append(
                (
                    joint.get("name", ""),
                    joint.get("type", ""),
                    parent_element.get("link", ""),
                    child_element.get("link", ""),
                )
            )
        planar = [j for j in joints if j[1] == "planar"]
        children = {child for _, _, _, child in joints}
        if planar:
            self.root = planar[0][3]
            above = {planar[0][2]}
        else:
            roots = sorted(links - children)
            self.root = roots[0] if roots else ""
            above = set()
        moving_joints = set(robot.model.names)
        self.moving_pairs: list[tuple[str, str]] = [(ODOM_FRAME, self.root)]
        self.static_pairs: list[tuple[str, str]] = []
        for name, kind, parent, child in joints:
            if kind == "planar" or parent in above or not self.model.existBodyName(child):
                continue
            if kind in _MOVABLE and name in moving_joints:
                self.moving_pairs.append((parent, child))
            else:
                self.static_pairs.append((parent, child))
        self.tool_frames: list[tuple[str, str, pin.SE3]] = []
        spec_frames = {} if robot.spec is None else {f.name: f for f in robot.spec.tool_frames}
        for tool in robot.tools:
            frame = spec_frames.get(tool)
            if frame is None:
                continue  # a link of the URDF: already in the tree
            if frame.parent in links:
                self.tool_frames.append((frame.parent, tool, pin.SE3(np.eye(3), np.asarray(frame.offset))))
            else:
                self.moving_pairs.append((ODOM_FRAME, tool))

    def placements(self, q: npt.NDArray[np.float64]) -> Any:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=np.float64))
        return self.data

    def _placement(self, data: Any, frame: str) -> pin.SE3:
        if frame == ODOM_FRAME:
            return pin.SE3.Identity()
        return data.oMf[self.model.getFrameId(frame)]

    def _relative(self, data: Any, pairs: Sequence[tuple[str, str]]) -> list[tuple[str, str, pin.SE3]]:
        return [
            (parent, child, self._placement(data, parent).actInv(self._placement(data, child)))
            for parent, child in pairs
        ]

    def moving(self, data: Any) -> list[tuple[str, str, pin.SE3]]:
        return self._relative(data, self.moving_pairs)

    def static(self, data: Any) -> list[tuple[str, str, pin.SE3]]:
        return self._relative(data, self.static_pairs) + self.tool_frames


def _default(store: Any, msgtype: str, values: dict[str, Any]) -> Any:
    """A ``msgtype`` message of the typestore with ``values`` and every other field at zero
    (numbers 0, strings empty, sequences empty, nested messages at their defaults)."""
    cls = store.types[msgtype]
    _, fields = store.fielddefs[msgtype]
    arguments = {}
    for name, (node, detail) in fields:
        if name in values:
            arguments[name] = values[name]
        else:
            arguments[name] = _zero(store, node, detail)
    return cls(**arguments)


_NUMPY_TYPES = {
    "bool": np.bool_,
    "int8": np.int8,
    "uint8": np.uint8,
    "byte": np.uint8,
    "char": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


def _zero(store: Any, node: Any, detail: Any) -> Any:
    """The zero value of a field of a rosbags field definition."""
    kind = getattr(node, "name", str(node))
    if kind == "BASE":
        base = detail[0]
        if base == "string":
            return ""
        if base == "bool":
            return False
        if base in ("float32", "float64"):
            return 0.0
        return 0
    if kind == "NAME":
        return _default(store, detail, {})
    inner, length = detail
    inner_node, inner_detail = inner
    if getattr(inner_node, "name", "") == "BASE" and inner_detail[0] in _NUMPY_TYPES:
        return np.zeros(length if kind == "ARRAY" else 0, dtype=_NUMPY_TYPES[inner_detail[0]])
    if kind == "ARRAY":
        return [_zero(store, inner_node, inner_detail) for _ in range(length)]
    return []
