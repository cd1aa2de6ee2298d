"""Play a bag back with its original timing: the scheduling core and its ROS publishers.

What ``ros2 bag play`` does.  :class:`Player` has no ROS types, so that it can be tested with
a fake clock: every message of the bag goes out in log-time order at wall time
``wall_start + (log_time - origin) / rate``, where ``origin`` is the bag's start plus
``start`` seconds, through ``publish`` and ``publish_clock`` callables.
:class:`BagPublishers` supplies them on a node: one publisher per topic with the recorded QoS
(:func:`playback_qos`), so latched topics stay latched.  The ``player`` node
(:mod:`hovercraft_sim.nodes.player_node`) and ``hovercraft bag play`` (:func:`play_bag`) both
play through it.  rclpy is imported on first use only: importing this module needs no ROS.

* ``topics``: play only these (full names); ``remap``: publish topic ``a`` as ``b``;
* ``start`` [s]: begin that far into the bag; the newest message of each latched
  (transient local) topic from before that point goes out first, so that a late start
  still has the walls;
* ``loop``: play again from ``start`` when the end is reached, until stopped;
* ``clock_hz`` > 0: publish the playback time on ``/clock`` at that rate (as
  ``ros2 bag play --clock``); the bag's own ``/clock`` messages are then not played.
"""

from __future__ import annotations

import io
import math
import signal
import statistics
import struct
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

from hovercraft_autopilot.timing import NS_PER_S
from hovercraft_sim.bag.integrity import (
    DamagedChunk,
    DamageError,
    chunk_data,
    chunk_indexes,
    read_chunk_at,
)
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.reader import BagReader
from hovercraft_sim.errors import BagError

CLOCK_TOPIC = "/clock"
#: [s] of wall time the last messages may take to be acknowledged before the player exits
ACK_TIMEOUT = 1.0


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    """``["/a:=/b", ...]`` to ``{"/a": "/b"}``.

    Raises:
        BagError: an item without ``:=`` or with an empty or relative side.
    """
    out: dict[str, str] = {}
    for item in items:
        source, sep, target = item.partition(":=")
        if not sep or not source.startswith("/") or not target.startswith("/") \
                or len(source) < 2 or len(target) < 2:
            raise BagError(f"remap {item!r} must look like /from:=/to (absolute topic names)")
        out[source] = target
    return out


def playback_qos(qos: QosSpec) -> QosSpec:
    """The QoS to publish a recorded topic with: the recorded offer, with a depth of 1
    (transient local) or 10 (volatile) when the recording does not know it (depth 0)."""
    if qos.depth > 0 or qos.history == "keep_all":
        return qos
    depth = 1 if qos.durability == "transient_local" else 10
    return QosSpec(qos.reliability, qos.durability, "keep_last", depth)


@dataclass(frozen=True)
class PlayOptions:
    """How to play a bag (see the module docstring).

    Attributes:
        rate: playback speed factor (> 0; 2.0 plays twice as fast).
        start: offset into the bag [s], >= 0.
        loop: play again from ``start`` at the end.
        topics: full names to play; None: every topic.
        remap: {recorded name: published name}.
        clock_hz: rate of the published /clock [Hz]; 0: none.
        delay: wall time to wait before the first message [s] (discovery).
        wait_for_subscribers: then wait up to this long [s] until every played topic has a
            subscriber (a message published before its subscriber is matched is lost).
    """

    rate: float = 1.0
    start: float = 0.0
    loop: bool = False
    topics: tuple[str, ...] | None = None
    remap: dict[str, str] = field(default_factory=dict)
    clock_hz: float = 0.0
    delay: float = 0.0
    wait_for_subscribers: float = 0.0

    def __post_init__(self) -> None:
        for name, value, lo in (("rate", self.rate, 0.0), ("start", self.start, 0.0),
                                ("clock_hz", self.clock_hz, 0.0), ("delay", self.delay, 0.0),
                                ("wait_for_subscribers", self.wait_for_subscribers, 0.0)):
            if not math.isfinite(value) or value < lo or (name == "rate" and value <= 0.0):
                bound = "> 0" if name == "rate" else f">= {lo:g}"
                raise BagError(f"{name}: {value!r} must be a finite number {bound}")


@dataclass
class PlayStats:
    """What a playback did.

    Attributes:
        published: messages published per (published) topic.
        lateness: for every message, actual minus scheduled wall time [s].
        loops: completed passes over the bag.
    """

    published: dict[str, int] = field(default_factory=dict)
    lateness: list[float] = field(default_factory=list)
    loops: int = 0

    def lateness_summary(self) -> tuple[float, float]:
        """(median, worst) lateness [s]; (0, 0) when nothing was published."""
        if not self.lateness:
            return 0.0, 0.0
        return statistics.median(self.lateness), max(self.lateness)


