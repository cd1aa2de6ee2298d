"""``hovercraft bag``: inspect, plot, export, repair, play and replay recorded flights.

Subcommands::

    hovercraft bag info DIR [--json]
    hovercraft bag plot DIR [--out PNG] [--namespace NS]
    hovercraft bag export DIR --csv OUT [--topics T ...]
    hovercraft bag repair DIR
    hovercraft bag play DIR [--rate R] [--start S] [--loop] [--topics T ...]
                            [--remap /a:=/b ...] [--clock [HZ]] [--delay S]
                            [--wait-for-subscribers S]
    hovercraft bag replay-autopilot DIR [--params FILE] [--tolerance X] [--json]

``DIR`` is a bag directory (``metadata.yaml`` + ``.mcap``) or a single ``.mcap`` file, from
``hovercraft run``, ``hovercraft graph``, the ``recorder`` node, ``ros2 bag record`` or a
real hovercraft.  Errors are one line naming the path, topic or flag and the bad value
(exit status 2), a damaged chunk by its file and byte offset; ``replay-autopilot`` exits
with 1 when the commands diverge beyond the tolerance, ``info`` with 1 when it lists
damaged chunks.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import datetime as _dt
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hovercraft_sim.bag.reader import BagReader
from hovercraft_sim.commands.args import check_non_negative, check_positive
from hovercraft_sim.errors import BagError

EXIT_OK, EXIT_DIVERGED = 0, 1
EXIT_DAMAGED = 1            #: ``bag info``: the bag has damaged chunks (they are listed)


# --- info ----------------------------------------------------------------------------------

def _human_size(n: int) -> str:
    size = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.1f} {unit}" if unit != "B" else f"{n} B"
        size /= 1024
    return f"{n} B"  # pragma: no cover


def _time_text(ns: int) -> str:
    stamp = _dt.datetime.fromtimestamp(ns / 1e9, _dt.timezone.utc)
    return f"{stamp:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} ({ns / 1e9:.9f})"


def bag_info(path: str | Path) -> dict[str, Any]:
    """What ``hovercraft bag info`` prints, as a dict (sizes [bytes], times [ns], rates
    [Hz]: (count - 1) / (last - first log time) per topic)."""
    reader = BagReader(path)
    damaged = reader.damaged_chunks()
    first: dict[str, int] = {}
    last: dict[str, int] = {}
    if not damaged:          # rates need every message; a damaged bag shows none
        for topic, log_ns, _pub, _data in reader.raw_messages():
            first.setdefault(topic, log_ns)
            last[topic] = log_ns
    topics = []
    for name, info in reader.topics.items():
        span = last.get(name, 0) - first.get(name, 0)
        rate = (info.count - 1) / (span / 1e9) if info.count > 1 and span > 0 else None
        topics.append({"name": name, "type": info.msg_type, "count": info.count, "rate": rate,
                       "reliability": info.qos.reliability, "durability": info.qos.durability,
                       "depth": info.qos.depth})
    return {
        "path": str(reader.path),
        "files": [str(f.name) for f in reader.files],
        "size": sum(f.stat().st_size for f in reader.files),
        "has_metadata_yaml": reader.metadata is not None,
        "ros_distro": ((reader.metadata or {}).get("rosbag2_bagfile_information", {})
                       .get("ros_distro", "")),
        "start_ns": reader.start_ns, "end_ns": reader.end_ns, "duration_ns": reader.duration_ns,
        "message_count": reader.message_count,
        "topics": topics,
        "damaged_chunks": [{"file": str(d.file), "offset": d.offset, "reason": d.reason}
                           for d in damaged],
    }


def format_info(info: dict[str, Any]) -> str:
    """``ros2 bag info``'s layout, with a rate and the QoS per topic."""
    lines = [
        f"Files:             {', '.join(info['files'])}",
        f"Bag size:          {_human_size(info['size'])}",
        "Storage id:        mcap",
        f"ROS Distro:        {info['ros_distro'] or 'unknown'}",
        f"Duration:          {info['duration_ns'] / 1e9:.9f}s",
        f"Start:             {_time_text(info['start_ns'])}",
        f"End:               {_time_text(info['end_ns'])}",
        f"Messages:          {info['message_count']}",
    ]
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    type_width = max((len(t["type"]) for t in info["topics"]), default=0)
    for i, t in enumerate(info["topics"]):
        rate = f"{t['rate']:8.2f} Hz" if t["rate"] is not None else f"{'-':>8s}   "
        head = "Topic information: " if i == 0 else " " * 19
        lines.append(f"{head}Topic: {t['name']:{width}s} | Type: {t['type']:{type_width}s} | "
                     f"Count: {t['count']:7d} | Rate: {rate} | QoS: {t['reliability']}, "
                     f"{t['durability']} | Serialization Format: cdr")
    if not info["topics"]:
        lines.append("Topic information:")
    damaged = info.get("damaged_chunks", [])
    if damaged:
        lines.append(f"Damaged chunks:    {len(damaged)} (their messages are counted above but "
                     "cannot be read; `hovercraft bag repair` salvages the intact chunks)")
        lines += [f"                   {Path(d['file']).name} at offset {d['offset']}: "
                  f"{d['reason']}" for d in damaged]
    if not info["has_metadata_yaml"]:
        lines.append(f"note: {info['path']} has no metadata.yaml; ros2 bag needs one "
                     "(hovercraft bag repair writes it)")
    return "\n".join(lines)


