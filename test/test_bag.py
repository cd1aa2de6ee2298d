"""Bags: write with BagWriter, read back with the independent ``rosbags`` reader and BagReader.

No ROS graph is started (no rclpy.init): messages are only (de)serialized.
"""

from __future__ import annotations

import array
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Vector3Stamped, WrenchStamped
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import MessageIndex
from mcap.writer import Writer
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Bool, ColorRGBA, Float64
from visualization_msgs.msg import Marker, MarkerArray

from hovercraft_sim.bag import (
    BagError,
    BagReader,
    BagWriter,
    QosSpec,
    compute_metadata,
    message_definition,
    repair,
    type_hash,
)
from hovercraft_sim.bag.cdr import canonical

T0 = 1_700_000_000_000_000_000  # a log time [ns] in 2023
MS = 1_000_000  # [ns]
DELIMITER = "\n" + "=" * 80 + "\n"

V9_KEYS = {
    "version", "storage_identifier", "duration", "starting_time", "message_count",
    "topics_with_message_count", "compression_format", "compression_mode",
    "relative_file_paths", "files", "custom_data", "ros_distro",
}
TOPIC_METADATA_KEYS = {
    "name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash",
}
QOS_KEYS = {
    "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
    "liveliness_lease_duration", "avoid_ros_namespace_conventions",
}
FILE_KEYS = {"path", "starting_time", "duration", "message_count"}


# --------------------------------------------------------------------------------------------
# Message factories: values exactly representable in float32 where a field is float32.


def _stamp(i: int) -> Time:
    return Time(sec=1_700_000_000 + i // 10, nanosec=(i % 10) * 100_000_000)


def make_range(i: int) -> Range:
    msg = Range()
    msg.header.stamp = _stamp(i)
    msg.header.frame_id = f"eye_{i % 8}"
    msg.radiation_type = Range.INFRARED
    msg.field_of_view = 0.0625
    msg.min_range = 0.25
    msg.max_range = 4.0
    msg.range = 0.125 * (i % 32)
    msg.variance = 0.015625 * (1 + i % 4)
    return msg


def make_imu(i: int) -> Imu:
    msg = Imu()
    msg.header.stamp = _stamp(i)
    msg.header.frame_id = "base_link"
    msg.orientation.z = np.sin(0.01 * i)
    msg.orientation.w = np.cos(0.01 * i)
    msg.orientation_covariance = [0.1 * k + i for k in range(9)]
    msg.angular_velocity.z = 0.3 + 1e-3 * i
    msg.angular_velocity_covariance = [-1.0] + [0.0] * 8
    msg.linear_acceleration.x = -0.25 * i
    msg.linear_acceleration_covariance = [float(k) for k in range(9)]
    return msg


def make_wrench(i: int) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = _stamp(i)
    msg.header.frame_id = "base_link"
    msg.wrench.force.x = 0.01 * i
    msg.wrench.force.y = -0.02 * i
    msg.wrench.torque.z = 1e-4 * i * i
    return msg


def make_odometry(i: int) -> Odometry:
    msg = Odometry()
    msg.header.stamp = _stamp(i)
    msg.header.frame_id = "odom"
    msg.child_frame_id = "base_link"
    msg.pose.pose.position.x = 0.5 * i
    msg.pose.pose.position.y = 1.0 / (i + 1)
    msg.pose.pose.orientation.w = 1.0
    msg.pose.covariance = [float(k * i) for k in range(36)]
    msg.twist.twist.linear.x = 1.5
    msg.twist.twist.angular.z = -0.1 * i
    msg.twist.covariance = [1e-3 * k for k in range(36)]
    return msg


def make_markers(i: int) -> MarkerArray:
    msg = MarkerArray()
    for k in range(2 + i % 2):
        marker = Marker()
        marker.header.frame_id = "map"
        marker.header.stamp = _stamp(i)
        marker.ns = f"walls_{i}"
        marker.id = k
        marker.type = Marker.LINE_STRIP
        marker.action = Marker.ADD
        marker.pose.orientation.w = 1.0
        marker.scale.x = 0.05
        marker.color = ColorRGBA(r=1.0, g=0.5, b=0.25, a=1.0)
        marker.lifetime = Duration(sec=0, nanosec=0)
        marker.frame_locked = bool(k % 2)
        marker.points = [Point(x=float(j), y=0.1 * j * k, z=0.0) for j in range(5)]
        marker.colors = [ColorRGBA(r=0.125 * j, g=0.0, b=1.0, a=0.5) for j in range(5)]
        marker.text = f"wall {k}"
        marker.mesh_resource = "package://saccadic_hovercraft/worlds/wall.stl"
        marker.texture.format = "png"
        marker.texture.data = bytes(range(k, k + 7))
        marker.mesh_file.filename = "wall.stl"
        marker.mesh_file.data = bytes([7, 8, 9])
        msg.markers.append(marker)
    return msg


def make_clock(i: int) -> Clock:
    return Clock(clock=_stamp(i))


def make_vector3(i: int) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp = _stamp(i)
    msg.header.frame_id = "eye"
    msg.vector.x = 0.7 * i
    msg.vector.y = -0.3
    msg.vector.z = 1e-9 * i
    return msg


def make_bool(i: int) -> Bool:
    return Bool(data=bool(i % 3))


def make_float64(i: int) -> Float64:
    return Float64(data=np.pi * i)


# topic, type, QoS, factory, period [ns], number of messages
TOPICS: list[tuple[str, str, QosSpec, Any, int, int]] = [
    ("/eye/range", "sensor_msgs/msg/Range", QosSpec(), make_range, 10 * MS, 40),
    ("/imu", "sensor_msgs/msg/Imu", QosSpec(reliability="best_effort", depth=5), make_imu,
     5 * MS, 80),
    ("/cmd_wrench", "geometry_msgs/msg/WrenchStamped", QosSpec(), make_wrench, 20 * MS, 20),
    ("/odom", "nav_msgs/msg/Odometry", QosSpec(), make_odometry, 20 * MS, 20),
    ("/walls", "visualization_msgs/msg/MarkerArray",
     QosSpec(durability="transient_local", depth=1), make_markers, 100 * MS, 4),
    ("/clock", "rosgraph_msgs/msg/Clock", QosSpec(reliability="best_effort", depth=1),
     make_clock, 5 * MS, 80),
    ("/optic_flow", "geometry_msgs/msg/Vector3Stamped", QosSpec(), make_vector3, 10 * MS, 40),
    ("/saccade", "std_msgs/msg/Bool", QosSpec(), make_bool, 50 * MS, 8),
    ("/heading_error", "std_msgs/msg/Float64", QosSpec(history="keep_all", depth=0),
     make_float64, 10 * MS, 40),
]


def schedule() -> list[tuple[int, str, Any, int | None]]:
    """(log_time, topic, message, publish_time) in non-decreasing log-time order; several
    topics share time stamps."""
    items = []
    for index, (topic, _type, _qos, factory, period, count) in enumerate(TOPICS):
        for i in range(count):
            log_time = T0 + i * period
            publish_time = None if index % 2 else log_time - 1000 * (index + 1)
            items.append((log_time, index, i, topic, factory(i), publish_time))
    items.sort(key=lambda item: item[:3])
    return [(log_time, topic, msg, pub) for log_time, _, _, topic, msg, pub in items]


def write_all_topics(directory: Path, **kwargs: Any) -> list[tuple[int, str, Any, int | None]]:
    items = schedule()
    with BagWriter(directory, **kwargs) as writer:
        for topic, msg_type, qos, *_ in TOPICS:
            writer.add_topic(topic, msg_type, qos)
        for log_time, topic, msg, publish_time in items:
            writer.write(topic, msg, log_time, publish_time)
    return items


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list]:
    directory = tmp_path_factory.mktemp("bags") / "flight"
    return directory, write_all_topics(directory)


