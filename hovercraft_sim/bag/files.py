"""Finding a bag's .mcap files and opening their summaries, checked.

A bag is a directory (``metadata.yaml`` naming its files, or only ``.mcap`` files) or a single
``.mcap`` file.  A summary is trusted only when the file ends in the MCAP magic, the footer's
summary CRC holds (:func:`hovercraft_sim.bag.integrity.check_summary_crc`) and it has a
Statistics record; otherwise the file was cut or damaged and ``hovercraft bag repair`` is
named in the error.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.reader import SeekingReader
from mcap.summary import Summary

from hovercraft_sim.bag.integrity import PARSE_ERRORS, check_summary_crc
from hovercraft_sim.bag.well_known import MAGIC, METADATA_FILE, STORAGE_IDENTIFIER
from hovercraft_sim.errors import BagError


def check_magic(path: Path, stream: BinaryIO) -> None:
    """BagError when ``stream`` (the file ``path``) is empty or does not start as MCAP."""
    stream.seek(0)
    head = stream.read(len(MAGIC))
    if not head:
        raise BagError(f"{path}: empty file (nothing recoverable)")
    if head != MAGIC:
        raise BagError(f"{path}: not an MCAP file (bad magic)")


def _truncated(path: Path) -> BagError:
    """The error of a file without a summary."""
    return BagError(f"{path}: truncated: no summary (run `hovercraft bag repair`)")


def read_summary(path: Path, stream: BinaryIO) -> Summary:
    """The summary of an MCAP file that was closed properly; BagError otherwise."""
    check_magic(path, stream)
    stream.seek(0, io.SEEK_END)
    size = stream.tell()
    if size < 2 * len(MAGIC):
        raise _truncated(path)
    stream.seek(size - len(MAGIC))
    if stream.read(len(MAGIC)) != MAGIC:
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


def bag_files(path: Path) -> tuple[Path | None, list[Path], dict[str, Any] | None]:
    """(bag directory or None, .mcap files in order, parsed metadata.yaml or None) of a bag
    directory, its metadata.yaml, or a .mcap file.

    Raises:
        BagError: missing path, unreadable or non-mcap metadata.yaml, listed files missing,
            a directory with neither metadata.yaml nor a .mcap file.
    """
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


