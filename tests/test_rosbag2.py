"""The rosbag2 export (dualmm/io/rosbag2.py) read back with a second, independent reader.

The bag is written with ``rosbags`` (its writer and typestore); here it is read with the ``mcap``
library and ``mcap-ros2-support``'s CDR decoder (which parses the message definitions embedded in
the MCAP file), and every value is compared with the run's result.npz.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from cli_process import run_dualmm

from dualmm.io.rosbag2 import ARM_COMMAND_TOPIC, METADATA_VERSION, TOPICS, WHEEL_JOINTS
from dualmm.kinematics.configuration import tool_positions
from dualmm.results.result import Result
from dualmm.results.verdict import limit_warnings
from dualmm.robots.loading import load_robot_from_spec
from dualmm.scene.obstacles import load_scene

mcap_reader = pytest.importorskip("mcap.reader")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")

TOLERANCE = 1e-12


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1 s youBot run past the pillar scene, with its bag (simulate --rosbag2)."""
    folder = tmp_path_factory.mktemp("rosbag2")
    completed = run_dualmm(
        "simulate",
        "--duration",
        "1",
        "--scene",
        "pillar",
        "--no-collision-avoidance",
        "--no-plots",
        "--no-html",
        "--out",
        "run",
        "--rosbag2",
        "run/bag",
        cwd=folder,
    )
    assert completed.returncode in (0, 3), completed.stderr
    return folder / "run"


def _read(bag: Path) -> tuple[dict[str, list[tuple[int, object]]], dict[str, str], dict[str, dict[str, str]]]:
    """(topic → [(log time [ns], decoded message)], topic → schema name, topic → channel metadata)."""
    (mcap_file,) = bag.glob("*.mcap")
    messages: dict[str, list[tuple[int, object]]] = {}
    with mcap_file.open("rb") as stream:
        reader = mcap_reader.make_reader(
            stream, validate_crcs=True, decoder_factories=[mcap_ros2_decoder.DecoderFactory()]
        )
        for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            messages.setdefault(channel.topic, []).append((message.log_time, decoded))
        summary = reader.get_summary()
    assert summary is not None
    types = {channel.topic: summary.schemas[channel.schema_id].name for channel in summary.channels.values()}
    metadata = {channel.topic: dict(channel.metadata) for channel in summary.channels.values()}
    return messages, types, metadata


@pytest.fixture(scope="module")
def bag(run: Path) -> tuple[dict[str, list[tuple[int, object]]], dict[str, str], dict[str, dict[str, str]]]:
    return _read(run / "bag")


@pytest.fixture(scope="module")
def result(run: Path) -> Result:
    return Result.load(run / "result.npz")


def _stamp(header_or_time: object) -> int:
    time = getattr(header_or_time, "stamp", header_or_time)
    return int(time.sec) * 1_000_000_000 + int(time.nanosec)  # type: ignore[attr-defined]


def test_bag_has_every_topic_with_its_ros2_type_and_count(bag, result: Result) -> None:
    messages, types, _ = bag
    assert types == {name: topic.msgtype for name, topic in TOPICS.items()}
    K = len(result.t)
    per_row = ["/clock", "/tf", "/joint_states", "/cmd_vel", ARM_COMMAND_TOPIC, "/task/h", "/task/hd"]
    per_row += ["/task/e", "/scene_markers"]
    for topic in per_row:
        assert len(messages[topic]) == K, topic
    assert len(messages["/robot_description"]) == 1
    assert len(messages["/tf_static"]) == 1
    summary = result.summary()
    exceeded = [
        kind
        for kind, report in summary["limits"].items()
        if isinstance(report, dict) and not report["respected"]
    ]
    assert len(messages["/diagnostics"]) == 1 + len(exceeded)


def test_message_times_are_the_runs_times(bag, result: Result) -> None:
    messages, _, _ = bag
    expected = [round(float(t) * 1e9) for t in result.t]
    for topic in ("/clock", "/tf", "/joint_states", "/task/h", "/scene_markers"):
        assert [time for time, _ in messages[topic]] == expected, topic
    assert [_stamp(m.clock) for _, m in messages["/clock"]] == expected
    assert [_stamp(m.header) for _, m in messages["/joint_states"]] == expected
    assert [_stamp(m.transforms[0].header) for _, m in messages["/tf"]] == expected
    np.testing.assert_allclose(np.array(expected) / 1e9, result.t, rtol=0, atol=1e-9)
    assert messages["/diagnostics"][-1][0] == expected[-1]