def cmd_info(args: argparse.Namespace) -> int:
    """``hovercraft bag info``; exit status 1 when a chunk is damaged (listed)."""
    info = bag_info(args.bag)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return EXIT_DAMAGED if info["damaged_chunks"] else EXIT_OK


# --- plot ----------------------------------------------------------------------------------

def cmd_plot(args: argparse.Namespace) -> int:
    """``hovercraft bag plot``: the figure code of the reproduction (Fig. 3 layout)."""
    from hovercraft_autopilot.conventions import full_name
    from hovercraft_sim.data.plots import plot_series, read_series

    path = Path(args.bag)
    reader = BagReader(path)
    wanted = [full_name(t, args.namespace) for t in
              ("ground_truth/odom", "heading_setpoint", "cmd_wrench", "eye/left_15")]
    if not any(t in reader.topics for t in wanted):
        raise BagError(f"{path}: nothing to plot: none of {', '.join(wanted)} is in the bag "
                       "(see --namespace)")
    out = Path(args.out) if args.out else (path / "flight.png" if path.is_dir()
                                           else path.with_suffix(".png"))
    series = read_series(path, args.namespace)
    try:
        written = plot_series(series, out, title=path.resolve().name)
    except OSError as e:
        raise BagError(f"cannot write {out}: {e.strerror or e}") from e
    print(f"plot: {written}")
    return EXIT_OK


# --- export --------------------------------------------------------------------------------

def _is_message(value: Any) -> bool:
    return hasattr(value, "get_fields_and_field_types")


def _plain(value: Any) -> Any:
    """A message field as JSON-friendly plain values."""
    if _is_message(value):
        return {name: _plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value
        return [_plain(v) for v in items]
    return value


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value)
    return json.dumps(_plain(value), separators=(",", ":"))


def flatten(msg: Any, prefix: str = "") -> Iterator[tuple[str, str]]:
    """(column, text) for every field of ``msg``: nested messages as ``a.b``, fixed-size
    arrays one column per element (``a.0``), variable-length sequences as one JSON cell;
    floats as the shortest text that reads back to the same value."""
    for name, field_type in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        key = f"{prefix}{name}"
        if _is_message(value):
            yield from flatten(value, f"{key}.")
        elif field_type.endswith("]") and "[" in field_type and "<=" not in field_type:
            for i, item in enumerate(value.tolist() if hasattr(value, "tolist") else value):
                if _is_message(item):
                    yield from flatten(item, f"{key}.{i}.")
                else:
                    yield f"{key}.{i}", _cell(item)
        else:
            yield key, _cell(value)


