"""Integrity of MCAP bag files: checked chunks, a checked summary, and salvage by resync.

Every byte of a bag that a reader uses is checked before it is trusted:

* the summary section by the footer's ``summary_crc`` (CRC-32 of the summary and the
  footer's first fields; 0 means the writer did not compute it);
* each chunk by its ``uncompressed_crc`` (CRC-32 of the decompressed records; 0: not
  computed), after checking that its header is plausible (known compression, sizes that
  add up, an uncompressed size of at most :data:`MAX_CHUNK_BYTES`), so that damage can
  neither allocate absurd memory nor hand out wrong messages.

DamageError is reported as :class:`BagError` with one line naming the file and the byte offset
of the damaged record.  :func:`scan` reads a damaged or cut file record by record and,
where the record structure is lost, searches forward for the next chunk whose CRC holds,
so every intact chunk survives wherever the damage is (:mod:`hovercraft_sim.bag.salvage`
rewrites the file from what it found).
"""

from __future__ import annotations

import heapq
import io
import mmap
import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, McapRecord, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.summary import Summary

from hovercraft_sim.bag.well_known import MAGIC
from hovercraft_sim.errors import BagError

#: Largest uncompressed chunk accepted [bytes]; a bigger declared size is damage.
MAX_CHUNK_BYTES = 1 << 30
_RECORD_HEAD = 9                  # opcode (1) + length (8)
_FOOTER_BODY = 8 + 8 + 4
_COMPRESSIONS = ("", "zstd", "lz4")


def _parse_errors() -> tuple[type[BaseException], ...]:
    """What parsing damaged bytes raises: the mcap library's errors, struct and codec errors,
    and the decompressors' errors."""
    errors: list[type[BaseException]] = [McapError, struct.error, ValueError, KeyError,
                                         IndexError, EOFError, OverflowError, MemoryError,
                                         RuntimeError]
    try:
        import zstandard

        errors.append(zstandard.ZstdError)
    except ImportError:
        pass
    return tuple(errors)


PARSE_ERRORS = _parse_errors()


class DamageError(ValueError):
    """A record whose bytes do not hold together (the reason, without the place)."""


@dataclass(frozen=True)
class DamagedChunk:
    """One chunk that failed its checks: file, byte offset of the record, why."""

    file: Path
    offset: int
    reason: str

    def __str__(self) -> str:
        return f"{self.file}: damaged chunk at offset {self.offset} ({self.reason})"


# --- chunks --------------------------------------------------------------------------------

def chunk_from_body(body: bytes | memoryview) -> Chunk:
    """Parse a Chunk record's body (the bytes after opcode and length), checking that its
    header is plausible; DamageError otherwise."""
    n = len(body)
    if n < 8 + 8 + 8 + 4 + 4 + 8:
        raise DamageError(f"chunk record of {n} bytes is too short")
    start, end, size, crc, clen = struct.unpack_from("<QQQII", body, 0)
    if clen > 4 or 32 + clen + 8 > n:
        raise DamageError(f"compression name of {clen} bytes")
    try:
        compression = bytes(body[32:32 + clen]).decode("ascii")
    except UnicodeDecodeError as e:
        raise DamageError("compression name is not text") from e
    if compression not in _COMPRESSIONS:
        raise DamageError(f"unknown compression {compression!r}")
    (records_length,) = struct.unpack_from("<Q", body, 32 + clen)
    data_start = 32 + clen + 8
    if records_length != n - data_start:
        raise DamageError(f"records length {records_length} does not fit the record ({n} bytes)")
    if size > MAX_CHUNK_BYTES:
        raise DamageError(f"uncompressed size {size} bytes")
    if compression == "" and size != records_length:
        raise DamageError(f"uncompressed size {size} differs from the data's {records_length}")
    if start > end:
        raise DamageError(f"message times {start}..{end} ns are reversed")
    return Chunk(compression=compression, data=bytes(body[data_start:]),
                 message_start_time=start, message_end_time=end, uncompressed_size=size,
                 uncompressed_crc=crc)


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        import zstandard

        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(chunk.data)
    else:
        data = chunk.data
    if len(data) != chunk.uncompressed_size:
        raise DamageError(f"decompressed to {len(data)} bytes, not {chunk.uncompressed_size}")
    return data


def chunk_data(chunk: Chunk) -> bytes:
    """The decompressed records of a chunk after its checks (decompression, size, CRC);
    DamageError otherwise."""
    try:
        data = _decompress(chunk)
    except DamageError:
        raise
    except PARSE_ERRORS as e:
        raise DamageError(f"does not decompress ({type(e).__name__}: {e})") from e
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise DamageError(f"CRC mismatch: expected {chunk.uncompressed_crc:#010x}, "
                     f"computed {zlib.crc32(data):#010x}")
    return data