def played_topics(reader: BagReader, options: PlayOptions) -> dict[str, str]:
    """{recorded topic: published topic} of what ``options`` plays from ``reader``.

    Raises:
        BagError: a requested or remapped topic that the bag does not have.
    """
    names = list(reader.topics) if options.topics is None else list(options.topics)
    for topic in [*names, *options.remap]:
        if topic not in reader.topics:
            raise BagError(f"{reader.path}: no topic {topic!r} in bag (it has "
                           f"{', '.join(sorted(reader.topics)) or 'none'})")
    if options.clock_hz > 0:
        names = [t for t in names if t != CLOCK_TOPIC]
    return {t: options.remap.get(t, t) for t in names}


_MESSAGE_OPCODE = 0x05


def _chunk_messages(stream: BinaryIO, index: Any, size: int, channels: dict[int, str],
                    wanted: set[str], start_ns: int,
                    file: Path) -> Iterator[tuple[str, int, int, bytes]]:
    """The messages of one chunk of ``file`` (``size`` bytes) in file order, after the chunk's
    checks (:func:`hovercraft_sim.bag.integrity.chunk_data`: header, decompression, CRC),
    parsed one at a time (so that no call takes the tens of milliseconds that parsing a whole
    chunk in Python takes).

    Raises:
        BagError: a damaged chunk, naming the file and the chunk's offset.
    """
    try:
        data = chunk_data(read_chunk_at(stream, index.chunk_start_offset, index.chunk_length,
                                        size))
    except DamageError as e:
        raise BagError(f"{DamagedChunk(file, index.chunk_start_offset, str(e))}; "
                       "`hovercraft bag repair` salvages the intact chunks") from e
    view = memoryview(data)
    pos, end = 0, len(data)
    while pos + 9 <= end:
        opcode = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if opcode == _MESSAGE_OPCODE:
            channel_id, _seq, log_ns, publish_ns = struct.unpack_from("<HIQQ", data, pos + 9)
            topic = channels.get(channel_id)
            if topic in wanted and log_ns >= start_ns:
                yield topic, log_ns, publish_ns, bytes(view[pos + 31:pos + 9 + length])
        pos += 9 + length


def timed_messages(reader: BagReader, topics: Sequence[str],
                   start_ns: int) -> Iterator[tuple[str, int, int, bytes]]:
    """``(topic, log_time_ns, publish_time_ns, cdr)`` of ``topics`` from ``start_ns`` on, in
    log-time order, read chunk by chunk and record by record.

    Bags whose chunks follow each other in time (every bag a recorder writes) are read this
    way; otherwise (overlapping chunks or files) :meth:`BagReader.raw_messages` sorts them.
    """
    plans = []
    previous_end = -1
    for file, summary in zip(reader.files, reader.summaries, strict=True):
        chunks = chunk_indexes(summary)
        counted = summary.statistics.message_count if summary.statistics else 0
        ordered = bool(chunks) or counted == 0
        for chunk in chunks:
            if chunk.message_start_time < previous_end:
                ordered = False
            previous_end = max(previous_end, chunk.message_end_time)
        if not ordered:
            yield from reader.raw_messages(topics, start_ns=start_ns)
            return
        channels = {cid: c.topic for cid, c in summary.channels.items()}
        plans.append((file, [c for c in chunks if c.message_end_time >= start_ns], channels))
    wanted = set(topics)
    for file, chunks, channels in plans:
        try:
            with open(file, "rb") as stream:
                size = stream.seek(0, io.SEEK_END)
                for chunk in chunks:
                    yield from _chunk_messages(stream, chunk, size, channels, wanted, start_ns,
                                               file)
        except OSError as e:
            raise BagError(f"cannot read {file}: {e}") from e
        except (struct.error, ValueError, UnicodeDecodeError) as e:
            raise BagError(f"{file}: corrupt chunk ({e})") from e


