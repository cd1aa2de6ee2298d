"""tf2_msgs/msg/TFMessage in CDR, without the tf2_msgs package (not among the ROS 2 wheels on
PyPI): the encoder the recorder and the live view use for ``/tf`` and ``/tf_static``, and the
decoder :class:`~hovercraft_sim.bag.reader.BagReader` uses for them.  Byte for byte what
rclpy's serialize_message gives where tf2_msgs is installed (``test/test_tf.py``); the schema
is :data:`hovercraft_sim.bag.schema.FALLBACK_DEFINITIONS`'s.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

from geometry_msgs.msg import TransformStamped

TF_TYPE = "tf2_msgs/msg/TFMessage"
#: CDR encapsulation header: little-endian plain CDR
_CDR_LE = b"\x00\x01\x00\x00"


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


def tf_message_cdr_of_transform(data: bytes) -> bytes:
    """The CDR of a TFMessage holding the one geometry_msgs/msg/TransformStamped whose CDR
    is ``data``, re-encoded field by field (the doubles' padding differs, the sequence's
    count coming first), without building the message: what the recorder and the live view
    do at every tick for ``/tf``.  Equals ``tf_message_cdr([deserialize(data)])``; ValueError
    when ``data`` is not a TransformStamped."""
    r = _CdrReader(data)
    sec, nanosec = r._take("<iI", 4)
    frame, child = r.string(), r.string()
    values = r._take("<7d", 8)
    out = _Cdr()
    out.u32(1)
    out.i32(sec)
    out.u32(nanosec)
    out.string(frame)
    out.string(child)
    out.f64(*values)
    return _CDR_LE + bytes(out.buf)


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
