"""Message types of a bag: ``ros2msg`` schema texts, RIHS01 type hashes and message classes.

A schema is the installed ``share/<pkg>/msg/<Type>.msg`` followed by every dependency once,
assembled the way rosbag2_storage_mcap (Jazzy) does it (:func:`message_definition`); the type
hash comes from the installed ``<Type>.json`` (:func:`type_hash`); the Python class from the
``<pkg>.msg`` module (:func:`message_class`).  Packages are found through the ament index when
AMENT_PREFIX_PATH is set, else under ``sys.prefix`` (the ROS wheels from PyPI).
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import re
import sys
from pathlib import Path

from hovercraft_sim.errors import BagError

_DELIMITER = "=" * 80
_MAX_DEPENDENCY_DEPTH = 50  # rosbag2_storage_mcap's MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH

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


def split_type(msg_type: str) -> tuple[str, str]:
    """``"pkg/msg/Type"`` or ``"pkg/Type"`` -> ``("pkg", "Type")``; BagError otherwise."""
    match = _TYPE_NAME_RE.match(msg_type) if isinstance(msg_type, str) else None
    if match is None:
        raise BagError(f"message type must look like 'pkg/msg/Type', got {msg_type!r}")
    return match.group(1), match.group(2)


def full_type(msg_type: str) -> str:
    """``"pkg/Type"`` or ``"pkg/msg/Type"`` -> ``"pkg/msg/Type"``; BagError otherwise."""
    package, name = split_type(msg_type)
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
    package, name = split_type(msg_type)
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


#: BagReader.messages: the topic's type is TFMessage, decoded by bag.tf_message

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
def _definition_of(full_name: str) -> str:
    seen: set[str] = set()

    def append_recursive(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"message definition of {full_name!r}: dependencies nested too deep")
        package, name = split_type(type_name)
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
                if type_name != full_name:
                    raise
                raise BagError(f"message definition of {full_name!r}: {e}") from e
        return "".join(parts)

    return append_recursive(full_name, _MAX_DEPENDENCY_DEPTH)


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
    return _definition_of(full_type(msg_type))


@functools.cache
def _type_hash_of(full_name: str) -> str:
    fallback = FALLBACK_DEFINITIONS.get(full_name)
    if fallback is not None and _share_dir(split_type(full_name)[0]) is None:
        return fallback[1]
    path = _interface_file(full_name, ".json")
    try:
        description = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return ""
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise BagError(f"cannot read type description {path}: {e}") from e
    try:
        for entry in description["type_hashes"]:
            if entry["type_name"] == full_name:
                return str(entry["hash_string"])
    except (KeyError, TypeError) as e:
        raise BagError(f"type description {path} has no type_hashes list: {e}") from e
    return ""


def type_hash(msg_type: str) -> str:
    """``RIHS01_<sha256>`` type description hash of ``msg_type`` from the installed
    ``share/<pkg>/msg/<Type>.json``; ``""`` when that file does not exist.  Cached per type.
    """
    return _type_hash_of(full_type(msg_type))


@functools.cache
def message_class(full_name: str) -> type:
    """The rclpy message class of ``"pkg/msg/Type"`` (what rosidl_runtime_py's get_message
    returns; that package is not published for Jazzy on PyPI, so it is looked up directly).
    Cached per type name.

    Raises:
        BagError: malformed type name, or no installed Python module or class for it.
    """
    package, name = split_type(full_name)
    try:
        module = importlib.import_module(f"{package}.msg")
    except ImportError as e:
        raise BagError(
            f"unknown message type {full_name!r}: Python module {package}.msg not installed"
        ) from e
    cls = getattr(module, name, None)
    if cls is None or not hasattr(cls, "get_fields_and_field_types"):
        raise BagError(f"unknown message type {full_name!r}: {package}.msg has no message {name}")
    return cls