class Player:
    """Publishes a bag's messages at their recorded pace through callables.

    Args:
        reader: the bag.
        options: what and how to play.
        publish: ``publish(topic, cdr)``, called with the published topic name.
        publish_clock: ``publish_clock(time_ns)``, needed when ``options.clock_hz`` > 0.
        ready: whether every played topic has a subscriber (``options.wait_for_subscribers``).
        now: a monotonic clock [s] (default ``time.monotonic``).
        sleep: sleeps a number of seconds (default ``time.sleep``).
    """

    def __init__(self, reader: BagReader, options: PlayOptions,
                 publish: Callable[[str, bytes], None],
                 publish_clock: Callable[[int], None] | None = None,
                 now: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep,
                 ready: Callable[[], bool] = lambda: True) -> None:
        if options.clock_hz > 0 and publish_clock is None:
            raise BagError("clock_hz > 0 needs a publish_clock callable")
        self.reader = reader
        self.options = options
        self.topics = played_topics(reader, options)
        self._publish = publish
        self._publish_clock = publish_clock
        self._now = now
        self._sleep = sleep
        self._ready = ready
        self.origin_ns = reader.start_ns + round(options.start * NS_PER_S)
        self.stats = PlayStats()

    def _latched_before_start(self) -> list[tuple[str, int, bytes]]:
        latched = [t for t in self.topics if self.reader.topics[t].qos.durability ==
                   "transient_local"]
        if not latched or self.origin_ns <= self.reader.start_ns:
            return []
        newest: dict[str, tuple[str, int, bytes]] = {}
        for topic, log_ns, _pub_ns, data in self.reader.raw_messages(
                latched, end_ns=self.origin_ns - 1):
            newest[topic] = (topic, log_ns, data)
        return sorted(newest.values(), key=lambda item: item[1])

    def _wait_until(self, due: float, stop: Callable[[], bool]) -> bool:
        """Sleep until wall time ``due``, publishing /clock on the way; False if stopped."""
        while True:
            if stop():
                return False
            now = self._now()
            if self._clock_period and self._next_clock <= min(due, now):
                self._tick_clock()
                continue
            target = min(due, self._next_clock) if self._clock_period else due
            if now >= due:
                return True
            self._sleep(min(target - now, 0.1))

    def _tick_clock(self) -> None:
        assert self._publish_clock is not None
        elapsed = self._next_clock - self._wall0
        self._publish_clock(self._pass_origin + round(elapsed * self.options.rate * NS_PER_S))
        self._next_clock += self._clock_period

    def run(self, stop: Callable[[], bool] = lambda: False) -> PlayStats:
        """Play (every pass when looping) until the end or until ``stop()`` is true."""
        opts = self.options
        self._clock_period = 0.0           # no /clock before the first message is due
        self._pass_origin = self.origin_ns
        if not self._wait_until(self._now() + opts.delay, stop):
            return self.stats
        give_up = self._now() + opts.wait_for_subscribers
        while opts.wait_for_subscribers and not self._ready() and self._now() < give_up:
            if not self._wait_until(self._now() + 0.01, stop):
                return self.stats
        self._clock_period = 1.0 / opts.clock_hz if opts.clock_hz > 0 else 0.0
        for topic, _log_ns, data in self._latched_before_start():
            self._send(topic, data, 0.0)
        selected = list(self.topics)
        while True:
            first = True
            for topic, log_ns, _pub_ns, data in timed_messages(self.reader, selected,
                                                                self.origin_ns):
                if first:    # the clock starts once the first chunk has been read
                    first = False
                    self._wall0 = self._now()
                    self._next_clock = self._wall0
                due = self._wall0 + (log_ns - self.origin_ns) / NS_PER_S / opts.rate
                if not self._wait_until(due, stop):
                    return self.stats
                self._send(topic, data, self._now() - due)
            self.stats.loops += 1
            if not opts.loop or stop():
                return self.stats

    def _send(self, topic: str, data: bytes, late: float) -> None:
        target = self.topics[topic]
        self._publish(target, data if isinstance(data, bytes) else bytes(data))
        self.stats.published[target] = self.stats.published.get(target, 0) + 1
        self.stats.lateness.append(late)


def spacing_errors(recorded_ns: Sequence[int], received_s: Sequence[float],
                   rate: float = 1.0) -> list[float]:
    """Per consecutive pair: received spacing minus recorded spacing / rate [s]."""
    if len(recorded_ns) != len(received_s):
        raise ValueError(f"{len(recorded_ns)} recorded times but {len(received_s)} received")
    return [(received_s[i] - received_s[i - 1]) - (recorded_ns[i] - recorded_ns[i - 1])
            / NS_PER_S / rate for i in range(1, len(recorded_ns))]


# --- on a ROS graph ------------------------------------------------------------------------

