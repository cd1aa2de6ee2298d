"""Repair of cut or damaged bags: every intact chunk kept, a closed file written in place.

A writer killed before :meth:`~hovercraft_sim.bag.writer.BagWriter.finish` (SIGKILL, a full
disk) leaves a .mcap without summary; a damaged file fails a chunk's CRC.  :func:`repair_bag`
rewrites such a file from what :func:`hovercraft_sim.bag.integrity.scan` finds intact, keeps
the original beside it and writes metadata.yaml again.  (The module is not called
``repair``: the package exports the function :func:`repair` under that name.)
"""

from __future__ import annotations

import contextlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.records import Attachment, Message, Metadata, Schema

from hovercraft_sim.bag.files import bag_files, check_magic, read_summary
from hovercraft_sim.bag.integrity import damaged_chunks, scan
from hovercraft_sim.bag.mcap_file import McapFile
from hovercraft_sim.bag.metadata import TopicRecord, compute_metadata, write_metadata_yaml
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.well_known import METADATA_FILE
from hovercraft_sim.errors import BagError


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
        check_magic(source, stream)
        with contextlib.suppress(BagError):
            summary = read_summary(source, stream)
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
            out = McapFile(out_stream, target.name, 256 * 1024, "zstd")
        schema_ids = {sid: out.add_schema(sc.name, sc.encoding, sc.data)
                      for sid, sc in sorted(schemas.items())}
        channel_ids: dict[int, int] = {}
        for cid, ch in sorted(channels.items()):
            schema_id = schema_ids.get(ch.schema_id, 0)
            topic = TopicRecord(name=ch.topic, msg_type=out.schema_names.get(schema_id, ""),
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
            check_magic(file, stream)
            try:
                summary = read_summary(file, stream)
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
    directory, files, _ = bag_files(Path(path))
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
        write_metadata_yaml(directory, compute_metadata(directory))
        result.wrote_metadata = True
    return result