def test_joint_states_are_the_applied_positions_and_velocities(bag, result: Result) -> None:
    messages, _, _ = bag
    names = list(result.limits["joint_names"]) + list(WHEEL_JOINTS)
    positions = np.array([m.position for _, m in messages["/joint_states"]])
    velocities = np.array([m.velocity for _, m in messages["/joint_states"]])
    assert all(list(m.name) == names for _, m in messages["/joint_states"])
    n = result.joints.shape[1]
    np.testing.assert_allclose(positions[:, :n], result.joints, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(velocities[:, :n], result.v[:, 3:], rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(velocities[:, n:], result.wheels, rtol=0, atol=TOLERANCE)
    dt = np.diff(result.t)
    wheel_angles = np.vstack([np.zeros(4), np.cumsum(result.wheels[:-1] * dt[:, None], axis=0)])
    np.testing.assert_allclose(positions[:, n:], wheel_angles, rtol=0, atol=TOLERANCE)


def test_commands_are_the_controllers_platform_twist_and_joint_speeds(bag, result: Result) -> None:
    messages, _, _ = bag
    twist = np.array([[m.linear.x, m.linear.y, m.angular.z] for _, m in messages["/cmd_vel"]])
    np.testing.assert_allclose(twist, result.v_command[:, :3], rtol=0, atol=TOLERANCE)
    assert all(m.linear.z == 0 and m.angular.x == 0 and m.angular.y == 0 for _, m in messages["/cmd_vel"])
    arms = np.array([m.data for _, m in messages[ARM_COMMAND_TOPIC]])
    np.testing.assert_allclose(arms, result.v_command[:, 3:], rtol=0, atol=TOLERANCE)


def test_task_series_are_h_hd_e_with_labelled_units(bag, result: Result) -> None:
    messages, _, _ = bag
    label = ",".join(f"{name}[{unit}]" for name, unit in zip(result.labels, result.task["units"]))
    assert label == "x[m],y[m],z[m],d[m],theta[rad],phi[rad]"
    for topic, series in (("/task/h", result.h), ("/task/hd", result.hd), ("/task/e", result.e)):
        np.testing.assert_allclose(
            np.array([m.data for _, m in messages[topic]]), series, rtol=0, atol=TOLERANCE
        )
        dims = [m.layout.dim for _, m in messages[topic]]
        assert all(len(d) == 1 and d[0].label == label and d[0].size == 6 and d[0].stride == 6 for d in dims)


def _se3(transform: object) -> pin.SE3:
    t, r = transform.translation, transform.rotation  # type: ignore[attr-defined]
    return pin.SE3(pin.Quaternion(r.w, r.x, r.y, r.z).toRotationMatrix(), np.array([t.x, t.y, t.z]))


def test_tf_tree_puts_the_tools_where_the_robot_has_them(bag, result: Result) -> None:
    """odom → … → arm1_tool composed from /tf and /tf_static equals the model's tool placement."""
    messages, _, metadata = bag
    robot = load_robot_from_spec(result.parameters["robot"], visuals=False)
    static = {
        m.child_frame_id: (m.header.frame_id, _se3(m.transform))
        for m in messages["/tf_static"][0][1].transforms
    }
    for k in (0, len(result.t) // 2, len(result.t) - 1):
        frames = dict(static)
        frames.update(
            {
                m.child_frame_id: (m.header.frame_id, _se3(m.transform))
                for m in messages["/tf"][k][1].transforms
            }
        )
        parents = [parent for parent, _ in frames.values()]
        assert "odom" in parents and "odom" not in frames  # odom is the root (REP 105)
        x, y, cos_psi, sin_psi = result.q[k, :4]
        root = next(
            child for child, (parent, _) in frames.items() if parent == "odom" and child != "carried_object"
        )
        np.testing.assert_allclose(frames[root][1].translation[:2], [x, y], atol=TOLERANCE)
        yaw = pin.rpy.matrixToRpy(frames[root][1].rotation)[2]
        assert math.isclose(yaw, math.atan2(sin_psi, cos_psi), abs_tol=1e-12)
        p_tools = tool_positions(robot, result.q[k])
        for tool, expected in zip(robot.tools, p_tools):
            placement, frame = pin.SE3.Identity(), tool
            while frame != "odom":
                parent, relative = frames[frame]
                placement, frame = relative * placement, parent
            np.testing.assert_allclose(placement.translation, expected, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            frames["carried_object"][1].translation, np.mean(p_tools, axis=0), atol=1e-12
        )
    for topic in ("/tf_static", "/robot_description"):
        assert "transient_local" in metadata[topic]["offered_qos_profiles"]


def test_robot_description_markers_and_diagnostics(bag, result: Result) -> None:
    messages, _, _ = bag
    robot = load_robot_from_spec(result.parameters["robot"], visuals=False)
    assert messages["/robot_description"][0][1].data == Path(robot.urdf_path).read_text(encoding="utf-8")
    scene = load_scene(result.parameters["scene"]["source"])
    for k, (_, array) in enumerate(messages["/scene_markers"]):
        obstacles = [m for m in array.markers if m.ns == "obstacles"]
        assert len(obstacles) == len(scene.obstacles)
        for marker, obstacle in zip(obstacles, scene.obstacles):
            p = marker.pose.position
            np.testing.assert_allclose([p.x, p.y, p.z], obstacle.position_at(result.t[k]), atol=TOLERANCE)
            assert marker.header.frame_id == "odom"
        assert {m.ns for m in array.markers} == {"obstacles", "carried_object"}
    final = messages["/diagnostics"][-1][1].status
    verdict = next(s for s in final if s.name == "dualmm/verdict")
    outcome = result.summary()["verdict"]
    assert {v.key: v.value for v in verdict.values}["exit_status"] == str(outcome["exit_status"])
    assert verdict.level == (0 if outcome["exit_status"] == 0 else 1 if outcome["exit_status"] == 3 else 2)
    limits = {s.name.removeprefix("dualmm/limits/"): s.level for s in final if s.name != "dualmm/verdict"}
    report = result.summary()["limits"]
    assert limits == {kind: 0 if report[kind]["respected"] else 1 for kind in limits}
    messages_by_kind = {s.name.removeprefix("dualmm/limits/"): s.message for s in final}
    for line in limit_warnings(result.summary()):  # each warning of the command line, on its kind
        assert line in messages_by_kind.values()
    assert limits  # the run has limits to report


def test_metadata_yaml_lists_the_topics_and_counts(run: Path, bag) -> None:
    messages, _, _ = bag
    info = yaml.safe_load((run / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == METADATA_VERSION == 9
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["bag.mcap"] and (run / "bag" / "bag.mcap").is_file()
    counts = {
        entry["topic_metadata"]["name"]: entry["message_count"] for entry in info["topics_with_message_count"]
    }
    assert counts == {topic: len(items) for topic, items in messages.items()}
    assert info["message_count"] == sum(counts.values()) == info["files"][0]["message_count"]
    types = {
        e["topic_metadata"]["name"]: e["topic_metadata"]["type"] for e in info["topics_with_message_count"]
    }
    assert types == {name: topic.msgtype for name, topic in TOPICS.items()}
    result = Result.load(run / "result.npz")
    assert info["starting_time"]["nanoseconds_since_epoch"] == 0
    assert info["duration"]["nanoseconds"] == round(float(result.t[-1]) * 1e9)
    durability = {
        e["topic_metadata"]["name"]: e["topic_metadata"]["offered_qos_profiles"][0]["durability"]
        for e in info["topics_with_message_count"]
    }
    assert durability["/robot_description"] == durability["/tf_static"] == "transient_local"
    assert durability["/tf"] == "volatile"


def test_mcap_file_passes_the_mcap_librarys_validation(run: Path) -> None:
    """Summary, statistics and chunk indexes present and consistent; every CRC checked, read
    both through the indexes (seeking) and as a stream (non-seeking)."""
    (path,) = (run / "bag").glob("*.mcap")
    with path.open("rb") as stream:
        seeking = mcap_reader.SeekingReader(stream, validate_crcs=True)
        summary = seeking.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.chunk_indexes, "no chunk index"
        indexed = sum(1 for _ in seeking.iter_messages())
        header = seeking.get_header()
    assert header.profile == "ros2"
    with path.open("rb") as stream:
        streamed = sum(1 for _ in mcap_reader.NonSeekingReader(stream, validate_crcs=True).iter_messages())
    assert indexed == streamed == summary.statistics.message_count
    assert sum(summary.statistics.channel_message_counts.values()) == indexed
    assert summary.statistics.chunk_count == len(summary.chunk_indexes)
    assert all(schema.encoding == "ros2msg" for schema in summary.schemas.values())


def test_export_writes_the_same_bag_from_the_saved_run(run: Path, bag) -> None:
    completed = run_dualmm("export", "run", "--rosbag2", "exported", cwd=run.parent)
    assert completed.returncode == 0, completed.stderr
    assert completed.stderr == ""
    again, types, _ = _read(run.parent / "exported")
    messages, expected_types, _ = bag
    assert types == expected_types
    assert {topic: [t for t, _ in items] for topic, items in again.items()} == {
        topic: [t for t, _ in items] for topic, items in messages.items()
    }
    for topic in ("/joint_states", "/task/e", "/cmd_vel"):
        assert [repr(m) for _, m in again[topic]] == [repr(m) for _, m in messages[topic]]
    (run.parent / "exported" / "stray.mcap").write_bytes(b"not a bag")  # not ours: left alone
    replaced = run_dualmm("export", "run/result.npz", "--rosbag2", "exported", cwd=run.parent)
    assert replaced.returncode == 0, replaced.stderr
    names = sorted(p.name for p in (run.parent / "exported").iterdir())
    assert names == ["exported.mcap", "manifest.json", "metadata.yaml", "stray.mcap"]  # no staging left


def test_export_of_a_missing_run_is_one_error_line(tmp_path: Path) -> None:
    completed = run_dualmm("export", "nowhere", "--rosbag2", "bag", cwd=tmp_path)
    assert completed.returncode == 2
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualmm: error:") and "nowhere" in lines[0]
    assert not (tmp_path / "bag").exists()


# The fields of ROS 2 Jazzy's .msg files (comments and constants left out), written here from the
# interface definitions, independently of rosbags' typestore and of mcap-ros2-support's parser.
ROS2_FIELDS = {
    "rosgraph_msgs/msg/Clock": ["builtin_interfaces/Time clock"],
    "std_msgs/msg/String": ["string data"],
    "sensor_msgs/msg/JointState": [
        "std_msgs/Header header",
        "string[] name",
        "float64[] position",
        "float64[] velocity",
        "float64[] effort",
    ],
    "geometry_msgs/msg/Twist": ["geometry_msgs/Vector3 linear", "geometry_msgs/Vector3 angular"],
    "std_msgs/msg/Float64MultiArray": ["std_msgs/MultiArrayLayout layout", "float64[] data"],
    "tf2_msgs/msg/TFMessage": ["geometry_msgs/TransformStamped[] transforms"],
    "visualization_msgs/msg/MarkerArray": ["visualization_msgs/Marker[] markers"],
    "diagnostic_msgs/msg/DiagnosticArray": [
        "std_msgs/Header header",
        "diagnostic_msgs/DiagnosticStatus[] status",
    ],
}
ROS2_DEPENDENCIES = {
    "std_msgs/Header": ["builtin_interfaces/Time stamp", "string frame_id"],
    "builtin_interfaces/Time": ["int32 sec", "uint32 nanosec"],
    "geometry_msgs/TransformStamped": [
        "std_msgs/Header header",
        "string child_frame_id",
        "geometry_msgs/Transform transform",
    ],
    "geometry_msgs/Transform": ["geometry_msgs/Vector3 translation", "geometry_msgs/Quaternion rotation"],
    "geometry_msgs/Quaternion": ["float64 x", "float64 y", "float64 z", "float64 w"],
    "std_msgs/MultiArrayDimension": ["string label", "uint32 size", "uint32 stride"],
    "diagnostic_msgs/DiagnosticStatus": [
        "byte level",
        "string name",
        "string message",
        "string hardware_id",
        "diagnostic_msgs/KeyValue[] values",
    ],
    "diagnostic_msgs/KeyValue": ["string key", "string value"],
}


def _fields(block: str) -> list[str]:
    return [
        line
        for line in block.strip().splitlines()
        if line and "=" not in line and not line.startswith("MSG:")
    ]


def test_schemas_are_the_ros2_message_definitions(run: Path) -> None:
    """Each MCAP schema is ros2msg text in ros2 bag's layout (the type's fields, then each
    dependency after a line of '=' and 'MSG: pkg/Type'), with ROS 2's fields."""
    (path,) = (run / "bag").glob("*.mcap")
    with path.open("rb") as stream:
        summary = mcap_reader.make_reader(stream).get_summary()
    assert summary is not None
    schemas = {schema.name: schema.data.decode() for schema in summary.schemas.values()}
    for name, fields in ROS2_FIELDS.items():
        first, *dependencies = schemas[name].split("=" * 80 + "\n")
        assert _fields(first) == fields, name
        for block in dependencies:
            header = block.splitlines()[0]
            assert header.startswith("MSG: ")
            dependency = header.removeprefix("MSG: ")
            if dependency in ROS2_DEPENDENCIES:
                assert _fields(block) == ROS2_DEPENDENCIES[dependency], (name, dependency)
