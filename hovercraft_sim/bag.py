"""rosbag2-compatible bag directories in MCAP: writer, reader and repair of cut files.

A bag is a directory ``<name>/`` holding ``<name>_0.mcap`` and ``metadata.yaml`` (rosbag2
metadata version 9, ROS 2 Jazzy).  The files open in ``ros2 bag info/play``
(rosbag2_storage_mcap), in Foxglove and in the pure-Python ``rosbags`` reader:

- header profile ``ros2``; one Schema per message type, encoding ``ros2msg``, whose text is the
  installed ``share/<pkg>/msg/<Type>.msg`` followed by every dependency once, assembled the way
  rosbag2_storage_mcap does it (see :func:`message_definition`);
- one Channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (YAML
  string) and ``topic_type_hash`` (``RIHS01_...`` or empty);
- chunk-level compression (zstd, else lz4, else none), message indexes, chunk indexes,
  statistics and a summary, and a ``rosbag2`` Metadata record with key ``serialized_metadata``.

All times are integer nanoseconds [ns].  ``log_time`` is the receive (recording) time and must
be >= 1 and non-decreasing within a file; ``publish_time`` is the send time.

Message objects are serialized with ``rclpy.serialization.serialize_message`` and read back with
``deserialize_message``; the padding of every CDR stream written is zeroed
(:mod:`hovercraft_sim.cdr`), so that the same flight always writes the same bytes.  rclpy
is imported on first use only, so the bytes paths
(:meth:`BagWriter.write` with CDR bytes, :meth:`BagReader.raw_messages`, :func:`repair`) work
without it.  No ROS graph is started.
"""

from __future__ import annotations

import contextlib
import functools
import heapq
import importlib
import io
import json
import operator
import os
import re
import shutil
import sys
import threading
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.reader import SeekingReader
from mcap.records import Attachment, Message, Metadata, Schema
from mcap.summary import Summary
from mcap.writer import CompressionType, Writer

from hovercraft_sim.bag_integrity import (
    PARSE_ERRORS,
    DamagedChunk,
    check_summary_crc,
    damaged_chunks,
    iter_messages,
    scan,
)
from hovercraft_sim.cdr import canonical as canonical_cdr
from hovercraft_sim.errors import BagError

__all__ = [
    "BagError",
    "BagReader",
    "BagWriter",
    "QosSpec",
    "TopicInfo",
    "compute_metadata",
    "message_definition",
    "repair",
    "type_hash",
]

METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
STORAGE_IDENTIFIER = "mcap"
METADATA_FILE = "metadata.yaml"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
#: Compression names accepted by :class:`BagWriter`, in order of preference.
COMPRESSIONS = ("zstd", "lz4", "none")

_MAGIC = b"\x89MCAP0\r\n"
_DELIMITER = "=" * 80
# rmw's RMW_DURATION_INFINITE as rosbag2 writes it: {sec: INT64_MAX // 1e9, nsec: ...}.
_INFINITE_SEC = 9223372036
_INFINITE_NSEC = 854775807
_MAX_DEPENDENCY_DEPTH = 50  # rosbag2_storage_mcap's MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH
_MAX_TIME_NS = 2**64 - 1

# Type names: "pkg/msg/Type" or "pkg/Type" (the second is how .msg fields name types).
_TYPE_NAME_RE = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:msg/)?([a-zA-Z][a-zA-Z0-9_]*)$")
# Field types of a .msg text, as rosbag2_storage_mcap matches them ("pkg/Type" in "pkg/Type[] x").
_MSG_FIELD_TYPE_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
# rosbag2's primitive list plus "wstring": rosbag2 would look for a message named "wstring",
# fail and fall back to an IDL schema; a ros2msg schema with a wstring field is still valid.
_PRIMITIVE_TYPES = frozenset(
    (
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string", "wstring",
    )
)

# Metadata version <= 8 stored the QoS policies as rmw enum integers.
_HISTORY_FROM_INT = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY_FROM_INT = {
    0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available",
}
_DURABILITY_FROM_INT = {
    0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available",
}
_LIVELINESS_FROM_INT = {
    0: "system_default", 1: "automatic", 2: "manual_by_node", 3: "manual_by_topic", 4: "unknown",
    5: "best_available",
}


def _library_identifier() -> str:
    try:
        own = version("saccadic_hovercraft")
    except PackageNotFoundError:
        own = "dev"
    try:
        mcap_version = version("mcap")
    except PackageNotFoundError:
        mcap_version = "unknown"
    return f"saccadic_hovercraft/{own} (mcap-python/{mcap_version})"


_LIBRARY = _library_identifier()


# --------------------------------------------------------------------------------------------
# QoS


def _infinite() -> dict[str, int]:
    return {"sec": _INFINITE_SEC, "nsec": _INFINITE_NSEC}


@dataclass(frozen=True)
class QosSpec:
    """The offered QoS of a recorded topic, as far as playback needs it.

    Attributes:
        reliability: ``"reliable"`` or ``"best_effort"``.
        durability: ``"volatile"`` or ``"transient_local"`` (latched topics, e.g. map markers).
        history: ``"keep_last"`` or ``"keep_all"``.
        depth: queue depth [messages], >= 0 (0: unknown, as rosbag2 records graph offers).

    Deadline, lifespan and liveliness lease are infinite and liveliness is automatic, which is
    what rclpy publishers offer by default.
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort"):
            raise BagError(
                f"QoS reliability must be 'reliable' or 'best_effort', got {self.reliability!r}"
            )
        if self.durability not in ("volatile", "transient_local"):
            raise BagError(
                f"QoS durability must be 'volatile' or 'transient_local', got {self.durability!r}"
            )
        if self.history not in ("keep_last", "keep_all"):
            raise BagError(f"QoS history must be 'keep_last' or 'keep_all', got {self.history!r}")
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise BagError(f"QoS depth must be an integer >= 0, got {self.depth!r}")

    def to_profile(self) -> dict[str, Any]:
        """One profile as rosbag2 Jazzy encodes it (metadata version 9, keys in its order)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _infinite(),
            "lifespan": _infinite(),
            "liveliness": "automatic",
            "liveliness_lease_duration": _infinite(),
            "avoid_ros_namespace_conventions": False,
        }

    def to_yaml(self) -> str:
        """The ``offered_qos_profiles`` string: a YAML list holding this one profile."""
        return _dump_yaml([self.to_profile()])

    @classmethod
    def from_yaml(cls, text: str) -> QosSpec:
        """Parse an ``offered_qos_profiles`` string (first profile of the list).

        Accepts metadata version 9 (policy names) and <= 8 (rmw enum integers).  An empty
        string or list gives the default.  Policies this class cannot express are mapped to the
        rmw defaults: ``system_default``/``unknown``/``best_available`` reliability to
        ``reliable``, durability to ``volatile``, history to ``keep_last``.
        """
        if not isinstance(text, str):
            raise BagError(f"offered_qos_profiles must be a YAML string, got {type(text).__name__}")
        data = _qos_yaml_list(text)
        if not data:
            return cls()
        profile = data[0]
        if not isinstance(profile, dict):
            raise BagError(f"offered_qos_profiles[0] is not a mapping: {text[:80]!r}")
        history = _policy_name(profile.get("history", "keep_last"), _HISTORY_FROM_INT)
        reliability = _policy_name(profile.get("reliability", "reliable"), _RELIABILITY_FROM_INT)
        durability = _policy_name(profile.get("durability", "volatile"), _DURABILITY_FROM_INT)
        depth = profile.get("depth", 10)
        if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
            raise BagError(f"offered_qos_profiles depth must be an integer >= 0, got {depth!r}")
        return cls(
            reliability=reliability if reliability == "best_effort" else "reliable",
            durability=durability if durability == "transient_local" else "volatile",
            history=history if history == "keep_all" else "keep_last",
            depth=depth,
        )


