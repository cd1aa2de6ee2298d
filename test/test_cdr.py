"""Canonical CDR and byte-reproducible bags.

The oracle for the padding is rosbags' own CDR serializer (an independent implementation
that zero-fills), and rclpy's decoding checks that nothing but padding changed.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from fuzzing import fuzz_settings
from geometry_msgs.msg import Point, Vector3Stamped, WrenchStamped
from hypothesis import given
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Bool, ColorRGBA, Float64, Header, String
from visualization_msgs.msg import Marker, MarkerArray

from hovercraft_sim.bag import BagReader, BagWriter
from hovercraft_sim.bag.cdr import canonical
from hovercraft_sim.data.recording import write_flight_bag
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import StartPose, load_world

TYPESTORE = get_typestore(Stores.ROS2_JAZZY if hasattr(Stores, "ROS2_JAZZY") else Stores.LATEST)
floats = st.floats(allow_nan=False, width=64)
frames = st.text(st.characters(codec="ascii", exclude_characters="\0"), max_size=13)
stamps = st.builds(Time, sec=st.integers(0, 2**31 - 1), nanosec=st.integers(0, 999_999_999))
headers = st.builds(Header, stamp=stamps, frame_id=frames)


def _wrench(h: Header, fx: float, tz: float) -> WrenchStamped:
    m = WrenchStamped(header=h)
    m.wrench.force.x, m.wrench.torque.z = fx, tz
    return m


def _imu(h: Header, r: float) -> Imu:
    m = Imu(header=h)
    m.angular_velocity.z = r
    return m


def _range(h: Header, value: float, kind: int) -> Range:
    return Range(header=h, radiation_type=kind, field_of_view=0.1, min_range=0.0,
                 max_range=1.0, range=value)


def _odom(h: Header, child: str, x: float) -> Odometry:
    m = Odometry(header=h, child_frame_id=child)
    m.pose.pose.position.x = x
    return m


def _markers(h: Header, ns: str, points: list[float]) -> MarkerArray:
    marker = Marker(header=h, ns=ns, id=3, type=Marker.LINE_STRIP,
                    points=[Point(x=p, y=-p) for p in points],
                    colors=[ColorRGBA(r=0.5)] * len(points), text=ns)
    return MarkerArray(markers=[marker, Marker(header=h)])


MESSAGES = st.one_of(
    st.builds(_wrench, headers, floats, floats),
    st.builds(_imu, headers, floats),
    st.builds(_range, headers, floats, st.integers(0, 255)),
    st.builds(_odom, headers, frames, floats),
    st.builds(Vector3Stamped, header=headers),
    st.builds(Bool, data=st.booleans()),
    st.builds(String, data=frames),
    st.builds(Float64, data=floats),
    st.builds(_markers, headers, frames, st.lists(floats, max_size=4)),
)


def type_name(msg: object) -> str:
    module = type(msg).__module__.split(".")[0]
    return f"{module}/msg/{type(msg).__name__}"


@fuzz_settings(200)
@given(msg=MESSAGES)
def test_canonical_cdr_zeroes_the_padding_and_changes_nothing_else(msg: object) -> None:
    raw = serialize_message(msg)
    out = canonical(raw, type(msg))
    assert len(out) == len(raw)
    assert deserialize_message(out, type(msg)) == deserialize_message(raw, type(msg))
    name = type_name(msg)
    independent = bytes(TYPESTORE.serialize_cdr(TYPESTORE.deserialize_cdr(raw, name), name))
    assert out[:len(independent)] == independent
    assert out[len(independent):] == bytes(len(out) - len(independent))
    assert canonical(out, type(msg)) == out


def test_the_writer_zeroes_the_padding_of_raw_cdr_too(tmp_path: Path) -> None:
    msg = WrenchStamped(header=Header(frame_id="base_link"))
    raw = bytearray(serialize_message(msg))
    raw[4 + 8 + 4 + 10:4 + 8 + 4 + 12] = b"\xde\xad"       # the gap before the doubles
    with BagWriter(tmp_path / "bag") as bag:
        bag.add_topic("/cmd", "geometry_msgs/msg/WrenchStamped")
        bag.write("/cmd", bytes(raw), 1)
    ((_, _, _, data),) = BagReader(tmp_path / "bag").raw_messages()
    assert data == canonical(bytes(raw), WrenchStamped) != bytes(raw)
    assert data[26:28] == b"\0\0"


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_same_flight_with_the_same_seed_writes_the_same_bytes(tmp_path: Path) -> None:
    world = load_world("s_turn")
    start = StartPose(0.5, 0.35, math.radians(45.0), world.corridor_axis)
    hashes = []
    for run in ("a", "b"):
        result = fly(world, start, seed=7, duration=3.0)
        bag = write_flight_bag(result, world, tmp_path / run / "flight")
        hashes.append({p.name: sha256(p) for p in sorted(bag.iterdir())})
    assert hashes[0] == hashes[1]
    assert len(hashes[0]) == 2          # the .mcap and metadata.yaml


@pytest.mark.parametrize("bad", [b"", b"\x00\x01", b"\x07\x07\x00\x00", b"\x00\x01\x00\x00\x05"],
                         ids=["empty", "no-header", "not-cdr", "cut"])
def test_bytes_that_do_not_fit_the_type_are_refused(bad: bytes) -> None:
    from hovercraft_sim.bag import BagError

    with pytest.raises(BagError, match="CDR: Odometry"):
        canonical(bad, Odometry)
