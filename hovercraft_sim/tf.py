"""Transforms of the hovercraft: ``world`` -> ``base_link`` and ``base_link`` -> ``facet_*``.

Frames (REP 103): ``world`` is the simulated world's fixed frame (x east, y north, z up),
the frame of the walls and of ``ground_truth/odom``; ``base_link`` is the hull (x forward,
y left); ``facet_<name>`` is a frame at the eye (the centre of the hull, where the
simulator casts its rays) whose x axis is the facet's optical axis, at the facet's azimuth
from ``base_link``'s x axis, as the Range messages' ``frame_id`` names it.  REP 105's
``map`` -> ``odom`` -> ``base_link`` chain is for a craft that estimates its own pose; this
one is the simulator's ground truth, which Gazebo and stage call ``world`` too (a real craft
with an odometry estimator would publish ``odom`` -> ``base_link`` beside it).

``tf2_msgs`` is not among the ROS 2 wheels on PyPI, so the graph publishes
geometry_msgs/msg/TransformStamped (which Foxglove reads as transforms): one per tick on
``ground_truth/transform`` and the 8 static ones, latched, on ``facet_transforms``.  Bags
and the live view carry the standard ``/tf`` and ``/tf_static`` topics of type
tf2_msgs/msg/TFMessage, encoded here (:func:`tf_message_cdr`) with the schema of
:data:`hovercraft_sim.bag.schema.FALLBACK_DEFINITIONS`: that is what ``ros2 bag play``, tf2 and
RViz users replay, and what Foxglove's 3D panel reads from a bag.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from geometry_msgs.msg import TransformStamped

from hovercraft_autopilot.conventions import FACET_TRANSFORMS, TRANSFORM
from hovercraft_autopilot.facets import FACET_AZIMUTHS, FACET_NAMES
from hovercraft_autopilot.messages import BASE_FRAME, WORLD_FRAME, to_time

TF_TYPE = "tf2_msgs/msg/TFMessage"
#: live topic (relative, TransformStamped) -> bag / live-view topic (global, TFMessage)
TF_TOPICS = {TRANSFORM: "/tf", FACET_TRANSFORMS: "/tf_static"}
#: CDR encapsulation header: little-endian plain CDR
_CDR_LE = b"\x00\x01\x00\x00"


def facet_frame(name: str) -> str:
    """The frame of a facet (``facet_left_30``), as its Range messages name it."""
    return f"facet_{name}"


def transform_msg(ns: int, parent: str, child: str, x: float, y: float,
                  yaw: float) -> TransformStamped:
    """A planar transform: ``child`` at (x, y) [m] in ``parent``, rotated by ``yaw`` [rad]
    about z (REP 103), stamped ``ns`` [ns]."""
    m = TransformStamped()
    m.header.stamp = to_time(ns)
    m.header.frame_id = parent
    m.child_frame_id = child
    m.transform.translation.x = float(x)
    m.transform.translation.y = float(y)
    m.transform.rotation.z = math.sin(0.5 * yaw)
    m.transform.rotation.w = math.cos(0.5 * yaw)
    return m


def base_link_msg(ns: int, x: float, y: float, psi: float) -> TransformStamped:
    """``world`` -> ``base_link`` at the craft's pose (x, y [m], heading psi [rad])."""
    return transform_msg(ns, WORLD_FRAME, BASE_FRAME, x, y, psi)


def facet_msgs(ns: int) -> list[TransformStamped]:
    """The 8 static ``base_link`` -> ``facet_*`` transforms (eye at the hull's centre)."""
    return [transform_msg(ns, BASE_FRAME, facet_frame(n), 0.0, 0.0, az)
            for n, az in zip(FACET_NAMES, FACET_AZIMUTHS, strict=True)]


# --- CDR of tf2_msgs/msg/TFMessage ---------------------------------------------------------