def _policy_name(value: Any, from_int: dict[int, str]) -> str:
    if isinstance(value, bool):
        raise BagError(f"QoS policy value must be a name or an rmw enum integer, got {value!r}")
    if isinstance(value, int):
        if value not in from_int:
            raise BagError(f"unknown rmw QoS policy enum value {value}")
        return from_int[value]
    if isinstance(value, str):
        return value.lower()
    raise BagError(f"QoS policy value must be a name or an rmw enum integer, got {value!r}")


def _qos_yaml_list(text: str) -> list[Any]:
    """An ``offered_qos_profiles`` string parsed as a YAML list (a lone mapping is a list of
    one; an empty string, the empty list)."""
    if not text.strip():
        return []
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise BagError(f"offered_qos_profiles is not valid YAML: {text[:80]!r}") from e
    if isinstance(data, dict):
        data = [data]
    if not isinstance(data, list):
        raise BagError(f"offered_qos_profiles is not a YAML list: {text[:80]!r}")
    return data


def _qos_profiles_v9(text: str) -> list[dict[str, Any]]:
    """The channel's ``offered_qos_profiles`` string as the YAML list metadata.yaml v9 holds."""
    data = _qos_yaml_list(text)
    tables = {
        "history": _HISTORY_FROM_INT,
        "reliability": _RELIABILITY_FROM_INT,
        "durability": _DURABILITY_FROM_INT,
        "liveliness": _LIVELINESS_FROM_INT,
    }
    profiles = []
    for item in data:
        if not isinstance(item, dict):
            raise BagError(f"offered_qos_profiles entry is not a mapping: {item!r}")
        profile = dict(item)
        for key, table in tables.items():
            if key in profile:
                profile[key] = _policy_name(profile[key], table)
        profiles.append(profile)
    return profiles


# --------------------------------------------------------------------------------------------
# YAML in the layout rosbag2 (yaml-cpp) writes: block style, keys in insertion order, null as ~.


class _Dumper(yaml.SafeDumper):
    def ignore_aliases(self, data: Any) -> bool:
        return True


_Dumper.add_representer(
    type(None), lambda dumper, _value: dumper.represent_scalar("tag:yaml.org,2002:null", "~")
)


def _dump_yaml(data: Any) -> str:
    text = yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=1000)
    return text.rstrip("\n")


# --------------------------------------------------------------------------------------------
# Message definitions, type hashes, message classes


def _split_type(msg_type: str) -> tuple[str, str]:
    """``"pkg/msg/Type"`` or ``"pkg/Type"`` -> ``("pkg", "Type")``; BagError otherwise."""
    match = _TYPE_NAME_RE.match(msg_type) if isinstance(msg_type, str) else None
    if match is None:
        raise BagError(f"message type must look like 'pkg/msg/Type', got {msg_type!r}")
    return match.group(1), match.group(2)


def _full_type(msg_type: str) -> str:
    package, name = _split_type(msg_type)
    return f"{package}/msg/{name}"


def _share_dir(package: str) -> Path | None:
    """``share/<package>`` from the ament index if AMENT_PREFIX_PATH is set, else sys.prefix."""
    if os.environ.get("AMENT_PREFIX_PATH"):
        try:
            from ament_index_python.packages import (
                PackageNotFoundError as AmentPackageNotFound,
            )
            from ament_index_python.packages import get_package_share_directory
        except ImportError:
            pass
        else:
            try:
                return Path(get_package_share_directory(package))
            except (AmentPackageNotFound, ValueError):
                pass
    candidate = Path(sys.prefix) / "share" / package
    return candidate if candidate.is_dir() else None


def _interface_file(msg_type: str, suffix: str) -> Path:
    package, name = _split_type(msg_type)
    share = _share_dir(package)
    if share is None:
        searched = os.environ.get("AMENT_PREFIX_PATH") or sys.prefix
        raise BagError(
            f"unknown message type '{package}/msg/{name}': package {package!r} not installed "
            f"(searched {searched})"
        )
    return share / "msg" / f"{name}{suffix}"