# --------------------------------------------------------------------------------------------
# Independent comparison of an rclpy message with a rosbags message


def assert_same(expected: Any, actual: Any, where: str) -> None:
    """Walk the rclpy message's fields and compare each with the rosbags object's."""
    for field in expected.get_fields_and_field_types():
        a = getattr(expected, field)
        b = getattr(actual, field)
        path = f"{where}.{field}"
        if hasattr(a, "get_fields_and_field_types"):
            assert_same(a, b, path)
        elif isinstance(a, list) and a and hasattr(a[0], "get_fields_and_field_types"):
            assert len(a) == len(b), path
            for k, (x, y) in enumerate(zip(a, b, strict=True)):
                assert_same(x, y, f"{path}[{k}]")
        elif isinstance(a, (list, tuple, array.array, np.ndarray, bytes)):
            assert np.asarray(list(a)).tolist() == np.asarray(b).tolist(), path
        else:
            assert a == b, f"{path}: {a!r} != {b!r}"


# --------------------------------------------------------------------------------------------
# Round trip


def test_round_trip_rosbags_reads_every_message(written: tuple[Path, list]) -> None:
    directory, items = written
    expected: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    for log_time, topic, msg, _ in items:
        expected[topic].append((log_time, msg))

    got: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    times = []
    with AnyReader([directory]) as reader:
        msgcounts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, timestamp, raw in reader.messages():
            got[connection.topic].append((timestamp, reader.deserialize(raw, connection.msgtype)))
            times.append(timestamp)

    assert times == sorted(times)
    assert types == {topic: msg_type for topic, msg_type, *_ in TOPICS}
    for topic, *_, count in TOPICS:
        assert len(got[topic]) == count == len(expected[topic]) == msgcounts[topic], topic
        for k, ((t_exp, m_exp), (t_got, m_got)) in enumerate(
            zip(expected[topic], got[topic], strict=True)
        ):
            assert t_got == t_exp
            assert_same(m_exp, m_got, f"{topic}[{k}]")


