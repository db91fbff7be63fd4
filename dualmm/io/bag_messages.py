"""The messages of a run's rosbag2, built from its result: :class:`BagMessages`.

:mod:`dualmm.io.rosbag2` writes them; its docstring says what each topic holds, in which frame and
units. Every message is built from the result's arrays (t, q, v, v_command, wheels, joints, h, hd, e),
the robot's model (the link tree, :mod:`dualmm.io.tf_tree`) and the scene, nothing recomputed by
the controller.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.compile import read_only_view
from ..results.limits_report import KINDS
from ..results.verdict import format_verdict, limit_warnings
from ..scene.carried_object import DEFAULT_OBJECT_RADIUS, CarriedObject, object_frame_into
from .ros_messages import default_message
from .tf_tree import ODOM_FRAME, LinkTree

if TYPE_CHECKING:
    from ..model.robot import Robot
    from ..results.result import Result
    from ..scene.obstacles import Scene

__all__ = ["ARM_COMMAND_TOPIC", "OBJECT_FRAME", "WHEEL_JOINTS", "BagMessages"]

OBJECT_FRAME = "carried_object"
"""The frame of the carried object (its own z axis from tool 1 to tool 2)."""

ARM_COMMAND_TOPIC = "/arm_velocity_controller/commands"
"""Where a ros2_control JointGroupVelocityController named ``arm_velocity_controller`` listens."""

WHEEL_JOINTS = ("wheel_joint_fl", "wheel_joint_fr", "wheel_joint_bl", "wheel_joint_br")
"""Names of the four mecanum wheels in ``/joint_states`` (front-left, front-right, rear-left,
rear-right: the order of ``Result.wheels``)."""


_OBSTACLE_COLOR = (0.85, 0.35, 0.3, 0.6)  # RGBA
_OBJECT_COLOR = (0.2, 0.6, 1.0, 0.9)


class BagMessages:
    """The bag's messages of ``result`` in time order, as (stamp [ns], topic, message) when iterated
    (:mod:`dualmm.io.rosbag2` says what each topic holds); ``store`` is a rosbags typestore."""

    def __init__(self, store: Any, result: Result, robot: Robot, scene: Scene | None) -> None:
        self.store = store
        self.types = store.types
        self.result = result
        self.robot = robot
        self.scene = scene
        self.stamps = [round(float(t) * 1e9) for t in result.t]
        self.description = Path(robot.urdf_path).read_text(encoding="utf-8")
        self.links = LinkTree(self.description, robot)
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
        return default_message(self.store, msgtype, values)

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
        if not object_frame_into(read_only_view(self._tool_positions(k)), frame):  # the kernel's one type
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