def csv_name(topic: str) -> str:
    """File name of a topic's CSV: ``/hovercraft/eye/left_15`` -> ``hovercraft.eye.left_15.csv``."""
    return topic.strip("/").replace("/", ".") + ".csv"


def export_csv(path: str | Path, out: str | Path, topics: list[str] | None = None) -> list[Path]:
    """One CSV per topic in directory ``out``: columns ``log_time_ns`` then the flattened
    fields (:func:`flatten`).  Returns the files written.

    Raises:
        BagError: unreadable bag, unknown topic or message type, ``out`` not writable.
    """
    reader = BagReader(path)
    selected = topics if topics else list(reader.topics)
    target = Path(out)
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BagError(f"cannot create CSV directory {target}: {e.strerror or e}") from e
    files: dict[str, Any] = {}
    writers: dict[str, Any] = {}
    written: list[Path] = []
    current = target
    try:
        for topic, log_ns, msg in reader.messages(selected):
            writer = writers.get(topic)
            row = list(flatten(msg))
            if writer is None:
                current = target / csv_name(topic)
                files[topic] = open(current, "w", newline="", encoding="utf-8")  # noqa: SIM115
                writer = writers[topic] = csv.writer(files[topic])
                writer.writerow(["log_time_ns", *(k for k, _ in row)])
                written.append(current)
            writer.writerow([log_ns, *(v for _, v in row)])
        for topic in selected:
            if topic not in files:          # a topic without messages: header only
                current = target / csv_name(topic)
                current.write_text("log_time_ns\n", encoding="utf-8")
                written.append(current)
        for topic, stream in files.items():
            current = target / csv_name(topic)
            stream.close()
    except OSError as e:
        raise BagError(f"cannot write {current}: {e.strerror or e}") from e
    finally:
        for stream in files.values():
            with contextlib.suppress(OSError):
                stream.close()
    return written


def cmd_export(args: argparse.Namespace) -> int:
    """``hovercraft bag export``."""
    files = export_csv(args.bag, args.csv, args.topics)
    print(f"wrote {len(files)} CSV files to {args.csv}")
    return EXIT_OK


# --- repair --------------------------------------------------------------------------------

def cmd_repair(args: argparse.Namespace) -> int:
    """``hovercraft bag repair``: rewrite a cut or damaged bag from every intact chunk."""
    from hovercraft_sim.bag.salvage import repair_bag

    result = repair_bag(Path(args.bag))
    after = BagReader(result.path)
    if not result.changed:
        note = "; wrote metadata.yaml" if result.wrote_metadata else ", nothing to repair"
        print(f"{result.path}: intact{note} ({after.message_count} messages)")
        return EXIT_OK
    for report in result.files:
        if report.state != "intact":
            print(f"{result.path}: {report.describe()}")
    print(f"{result.path}: now {after.message_count} messages on {len(after.topics)} topics, "
          f"{after.duration_ns / 1e9:.3f} s")
    return EXIT_OK


# --- play ----------------------------------------------------------------------------------

def cmd_play(args: argparse.Namespace) -> int:
    """``hovercraft bag play``."""
    from hovercraft_sim.data.player import PlayOptions, parse_remaps, play_bag

    check_positive("--rate", args.rate)
    for flag in ("--start", "--clock", "--delay", "--wait-for-subscribers"):
        check_non_negative(flag, getattr(args, flag[2:].replace("-", "_")))
    options = PlayOptions(rate=args.rate, start=args.start, loop=args.loop,
                          topics=tuple(args.topics) if args.topics else None,
                          remap=parse_remaps(args.remap or []), clock_hz=args.clock,
                          delay=args.delay, wait_for_subscribers=args.wait_for_subscribers)
    BagReader(args.bag)               # bad input is reported before rclpy starts
    stats = play_bag(args.bag, options)
    median, worst = stats.lateness_summary()
    print(f"published {sum(stats.published.values())} messages on {len(stats.published)} "
          f"topics; lateness median {median * 1e3:.2f} ms, worst {worst * 1e3:.2f} ms")
    return EXIT_OK


# --- replay-autopilot ----------------------------------------------------------------------