class _Cdr:
    """Little-endian CDR (XCDR1, as Fast DDS writes ROS 2 messages): alignment relative to
    the start of the payload, after the 4-byte encapsulation header."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def _align(self, n: int) -> None:
        self.buf += b"\x00" * (-len(self.buf) % n)

    def u32(self, value: int) -> None:
        self._align(4)
        self.buf += struct.pack("<I", value)

    def i32(self, value: int) -> None:
        self._align(4)
        self.buf += struct.pack("<i", value)

    def string(self, text: str) -> None:
        data = text.encode("utf-8") + b"\x00"
        self.u32(len(data))
        self.buf += data

    def f64(self, *values: float) -> None:
        self._align(8)
        self.buf += struct.pack(f"<{len(values)}d", *values)


def tf_message_cdr(transforms: Sequence[TransformStamped]) -> bytes:
    """The CDR serialization of a tf2_msgs/msg/TFMessage holding ``transforms`` (byte for
    byte what rclpy's serialize_message gives where tf2_msgs is installed)."""
    out = _Cdr()
    out.u32(len(transforms))
    for m in transforms:
        out.i32(m.header.stamp.sec)
        out.u32(m.header.stamp.nanosec)
        out.string(m.header.frame_id)
        out.string(m.child_frame_id)
        t, q = m.transform.translation, m.transform.rotation
        out.f64(t.x, t.y, t.z)
        out.f64(q.x, q.y, q.z, q.w)
    return _CDR_LE + bytes(out.buf)


class _CdrReader:
    """Reads what :class:`_Cdr` writes."""

    def __init__(self, data: bytes) -> None:
        if data[:2] not in (b"\x00\x01", b"\x00\x00"):
            raise ValueError(f"not little-endian plain CDR (header {data[:4].hex()})")
        self.buf = memoryview(data)[4:]
        self.pos = 0

    def _take(self, fmt: str, align: int) -> tuple:
        self.pos += -self.pos % align
        size = struct.calcsize(fmt)
        if self.pos + size > len(self.buf):
            raise ValueError(f"CDR ends at byte {len(self.buf)}, reading {size} at {self.pos}")
        values = struct.unpack_from(fmt, self.buf, self.pos)
        self.pos += size
        return values

    def string(self) -> str:
        (n,) = self._take("<I", 4)
        (raw,) = self._take(f"{n}s", 1)
        return bytes(raw[:-1]).decode("utf-8")


@dataclass
class TFMessage:
    """tf2_msgs/msg/TFMessage where the tf2_msgs Python package is not installed: what
    :class:`hovercraft_sim.bag.reader.BagReader` yields for ``/tf`` and ``/tf_static``."""

    transforms: list[TransformStamped] = field(default_factory=list)

    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]:
        """Field names and types, as rclpy's message classes give them."""
        return {"transforms": "sequence<geometry_msgs/TransformStamped>"}


def tf_message_from_cdr(data: bytes) -> TFMessage:
    """Decode the CDR of a tf2_msgs/msg/TFMessage (ValueError when it is not one)."""
    r = _CdrReader(data)
    (count,) = r._take("<I", 4)
    out = TFMessage()
    for _ in range(count):
        sec, nanosec = r._take("<iI", 4)
        frame, child = r.string(), r.string()
        tx, ty, tz = r._take("<3d", 8)
        qx, qy, qz, qw = r._take("<4d", 8)
        m = TransformStamped()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        m.header.frame_id, m.child_frame_id = frame, child
        t, q = m.transform.translation, m.transform.rotation
        t.x, t.y, t.z = tx, ty, tz
        q.x, q.y, q.z, q.w = qx, qy, qz, qw
        out.transforms.append(m)
    return out


class StaticTransforms:
    """What ``/tf_static`` holds: every static transform seen, one per child frame; each
    new one gives a TFMessage with all of them (``/tf_static`` is latched with depth 1, so
    the last message must carry every frame)."""

    def __init__(self) -> None:
        self._by_child: dict[str, TransformStamped] = {}

    def add(self, transforms: Iterable[TransformStamped]) -> bytes:
        """Add ``transforms``; returns the CDR of the TFMessage with all of them."""
        for m in transforms:
            self._by_child[m.child_frame_id] = m
        return tf_message_cdr(list(self._by_child.values()))
