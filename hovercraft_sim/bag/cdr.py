"""CDR of message objects: rclpy's (de)serialisation, and canonical bytes.

:func:`rclpy_serialization` imports ``rclpy.serialization`` on first use (the bytes paths of
the bag package work without rclpy).

Canonical CDR: the same message always serialises to the same bytes.

rclpy (through Fast CDR) skips the alignment gaps of a CDR stream without writing them, so
the padding before an 8-byte field that follows a string, and the trailing padding of a
message, hold whatever the process's memory held: two flights with the same seed wrote
different bags, and process memory ended up in the files.  :func:`canonical` walks the
serialised bytes of a message type (from the type's rosidl introspection: ``SLOT_TYPES``)
and returns them with every padding byte zeroed; every other byte is kept as it is, so
rclpy (and any CDR reader) decodes the same message from them.

Plain CDR (XCDR1, the ROS 2 default): a 4-byte encapsulation header, then each primitive
aligned to its size (at most 8) relative to the byte after the header; strings and
sequences are a uint32 count followed by the elements (strings with their NUL).
"""

from __future__ import annotations

import functools
import importlib
import struct
from collections.abc import Callable
from typing import Any

from hovercraft_sim.errors import BagError

_HEADER = 4
#: rosidl basic type name -> size [bytes]
_SIZES = {"boolean": 1, "octet": 1, "char": 1, "uint8": 1, "int8": 1, "int16": 2,
          "uint16": 2, "int32": 4, "uint32": 4, "int64": 8, "uint64": 8, "float": 4,
          "double": 8, "long double": 8, "wchar": 2}

#: a step of the walk: (data, out, position) -> new position
_Step = Callable[[bytes, bytearray, int], int]


def _align(out: bytearray, position: int, size: int) -> int:
    """Zero the gap up to the next multiple of ``size`` (relative to the header's end)."""
    aligned = _HEADER + -(-(position - _HEADER) // size) * size
    if aligned > position:
        out[position:aligned] = bytes(aligned - position)
    return aligned


def _count(data: bytes, out: bytearray, position: int) -> tuple[int, int]:
    position = _align(out, position, 4)
    (n,) = struct.unpack_from("<I" if data[1] & 1 else ">I", data, position)
    return n, position + 4


def _basic(size: int) -> _Step:
    def step(data: bytes, out: bytearray, position: int) -> int:
        return _align(out, position, size) + size
    return step


def _basic_run(size: int, n: int) -> _Step:
    def step(data: bytes, out: bytearray, position: int) -> int:
        return _align(out, position, size) + size * n
    return step


def _string(data: bytes, out: bytearray, position: int) -> int:
    n, position = _count(data, out, position)
    return position + n


def _wstring(data: bytes, out: bytearray, position: int) -> int:
    n, position = _count(data, out, position)
    return position + 4 * n


def _repeat(element: _Step, n: int) -> _Step:
    def step(data: bytes, out: bytearray, position: int) -> int:
        for _ in range(n):
            position = element(data, out, position)
        return position
    return step


def _sequence(element: _Step, size: int | None) -> _Step:
    def step(data: bytes, out: bytearray, position: int) -> int:
        n, position = _count(data, out, position)
        if size is not None:
            return _align(out, position, size) + size * n if n else position
        for _ in range(n):
            position = element(data, out, position)
        return position
    return step


def _type_step(slot: Any) -> tuple[_Step, int | None]:
    """The walk of one rosidl type, and its size if it is a basic type (else None)."""
    from rosidl_parser import definition as d

    if isinstance(slot, d.BasicType):
        size = _SIZES[slot.typename]
        return _basic(size), size
    if isinstance(slot, d.AbstractWString):
        return _wstring, None
    if isinstance(slot, d.AbstractString):
        return _string, None
    if isinstance(slot, d.NamespacedType):
        return _message_step(f"{'.'.join(slot.namespaces)}", slot.name), None
    if isinstance(slot, d.Array):
        element, size = _type_step(slot.value_type)
        if size is not None:
            return _basic_run(size, slot.size), None
        return _repeat(element, slot.size), None
    if isinstance(slot, d.AbstractSequence):
        element, size = _type_step(slot.value_type)
        return _sequence(element, size), None
    raise BagError(f"CDR: unsupported field type {type(slot).__name__}")


@functools.cache
def _message_step(module: str, name: str) -> _Step:
    """The walk of the message ``module.name`` (e.g. ``sensor_msgs.msg``, ``Imu``)."""
    cls = getattr(importlib.import_module(module), name)
    steps = [_type_step(slot)[0] for slot in cls.SLOT_TYPES]
    if not steps:           # an empty message is serialised as one uint8
        steps = [_basic(1)]

    def step(data: bytes, out: bytearray, position: int) -> int:
        for s in steps:
            position = s(data, out, position)
        return position
    return step


@functools.cache
def _walk_of(cls: type) -> _Step:
    return _message_step(cls.__module__.rsplit(".", 1)[0] if cls.__module__.count(".") > 1
                         else cls.__module__, cls.__name__)


def canonical(data: bytes, cls: type) -> bytes:
    """``data`` (CDR of a message of class ``cls``) with every padding byte zeroed.

    Raises:
        BagError: ``data`` is shorter than the type's layout says, or not plain CDR.
    """
    if len(data) < _HEADER or data[0] != 0 or data[1] not in (0, 1):
        raise BagError(f"CDR: {cls.__name__}: not a plain CDR stream "
                       f"(encapsulation {data[:2].hex() or 'missing'})")
    out = bytearray(data)
    out[2:4] = b"\0\0"                     # encapsulation options
    try:
        end = _walk_of(cls)(data, out, _HEADER)
    except struct.error as e:
        raise BagError(f"CDR: {cls.__name__}: {len(data)} bytes end inside the message") from e
    if end > len(data):
        raise BagError(f"CDR: {cls.__name__}: {len(data)} bytes end inside the message "
                       f"(needs {end})")
    out[end:] = bytes(len(data) - end)     # trailing padding
    return bytes(out)


@functools.lru_cache(maxsize=1)
def rclpy_serialization() -> Any:
    """The ``rclpy.serialization`` module (``serialize_message``, ``deserialize_message``).

    Raises:
        BagError: rclpy is not installed (with the install hint).
    """
    try:
        from rclpy import serialization
    except ImportError as e:
        raise BagError(
            f"rclpy is needed to (de)serialize message objects: {e} "
            "(pip install ros-jazzy-rclpy ros-jazzy-rmw-fastrtps-cpp)"
        ) from e
    return serialization
