"""metadata.yaml: the rosbag2 bag information (version 9, ROS 2 Jazzy) of a bag directory.

The same document goes into each .mcap as the ``rosbag2`` Metadata record (key
``serialized_metadata``); ``ros2 bag play DIR`` needs the file.  Every field of the version is
written (yaml-cpp throws on a missing one).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hovercraft_sim.bag.files import bag_files, read_summary
from hovercraft_sim.bag.qos import qos_profiles_v9
from hovercraft_sim.bag.well_known import (
    METADATA_FILE,
    METADATA_VERSION,
    ROS_DISTRO,
    STORAGE_IDENTIFIER,
)
from hovercraft_sim.bag.yaml_layout import dump_yaml
from hovercraft_sim.errors import BagError


@dataclass
class TopicRecord:
    """A topic as metadata.yaml lists it (and as a file being written keeps count of it).

    Attributes:
        name: topic name (``/range/front``).
        msg_type: ``pkg/msg/Type`` (empty when the channel has no schema).
        serialization_format: ``cdr``.
        qos_yaml: the ``offered_qos_profiles`` string of the channel.
        type_hash: ``RIHS01_...`` or empty.
        count: messages so far.
    """

    name: str
    msg_type: str
    serialization_format: str
    qos_yaml: str
    type_hash: str
    count: int = 0

def metadata_document(
    files: list[tuple[str, int | None, int | None, int]], topics: list[TopicRecord]
) -> dict[str, Any]:
    """metadata.yaml content; ``files`` holds (name, first log time [ns], last log time [ns],
    message count) per file, ``topics`` every topic with its count over all files."""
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
                    "offered_qos_profiles": qos_profiles_v9(topic.qos_yaml),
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

def write_metadata_yaml(directory: Path, document: dict[str, Any]) -> Path:
    """Write ``document`` as ``directory/metadata.yaml`` (through a temporary file, replaced
    atomically); returns its path.  BagError when it cannot be written."""
    target = directory / METADATA_FILE
    tmp = directory / f".{METADATA_FILE}.tmp"
    try:
        tmp.write_text(dump_yaml(document) + "\n", encoding="utf-8")
        os.replace(tmp, target)
    except OSError as e:
        raise BagError(f"cannot write {target}: {e}") from e
    return target

def compute_metadata(path: str | Path) -> dict[str, Any]:
    """Recompute the metadata.yaml document (``{"rosbag2_bagfile_information": {...}}``) from
    the summaries of a closed .mcap file or of the .mcap files of a bag directory.

    Raises:
        BagError: as :class:`BagReader` (missing, not MCAP, truncated).
    """
    _, files, _ = bag_files(Path(path))
    try:
        return _compute_metadata(files)
    except BagError as e:
        if any(str(f) in str(e) for f in files):
            raise
        raise BagError(f"{files[0]}: {e}") from e

def _compute_metadata(files: list[Path]) -> dict[str, Any]:
    file_rows: list[tuple[str, int | None, int | None, int]] = []
    topics: list[TopicRecord] = []
    for file in files:
        try:
            with open(file, "rb") as stream:
                summary = read_summary(file, stream)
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
            topic = TopicRecord(
                name=channel.topic,
                msg_type=schema.name if schema is not None else "",
                serialization_format=channel.message_encoding,
                qos_yaml=channel.metadata.get("offered_qos_profiles", ""),
                type_hash=channel.metadata.get("topic_type_hash", ""),
                count=count,
            )
            topics.append(topic)
            by_name[topic.name] = topic
    return metadata_document(file_rows, topics)