#: least history [messages] of a played reliable, volatile, keep-last topic: the depth is not
#: part of QoS matching, so subscribers still see the recorded offer, but a subscriber that
#: falls behind for a moment (a loaded machine: 10 messages are 50 ms of a 100 Hz topic at
#: twice the speed) has the messages resent instead of losing those beyond the recorded 10
RELIABLE_PLAY_DEPTH = 1000


def qos_profile(qos: QosSpec) -> Any:
    """An rclpy ``QoSProfile`` for a recorded offer (unknown depth: see :func:`playback_qos`;
    a reliable, volatile, keep-last topic keeps at least :data:`RELIABLE_PLAY_DEPTH`
    messages; a latched one keeps its recorded depth, which is what a late subscriber gets)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    q = playback_qos(qos)
    depth = max(q.depth, 1)
    if q.reliability == "reliable" and q.durability == "volatile" and q.history == "keep_last":
        depth = max(depth, RELIABLE_PLAY_DEPTH)
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if q.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if q.reliability == "best_effort"
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if q.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE))


class BagPublishers:
    """The publishers of a bag's played topics on ``node``, and the :class:`Player` feeding them.

    One publisher per played topic, typed from the bag's schema name and offered with the
    recorded QoS (:func:`qos_profile`); CDR bytes are published as they were recorded.  With
    ``options.clock_hz`` > 0, the playback time goes out on ``/clock``.

    Args:
        node: an rclpy node to create the publishers on.
        reader: the bag.
        options: what and how to play.

    Raises:
        BagError: a played topic whose message type has no installed Python class (topics
            of tf2_msgs/msg/TFMessage are then left out with a warning instead: tf2_msgs is
            not among the ROS wheels on PyPI, and nothing here could subscribe to them).
    """

    def __init__(self, node: Any, reader: BagReader, options: PlayOptions) -> None:
        from hovercraft_sim.bag.schema import message_class

        self.node = node
        self.reader = reader
        self.options = options
        self.player = Player(reader, options, self._publish, self._publish_clock,
                             ready=self._subscribed)
        self.publishers_by_topic: dict[str, Any] = {}
        for recorded, published in list(self.player.topics.items()):
            info = reader.topics[recorded]
            try:
                cls = message_class(info.msg_type)
            except BagError as e:
                if info.msg_type.endswith("TFMessage"):
                    node.get_logger().warn(f"not playing {recorded}: {e}")
                    del self.player.topics[recorded]
                    continue
                raise BagError(f"{reader.path}: topic {recorded!r}: {e}") from e
            self.publishers_by_topic[published] = node.create_publisher(
                cls, published, qos_profile(info.qos))
        self._clock_pub = None
        if options.clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, 10)

    def _subscribed(self) -> bool:
        return all(p.get_subscription_count() > 0 for p in self.publishers_by_topic.values())

    def _publish(self, topic: str, data: bytes) -> None:
        pub = self.publishers_by_topic.get(topic)
        if pub is not None:
            pub.publish(data)

    def _publish_clock(self, ns: int) -> None:
        from hovercraft_autopilot.messages import clock_msg

        assert self._clock_pub is not None
        self._clock_pub.publish(clock_msg(ns))

    def play(self, stop: Callable[[], bool] | None = None) -> PlayStats:
        """Play until the end (or, looping, until ``stop()`` is true or rclpy shuts down),
        then wait (at most :data:`ACK_TIMEOUT`) until every subscriber has the last
        messages: a player that exits at once can leave them undelivered."""
        import rclpy
        from rclpy.duration import Duration

        def stopped() -> bool:
            return (stop is not None and stop()) or not rclpy.ok(context=self.node.context)

        stats = self.player.run(stopped)
        end = time.monotonic() + ACK_TIMEOUT
        unacked = [p.topic_name for p in self.publishers_by_topic.values()
                   if not p.wait_for_all_acked(Duration(seconds=max(0.0,
                                                                    end - time.monotonic())))]
        if unacked:
            self.node.get_logger().warn(f"the last messages on {', '.join(unacked)} were not "
                                        f"acknowledged by every subscriber within "
                                        f"{ACK_TIMEOUT} s")
        return stats


def play_bag(bag: str, options: PlayOptions, args: list[str] | None = None) -> PlayStats:
    """Init rclpy in a context of its own, play ``bag`` from a node named ``player`` until the
    end or SIGINT/SIGTERM, shut down.  Used by ``hovercraft bag play``.

    Raises:
        BagError: an unreadable bag, a topic it lacks, a type with no Python class.
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    stopping = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stopping.set())
                for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        node = Node("player", context=context)
        return BagPublishers(node, BagReader(bag), options).play(stopping.is_set)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