def chunk_records(chunk: Chunk) -> list[McapRecord]:
    """The records of a chunk after its checks (:func:`chunk_data`); DamageError
    otherwise."""
    data = chunk_data(chunk)
    plain = Chunk(compression="", data=data, message_start_time=chunk.message_start_time,
                  message_end_time=chunk.message_end_time, uncompressed_size=len(data),
                  uncompressed_crc=0)
    try:
        return breakup_chunk(plain)
    except PARSE_ERRORS as e:
        raise DamageError(f"records do not parse ({type(e).__name__}: {e})") from e


def read_chunk_at(stream: BinaryIO, offset: int, length: int, size: int) -> Chunk:
    """The Chunk record at ``offset`` of ``length`` bytes (from a chunk index) in a file of
    ``size`` bytes; DamageError when it is not one."""
    if offset < len(MAGIC) or length < _RECORD_HEAD or offset + length > size:
        raise DamageError(f"chunk of {length} bytes at {offset} lies outside the file")
    stream.seek(offset)
    raw = stream.read(length)
    opcode, body_length = raw[0], struct.unpack_from("<Q", raw, 1)[0]
    if opcode != Opcode.CHUNK or body_length != length - _RECORD_HEAD:
        raise DamageError(f"no chunk record there (opcode {opcode:#04x}, length {body_length})")
    return chunk_from_body(memoryview(raw)[_RECORD_HEAD:])


def check_summary_crc(path: Path, stream: BinaryIO, size: int) -> None:
    """BagError when the footer's summary CRC does not match the summary section."""
    footer_at = size - len(MAGIC) - _RECORD_HEAD - _FOOTER_BODY
    if footer_at < len(MAGIC):
        raise BagError(f"{path}: truncated: no footer")
    stream.seek(footer_at)
    raw = stream.read(_RECORD_HEAD + _FOOTER_BODY)
    opcode, length, summary_start, _offsets, crc = struct.unpack("<BQQQI", raw)
    if opcode != Opcode.FOOTER or length != _FOOTER_BODY:
        raise BagError(f"{path}: damaged footer at offset {footer_at}; run "
                       "`hovercraft bag repair`")
    if crc == 0:
        return
    start = summary_start or footer_at
    if not len(MAGIC) <= start <= footer_at:
        raise BagError(f"{path}: damaged footer at offset {footer_at} (summary start "
                       f"{summary_start}); run `hovercraft bag repair`")
    stream.seek(start)
    computed = zlib.crc32(stream.read(footer_at + _RECORD_HEAD + 16 - start))
    if computed != crc:
        raise BagError(f"{path}: damaged summary at offset {start} (CRC mismatch); run "
                       "`hovercraft bag repair`")


def chunk_indexes(summary: Summary) -> list[ChunkIndex]:
    """The summary's chunk indexes in message-time order."""
    return sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time,
                                                        c.chunk_start_offset))


def damaged_chunks(path: Path, stream: BinaryIO, summary: Summary) -> list[DamagedChunk]:
    """Every chunk of the summary that fails its checks."""
    stream.seek(0, io.SEEK_END)
    size = stream.tell()
    out = []
    for index in chunk_indexes(summary):
        try:
            chunk_records(read_chunk_at(stream, index.chunk_start_offset, index.chunk_length,
                                        size))
        except DamageError as e:
            out.append(DamagedChunk(path, index.chunk_start_offset, str(e)))
    return out


def iter_messages(path: Path, stream: BinaryIO, summary: Summary,
                  topics: Iterable[str] | None, start_ns: int | None,
                  end_ns: int | None) -> Iterator[tuple[str, int, int, bytes]]:
    """``(topic, log_time, publish_time, data)`` of a checked file in log-time order, chunk
    by chunk (each chunk's CRC is checked before any of its messages is handed out).

    Raises:
        BagError: a damaged chunk (file and offset named), or a message on a channel the
            summary does not define.
    """
    stream.seek(0, io.SEEK_END)
    size = stream.tell()
    wanted = None if topics is None else set(topics)
    channels = {cid: c.topic for cid, c in summary.channels.items()
                if wanted is None or c.topic in wanted}
    lo = -1 if start_ns is None else start_ns
    hi = float("inf") if end_ns is None else end_ns
    pending: list[tuple[int, int, str, int, bytes]] = []
    sequence = 0
    for index in chunk_indexes(summary):
        while pending and pending[0][0] < index.message_start_time:
            log, _, topic, publish, data = heapq.heappop(pending)
            yield topic, log, publish, data
        if index.message_end_time < lo or index.message_start_time > hi:
            continue
        try:
            records = chunk_records(read_chunk_at(stream, index.chunk_start_offset,
                                                  index.chunk_length, size))
        except DamageError as e:
            raise BagError(f"{DamagedChunk(path, index.chunk_start_offset, str(e))}; "
                           "`hovercraft bag repair` salvages the intact chunks") from e
        for record in records:
            if not isinstance(record, Message):
                continue
            topic = channels.get(record.channel_id)
            if topic is None:
                if record.channel_id not in summary.channels:
                    raise BagError(f"{path}: chunk at offset {index.chunk_start_offset}: "
                                   f"message on unknown channel {record.channel_id}")
                continue
            if lo <= record.log_time <= hi:
                sequence += 1
                heapq.heappush(pending, (record.log_time, sequence, topic,
                                         record.publish_time, record.data))
    while pending:
        log, _, topic, publish, data = heapq.heappop(pending)
        yield topic, log, publish, data


