"""A run written as a rosbag2 log (MCAP storage) that ``ros2 bag``, RViz and Foxglove open.

:func:`write_rosbag2` writes a :class:`~dualmm.results.result.Result` into a rosbag2 folder: one MCAP file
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
  on this bag), ``odom`` → ``carried_object`` (its placement rule, :mod:`dualmm.scene.carried_object`).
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

The bag folder is written at once (:class:`dualmm.core.atomic.OutputFolder`: ``metadata.yaml``,
``OUT.mcap`` and dualmm's ``manifest.json``); a failure leaves the folder as it was.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from ..core.atomic import OutputFolder
from ..errors import InvalidParameterError, MissingDependencyError, OutputError
from .bag_messages import ARM_COMMAND_TOPIC, OBJECT_FRAME, WHEEL_JOINTS, BagMessages
from .tf_tree import ODOM_FRAME

if TYPE_CHECKING:
    from ..model.robot import Robot
    from ..results.result import Result
    from ..scene.obstacles import Scene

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


def export_run(run: str | Path, out: str | Path) -> Path:
    """Write the saved run ``run`` (a ``result.npz`` or the folder holding it) as the rosbag2 folder
    ``out``; the robot is rebuilt from the spec the result records, the scene from its source.

    Raises:
        ResultFileError: no readable result file there.
        URDFError: the recorded robot no longer loads.
        SceneFileError: the recorded scene file is gone.
        OutputError, MissingDependencyError: as :func:`write_rosbag2`.
    """
    from ..results.collision_run import recorded_scene
    from ..results.result import Result
    from ..robots.loading import load_robot_from_spec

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
        from ..results.collision_run import recorded_scene

        scene = recorded_scene(result.parameters)
    out = Path(out)
    name = out.absolute().name
    if not name:
        raise InvalidParameterError(f"--rosbag2 {out}: give a folder name for the bag")
    store = get_typestore(Stores.ROS2_JAZZY)
    messages = BagMessages(store, result, robot, scene)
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
