"""One MCAP file being written with rosbag2's bookkeeping: shared by the writer and repair.

Header profile ``ros2``, schemas, channels with their metadata, messages in chunks (zstd,
else lz4, else none), and on :meth:`McapFile.finish` the ``rosbag2`` Metadata record,
statistics, message and chunk indexes and the summary (the base ``mcap.writer.Writer``).
"""

from __future__ import annotations

import importlib
import warnings
from importlib.metadata import PackageNotFoundError, version
from typing import Any, BinaryIO

from mcap.records import Attachment
from mcap.writer import CompressionType, Writer

from hovercraft_sim.bag.metadata import TopicRecord, metadata_document
from hovercraft_sim.bag.well_known import COMPRESSIONS, PROFILE, ROS_DISTRO
from hovercraft_sim.bag.yaml_layout import dump_yaml
from hovercraft_sim.errors import BagError


def _library_identifier() -> str:
    """The header's ``library``: this package's and the mcap library's versions."""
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


def compression_type(requested: str) -> tuple[str, CompressionType]:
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


class McapFile:
    """An open MCAP file being written: schemas, channels, messages and the closing records.

    Args:
        stream: the open file, written from its start.
        file_name: the file's name as metadata.yaml lists it.
        chunk_size: uncompressed chunk size [bytes].
        compression: one of :data:`~hovercraft_sim.bag.well_known.COMPRESSIONS` (see
            :func:`compression_type`).

    Attributes:
        channels: per channel id, its topic (with its message count).
        schema_names: per schema id, its name.
        message_count: messages written.
        start_ns, end_ns: first and last log time written [ns] (None before any message).
    """

    def __init__(self, stream: BinaryIO, file_name: str, chunk_size: int, compression: str):
        self.file_name = file_name
        self.compression, kind = compression_type(compression)
        self._stream = stream
        self._writer = Writer(stream, chunk_size=chunk_size, compression=kind)
        self._writer.start(profile=PROFILE, library=_LIBRARY)
        self.channels: dict[int, TopicRecord] = {}
        self.schema_names: dict[int, str] = {}
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = self._writer.register_schema(name=name, encoding=encoding, data=data)
        self.schema_names[schema_id] = name
        return schema_id

    def add_channel(self, topic: TopicRecord, schema_id: int, metadata: dict[str, str]) -> int:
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
        document = metadata_document(
            [(self.file_name, self.start_ns, self.end_ns, self.message_count)],
            list(self.channels.values()),
        )
        self._writer.add_metadata(
            "rosbag2",
            {
                "serialized_metadata": dump_yaml(document["rosbag2_bagfile_information"]),
                "ROS_DISTRO": ROS_DISTRO,
            },
        )
        self._writer.finish()
        self._stream.flush()
        return document