# --- the resync scan, what repair salvages from -------------------------------------------

@dataclass
class Scan:
    """What a record-by-record scan of a file found."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    #: (offset, records) of every intact chunk, in file order
    chunks: list[tuple[int, list[McapRecord]]] = field(default_factory=list)
    #: records outside chunks (messages, metadata, attachments), in file order
    loose: list[McapRecord] = field(default_factory=list)
    damaged: list[DamagedChunk] = field(default_factory=list)
    #: schemas and channels outside chunks (no CRC covers them)
    loose_definitions: list[McapRecord] = field(default_factory=list)
    #: offsets where the record structure was lost (and the scan searched for a chunk)
    lost_at: list[int] = field(default_factory=list)


_LOOSE = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.METADATA, Opcode.ATTACHMENT}
_KNOWN = {int(o) for o in Opcode}


def _parse_loose(opcode: int, body: memoryview) -> McapRecord:
    """A record outside chunks (Schema, Channel, Message, Metadata, Attachment)."""
    from mcap.records import Attachment, Metadata

    stream = ReadDataStream(io.BytesIO(bytes(body)))
    if opcode == Opcode.SCHEMA:
        return Schema.read(stream)
    if opcode == Opcode.CHANNEL:
        return Channel.read(stream)
    if opcode == Opcode.MESSAGE:
        return Message.read(stream, len(body))
    if opcode == Opcode.METADATA:
        return Metadata.read(stream)
    return Attachment.read(stream)


def scan(path: Path) -> Scan:
    """Read ``path`` record by record from the magic on, keeping every intact chunk and
    every parseable record outside chunks, up to the footer or the end of the file.  Where
    a record does not hold together, the scan searches forward for the next chunk whose
    checks pass (a chunk's CRC makes a false match practically impossible)."""
    result = Scan()
    with open(path, "rb") as f:
        size = f.seek(0, io.SEEK_END)
        if size == 0:
            return result
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            view = memoryview(mm)
            try:
                _scan(path, view, size, result)
            finally:
                view.release()
    return result


def _scan(path: Path, view: memoryview, size: int, result: Scan) -> None:
    position = len(MAGIC)
    in_sync = True
    while position + _RECORD_HEAD <= size:
        opcode = view[position]
        (length,) = struct.unpack_from("<Q", view, position + 1)
        end = position + _RECORD_HEAD + length
        if in_sync and (opcode not in _KNOWN or end > size):
            result.lost_at.append(position)
            in_sync = False
        if not in_sync:
            found = _next_chunk(view, position + 1 if opcode != Opcode.CHUNK else position,
                                size)
            if found is None:
                return
            position, in_sync = found, True
            continue
        if opcode in (Opcode.FOOTER, Opcode.DATA_END):
            return              # the summary section is trusted only through its CRC
        body = view[position + _RECORD_HEAD:end]
        if opcode == Opcode.CHUNK:
            try:
                records = chunk_records(chunk_from_body(body))
            except DamageError as e:
                result.damaged.append(DamagedChunk(path, position, str(e)))
                # its length may be the damaged part: look for the next intact chunk
                found = _next_chunk(view, position + 1, size)
                if found is None:
                    return
                position = found
                continue
            for record in records:
                _note(record, result)
            result.chunks.append((position, records))
        elif opcode in _LOOSE:
            try:
                record = _parse_loose(opcode, body)
            except PARSE_ERRORS:
                result.lost_at.append(position)
                in_sync = False
                continue
            if isinstance(record, (Schema, Channel)):
                result.loose_definitions.append(record)   # unchecked: used last
            else:
                result.loose.append(record)
        position = end


def _note(record: McapRecord, result: Scan) -> None:
    if isinstance(record, Schema):
        result.schemas.setdefault(record.id, record)
    elif isinstance(record, Channel):
        result.channels.setdefault(record.id, record)


def _next_chunk(view: memoryview, start: int, size: int) -> int | None:
    """Offset of the next chunk record at or after ``start`` whose checks pass."""
    data = view.obj if isinstance(view.obj, mmap.mmap) else bytes(view)
    position = start
    while True:
        position = data.find(bytes([Opcode.CHUNK]), position)
        if position < 0 or position + _RECORD_HEAD > size:
            return None
        (length,) = struct.unpack_from("<Q", view, position + 1)
        end = position + _RECORD_HEAD + length
        if end <= size:
            try:
                chunk_records(chunk_from_body(view[position + _RECORD_HEAD:end]))
            except DamageError:
                pass
            else:
                return position
        position += 1