def cmd_replay(args: argparse.Namespace) -> int:
    """``hovercraft bag replay-autopilot``."""
    from hovercraft_sim.data.replay import DEFAULT_TOLERANCE, replay_from_files

    setpoint = None if args.setpoint is None else math.radians(args.setpoint)
    tolerance = DEFAULT_TOLERANCE if args.tolerance is None else \
        check_non_negative("--tolerance", args.tolerance)
    report = replay_from_files(args.bag, args.params, namespace=args.namespace,
                               tolerance=tolerance, initial_setpoint=setpoint)
    print(json.dumps(report.as_dict(), indent=2) if args.json else report.text())
    return EXIT_DIVERGED if report.diverged() else EXIT_OK


# --- parser --------------------------------------------------------------------------------

def register(subparsers: Any) -> None:
    """Add ``bag`` and its subcommands to the ``hovercraft`` parser."""
    from hovercraft_autopilot.conventions import NAMESPACE

    bag = subparsers.add_parser("bag", help="inspect, plot, export, repair, play and replay bags",
                                description=__doc__.split("\n")[0])
    sub = bag.add_subparsers(dest="bag_command", required=True)

    info = sub.add_parser("info", help="topics, types, counts, rates, duration, size")
    info.add_argument("bag", help="bag directory or .mcap file")
    info.add_argument("--json", action="store_true", help="print as JSON")
    info.set_defaults(func=cmd_info)

    plot = sub.add_parser("plot", help="trajectory over the walls and the Fig. 3 time series")
    plot.add_argument("bag", help="bag directory or .mcap file")
    plot.add_argument("--out", help="PNG to write (default: DIR/flight.png)")
    plot.add_argument("--namespace", default=NAMESPACE, help="namespace of the graph topics")
    plot.set_defaults(func=cmd_plot)

    export = sub.add_parser("export", help="one CSV per topic, fields flattened")
    export.add_argument("bag", help="bag directory or .mcap file")
    export.add_argument("--csv", required=True, help="directory for the CSV files")
    export.add_argument("--topics", nargs="+", help="only these topics (full names)")
    export.set_defaults(func=cmd_export)

    rep = sub.add_parser("repair", help="close a bag cut by a kill or a full disk, or salvage "
                         "the intact chunks of a damaged one")
    rep.add_argument("bag", help="bag directory or .mcap file")
    rep.set_defaults(func=cmd_repair)

    play = sub.add_parser("play", help="publish a bag with its timing and QoS")
    play.add_argument("bag", help="bag directory or .mcap file")
    play.add_argument("--rate", type=float, default=1.0, help="speed factor")
    play.add_argument("--start", type=float, default=0.0,
                      help="start this far into the bag [s]")
    play.add_argument("--loop", action="store_true", help="play again at the end")
    play.add_argument("--topics", nargs="+", help="only these topics (full names)")
    play.add_argument("--remap", nargs="+", metavar="FROM:=TO", help="publish FROM as TO")
    play.add_argument("--clock", type=float, nargs="?", const=40.0, default=0.0,
                      metavar="HZ", help="publish the playback time on /clock "
                      "(default 40 Hz when given without a rate)")
    play.add_argument("--delay", type=float, default=0.0,
                      help="wait this long before the first message [s]")
    play.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                      help="then wait up to S seconds until every played topic has a subscriber")
    play.set_defaults(func=cmd_play)

    replay = sub.add_parser("replay-autopilot",
                            help="feed the recorded sensors to the autopilot, compare commands")
    replay.add_argument("bag", help="bag directory or .mcap file")
    replay.add_argument("--params", help="parameter file (config/*.yaml format)")
    replay.add_argument("--tolerance", type=float, default=None,
                        help="largest accepted difference [N, N m, rad, -] (default 1e-9)")
    replay.add_argument("--setpoint", type=float, default=None,
                        help="initial heading set-point [deg] (default: the first recorded)")
    replay.add_argument("--namespace", default=NAMESPACE, help="namespace of the graph topics")
    replay.add_argument("--json", action="store_true", help="print the report as JSON")
    replay.set_defaults(func=cmd_replay)
