"""``recorder`` node: every topic of the graph (or a chosen set) into a rosbag2 MCAP bag.

Writes the bag directory ``output`` with :class:`hovercraft_sim.bag.writer.BagWriter` (metadata.yaml
version 9, ros2msg schemas from the installed definitions, cdr messages, channel metadata
``offered_qos_profiles`` and ``topic_type_hash``, statistics, indexes, zstd chunks), the way
``ros2 bag record`` does:

* messages are taken as CDR bytes (``raw=True`` subscriptions), never deserialized;
* ``log_time`` is the receive time on the node's clock (simulated time with
  ``use_sim_time:=true``, as in ``hovercraft graph``), kept non-decreasing
  (``max(now, last)``); ``publish_time`` is the same time (rclpy's events executor, which
  keeps up where the Python executors do not, does not hand over the sender's timestamp).
  Messages that arrive while a simulated clock has not started
  yet (reads 0) are held and written at the clock's first reading;
* each subscription's QoS matches the publishers' offers (``get_publishers_info_by_topic``:
  best effort if any publisher is best effort, transient local if all publishers are, as
  rosbag2 does), keep last ``queue_depth``; the offer is written into the channel metadata
  (depth 0: the graph does not tell publishers' depths, as rosbag2 records it);
* topics are discovered every ``discovery_period`` (wall time); ``topics`` (names), ``regex``
  and ``exclude`` choose which; with ``graph_topics:=true`` the topics of the hovercraft graph
  (:data:`hovercraft_sim.data.recording.TOPICS` in the node's namespace, ``/clock`` global) are
  subscribed at start, before their publishers exist, so that nothing they publish later is
  missed;
* a chunk is closed and written after ``chunk_size`` bytes or ``max_chunk_duration`` of log
  time (1 s by default, about 170 kB of the graph's data), so a SIGKILL loses at most about
  one second of data; ``hovercraft bag repair DIR`` recovers the rest.

SIGINT, SIGTERM and SIGHUP stop spinning between two callbacks (never in the middle of a write),
deliver what is still queued (``drain`` seconds) and close the bag.  An output directory
that cannot be created or written is reported at start (one line naming the path, exit
code 1); a write error while recording (a full disk) stops the recording, closes what can
be closed and exits with code 1.  A topic whose type is not installed is skipped with a
warning.  The recorder only subscribes: it can never stall or take down a publisher.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from geometry_msgs.msg import TransformStamped
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hovercraft_autopilot.conventions import TRANSFORM_TYPE, full_name
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.nodes.parameters import declare_read_only
from hovercraft_autopilot.nodes.process import error_line, run_node, spin_until
from hovercraft_autopilot.nodes.qos import all_peers_matched
from hovercraft_autopilot.nodes.readiness import LIVE_URL, READY
from hovercraft_autopilot.nodes.resume import HELD_SETPOINT
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.schema import message_class, message_definition
from hovercraft_sim.bag.writer import BagWriter
from hovercraft_sim.data.recording import TF_BAG_TOPICS, TOPICS, default_bag_dir
from hovercraft_sim.data.tf import (
    TF_TOPICS,
    TF_TYPE,
    StaticTransforms,
    tf_message_cdr_of_transform,
)
from hovercraft_sim.errors import BagError
from hovercraft_sim.sim.schemas import RECORDER_SCALARS
from hovercraft_sim.sim.schemas import recorder as recorder_schema

# --- plain-value helpers (no ROS types) ----------------------------------------------------

def matched_qos(offers: Sequence[tuple[str, str]], fallback: QosSpec | None = None) -> QosSpec:
    """The QoS to subscribe with and to record, from the publishers' offers.

    Args:
        offers: one ``(reliability, durability)`` per publisher, policy names as in
            :class:`~hovercraft_sim.bag.qos.QosSpec` (``"reliable"``/``"best_effort"``,
            ``"volatile"``/``"transient_local"``).
        fallback: what to use when there is no publisher (default: reliable, volatile).

    Returns:
        Best effort if any publisher is best effort (a reliable reader would not match it),
        transient local only if every publisher is (a transient-local reader does not match a
        volatile writer); keep last, depth 0 (unknown: the graph does not tell publishers'
        depths).
    """
    if not offers:
        return fallback or QosSpec(depth=0)
    reliability = "best_effort" if any(r == "best_effort" for r, _ in offers) else "reliable"
    durability = ("transient_local" if all(d == "transient_local" for _, d in offers)
                  else "volatile")
    return QosSpec(reliability=reliability, durability=durability, depth=0)


def compatible(subscribed: QosSpec, offers: Sequence[tuple[str, str]]) -> bool:
    """Whether a reader with ``subscribed`` QoS matches every one of the ``offers``."""
    for reliability, durability in offers:
        if subscribed.reliability == "reliable" and reliability == "best_effort":
            return False
        if subscribed.durability == "transient_local" and durability == "volatile":
            return False
    return True


#: the graph's bring-up topics (msg_conventions.md, "Bring-up": readiness, the live view's
#: address, the set-point the heading lock holds for a restart), relative to its
#: namespace, and the suffix of a managed node's lifecycle transitions
BRING_UP = (READY, LIVE_URL, HELD_SETPOINT)
TRANSITION_EVENT = "/transition_event"


def select_topics(available: Iterable[tuple[str, Sequence[str]]], names: Sequence[str],
                  regex: str, exclude: str) -> tuple[dict[str, str], dict[str, str]]:
    """Which of the ``available`` (topic, types) to record.

    A topic named in ``names`` is always taken; with no names and no regex, every topic is;
    ``regex`` (``re.search``) adds matching topics; ``exclude`` removes matching topics that
    are not named explicitly.  Returns ``({topic: type}, {topic: reason skipped})``: a topic
    with several types is skipped.
    """
    chosen: dict[str, str] = {}
    skipped: dict[str, str] = {}
    pattern = re.compile(regex) if regex else None
    excluded = re.compile(exclude) if exclude else None
    wanted = set(names)
    for topic, types in available:
        named = topic in wanted
        if not named:
            if wanted and pattern is None:
                continue
            if pattern is not None and not pattern.search(topic):
                continue
            if excluded is not None and excluded.search(topic):
                continue
        if len(types) != 1:
            skipped[topic] = f"{len(types)} types ({', '.join(types)})"
            continue
        chosen[topic] = types[0]
    return chosen, skipped


def graph_topics(namespace: str) -> dict[str, tuple[str, QosSpec]]:
    """Every topic of the hovercraft graph in ``namespace``: {full name: (type, QoS)}."""
    ns = namespace.rstrip("/")
    return {full_name(t, ns) if ns else f"/{t.lstrip('/')}": (msg_type, qos)
            for t, msg_type, qos in TOPICS}


@dataclass
class LogClock:
    """Log times [ns] from a clock that may not have started (0) or may step back.

    ``stamp(now)`` returns ``None`` while the clock reads 0 (a simulated clock before its
    first /clock message), else ``max(now, last)`` and never less than 1.
    """

    last: int = 0

    def stamp(self, now_ns: int) -> int | None:
        """The log time for a message received at ``now_ns`` [ns], or None if not yet."""
        if now_ns <= 0:
            return None
        self.last = max(now_ns, self.last, 1)
        return self.last


# --- the node ------------------------------------------------------------------------------

_RELIABILITY = {ReliabilityPolicy.RELIABLE: "reliable",
                ReliabilityPolicy.BEST_EFFORT: "best_effort"}
_DURABILITY = {DurabilityPolicy.TRANSIENT_LOCAL: "transient_local",
               DurabilityPolicy.VOLATILE: "volatile"}


def _profile(qos: QosSpec, depth: int) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if qos.reliability == "best_effort"
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE))


@dataclass
class _Recorded:
    """One recorded topic: its subscription and bookkeeping."""

    msg_type: str
    qos: QosSpec                      #: the subscription's QoS
    subscription: Any = None
    registered: bool = False          #: channel written to the bag
    received: int = 0
    lost: int = 0


@dataclass(frozen=True)
class RecorderConfig:
    """Everything the node is configured with."""

    output: str
    topics: tuple[str, ...]
    regex: str
    exclude: str
    graph_topics: bool
    queue_depth: int
    chunk_size: int
    max_chunk_duration: float
    discovery_period: float
    compression: str
    drain: float


def _config(node: Node) -> RecorderConfig:
    get = {name: node.get_parameter(name).value for name, *_ in RECORDER_SCALARS}
    try:
        topics = node.get_parameter("topics").value or []
    except ParameterUninitializedException:    # declared by type: none given
        topics = []
    resolved = tuple(node.resolve_topic_name(t) for t in topics if t)
    for name in ("regex", "exclude"):
        try:
            re.compile(get[name])
        except re.error as e:
            raise ParameterError(f"{name}: {get[name]!r} is not a regular expression ({e})") from e
    for name, lo in (("queue_depth", 1), ("chunk_size", 1)):
        if not isinstance(get[name], int) or get[name] < lo:
            raise ParameterError(f"{name}: {get[name]!r} must be an integer >= {lo}")
    for name, lo in (("max_chunk_duration", 0.0), ("discovery_period", 0.01), ("drain", 0.0)):
        value = float(get[name])
        if not value >= lo or value != value or value == float("inf"):
            raise ParameterError(f"{name}: {get[name]!r} must be a finite number >= {lo}")
    output = get["output"] or str(default_bag_dir("recording"))
    return RecorderConfig(output=output, topics=resolved, regex=get["regex"],
                          exclude=get["exclude"], graph_topics=bool(get["graph_topics"]),
                          queue_depth=int(get["queue_depth"]), chunk_size=int(get["chunk_size"]),
                          max_chunk_duration=float(get["max_chunk_duration"]),
                          discovery_period=float(get["discovery_period"]),
                          compression=str(get["compression"]), drain=float(get["drain"]))


class RecorderNode(Node):
    """Subscribes (raw) to the chosen topics and writes every message to one bag."""

    publishes_on_close = False      #: close() only closes the bag (after a shutdown too)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        declare_read_only(self, recorder_schema())
        self.config = _config(self)
        c = self.config
        self.writer = BagWriter(c.output, chunk_size=c.chunk_size, compression=c.compression)
        self.error: BagError | None = None
        self.recorded: dict[str, _Recorded] = {}
        self.skipped: dict[str, str] = {}
        self._log_clock = LogClock()
        self._pending: list[tuple[str, bytes]] = []
        self._last_flush = 0
        self._flush_ns = round(c.max_chunk_duration * 1e9)
        self._tf_topics = {full_name(t, self.get_namespace().rstrip("/")): tf
                           for t, tf in TF_TOPICS.items()}
        self._static = StaticTransforms()
        if c.graph_topics:
            for topic, (msg_type, qos) in graph_topics(self.get_namespace()).items():
                self._subscribe(topic, msg_type, qos)
        self.discover()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(c.discovery_period, self.discover, clock=self._steady)
        self.get_logger().info(f"recording to {self.writer.directory}")

    # --- discovery -------------------------------------------------------------------------

    def _offers(self, topic: str) -> list[tuple[str, str]]:
        offers = []
        for info in self.get_publishers_info_by_topic(topic):
            q = info.qos_profile
            offers.append((_RELIABILITY.get(q.reliability, "reliable"),
                           _DURABILITY.get(q.durability, "volatile")))
        return offers

    def discover(self) -> None:
        """Subscribe to new topics that are chosen; re-subscribe where a publisher's QoS no
        longer matches the subscription.  The publishers' QoS of a recorded topic is read
        (some 0.1 ms a topic) only where the graph shows a publisher the subscription has
        not matched: a reader matches every writer it is compatible with, so a topic whose
        publishers are all matched needs nothing."""
        if self.error is not None:
            return
        c = self.config
        chosen, skipped = select_topics(self.get_topic_names_and_types(), c.topics, c.regex,
                                        c.exclude)
        for topic, reason in skipped.items():
            self._skip(topic, reason)
        if c.graph_topics:      # the graph's /tf, /tf_static are written from its transforms
            for topic in set(TF_TOPICS.values()) & set(chosen):
                del chosen[topic]
                self._skip(topic, "written from the graph's TransformStamped topics")
            # its bring-up is not its flight: a graph's bag holds a batch flight's topics
            bring_up = {full_name(t, self.get_namespace().rstrip("/")) for t in BRING_UP}
            for topic in [t for t in chosen if t in bring_up or t.endswith(TRANSITION_EVENT)]:
                del chosen[topic]       # expected: no warning
                self.skipped.setdefault(topic, "the graph's bring-up, not its flight")
        for topic, msg_type in chosen.items():
            state = self.recorded.get(topic)
            if state is None:
                if topic not in self.skipped:
                    self._subscribe(topic, msg_type, matched_qos(self._offers(topic)))
                continue
            if state.msg_type != msg_type:
                self._skip(topic, f"type {msg_type} differs from the recorded {state.msg_type}")
                continue
            if all_peers_matched(self, state.subscription):
                continue        # every publisher matched: compatible with each
            offers = self._offers(topic)
            if not compatible(state.qos, offers):
                qos = matched_qos(offers)
                self.get_logger().warn(f"{topic}: publisher QoS changed; subscribing again as "
                                       f"{qos.reliability}/{qos.durability}")
                self.destroy_subscription(state.subscription)
                state.qos = qos
                state.subscription = self._create(topic, msg_type, qos)

    def _skip(self, topic: str, reason: str) -> None:
        if topic not in self.skipped and topic not in self.recorded:
            self.skipped[topic] = reason
            self.get_logger().warn(f"not recording {topic}: {reason}")

    def _subscribe(self, topic: str, msg_type: str, qos: QosSpec) -> None:
        try:
            message_definition(msg_type)
            message_class(msg_type)
        except BagError as e:
            self._skip(topic, str(e))
            return
        state = _Recorded(msg_type, qos)
        self.recorded[topic] = state
        state.subscription = self._create(topic, msg_type, qos)

    def _create(self, topic: str, msg_type: str, qos: QosSpec) -> Any:
        from rclpy.event_handler import SubscriptionEventCallbacks

        def on_message(data: bytes) -> None:
            self._on_message(topic, data)

        def on_lost(event: Any) -> None:
            self._on_lost(topic, event)

        return self.create_subscription(
            message_class(msg_type), topic, on_message, _profile(qos, self.config.queue_depth),
            raw=True, event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost))

    # --- recording -------------------------------------------------------------------------

    def _on_lost(self, topic: str, event: Any) -> None:
        state = self.recorded.get(topic)
        if state is not None:
            state.lost += int(event.total_count_change)
        self.get_logger().warn(f"{topic}: {event.total_count_change} message(s) lost before "
                               "reaching the recorder", throttle_duration_sec=1.0)

    def _on_message(self, topic: str, data: bytes) -> None:
        if self.error is not None:
            return
        self.recorded[topic].received += 1
        log_ns = self._log_clock.stamp(self.get_clock().now().nanoseconds)
        if log_ns is None:
            self._pending.append((topic, data))
            return
        try:
            if self._pending:
                pending, self._pending = self._pending, []
                for p_topic, p_data in pending:
                    self._write(p_topic, p_data, log_ns)
            self._write(topic, data, log_ns)
        except BagError as e:
            self._fail(e)

    def _write(self, topic: str, data: bytes, log_ns: int) -> None:
        state = self.recorded[topic]
        if not state.registered:
            self.writer.add_topic(topic, state.msg_type,
                                  matched_qos(self._offers(topic), fallback=state.qos))
            state.registered = True
        self.writer.write(topic, data, log_ns)
        tf_topic = self._tf_topics.get(topic)
        if tf_topic is not None and state.msg_type == TRANSFORM_TYPE:
            self._write_tf(tf_topic, data, log_ns)
        if self._flush_ns and log_ns - self._last_flush >= self._flush_ns:
            if self._last_flush:
                self.writer.flush()
            self._last_flush = log_ns

    def _write_tf(self, tf_topic: str, data: bytes, log_ns: int) -> None:
        """The transform as tf2 has it: one TFMessage on ``/tf`` per transform, and on
        ``/tf_static`` one with every static transform so far (hovercraft_sim.data.tf)."""
        from rclpy.serialization import deserialize_message

        if tf_topic not in self.writer.counts:
            qos = next(q for t, _, q in TF_BAG_TOPICS if t == tf_topic)
            self.writer.add_topic(tf_topic, TF_TYPE, qos)
        cdr = self._static.add([deserialize_message(data, TransformStamped)]) \
            if tf_topic == "/tf_static" else tf_message_cdr_of_transform(bytes(data))
        self.writer.write(tf_topic, cdr, log_ns)

    def _fail(self, error: BagError) -> None:
        self.error = error
        self.get_logger().error(f"recording stopped: {error}")
        for state in self.recorded.values():
            if state.subscription is not None:
                self.destroy_subscription(state.subscription)
                state.subscription = None

    def close(self) -> None:
        """Write what is held (messages before the clock started) and close the bag.
        Idempotent.  Raises BagError when the bag cannot be closed (unless a write error
        stopped the recording already: that one is reported)."""
        if self.writer.finished:
            return
        try:
            if self._pending and self.error is None:
                pending, self._pending = self._pending, []
                log_ns = max(self._log_clock.last, 1)
                for topic, data in pending:
                    self._write(topic, data, log_ns)
        except BagError as e:
            self._fail(e)
        try:
            try:
                self.writer.finish()
            except OSError as e:         # closing the file failed too (a full disk)
                raise BagError(f"cannot close bag file {self.writer.path}: {e}") from e
        except BagError:
            if self.error is None:       # else the write error is the one reported
                raise

    def summary(self) -> str:
        """One line: messages and topics recorded, and what was lost or skipped."""
        counts = self.writer.counts
        lost = sum(s.lost for s in self.recorded.values())
        text = (f"recorded {sum(counts.values())} messages on {len(counts)} topics to "
                f"{self.writer.directory}")
        if lost:
            text += f"; {lost} reported lost by the middleware"
        if self.skipped:
            text += f"; skipped {', '.join(sorted(self.skipped))}"
        return text


# --- main ----------------------------------------------------------------------------------

def _record(node: RecorderNode, executor: Any, stopped: Callable[[], bool]) -> None:
    """Record until stopped (or a write error), then deliver what is still queued."""
    spin_until(executor, lambda: stopped() or not rclpy.ok() or node.error is not None)
    if node.error is None and rclpy.ok():
        spin_until(executor, lambda: node.error is not None, node.config.drain)


def _report(node: RecorderNode) -> int:
    """The recording's summary line (and its error, if any); 1 after an error."""
    if node.error is not None:
        print(error_line("recorder", node.error), file=sys.stderr)
    print(f"recorder: {node.summary()}", file=sys.stderr)
    return 1 if node.error is not None else 0


def main(args: list[str] | None = None) -> int:
    """Console script ``recorder``: record until SIGINT, SIGTERM or SIGHUP.  Exit code 0,
    or 1 when the output cannot be written (at start or while recording) or a parameter is
    refused.  The C++ events executor keeps up with several 10,000 messages per second,
    where the Python executors fall behind at a few thousand."""
    return run_node(RecorderNode, args, name="recorder", events=True, body=_record,
                    after=_report)


if __name__ == "__main__":
    raise SystemExit(main())
