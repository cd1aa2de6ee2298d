"""BagWriter: one rosbag2 bag directory ``<name>/<name>_0.mcap`` + ``metadata.yaml``.

Message objects are serialised with ``rclpy.serialization.serialize_message`` (imported on
first use: writing CDR bytes works without rclpy), and the padding of every CDR stream
written is zeroed (:func:`hovercraft_sim.bag.cdr.canonical`), so that the same flight always
writes the same bytes.  All times are integer nanoseconds [ns]; ``log_time`` is >= 1 and
non-decreasing.
"""

from __future__ import annotations

import contextlib
import operator
import re
import shutil
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hovercraft_sim.bag.cdr import canonical as canonical_cdr
from hovercraft_sim.bag.cdr import rclpy_serialization
from hovercraft_sim.bag.mcap_file import McapFile, compression_type
from hovercraft_sim.bag.metadata import TopicRecord, write_metadata_yaml
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.schema import full_type, message_class, message_definition, type_hash
from hovercraft_sim.bag.well_known import MAX_TIME_NS, MESSAGE_ENCODING, SCHEMA_ENCODING
from hovercraft_sim.errors import BagError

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
    .mcap has no summary (a cut file can be recovered with
    :func:`hovercraft_sim.bag.salvage.repair`) and there is no metadata.yaml.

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
        self._file: McapFile | None = None
        self._result: Path | None = None
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
            raise BagError(f"chunk_size must be a positive integer [bytes], got {chunk_size!r}")
        self.directory = Path(directory)
        name = self.directory.resolve().name
        if not name:
            raise BagError(f"bag directory {directory!s} has no name to call its file after")
        self.path = self.directory / f"{name}_0.mcap"
        compression_type(compression)  # validate before touching the file system
        _prepare_directory(self.directory, overwrite)
        try:
            stream = open(self.path, "xb")  # noqa: SIM115 (closed in finish())
        except OSError as e:
            raise BagError(f"cannot write bag file {self.path}: {e}") from e
        try:
            self._file = McapFile(stream, self.path.name, chunk_size, compression)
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
        type_name = full_type(msg_type)
        assert self._file is not None
        existing = self._topics.get(topic)
        if existing is not None:
            record = self._file.channels[existing.channel_id]
            if record.msg_type == type_name and record.qos_yaml == qos.to_yaml():
                return
            raise BagError(
                f"topic {topic!r} already added as {record.msg_type} with other QoS or type; "
                f"cannot add it as {type_name}"
            )
        schema_id = self._schema_ids.get(type_name)
        if schema_id is None:
            definition = message_definition(type_name)
            schema_id = self._file.add_schema(type_name, SCHEMA_ENCODING, definition.encode())
            self._schema_ids[type_name] = schema_id
        record = TopicRecord(
            name=topic,
            msg_type=type_name,
            serialization_format=MESSAGE_ENCODING,
            qos_yaml=qos.to_yaml(),
            type_hash=type_hash(type_name),
        )
        try:
            channel_id = self._file.add_channel(
                record,
                schema_id,
                {"offered_qos_profiles": record.qos_yaml, "topic_type_hash": record.type_hash},
            )
        except OSError as e:
            raise BagError(f"cannot write bag file {self.path}: {e}") from e
        self._topics[topic] = _WriterTopic(channel_id=channel_id, msg_type=type_name)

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
                    cls = state.cls = message_class(state.msg_type)
            if cls is not None:
                # Zero the padding; bytes that do not follow the type's layout are kept
                # as they came (a recorder writes what it received).
                with contextlib.suppress(BagError):
                    data = canonical_cdr(data, cls)
        else:
            cls = state.cls
            if cls is None:
                cls = state.cls = message_class(state.msg_type)
            if type(msg_or_cdr) is not cls:
                raise BagError(
                    f"topic {topic!r} carries {state.msg_type}, got {type(msg_or_cdr).__name__}"
                )
            data = canonical_cdr(rclpy_serialization().serialize_message(msg_or_cdr), cls)
        try:
            log_time = operator.index(log_time_ns)
            publish_time = log_time if publish_time_ns is None else operator.index(publish_time_ns)
        except TypeError:
            raise BagError(
                f"topic {topic!r}: times must be integer nanoseconds, got log_time_ns="
                f"{log_time_ns!r}, publish_time_ns={publish_time_ns!r}"
            ) from None
        if not 1 <= log_time <= MAX_TIME_NS:
            raise BagError(f"topic {topic!r}: log_time_ns must be in [1, 2**64), got {log_time}")
        if log_time < self._last_log_time:
            raise BagError(
                f"topic {topic!r}: log_time_ns {log_time} is before the previous message's "
                f"{self._last_log_time} in {self.path}"
            )
        if not 0 <= publish_time <= MAX_TIME_NS:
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
            write_metadata_yaml(self.directory, document)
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