def test_round_trip_counts_match_metadata(written: tuple[Path, list]) -> None:
    directory, items = written
    info = yaml.safe_load((directory / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    written_counts: dict[str, int] = defaultdict(int)
    for _, topic, _, _ in items:
        written_counts[topic] += 1
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert counts == dict(written_counts)
    assert info["message_count"] == len(items) == info["files"][0]["message_count"]
    first, last = items[0][0], items[-1][0]
    assert info["starting_time"]["nanoseconds_since_epoch"] == first
    assert info["duration"]["nanoseconds"] == last - first


def test_round_trip_bag_reader(written: tuple[Path, list]) -> None:
    directory, items = written
    reader = BagReader(directory)
    assert reader.message_count == len(items)
    assert reader.start_ns == items[0][0]
    assert reader.end_ns == items[-1][0]
    assert reader.duration_ns == items[-1][0] - items[0][0]
    assert {t: (i.msg_type, i.qos) for t, i in reader.topics.items()} == {
        topic: (msg_type, qos) for topic, msg_type, qos, *_ in TOPICS
    }
    assert {t: i.count for t, i in reader.topics.items()} == {
        topic: count for topic, *_, count in TOPICS
    }

    expected: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    for log_time, topic, msg, _ in items:
        expected[topic].append((log_time, msg))
    got: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    times = []
    for topic, log_time, msg in reader.messages():
        got[topic].append((log_time, msg))
        times.append(log_time)
    assert times == sorted(times)
    assert dict(got) == dict(expected)

    publish = {(topic, log_time): pub for log_time, topic, _, pub in items}
    for topic, log_time, publish_time, cdr in reader.raw_messages(["/imu", "/cmd_wrench"]):
        assert topic in ("/imu", "/cmd_wrench")
        expected_publish = publish[(topic, log_time)]
        assert publish_time == (log_time if expected_publish is None else expected_publish)
        assert cdr[:2] == b"\x00\x01"  # CDR little endian encapsulation


def test_reader_time_window_is_inclusive(written: tuple[Path, list]) -> None:
    directory, items = written
    start, end = T0 + 20 * MS, T0 + 40 * MS
    expected = sorted((t, topic) for t, topic, _, _ in items if start <= t <= end)
    got = sorted((t, topic) for topic, t, *_ in BagReader(directory).raw_messages(
        start_ns=start, end_ns=end))
    assert got == expected
    assert any(t == end for t, _ in got)


def test_bytes_path_equals_message_path(tmp_path: Path) -> None:
    messages = [make_range(i) for i in range(10)]
    with BagWriter(tmp_path / "objects") as writer:
        writer.add_topic("/r", "sensor_msgs/msg/Range")
        for i, msg in enumerate(messages):
            writer.write("/r", msg, T0 + i)
    with BagWriter(tmp_path / "bytes") as writer:
        writer.add_topic("/r", "sensor_msgs/msg/Range")
        for i, msg in enumerate(messages):
            data = serialize_message(msg)
            writer.write("/r", bytearray(data) if i % 2 else data, T0 + i)
        assert writer.counts == {"/r": 10}
    a = list(BagReader(tmp_path / "objects").raw_messages())
    b = list(BagReader(tmp_path / "bytes").raw_messages())
    assert a == b
    # what rclpy serialises, with its uninitialised padding zeroed (hovercraft_sim.bag.cdr)
    assert [cdr for *_, cdr in a] == [canonical(serialize_message(m), type(m)) for m in messages]
    assert [deserialize_message(cdr, type(m)) for (*_, cdr), m in zip(a, messages, strict=True)] \
        == messages


def test_directory_without_metadata_yaml_reads(written: tuple[Path, list], tmp_path: Path) -> None:
    directory, items = written
    copy = tmp_path / "flight"
    shutil.copytree(directory, copy)
    (copy / "metadata.yaml").unlink()
    reader = BagReader(copy)
    assert reader.metadata is None
    assert reader.message_count == len(items)
    single = BagReader(copy / "flight_0.mcap")
    assert single.message_count == len(items)
    assert BagReader(directory / "metadata.yaml").message_count == len(items)


# --------------------------------------------------------------------------------------------
# Schemas


def share_dir(package: str) -> Path:
    if os.environ.get("AMENT_PREFIX_PATH"):
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(package))
    return Path(sys.prefix) / "share" / package


def msg_file(type_name: str) -> Path:
    package, *_, name = type_name.split("/")
    return share_dir(package) / "msg" / f"{name}.msg"


def parsed_dependencies(type_name: str) -> list[str]:
    """Message-typed fields of a .msg via rosidl_adapter's parser, as "pkg/Type", sorted."""
    from rosidl_adapter.parser import parse_message_file

    package = type_name.split("/")[0]
    spec = parse_message_file(package, str(msg_file(type_name)))
    return sorted({f"{f.type.pkg_name}/{f.type.type}"
                   for f in spec.fields if not f.type.is_primitive_type()})


def closure(type_name: str) -> set[str]:
    todo, seen = [type_name], set()
    while todo:
        for dependency in parsed_dependencies(todo.pop()):
            if dependency not in seen:
                seen.add(dependency)
                todo.append(dependency)
    return seen


def depth_first_order(type_name: str) -> list[str]:
    """rosbag2's order: depth first, dependencies of each type in sorted order, each once."""
    order: list[str] = []

    def visit(name: str) -> None:
        for dependency in parsed_dependencies(name):
            if dependency not in order:
                order.append(dependency)
                visit(dependency)

    visit(type_name)
    return order


def test_range_schema_has_variance_header_and_time() -> None:
    text = message_definition("sensor_msgs/msg/Range")
    lines = text.splitlines()
    assert any(line.split("#")[0].split() == ["float32", "variance"] for line in lines)
    assert "\nMSG: std_msgs/Header\n" in text
    assert "\nMSG: builtin_interfaces/Time\n" in text
    assert text.startswith(msg_file("sensor_msgs/msg/Range").read_text())
    assert message_definition("sensor_msgs/Range") == text


@pytest.mark.parametrize("msg_type", [t for _, t, *_ in TOPICS], ids=lambda t: t.split("/")[-1])
def test_schema_sections_are_the_installed_files(msg_type: str) -> None:
    sections = message_definition(msg_type).split(DELIMITER)
    assert sections[0] == msg_file(msg_type).read_text()
    names = []
    for section in sections[1:]:
        head, body = section.split("\n", 1)
        assert head.startswith("MSG: ")
        names.append(head[len("MSG: "):])
        assert body == msg_file(names[-1]).read_text(), names[-1]
    assert len(names) == len(set(names))
    assert set(names) == closure(msg_type)
    assert names == depth_first_order(msg_type)


def test_marker_array_schema_lists_every_nested_type_once() -> None:
    text = message_definition("visualization_msgs/msg/MarkerArray")
    msg_lines = [line[len("MSG: "):] for line in text.splitlines() if line.startswith("MSG: ")]
    expected = closure("visualization_msgs/msg/MarkerArray")
    assert {"visualization_msgs/Marker", "std_msgs/Header", "builtin_interfaces/Time",
            "sensor_msgs/CompressedImage", "visualization_msgs/MeshFile"} <= expected
    assert sorted(msg_lines) == sorted(expected)
    assert msg_lines == depth_first_order("visualization_msgs/msg/MarkerArray")


def test_definition_from_the_ament_index_in_rosbag2_layout(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A package found through AMENT_PREFIX_PATH; the expected text is spelled out by hand."""
    prefix = tmp_path / "prefix"
    (prefix / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (prefix / "share/ament_index/resource_index/packages/hc_test_msgs").write_text("")
    msg_dir = prefix / "share/hc_test_msgs/msg"
    msg_dir.mkdir(parents=True)
    top = "# a comment naming a type: std_msgs/Bool is not a field\nstd_msgs/Header header\n" \
          "Inner[] inners  # same-package type\nInner[<=3] bounded\nstring<=8 label\n" \
          "uint8 KIND=1\n"
    inner = "float64 x\n"
    (msg_dir / "Top.msg").write_text(top)
    (msg_dir / "Inner.msg").write_text(inner)
    (msg_dir / "Broken.msg").write_text("hc_test_msgs/Missing missing\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", os.pathsep.join([str(prefix), sys.prefix]))
    header = msg_file("std_msgs/msg/Header").read_text()
    time_text = msg_file("builtin_interfaces/msg/Time").read_text()
    expected = (top + DELIMITER + "MSG: hc_test_msgs/Inner\n" + inner
                + DELIMITER + "MSG: std_msgs/Header\n" + header
                + DELIMITER + "MSG: builtin_interfaces/Time\n" + time_text)
    assert message_definition("hc_test_msgs/msg/Top") == expected
    assert type_hash("hc_test_msgs/msg/Top") == ""  # no .json installed
    with pytest.raises(BagError, match=r"'hc_test_msgs/msg/Broken'.*hc_test_msgs/msg/Missing"):
        message_definition("hc_test_msgs/msg/Broken")


def test_type_hash_is_rihs01_from_the_installed_description() -> None:
    value = type_hash("sensor_msgs/msg/Range")
    assert value.startswith("RIHS01_") and len(value) == len("RIHS01_") + 64
    description = yaml.safe_load(msg_file("sensor_msgs/msg/Range").with_suffix(".json").read_text())
    assert value in {h["hash_string"] for h in description["type_hashes"]}
    assert type_hash("sensor_msgs/msg/Range") != type_hash("sensor_msgs/msg/Imu")


def test_mcap_records_follow_the_ros2_profile(written: tuple[Path, list]) -> None:
    directory, _ = written
    qos_by_topic = {topic: qos for topic, _, qos, *_ in TOPICS}
    with open(directory / "flight_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
    assert header.profile == "ros2"
    assert header.library.startswith("saccadic_hovercraft")
    assert summary is not None and summary.statistics is not None
    assert summary.chunk_indexes and all(c.message_index_length > 0 for c in summary.chunk_indexes)
    assert {s.name for s in summary.schemas.values()} == {t for _, t, *_ in TOPICS}
    assert len(summary.schemas) == len(TOPICS)
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        assert schema.data.decode() == message_definition(schema.name)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        qos_text = channel.metadata["offered_qos_profiles"]
        assert isinstance(qos_text, str)
        profiles = yaml.safe_load(qos_text)
        assert isinstance(profiles, list) and len(profiles) == 1
        assert set(profiles[0]) == QOS_KEYS
        spec = qos_by_topic[channel.topic]
        assert profiles[0]["reliability"] == spec.reliability
        assert profiles[0]["durability"] == spec.durability
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
    rosbag2 = [m for m in metadata if m.name == "rosbag2"]
    assert len(rosbag2) == 1
    document = yaml.safe_load((directory / "metadata.yaml").read_text())
    serialized = yaml.safe_load(rosbag2[0].metadata["serialized_metadata"])
    assert serialized == document["rosbag2_bagfile_information"]


def test_rosbags_sees_the_offered_qos(written: tuple[Path, list]) -> None:
    directory, _ = written
    with AnyReader([directory]) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert qos["/walls"].durability == QosDurability.TRANSIENT_LOCAL
    assert qos["/walls"].depth == 1
    assert qos["/clock"].reliability == QosReliability.BEST_EFFORT
    assert qos["/eye/range"].reliability == QosReliability.RELIABLE
    assert qos["/eye/range"].durability == QosDurability.VOLATILE


# --------------------------------------------------------------------------------------------
# metadata.yaml


def test_metadata_yaml_has_every_version_9_field(written: tuple[Path, list]) -> None:
    directory, _ = written
    text = (directory / "metadata.yaml").read_text()
    info = yaml.safe_load(text)["rosbag2_bagfile_information"]
    assert set(info) == V9_KEYS
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["custom_data"] is None and "custom_data: ~" in text
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["relative_file_paths"] == ["flight_0.mcap"]
    assert len(info["files"]) == 1 and set(info["files"][0]) == FILE_KEYS
    assert info["files"][0]["path"] == "flight_0.mcap"
    assert info["files"][0]["starting_time"] == info["starting_time"]
    assert info["files"][0]["duration"] == info["duration"]
    qos_by_topic = {topic: qos for topic, _, qos, *_ in TOPICS}
    for entry in info["topics_with_message_count"]:
        assert set(entry) == {"topic_metadata", "message_count"}
        meta = entry["topic_metadata"]
        assert set(meta) == TOPIC_METADATA_KEYS
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == type_hash(meta["type"])
        profiles = meta["offered_qos_profiles"]
        assert isinstance(profiles, list) and len(profiles) == 1 and set(profiles[0]) == QOS_KEYS
        spec = qos_by_topic[meta["name"]]
        assert (profiles[0]["reliability"], profiles[0]["durability"]) == (
            spec.reliability, spec.durability)
        assert profiles[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert compute_metadata(directory) == yaml.safe_load(text)


@pytest.mark.parametrize("reliability", ["reliable", "best_effort"])
@pytest.mark.parametrize("durability", ["volatile", "transient_local"])
@pytest.mark.parametrize("history,depth", [("keep_last", 1), ("keep_last", 10), ("keep_all", 0)])
def test_qos_yaml_round_trip(reliability: str, durability: str, history: str, depth: int) -> None:
    spec = QosSpec(reliability=reliability, durability=durability, history=history, depth=depth)
    text = spec.to_yaml()
    assert text.startswith("- history: ")
    assert QosSpec.from_yaml(text) == spec
    assert yaml.safe_load(text)[0]["reliability"] == reliability


def test_qos_from_yaml_reads_version_8_integers_and_empty() -> None:
    v8 = ("- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n"
          "  deadline: {sec: 0, nsec: 0}\n  lifespan: {sec: 0, nsec: 0}\n  liveliness: 1\n"
          "  liveliness_lease_duration: {sec: 0, nsec: 0}\n"
          "  avoid_ros_namespace_conventions: false")
    assert QosSpec.from_yaml(v8) == QosSpec("best_effort", "transient_local", "keep_last", 5)
    assert QosSpec.from_yaml("") == QosSpec()


@pytest.mark.parametrize("kwargs,match", [
    ({"reliability": "sometimes"}, "sometimes"),
    ({"durability": "forever"}, "forever"),
    ({"history": "keep_some"}, "keep_some"),
    ({"depth": -1}, "-1"),
])
def test_qos_rejects_bad_values(kwargs: dict, match: str) -> None:
    with pytest.raises(BagError, match=match):
        QosSpec(**kwargs)


# --------------------------------------------------------------------------------------------
# Closing


def test_finish_is_idempotent(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "b")
    writer.add_topic("/flag", "std_msgs/msg/Bool")
    writer.write("/flag", Bool(data=True), 5)
    first = writer.finish()
    mcap_bytes = writer.path.read_bytes()
    assert writer.finish() == first == tmp_path / "b"
    assert writer.path.read_bytes() == mcap_bytes
    with pytest.raises(BagError, match="already finished"):
        writer.write("/flag", Bool(data=False), 6)
    assert BagReader(first).message_count == 1


def test_context_manager_closes_on_exception(tmp_path: Path) -> None:
    directory = tmp_path / "crash"
    with pytest.raises(RuntimeError, match="controller diverged"), BagWriter(directory) as writer:
        writer.add_topic("/heading_error", "std_msgs/msg/Float64")
        for i in range(3):
            writer.write("/heading_error", Float64(data=0.5 * i), T0 + i * MS)
        raise RuntimeError("controller diverged")
    assert (directory / "metadata.yaml").is_file()
    reader = BagReader(directory)
    assert reader.message_count == 3
    assert [m.data for _, _, m in reader.messages()] == [0.0, 0.5, 1.0]
    with AnyReader([directory]) as any_reader:
        assert len(list(any_reader.messages())) == 3


def test_empty_bag_is_valid(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "empty") as writer:
        writer.add_topic("/flag", "std_msgs/msg/Bool")
    reader = BagReader(tmp_path / "empty")
    assert reader.message_count == 0 and reader.topics["/flag"].count == 0
    with AnyReader([tmp_path / "empty"]) as any_reader:
        assert list(any_reader.messages()) == []


def test_existing_bag_directory_needs_overwrite(tmp_path: Path) -> None:
    directory = tmp_path / "run"
    with BagWriter(directory) as writer:
        writer.add_topic("/flag", "std_msgs/msg/Bool")
        writer.write("/flag", Bool(data=True), 1)
    with pytest.raises(BagError, match=f"{directory}.*not empty"):
        BagWriter(directory)
    with BagWriter(directory, overwrite=True) as writer:
        writer.add_topic("/flag", "std_msgs/msg/Bool")
    assert BagReader(directory).message_count == 0
    (directory / "notes.txt").write_text("keep me")
    with pytest.raises(BagError, match=r"notes\.txt"):
        BagWriter(directory, overwrite=True)
    assert (directory / "notes.txt").read_text() == "keep me"


# --------------------------------------------------------------------------------------------
# Repair


def write_many(directory: Path, n: int, chunk_size: int) -> None:
    with BagWriter(directory, chunk_size=chunk_size) as writer:
        writer.add_topic("/imu", "sensor_msgs/msg/Imu", QosSpec(reliability="best_effort"))
        writer.add_topic("/eye/range", "sensor_msgs/msg/Range")
        for i in range(n):
            writer.write("/imu", make_imu(i), T0 + 2 * i * MS)
            if i % 3 == 0:
                writer.write("/eye/range", make_range(i), T0 + (2 * i + 1) * MS)


def messages_in_complete_chunks(mcap_file: Path, cut: int) -> int:
    """Messages of the chunks that end at or before byte ``cut``, counted from the message
    index records of the intact file."""
    total = 0
    with open(mcap_file, "rb") as stream:
        summary = make_reader(stream).get_summary()
        assert summary is not None
        for chunk in summary.chunk_indexes:
            if chunk.chunk_start_offset + chunk.chunk_length > cut:
                continue
            for offset in chunk.message_index_offsets.values():
                stream.seek(offset + 1 + 8)  # opcode, record length
                total += len(MessageIndex.read(ReadDataStream(stream)).records)
    return total


def rosbags_messages(path: Path) -> list[tuple[str, int, bytes]]:
    with AnyReader([path]) as reader:
        out = []
        for connection, timestamp, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)  # every message decodes
            out.append((connection.topic, timestamp, bytes(raw)))
    return out


@pytest.fixture(scope="module")
def intact_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("intact") / "long"
    write_many(directory, 600, chunk_size=4096)
    return directory


def cut_copy(intact: Path, target: Path, cut: int) -> Path:
    """A copy of the bag as a killed writer leaves it: .mcap cut at ``cut``, no metadata.yaml."""
    shutil.copytree(intact, target)
    (target / "metadata.yaml").unlink()
    mcap_file = target / "long_0.mcap"
    with open(mcap_file, "r+b") as stream:
        stream.truncate(cut)
    return mcap_file


@pytest.mark.parametrize("where", ["13%", "50%", "80%", "summary"])
def test_repair_recovers_every_complete_chunk(
    intact_bag: Path, tmp_path: Path, where: str
) -> None:
    original = intact_bag / "long_0.mcap"
    size = original.stat().st_size
    with open(original, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    assert len(summary.chunk_indexes) > 20  # small chunks
    total = summary.statistics.message_count
    # "summary": killed while finish() writes the summary, after the last chunk.
    cut = size - 60 if where == "summary" else size * int(where[:-1]) // 100
    expected = messages_in_complete_chunks(original, cut)
    assert 0 < expected <= total
    assert (expected == total) == (where == "summary")

    directory = tmp_path / "long"
    cut_copy(intact_bag, directory, cut)
    with pytest.raises(BagError, match=r"long_0\.mcap: truncated: no summary \(run `hovercraft "
                                       r"bag repair`\)"):
        BagReader(directory)

    assert repair(directory) == directory
    reader = BagReader(directory)
    assert reader.message_count == expected
    assert (directory / "long_0.mcap.truncated").stat().st_size == cut
    recovered = rosbags_messages(directory)
    assert len(recovered) == expected
    assert recovered == rosbags_messages(intact_bag)[:expected]
    info = yaml.safe_load((directory / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == expected
    assert set(info) == V9_KEYS
    assert {t: i.qos for t, i in reader.topics.items()} == {
        "/imu": QosSpec(reliability="best_effort"), "/eye/range": QosSpec()}
    assert repair(directory) == directory  # already intact: nothing changes
    assert BagReader(directory).message_count == expected


def test_repair_at_a_chunk_boundary_keeps_that_chunk(intact_bag: Path, tmp_path: Path) -> None:
    original = intact_bag / "long_0.mcap"
    with open(original, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    chunk = summary.chunk_indexes[4]
    cut = chunk.chunk_start_offset + chunk.chunk_length
    expected = messages_in_complete_chunks(original, cut)
    mcap_file = cut_copy(intact_bag, tmp_path / "long", cut)
    repair(mcap_file)
    assert BagReader(tmp_path / "long").message_count == expected


def test_repair_after_sigkill(tmp_path: Path) -> None:
    """A writer process killed with SIGKILL mid-flight leaves a bag that repair recovers."""
    directory = tmp_path / "killed"
    cdr = serialize_message(make_imu(1))
    script = textwrap.dedent(f"""
        import time
        from hovercraft_sim.bag import BagWriter
        writer = BagWriter({str(directory)!r}, chunk_size=2048)
        writer.add_topic("/imu", "sensor_msgs/msg/Imu")
        i = 0
        while True:
            i += 1
            writer.write("/imu", {cdr!r}, i)
            if i % 50 == 0:
                time.sleep(0.001)
    """)
    root = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get(
        "PYTHONPATH")])))
    process = subprocess.Popen([sys.executable, "-c", script], env=env)
    try:
        mcap_file = directory / "killed_0.mcap"
        deadline = time.monotonic() + 60
        while not (mcap_file.exists() and mcap_file.stat().st_size > 50_000):
            assert process.poll() is None, "writer exited early"
            assert time.monotonic() < deadline, "writer too slow"
            time.sleep(0.02)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    with pytest.raises(BagError, match="truncated"):
        BagReader(directory)
    repair(directory)
    reader = BagReader(directory)
    times = [t for _, t, *_ in reader.raw_messages()]
    assert len(times) > 100
    assert times == list(range(1, len(times) + 1))  # a gap-free prefix of what was written
    assert len(rosbags_messages(directory)) == len(times)


def test_repair_with_nothing_recoverable_names_the_file(intact_bag: Path, tmp_path: Path) -> None:
    mcap_file = cut_copy(intact_bag, tmp_path / "long", 300)
    with pytest.raises(BagError, match=f"{mcap_file}: nothing recoverable"):
        repair(tmp_path / "long")
    assert mcap_file.stat().st_size == 300  # left as it was


# --------------------------------------------------------------------------------------------
# Bad input


def test_reader_rejects_a_file_that_is_not_mcap(tmp_path: Path) -> None:
    path = tmp_path / "notes_0.mcap"
    path.write_bytes(b"this is a text file, not a recording\n" * 4)
    with pytest.raises(BagError, match=f"{path}: not an MCAP file"):
        BagReader(path)
    with pytest.raises(BagError, match=f"{path}: not an MCAP file"):
        BagReader(tmp_path)
    with pytest.raises(BagError, match=f"{path}: not an MCAP file"):
        repair(path)


def test_empty_mcap_file_is_reported(tmp_path: Path) -> None:
    (tmp_path / "b").mkdir()
    path = tmp_path / "b" / "b_0.mcap"
    path.write_bytes(b"")
    with pytest.raises(BagError, match=f"{path}: empty file"):
        BagReader(tmp_path / "b")
    with pytest.raises(BagError, match=f"{path}: empty file"):
        repair(tmp_path / "b")


def test_reader_rejects_a_directory_without_bag_files(tmp_path: Path) -> None:
    (tmp_path / "readme.txt").write_text("no bag here")
    with pytest.raises(BagError, match=f"{tmp_path}: not a bag directory"):
        BagReader(tmp_path)
    with pytest.raises(BagError, match=f"bag not found: {tmp_path / 'missing'}"):
        BagReader(tmp_path / "missing")


def test_writer_rejects_an_unwritable_directory(tmp_path: Path) -> None:
    if os.geteuid() == 0:  # root writes through chmod 0o500; a path under a file fails for all
        (tmp_path / "afile").write_text("")
        target = tmp_path / "afile" / "bag"
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        target = locked / "bag"
    try:
        with pytest.raises(BagError, match=f"cannot create bag directory {target}"):
            BagWriter(target)
    finally:
        if (tmp_path / "locked").exists():
            (tmp_path / "locked").chmod(0o700)


def test_writer_rejects_log_time_going_backwards(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as writer:
        writer.add_topic("/flag", "std_msgs/msg/Bool")
        writer.add_topic("/heading_error", "std_msgs/msg/Float64")
        writer.write("/flag", Bool(data=True), T0)
        writer.write("/heading_error", Float64(data=1.0), T0)  # equal is fine
        with pytest.raises(BagError, match=f"'/heading_error'.*{T0 - 1}.*before.*{T0}"):
            writer.write("/heading_error", Float64(data=1.0), T0 - 1)
        with pytest.raises(BagError, match=r"'/flag'.*log_time_ns must be in.*got 0"):
            writer.write("/flag", Bool(), 0)
        with pytest.raises(BagError, match=r"integer nanoseconds.*1\.5"):
            writer.write("/flag", Bool(), 1.5)
    assert BagReader(tmp_path / "b").message_count == 2


def test_writer_rejects_unknown_topics_and_types(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as writer:
        with pytest.raises(BagError, match="foo_msgs/msg/Bar"):
            writer.add_topic("/bar", "foo_msgs/msg/Bar")
        with pytest.raises(BagError, match=r"'/nowhere'.*add_topic"):
            writer.write("/nowhere", Bool(), 1)
        writer.add_topic("/flag", "std_msgs/msg/Bool")
        with pytest.raises(BagError, match="'/flag' carries std_msgs/msg/Bool, got Float64"):
            writer.write("/flag", Float64(), 1)
        with pytest.raises(BagError, match="'/flag' already added as std_msgs/msg/Bool"):
            writer.add_topic("/flag", "std_msgs/msg/Float64")
        with pytest.raises(BagError, match=r"must start with '/'.*'flag'"):
            writer.add_topic("flag", "std_msgs/msg/Bool")
        with pytest.raises(BagError, match=r"'/flag'.*2 bytes"):
            writer.write("/flag", b"\x00\x01", 1)
    with pytest.raises(BagError, match="foo_msgs/msg/Bar"):
        message_definition("foo_msgs/msg/Bar")
    with pytest.raises(BagError, match="'sensor_msgs/msg/NoSuchType'"):
        message_definition("sensor_msgs/msg/NoSuchType")
    with pytest.raises(BagError, match="'not a type'"):
        message_definition("not a type")
    with pytest.raises(BagError, match=r"compression.*'brotli'"):
        BagWriter(tmp_path / "c", compression="brotli")


def test_reader_reports_cdr_that_does_not_match_its_type(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as writer:
        writer.add_topic("/imu", "sensor_msgs/msg/Imu")
        writer.write("/imu", b"\x00\x01\x00\x00\x01\x02", 5)
        assert writer.last_log_time_ns == 5
    with pytest.raises(BagError, match=r"'/imu' at log time 5 ns: 6 bytes.*sensor_msgs/msg/Imu"):
        list(BagReader(tmp_path / "b").messages())


def test_reader_rejects_unknown_message_type_when_deserializing(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("foo_msgs/msg/Bar", "ros2msg", b"int32 x\n")
        channel = writer.register_channel("/bar", "cdr", schema)
        writer.add_message(channel, log_time=10, data=b"\x00\x01\x00\x00\x07\x00\x00\x00",
                           publish_time=10)
        writer.finish()
    reader = BagReader(path)
    assert reader.topics["/bar"].msg_type == "foo_msgs/msg/Bar"
    assert [cdr for *_, cdr in reader.raw_messages()] == [b"\x00\x01\x00\x00\x07\x00\x00\x00"]
    with pytest.raises(BagError, match=f"{path}: topic '/bar'.*'foo_msgs/msg/Bar'"):
        list(reader.messages())
    with pytest.raises(BagError, match=f"{path}: no topic '/baz'"):
        list(reader.raw_messages(["/baz"]))