#: Definitions (.msg text, RIHS01 type hash) of message types that bags carry but the ROS
#: wheels on PyPI lack: used only when the package is not installed (a full ROS 2 install
#: has its own).  tf2_msgs/msg/TFMessage is Jazzy's tf2_msgs/msg/TFMessage.msg; its hash is
#: that of Jazzy's type description (checked in test/test_tf.py against rosbags').
FALLBACK_DEFINITIONS: dict[str, tuple[str, str]] = {
    "tf2_msgs/msg/TFMessage": (
        "geometry_msgs/TransformStamped[] transforms\n",
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"),
}


#: BagReader.messages: the topic's type is TFMessage, decoded by hovercraft_sim.tf
_TF_MESSAGE: type = type("TFMessageDecodedInPython", (), {})


@functools.cache
def _msg_file_text(package: str, name: str) -> str:
    fallback = FALLBACK_DEFINITIONS.get(f"{package}/msg/{name}")
    if fallback is not None and _share_dir(package) is None:
        return fallback[0]
    path = _interface_file(f"{package}/{name}", ".msg")
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise BagError(f"unknown message type '{package}/msg/{name}': no {path}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise BagError(f"cannot read message definition {path}: {e}") from e


def _msg_dependencies(text: str, package: str) -> list[str]:
    """Field types of a .msg text that are messages, as rosbag2 names them, sorted."""
    dependencies = set()
    for match in _MSG_FIELD_TYPE_RE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        dependencies.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(dependencies)


@functools.cache
def _definition_of(full_type: str) -> str:
    seen: set[str] = set()

    def append_recursive(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"message definition of {full_type!r}: dependencies nested too deep")
        package, name = _split_type(type_name)
        text = _msg_file_text(package, name)
        parts = [text]
        for dependency in _msg_dependencies(text, package):
            if dependency in seen:
                continue
            seen.add(dependency)
            parts.append(f"\n{_DELIMITER}\nMSG: {dependency}\n")
            try:
                parts.append(append_recursive(dependency, depth - 1))
            except BagError as e:
                if type_name != full_type:
                    raise
                raise BagError(f"message definition of {full_type!r}: {e}") from e
        return "".join(parts)

    return append_recursive(full_type, _MAX_DEPENDENCY_DEPTH)


def message_definition(msg_type: str) -> str:
    """Full ``ros2msg`` schema text of ``msg_type`` (``"sensor_msgs/msg/Range"``).

    The installed ``share/<pkg>/msg/<Type>.msg`` text comes first; then each message type it
    depends on, once, depth first in sorted order, each preceded by a newline, a line of 80
    ``=`` and a line ``MSG: <pkg>/<Type>`` naming the type as the field does.  This is the text
    rosbag2_storage_mcap (Jazzy) stores.  Cached per type.

    Raises:
        BagError: malformed type name, or a definition (of the type or a dependency) that is
            not installed.
    """
    return _definition_of(_full_type(msg_type))


@functools.cache
def _type_hash_of(full_type: str) -> str:
    fallback = FALLBACK_DEFINITIONS.get(full_type)
    if fallback is not None and _share_dir(_split_type(full_type)[0]) is None:
        return fallback[1]
    path = _interface_file(full_type, ".json")
    try:
        description = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return ""
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise BagError(f"cannot read type description {path}: {e}") from e
    try:
        for entry in description["type_hashes"]:
            if entry["type_name"] == full_type:
                return str(entry["hash_string"])
    except (KeyError, TypeError) as e:
        raise BagError(f"type description {path} has no type_hashes list: {e}") from e
    return ""


def type_hash(msg_type: str) -> str:
    """``RIHS01_<sha256>`` type description hash of ``msg_type`` from the installed
    ``share/<pkg>/msg/<Type>.json``; ``""`` when that file does not exist.  Cached per type.
    """
    return _type_hash_of(_full_type(msg_type))


@functools.cache
def _message_class(full_type: str) -> type:
    """The rclpy message class of ``"pkg/msg/Type"`` (what rosidl_runtime_py's get_message
    returns; that package is not published for Jazzy on PyPI, so it is looked up directly)."""
    package, name = _split_type(full_type)
    try:
        module = importlib.import_module(f"{package}.msg")
    except ImportError as e:
        raise BagError(
            f"unknown message type {full_type!r}: Python module {package}.msg not installed"
        ) from e
    cls = getattr(module, name, None)
    if cls is None or not hasattr(cls, "get_fields_and_field_types"):
        raise BagError(f"unknown message type {full_type!r}: {package}.msg has no message {name}")
    return cls


@functools.lru_cache(maxsize=1)
def _rclpy_serialization() -> Any:
    try:
        from rclpy import serialization
    except ImportError as e:
        raise BagError(
            f"rclpy is needed to (de)serialize message objects: {e} "
            "(pip install ros-jazzy-rclpy ros-jazzy-rmw-fastrtps-cpp)"
        ) from e
    return serialization


# --------------------------------------------------------------------------------------------
# One MCAP file with rosbag2 bookkeeping, shared by the writer and repair


@dataclass
class _Topic:
    name: str
    msg_type: str
    serialization_format: str
    qos_yaml: str
    type_hash: str
    count: int = 0


def _compression_type(requested: str) -> tuple[str, CompressionType]:
    """The compression to use: ``requested`` if its module is installed, else the next
    available of zstd, lz4, none (with a RuntimeWarning)."""
    if requested not in COMPRESSIONS:
        raise BagError(f"compression must be one of {COMPRESSIONS}, got {requested!r}")
    available = {"none": True}
    for name, module in (("zstd", "zstandard"), ("lz4", "lz4.frame")):
        try:
            importlib.import_module(module)
        except ImportError:
            available[name] = False
        else:
            available[name] = True
    order = [requested, *[c for c in COMPRESSIONS if c != requested]]
    chosen = next(c for c in order if available[c])
    if chosen != requested:
        warnings.warn(
            f"MCAP compression {requested!r} unavailable (module missing); using {chosen!r}",
            RuntimeWarning,
            stacklevel=3,
        )
    types = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
    return chosen, types[chosen]


class _McapFile:
    """An open MCAP file being written: schemas, channels, messages and the closing records."""

    def __init__(self, stream: BinaryIO, file_name: str, chunk_size: int, compression: str):
        self.file_name = file_name
        self.compression, compression_type = _compression_type(compression)
        self._stream = stream
        self._writer = Writer(stream, chunk_size=chunk_size, compression=compression_type)
        self._writer.start(profile=PROFILE, library=_LIBRARY)
        self.channels: dict[int, _Topic] = {}
        self.schema_names: dict[int, str] = {}
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = self._writer.register_schema(name=name, encoding=encoding, data=data)
        self.schema_names[schema_id] = name
        return schema_id

    def add_channel(self, topic: _Topic, schema_id: int, metadata: dict[str, str]) -> int:
        channel_id = self._writer.register_channel(
            topic=topic.name,
            message_encoding=topic.serialization_format,
            schema_id=schema_id,
            metadata=metadata,
        )
        self.channels[channel_id] = topic
        return channel_id

    def add_message(self, channel_id: int, log_time: int, publish_time: int, data: bytes) -> None:
        self._writer.add_message(
            channel_id=channel_id, log_time=log_time, data=data, publish_time=publish_time
        )
        self.channels[channel_id].count += 1
        self.message_count += 1
        if self.start_ns is None or log_time < self.start_ns:
            self.start_ns = log_time
        if self.end_ns is None or log_time > self.end_ns:
            self.end_ns = log_time

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def add_attachment(self, attachment: Attachment) -> None:
        self._writer.add_attachment(
            create_time=attachment.create_time,
            log_time=attachment.log_time,
            name=attachment.name,
            media_type=attachment.media_type,
            data=attachment.data,
        )

    def flush(self) -> None:
        self._writer.flush()

    def finish(self) -> dict[str, Any]:
        """Write the rosbag2 Metadata record and the summary; return the metadata document."""
        document = _metadata_document(
            [(self.file_name, self.start_ns, self.end_ns, self.message_count)],
            list(self.channels.values()),
        )
        self._writer.add_metadata(
            "rosbag2",
            {
                "serialized_metadata": _dump_yaml(document["rosbag2_bagfile_information"]),
                "ROS_DISTRO": ROS_DISTRO,
            },
        )
        self._writer.finish()
        self._stream.flush()
        return document


def _metadata_document(
    files: list[tuple[str, int | None, int | None, int]], topics: list[_Topic]
) -> dict[str, Any]:
    """metadata.yaml content; ``files`` holds (name, first log time, last log time, count)."""
    starts = [start for _, start, _, count in files if count and start is not None]
    ends = [end for _, _, end, count in files if count and end is not None]
    start = min(starts) if starts else 0
    duration = max(ends) - start if ends else 0
    info: dict[str, Any] = {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(count for *_, count in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": topic.name,
                    "type": topic.msg_type,
                    "serialization_format": topic.serialization_format,
                    "offered_qos_profiles": _qos_profiles_v9(topic.qos_yaml),
                    "type_description_hash": topic.type_hash,
                },
                "message_count": topic.count,
            }
            for topic in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [name for name, *_ in files],
        "files": [
            {
                "path": name,
                "starting_time": {"nanoseconds_since_epoch": first if count else 0},
                "duration": {"nanoseconds": last - first if count else 0},
                "message_count": count,
            }
            for name, first, last, count in files
        ],
        "custom_data": None,
        "ros_distro": ROS_DISTRO,
    }
    return {"rosbag2_bagfile_information": info}


def _write_metadata_yaml(directory: Path, document: dict[str, Any]) -> Path:
    target = directory / METADATA_FILE
    tmp = directory / f".{METADATA_FILE}.tmp"
    try:
        tmp.write_text(_dump_yaml(document) + "\n", encoding="utf-8")
        os.replace(tmp, target)
    except OSError as e:
        raise BagError(f"cannot write {target}: {e}") from e
    return target


# --------------------------------------------------------------------------------------------
# Writer


_BAG_ENTRY_RE = re.compile(
    r"^(metadata\.yaml|\.metadata\.yaml\.tmp|.*\.mcap(\.truncated(\.\d+)?)?|\..*\.mcap\.repair)$"
)


def _prepare_directory(directory: Path, overwrite: bool) -> None:
    if directory.exists() and not directory.is_dir():
        raise BagError(f"bag directory {directory} exists and is not a directory")
    if directory.is_dir():
        try:
            entries = sorted(p.name for p in directory.iterdir())
        except OSError as e:
            raise BagError(f"bag directory {directory} is not readable: {e}") from e
        if entries:
            if not overwrite:
                raise BagError(
                    f"bag directory {directory} is not empty ({', '.join(entries[:3])}"
                    f"{', ...' if len(entries) > 3 else ''}); pass overwrite=True to replace it"
                )
            foreign = [name for name in entries if not _BAG_ENTRY_RE.match(name)]
            if foreign:
                raise BagError(
                    f"bag directory {directory} holds files that are not part of a bag "
                    f"({', '.join(foreign[:3])}); not overwriting it"
                )
            try:
                shutil.rmtree(directory)
            except OSError as e:
                raise BagError(f"cannot remove old bag directory {directory}: {e}") from e
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BagError(f"cannot create bag directory {directory}: {e}") from e


@dataclass
class _WriterTopic:
    channel_id: int
    msg_type: str
    cls: type | None = None


class BagWriter:
    """Writes one rosbag2 bag directory ``<directory>/<name>_0.mcap`` + ``metadata.yaml``.

    Use as a context manager, or call :meth:`finish` (idempotent) yourself: until then the
    .mcap has no summary (a cut file can be recovered with :func:`repair`) and there is no
    metadata.yaml.

    Args:
        directory: bag directory; created (with parents).  Its last component names the file.
        chunk_size: uncompressed chunk size [bytes] after which a chunk is compressed and
            written; smaller chunks lose less on a kill, larger ones compress better.
        compression: ``"zstd"`` (default), ``"lz4"`` or ``"none"``; chunk-level, which every
            reader of MCAP decompresses.  Falls back to the next available one if the
            compressor module is missing.
        overwrite: replace an existing non-empty bag directory (only if it holds nothing but
            bag files).

    Raises:
        BagError: the directory exists and is not empty (and not ``overwrite``), exists as a
            file, or cannot be created or written; bad ``chunk_size`` or ``compression``.
    """

    def __init__(
        self,
        directory: str | Path,
        *,
        chunk_size: int = 256 * 1024,
        compression: str = "zstd",
        overwrite: bool = False,
    ) -> None:
        self._file: _McapFile | None = None
        self._result: Path | None = None
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
            raise BagError(f"chunk_size must be a positive integer [bytes], got {chunk_size!r}")
        self.directory = Path(directory)
        name = self.directory.resolve().name
        if not name:
            raise BagError(f"bag directory {directory!s} has no name to call its file after")
        self.path = self.directory / f"{name}_0.mcap"
        _compression_type(compression)  # validate before touching the file system
        _prepare_directory(self.directory, overwrite)
        try:
            stream = open(self.path, "xb")  # noqa: SIM115 (closed in finish())
        except OSError as e:
            raise BagError(f"cannot write bag file {self.path}: {e}") from e
        try:
            self._file = _McapFile(stream, self.path.name, chunk_size, compression)
        except BaseException:
            stream.close()
            raise
        self._stream = stream
        self._topics: dict[str, _WriterTopic] = {}
        self._schema_ids: dict[str, int] = {}
        self._last_log_time = 0
        self._lock = threading.Lock()

    # -- properties ---------------------------------------------------------------------------

    @property
    def compression(self) -> str:
        """The chunk compression in use: ``"zstd"``, ``"lz4"`` or ``"none"``."""
        assert self._file is not None
        return self._file.compression

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        assert self._file is not None
        return {topic.name: topic.count for topic in self._file.channels.values()}

    @property
    def finished(self) -> bool:
        """True once :meth:`finish` has run."""
        return self._result is not None

    @property
    def last_log_time_ns(self) -> int:
        """Log time of the last message written [ns] (0 before the first); the next write
        must not be earlier."""
        return self._last_log_time

    # -- writing ------------------------------------------------------------------------------

    def add_topic(self, topic: str, msg_type: str, qos: QosSpec | None = None) -> None:
        """Register ``topic`` (e.g. ``"/range/front"``) carrying ``msg_type``
        (``"sensor_msgs/msg/Range"``) as offered with ``qos`` (default :class:`QosSpec`).

        Registers the type's schema once per file.  Registering a topic again with the same
        type and QoS does nothing.

        Raises:
            BagError: after finish(); a topic name not starting with ``/``; a topic already
                registered with another type or QoS; an unknown message type.
        """
        with self._lock:
            self._add_topic(topic, msg_type, qos)

    def _add_topic(self, topic: str, msg_type: str, qos: QosSpec | None) -> None:
        self._check_open()
        qos = QosSpec() if qos is None else qos
        if not isinstance(qos, QosSpec):
            raise BagError(f"topic {topic!r}: qos must be a QosSpec, got {type(qos).__name__}")
        if not isinstance(topic, str) or not topic.startswith("/") or len(topic) < 2:
            raise BagError(f"topic name must start with '/', got {topic!r}")
        full_type = _full_type(msg_type)
        assert self._file is not None
        existing = self._topics.get(topic)
        if existing is not None:
            record = self._file.channels[existing.channel_id]
            if record.msg_type == full_type and record.qos_yaml == qos.to_yaml():
                return
            raise BagError(
                f"topic {topic!r} already added as {record.msg_type} with other QoS or type; "
                f"cannot add it as {full_type}"
            )
        schema_id = self._schema_ids.get(full_type)
        if schema_id is None:
            definition = message_definition(full_type)
            schema_id = self._file.add_schema(full_type, SCHEMA_ENCODING, definition.encode())
            self._schema_ids[full_type] = schema_id
        record = _Topic(
            name=topic,
            msg_type=full_type,
            serialization_format=MESSAGE_ENCODING,
            qos_yaml=qos.to_yaml(),
            type_hash=type_hash(full_type),
        )
        try:
            channel_id = self._file.add_channel(
                record,
                schema_id,
                {"offered_qos_profiles": record.qos_yaml, "topic_type_hash": record.type_hash},
            )
        except OSError as e:
            raise BagError(f"cannot write bag file {self.path}: {e}") from e
        self._topics[topic] = _WriterTopic(channel_id=channel_id, msg_type=full_type)

    def write(
        self,
        topic: str,
        msg_or_cdr: Any,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Append one message.

        Args:
            topic: a topic registered with :meth:`add_topic`.
            msg_or_cdr: an rclpy message object of the topic's type, or its CDR serialization
                (``bytes``/``bytearray``/``memoryview``, e.g. from a ``raw=True`` subscription).
            log_time_ns: receive/record time [ns], >= 1, not earlier than the previous write.
            publish_time_ns: send time [ns], >= 0; defaults to ``log_time_ns``.

        Raises:
            BagError: after finish(); unknown topic; wrong message type; log time < 1 or going
                backwards; bad publish time; CDR shorter than its 4-byte encapsulation header;
                the file cannot be written (e.g. disk full).

        Safe to call from several threads (calls are serialized).
        """
        with self._lock:
            self._write(topic, msg_or_cdr, log_time_ns, publish_time_ns)

    def _write(
        self, topic: str, msg_or_cdr: Any, log_time_ns: int, publish_time_ns: int | None
    ) -> None:
        self._check_open()
        state = self._topics.get(topic)
        if state is None:
            raise BagError(f"topic {topic!r} was not added to {self.path} (call add_topic first)")
        if isinstance(msg_or_cdr, (bytes, bytearray, memoryview)):
            data = bytes(msg_or_cdr)
            if len(data) < 4:
                raise BagError(
                    f"topic {topic!r}: CDR data of {len(data)} bytes is shorter than its header"
                )
            cls = state.cls
            if cls is None:
                with contextlib.suppress(BagError):
                    cls = state.cls = _message_class(state.msg_type)
            if cls is not None:
                # Zero the padding; bytes that do not follow the type's layout are kept
                # as they came (a recorder writes what it received).
                with contextlib.suppress(BagError):
                    data = canonical_cdr(data, cls)
        else:
            cls = state.cls
            if cls is None:
                cls = state.cls = _message_class(state.msg_type)
            if type(msg_or_cdr) is not cls:
                raise BagError(
                    f"topic {topic!r} carries {state.msg_type}, got {type(msg_or_cdr).__name__}"
                )
            data = canonical_cdr(_rclpy_serialization().serialize_message(msg_or_cdr), cls)
        try:
            log_time = operator.index(log_time_ns)
            publish_time = log_time if publish_time_ns is None else operator.index(publish_time_ns)
        except TypeError:
            raise BagError(
                f"topic {topic!r}: times must be integer nanoseconds, got log_time_ns="
                f"{log_time_ns!r}, publish_time_ns={publish_time_ns!r}"
            ) from None
        if not 1 <= log_time <= _MAX_TIME_NS:
            raise BagError(f"topic {topic!r}: log_time_ns must be in [1, 2**64), got {log_time}")
        if log_time < self._last_log_time:
            raise BagError(
                f"topic {topic!r}: log_time_ns {log_time} is before the previous message's "
                f"{self._last_log_time} in {self.path}"
            )
        if not 0 <= publish_time <= _MAX_TIME_NS:
            raise BagError(
                f"topic {topic!r}: publish_time_ns must be in [0, 2**64), got {publish_time}"
            )
        assert self._file is not None
        try:
            self._file.add_message(state.channel_id, log_time, publish_time, data)
        except OSError as e:
            raise BagError(f"cannot write bag file {self.path}: {e}") from e
        self._last_log_time = log_time

    def flush(self) -> None:
        """Close the chunk being built and flush it to the file (no fsync), so that a killed
        process loses at most what was written after this call."""
        with self._lock:
            self._check_open()
            assert self._file is not None
            try:
                self._file.flush()
            except OSError as e:
                raise BagError(f"cannot write bag file {self.path}: {e}") from e

    def finish(self) -> Path:
        """Close the .mcap (summary, statistics, indexes, rosbag2 metadata record) and write
        metadata.yaml.  Returns the bag directory.  Calling it again returns the same path."""
        with self._lock:
            if self._result is not None:
                return self._result
            file = self._file
            assert file is not None
            self._result = self.directory
            try:
                document = file.finish()
                self._stream.close()     # flushes the last bytes: a full disk shows here
            except OSError as e:
                if not self._stream.closed:
                    with contextlib.suppress(OSError):
                        self._stream.close()
                raise BagError(f"cannot finish bag file {self.path}: {e}") from e
            _write_metadata_yaml(self.directory, document)
            return self.directory

    def _check_open(self) -> None:
        if self._result is not None:
            raise BagError(f"bag {self.directory} is already finished")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.finish()

    def __del__(self) -> None:
        if getattr(self, "_file", None) is not None and getattr(self, "_result", 1) is None:
            warnings.warn(
                f"BagWriter for {self.directory} was never finished; its .mcap has no summary "
                "(use `with BagWriter(...)` or call finish())",
                ResourceWarning,
                stacklevel=2,
            )

    def __repr__(self) -> str:
        state = "finished" if self._result is not None else "open"
        return f"BagWriter({str(self.directory)!r}, {state})"


# --------------------------------------------------------------------------------------------
# Reading


@dataclass
class TopicInfo:
    """A topic of a bag: name, ``pkg/msg/Type``, message count and offered QoS."""

    name: str
    msg_type: str
    count: int
    qos: QosSpec


def _check_magic(path: Path, stream: BinaryIO) -> None:
    stream.seek(0)
    head = stream.read(len(_MAGIC))
    if not head:
        raise BagError(f"{path}: empty file (nothing recoverable)")
    if head != _MAGIC:
        raise BagError(f"{path}: not an MCAP file (bad magic)")


def _truncated(path: Path) -> BagError:
    return BagError(f"{path}: truncated: no summary (run `hovercraft bag repair`)")


def _read_summary(path: Path, stream: BinaryIO) -> Summary:
    """The summary of an MCAP file that was closed properly; BagError otherwise."""
    _check_magic(path, stream)
    stream.seek(0, io.SEEK_END)
    size = stream.tell()
    if size < 2 * len(_MAGIC):
        raise _truncated(path)
    stream.seek(size - len(_MAGIC))
    if stream.read(len(_MAGIC)) != _MAGIC:
        raise _truncated(path)
    check_summary_crc(path, stream, size)
    stream.seek(0)
    try:
        summary = SeekingReader(stream).get_summary()
    except PARSE_ERRORS as e:
        raise BagError(f"{path}: unreadable summary ({type(e).__name__}: {e}); run "
                       "`hovercraft bag repair`") from e
    if summary is None:
        raise _truncated(path)
    if summary.statistics is None:
        raise BagError(f"{path}: summary has no Statistics record; run `hovercraft bag repair`")
    for channel in summary.channels.values():
        if channel.schema_id and channel.schema_id not in summary.schemas:
            raise BagError(f"{path}: channel {channel.topic!r} refers to schema "
                           f"{channel.schema_id}, which the summary lacks")
    return summary


def _bag_files(path: Path) -> tuple[Path | None, list[Path], dict[str, Any] | None]:
    """(bag directory or None, .mcap files in order, parsed metadata.yaml or None)."""
    if not path.exists():
        raise BagError(f"bag not found: {path}")
    if path.name == METADATA_FILE and path.is_file():
        path = path.parent
    if path.is_file():
        directory = path.parent if (path.parent / METADATA_FILE).is_file() else None
        return directory, [path], None
    metadata_path = path / METADATA_FILE
    if metadata_path.is_file():
        try:
            document = yaml.safe_load(metadata_path.read_text(encoding="utf-8"))
            info = document["rosbag2_bagfile_information"]
            names = [str(name) for name in info["relative_file_paths"]]
        except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError) as e:
            raise BagError(f"{metadata_path}: not rosbag2 metadata ({e})") from e
        if info.get("storage_identifier") != STORAGE_IDENTIFIER:
            raise BagError(
                f"{metadata_path}: storage {info.get('storage_identifier')!r} is not mcap"
            )
        files = [path / Path(name).name for name in names]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagError(f"{metadata_path}: listed bag files missing: {', '.join(missing)}")
        return path, files, document
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: not a bag directory (no {METADATA_FILE} and no .mcap file)")
    return path, files, None


class BagReader:
    """Reads a bag directory (or a single .mcap file) written by rosbag2 or :class:`BagWriter`.

    Everything comes from the MCAP summaries (metadata.yaml only locates the files), so a
    directory whose metadata.yaml was never written still reads.  No file stays open between
    calls.

    Attributes:
        path: what was opened.
        files: the .mcap files, in order.
        metadata: metadata.yaml parsed, or None when there is none.
        topics: per topic name, its :class:`TopicInfo`.
        start_ns, end_ns: first and last log time [ns] (0 for an empty bag).
        duration_ns: ``end_ns - start_ns`` [ns].
        message_count: number of messages.

    Raises:
        BagError: missing path; a directory with neither metadata.yaml nor a .mcap; a file that
            is not MCAP; a truncated file (no summary).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        _, self.files, self.metadata = _bag_files(self.path)
        self.topics: dict[str, TopicInfo] = {}
        self._summaries: list[Summary] = []
        starts, ends, total = [], [], 0
        for file in self.files:
            try:
                with open(file, "rb") as stream:
                    summary = _read_summary(file, stream)
            except OSError as e:
                raise BagError(f"cannot read {file}: {e}") from e
            self._summaries.append(summary)
            stats = summary.statistics
            assert stats is not None
            if stats.message_count:
                starts.append(stats.message_start_time)
                ends.append(stats.message_end_time)
                total += stats.message_count
            for channel_id, channel in sorted(summary.channels.items()):
                schema = summary.schemas.get(channel.schema_id)
                msg_type = schema.name if schema is not None else ""
                count = stats.channel_message_counts.get(channel_id, 0)
                info = self.topics.get(channel.topic)
                if info is None:
                    try:
                        qos = QosSpec.from_yaml(channel.metadata.get("offered_qos_profiles", ""))
                    except BagError as e:
                        raise BagError(f"{file}: topic {channel.topic!r}: {e}") from e
                    self.topics[channel.topic] = TopicInfo(channel.topic, msg_type, count, qos)
                else:
                    info.count += count
        self.start_ns = min(starts) if starts else 0
        self.end_ns = max(ends) if ends else 0
        self.duration_ns = self.end_ns - self.start_ns
        self.message_count = total
        self._classes: dict[str, type] = {}

    def raw_messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[tuple[str, int, int, bytes]]:
        """Yield ``(topic, log_time_ns, publish_time_ns, cdr)`` in log-time order.

        Args:
            topics: only these topics (default: all).
            start_ns, end_ns: only log times in ``[start_ns, end_ns]`` [ns], both inclusive.

        Raises:
            BagError: a requested topic that the bag does not have.
        """
        selected = None if topics is None else list(topics)
        if selected is not None:
            unknown = [t for t in selected if t not in self.topics]
            if unknown:
                raise BagError(f"{self.path}: no topic {unknown[0]!r} in bag")
        streams = [self._file_messages(f, selected, start_ns, end_ns) for f in self.files]
        if len(streams) == 1:
            yield from streams[0]
        else:
            yield from heapq.merge(*streams, key=operator.itemgetter(1))

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[tuple[str, int, Any]]:
        """Yield ``(topic, log_time_ns, rclpy message)`` in log-time order (see
        :meth:`raw_messages` for the arguments).

        Raises:
            BagError: a message type with no installed Python message class.
        """
        deserialize = None
        for topic, log_time, _publish_time, data in self.raw_messages(topics, start_ns, end_ns):
            cls = self._classes.get(topic)
            if cls is None:
                msg_type = self.topics[topic].msg_type
                try:
                    cls = self._classes[topic] = _message_class(_full_type(msg_type))
                except BagError as e:
                    if _full_type(msg_type) != "tf2_msgs/msg/TFMessage":
                        raise BagError(f"{self.path}: topic {topic!r}: {e}") from e
                    cls = self._classes[topic] = _TF_MESSAGE
            if cls is _TF_MESSAGE:      # tf2_msgs is not among the ROS wheels: decode here
                from hovercraft_sim.tf import tf_message_from_cdr

                try:
                    yield topic, log_time, tf_message_from_cdr(data)
                except ValueError as e:
                    raise BagError(f"{self.path}: topic {topic!r} at log time {log_time} ns: "
                                   f"not a tf2_msgs/msg/TFMessage ({e})") from e
                continue
            if deserialize is None:
                deserialize = _rclpy_serialization().deserialize_message
            try:
                msg = deserialize(data, cls)
            except RuntimeError as e:  # rclpy's RMWError: CDR does not match the type
                raise BagError(
                    f"{self.path}: topic {topic!r} at log time {log_time} ns: {len(data)} bytes "
                    f"do not deserialize as {self.topics[topic].msg_type} ({e})"
                ) from e
            yield topic, log_time, msg

    def damaged_chunks(self) -> list[DamagedChunk]:
        """Every chunk of every file that fails its checks (CRC, decompression, header)."""
        out: list[DamagedChunk] = []
        for file, summary in zip(self.files, self._summaries, strict=True):
            try:
                with open(file, "rb") as stream:
                    out += damaged_chunks(file, stream, summary)
            except OSError as e:
                raise BagError(f"cannot read {file}: {e}") from e
        return out

    def _file_messages(
        self, file: Path, topics: list[str] | None, start_ns: int | None, end_ns: int | None
    ) -> Iterator[tuple[str, int, int, bytes]]:
        summary = self._summaries[self.files.index(file)]
        try:
            with open(file, "rb") as stream:
                if summary.chunk_indexes or not summary.statistics.message_count:
                    yield from iter_messages(file, stream, summary, topics, start_ns, end_ns)
                    return
                # A file without chunks: its messages are plain records.
                reader = SeekingReader(stream)
                for _schema, channel, message in reader.iter_messages(
                    topics=topics, starting_at=start_ns, ending_at=end_ns, log_time_order=True
                ):
                    yield channel.topic, message.log_time, message.publish_time, message.data
        except OSError as e:
            raise BagError(f"cannot read {file}: {e}") from e
        except PARSE_ERRORS as e:
            raise BagError(f"{file}: corrupt data ({type(e).__name__}: {e})") from e

    def __repr__(self) -> str:
        return (
            f"BagReader({str(self.path)!r}, {len(self.topics)} topics, "
            f"{self.message_count} messages, {self.duration_ns / 1e9:.3f} s)"
        )


def compute_metadata(path: str | Path) -> dict[str, Any]:
    """Recompute the metadata.yaml document (``{"rosbag2_bagfile_information": {...}}``) from
    the summaries of a closed .mcap file or of the .mcap files of a bag directory.

    Raises:
        BagError: as :class:`BagReader` (missing, not MCAP, truncated).
    """
    _, files, _ = _bag_files(Path(path))
    try:
        return _compute_metadata(files)
    except BagError as e:
        if any(str(f) in str(e) for f in files):
            raise
        raise BagError(f"{files[0]}: {e}") from e


def _compute_metadata(files: list[Path]) -> dict[str, Any]:
    file_rows: list[tuple[str, int | None, int | None, int]] = []
    topics: list[_Topic] = []
    for file in files:
        try:
            with open(file, "rb") as stream:
                summary = _read_summary(file, stream)
        except OSError as e:
            raise BagError(f"cannot read {file}: {e}") from e
        stats = summary.statistics
        assert stats is not None
        file_rows.append(
            (file.name, stats.message_start_time, stats.message_end_time, stats.message_count)
        )
        by_name = {t.name: t for t in topics}
        for channel_id, channel in sorted(summary.channels.items()):
            count = stats.channel_message_counts.get(channel_id, 0)
            if channel.topic in by_name:
                by_name[channel.topic].count += count
                continue
            schema = summary.schemas.get(channel.schema_id)
            topic = _Topic(
                name=channel.topic,
                msg_type=schema.name if schema is not None else "",
                serialization_format=channel.message_encoding,
                qos_yaml=channel.metadata.get("offered_qos_profiles", ""),
                type_hash=channel.metadata.get("topic_type_hash", ""),
                count=count,
            )
            topics.append(topic)
            by_name[topic.name] = topic
    return _metadata_document(file_rows, topics)


# --------------------------------------------------------------------------------------------
# Repair


@dataclass
class FileRepair:
    """What :func:`repair_bag` did to one .mcap file."""

    file: Path
    state: str                      #: "intact", "cut" (no summary) or "damaged"
    kept: int = 0                   #: messages in the file afterwards
    dropped: int | None = None      #: messages lost (None: unknown, the summary is gone)
    damaged_chunks: int = 0
    kept_as: Path | None = None     #: where the original file was kept

    def describe(self) -> str:
        """One line for ``hovercraft bag repair``."""
        if self.state == "intact":
            return f"{self.file.name}: intact ({self.kept} messages)"
        dropped = "an unknown number of" if self.dropped is None else str(self.dropped)
        what = "cut (no summary)" if self.state == "cut" else "damaged"
        chunks = f", {self.damaged_chunks} damaged chunk(s) left out" \
            if self.damaged_chunks else ""
        return (f"{self.file.name}: {what}: recovered {self.kept} messages, dropped {dropped}"
                f"{chunks} (original kept as {self.kept_as.name if self.kept_as else '-'})")


@dataclass
class RepairResult:
    """What :func:`repair_bag` did: the path to open, and one entry per file."""

    path: Path
    files: list[FileRepair]
    wrote_metadata: bool = False

    @property
    def changed(self) -> bool:
        """Whether any file was rewritten."""
        return any(f.state != "intact" for f in self.files)


def _salvage(source: Path, target: Path, report: FileRepair) -> None:
    """Write every message of every intact chunk (and every intact record outside chunks)
    of the cut or damaged file ``source`` into a new, closed file ``target``.

    Schemas and channels come from the summary when it survived (its CRC holds) and from
    every intact chunk.  The intact chunks' records are held in memory meanwhile."""
    summary = None
    with open(source, "rb") as stream:
        _check_magic(source, stream)
        with contextlib.suppress(BagError):
            summary = _read_summary(source, stream)
    found = scan(source)
    schemas = dict(found.schemas)
    channels = dict(found.channels)
    if summary is not None:
        for sid, schema in summary.schemas.items():
            schemas.setdefault(sid, schema)
        for cid, channel in summary.channels.items():
            channels.setdefault(cid, channel)
    for record in found.loose_definitions:      # outside chunks: no CRC, so last
        if isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        else:
            channels.setdefault(record.id, record)
    for cid, channel in list(channels.items()):
        try:
            QosSpec.from_yaml(channel.metadata.get("offered_qos_profiles", ""))
        except BagError:
            del channels[cid]                    # its messages are dropped and counted
    with open(target, "wb") as out_stream:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            out = _McapFile(out_stream, target.name, 256 * 1024, "zstd")
        schema_ids = {sid: out.add_schema(sc.name, sc.encoding, sc.data)
                      for sid, sc in sorted(schemas.items())}
        channel_ids: dict[int, int] = {}
        for cid, ch in sorted(channels.items()):
            schema_id = schema_ids.get(ch.schema_id, 0)
            topic = _Topic(name=ch.topic, msg_type=out.schema_names.get(schema_id, ""),
                           serialization_format=ch.message_encoding,
                           qos_yaml=ch.metadata.get("offered_qos_profiles", ""),
                           type_hash=ch.metadata.get("topic_type_hash", ""))
            channel_ids[cid] = out.add_channel(topic, schema_id, dict(ch.metadata))
        orphans = 0

        def copy(record: Any) -> None:
            nonlocal orphans
            if isinstance(record, Message):
                channel_id = channel_ids.get(record.channel_id)
                if channel_id is None:
                    orphans += 1
                    return
                out.add_message(channel_id, record.log_time, record.publish_time, record.data)
                report.kept += 1
            elif isinstance(record, Metadata) and record.name != "rosbag2":
                out.add_metadata(record.name, dict(record.metadata))
            elif isinstance(record, Attachment):
                out.add_attachment(record)

        for _offset, records in found.chunks:
            for record in records:
                copy(record)
        for record in found.loose:
            copy(record)
        report.damaged_chunks = len(found.damaged)
        if summary is not None and summary.statistics is not None:
            report.dropped = max(summary.statistics.message_count - report.kept, 0)
        elif not found.damaged and not found.lost_at:
            report.dropped = orphans if orphans else None
        if report.kept == 0:
            where = f"; damage at offset {found.damaged[0].offset}" if found.damaged else ""
            raise BagError(f"{source}: nothing recoverable (no intact chunk with messages"
                           f"{where})")
        out.finish()


def _file_state(file: Path) -> tuple[str, int]:
    """("intact" | "cut" | "damaged", message count if intact); BagError if not MCAP."""
    try:
        with open(file, "rb") as stream:
            _check_magic(file, stream)
            try:
                summary = _read_summary(file, stream)
            except BagError as e:
                return ("cut" if "truncated" in str(e) else "damaged"), 0
            if damaged_chunks(file, stream, summary):
                return "damaged", 0
            assert summary.statistics is not None
            return "intact", summary.statistics.message_count
    except OSError as e:
        raise BagError(f"cannot read {file}: {e}") from e


def _free_name(path: Path) -> Path:
    if not path.exists():
        return path
    n = 1
    while path.with_name(f"{path.name}.{n}").exists():
        n += 1
    return path.with_name(f"{path.name}.{n}")


def repair(path: str | Path) -> Path:
    """:func:`repair_bag`, returning only the path to open."""
    return repair_bag(path).path


def repair_bag(path: str | Path) -> RepairResult:
    """Make a bag whose .mcap was cut (killed writer, full disk) or damaged readable again.

    Every .mcap without a usable summary, or with a chunk that fails its checks, is
    rewritten from what survives: records are read in file order, every message of every
    intact chunk is kept wherever the damage lies (the scan finds the next intact chunk
    after damage), and a new closed file (summary, statistics, indexes, rosbag2 metadata
    record) replaces it; the original is kept beside it as ``<file>.truncated`` (cut) or
    ``<file>.damaged``.  metadata.yaml is then rewritten from the files.  A bag that is
    already intact only gets a metadata.yaml if it has none.

    Args:
        path: a bag directory, or a .mcap file (its directory is rewritten too if it holds a
            metadata.yaml).

    Returns:
        The path to open with :class:`BagReader` (the bag directory, or the .mcap file given
        when it is not in a bag directory) and what was done to each file.

    Raises:
        BagError: missing path, not MCAP, or nothing recoverable (no intact chunk with
            messages), each naming the file.
    """
    directory, files, _ = _bag_files(Path(path))
    reports = []
    for file in files:
        state, count = _file_state(file)
        report = FileRepair(file, state, kept=count)
        reports.append(report)
        if state == "intact":
            continue
        tmp = file.with_name(f".{file.name}.repair")
        try:
            _salvage(file, tmp, report)
            suffix = "truncated" if state == "cut" else "damaged"
            report.kept_as = _free_name(file.with_name(f"{file.name}.{suffix}"))
            os.replace(file, report.kept_as)
            os.replace(tmp, file)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    if directory is None:
        return RepairResult(files[0], reports)
    result = RepairResult(directory, reports)
    if result.changed or not (directory / METADATA_FILE).is_file():
        _write_metadata_yaml(directory, compute_metadata(directory))
        result.wrote_metadata = True
    return result
