"""BagReader: the topics, times and messages of a bag directory or a single .mcap file.

Reads what rosbag2 or :class:`hovercraft_sim.bag.writer.BagWriter` wrote.  Every chunk's CRC
is checked before any of its messages is handed out (:mod:`hovercraft_sim.bag.integrity`).
Message objects are deserialised with ``rclpy.serialization.deserialize_message`` (imported on
first use: :meth:`BagReader.raw_messages` works without rclpy); ``tf2_msgs/msg/TFMessage``,
which the ROS wheels on PyPI lack, is decoded by :mod:`hovercraft_sim.bag.tf_message`.
"""

from __future__ import annotations

import heapq
import operator
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import SeekingReader
from mcap.summary import Summary

from hovercraft_sim.bag.cdr import rclpy_serialization
from hovercraft_sim.bag.files import bag_files, read_summary
from hovercraft_sim.bag.integrity import PARSE_ERRORS, DamagedChunk, damaged_chunks, iter_messages
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.schema import full_type, message_class
from hovercraft_sim.errors import BagError

#: BagReader.messages: the topic's type is TFMessage, decoded by bag.tf_message
_TF_MESSAGE: type = type("TFMessageDecodedInPython", (), {})


@dataclass
class TopicInfo:
    """A topic of a bag: name, ``pkg/msg/Type``, message count and offered QoS."""

    name: str
    msg_type: str
    count: int
    qos: QosSpec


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
        _, self.files, self.metadata = bag_files(self.path)
        self.topics: dict[str, TopicInfo] = {}
        self._summaries: list[Summary] = []
        starts, ends, total = [], [], 0
        for file in self.files:
            try:
                with open(file, "rb") as stream:
                    summary = read_summary(file, stream)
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

    @property
    def summaries(self) -> list[Summary]:
        """The MCAP summary of each file (in the order of :attr:`files`), checked when the
        bag was opened."""
        return list(self._summaries)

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
                    cls = self._classes[topic] = message_class(full_type(msg_type))
                except BagError as e:
                    if full_type(msg_type) != "tf2_msgs/msg/TFMessage":
                        raise BagError(f"{self.path}: topic {topic!r}: {e}") from e
                    cls = self._classes[topic] = _TF_MESSAGE
            if cls is _TF_MESSAGE:      # tf2_msgs is not among the ROS wheels: decode here
                from hovercraft_sim.bag.tf_message import tf_message_from_cdr

                try:
                    yield topic, log_time, tf_message_from_cdr(data)
                except ValueError as e:
                    raise BagError(f"{self.path}: topic {topic!r} at log time {log_time} ns: "
                                   f"not a tf2_msgs/msg/TFMessage ({e})") from e
                continue
            if deserialize is None:
                deserialize = rclpy_serialization().deserialize_message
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

