"""``fault_relay`` node: republish topics of the graph with lost, late, duplicated and
reordered messages.

For each topic of ``topics`` (relative names of the graph, msg_conventions.md) it
subscribes to ``<topic>`` and publishes on ``faults/<topic>``, both with the topic's own QoS
(:data:`hovercraft_autopilot.conventions.GRAPH_TOPICS`: reliable, keep last, transient
local where latched).  ``hovercraft graph --faults FILE`` remaps the topic's subscribers to
``faults/<topic>``, so that the relay sits between the publisher and them.

Each message gets one fate (:func:`hovercraft_sim.sim.faults.fate`): passed, dropped,
published twice, published ``delay`` seconds of wall time late, or held until the next
message of its topic has been published (at most
:data:`~hovercraft_sim.sim.faults.REORDER_HOLD`).  The fate comes from the seed, the
relay's ``stream`` and the message's header stamp (the arrival index on a topic without a
header): the same seed, the same faults on the same messages, and one fate for the eight
facets of one eye refresh when a relay carries them all.  Messages stamped outside
[``start``, ``end``) pass (the node's clock for a topic without a header).

Readiness: once each of its subscriptions has matched a publisher on the relay's own side
(``get_publisher_count``; discovery is per side: the simulator's writer can count the relay
as a reader before the relay's reader has matched it, and until then what the writer sends
is dropped), the relay says so on ``ready`` (:mod:`~hovercraft_autopilot.nodes.readiness`,
its node name), and ``hovercraft graph`` starts the clock only then: a relay that matched
its input late missed the first 1.6 s of the eye's refreshes in a loaded suite run.

A message stamped like one already received on its topic (the simulator's tick 0, published
again while it is unanswered) gets the same fate again and is counted once.

At its end it logs one line with what it did (``fault_relay: 412 messages: 310 passed, 41
dropped, ...``); :attr:`FaultRelayNode.counts` holds the same numbers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hovercraft_autopilot.conventions import GRAPH_TOPICS, Topic
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.messages import time_ns
from hovercraft_autopilot.nodes.common import LeanNode, declare_all, run_node, watch_parameters
from hovercraft_autopilot.nodes.readiness import announce_ready
from hovercraft_autopilot.params import build
from hovercraft_autopilot.timing import ns_to_seconds
from hovercraft_sim.bag.schema import full_type, message_class
from hovercraft_sim.sim.faults import (
    DELAY,
    DROP,
    DUPLICATE,
    PASS,
    REORDER,
    REORDER_HOLD,
    FaultParams,
    fate,
    faulted,
    in_window,
    stream_id,
)
from hovercraft_sim.sim.schemas import fault_relay as declarations

#: [s] of wall time between the relay's checks of its inputs' matching, until it is ready
READY_POLL = 0.02
#: the graph's topics by relative name
_TOPICS = {t.name: t for t in GRAPH_TOPICS}


@dataclass(frozen=True)
class RelayConfig:
    """Everything the node is configured with."""

    topics: tuple[Topic, ...]
    stream: str
    faults: FaultParams


def _build(get: Callable[[str], Any]) -> RelayConfig:
    names = list(get("topics") or [])
    if not names:
        raise ParameterError("topics: give at least one topic to relay")
    unknown = [n for n in names if n not in _TOPICS]
    if unknown:
        raise ParameterError(f"topics: {unknown[0]!r} is not a topic of the graph "
                             f"(msg_conventions.md)")
    if len(set(names)) != len(names):
        raise ParameterError(f"topics: {names!r} names a topic twice")
    faults = build(FaultParams, {name: get(name) for name in FaultParams.__dataclass_fields__})
    return RelayConfig(tuple(_TOPICS[n] for n in names), get("stream") or names[0], faults)


def topic_qos(topic: Topic) -> QoSProfile:
    """The QoS a topic's publisher offers (msg_conventions.md)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topic.depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if topic.latched
                      else DurabilityPolicy.VOLATILE)


class FaultRelayNode(LeanNode):
    """``<topic>`` -> faults -> ``faults/<topic>``, for each topic of ``topics``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("fault_relay", **kwargs)
        declare_all(self, declarations())
        self.config = watch_parameters(self, _build)
        self._stream = stream_id(self.config.stream)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.counts = {k: 0 for k in (PASS, DROP, DUPLICATE, DELAY, REORDER)}
        self._index: list[int] = []                       # arrivals per topic (no header)
        self._newest: list[int] = []                      # newest stamp counted per topic
        self._held: list[list[tuple[int, Any]]] = []      # reordered: (wall ns, message)
        self._pubs: list[Any] = []
        self._subs: list[Any] = []
        self._ready_pub: Any = None
        for i, topic in enumerate(self.config.topics):
            qos = topic_qos(topic)
            cls = message_class(full_type(topic.type))
            self._pubs.append(self.create_publisher(cls, faulted(topic.name), qos))
            self._index.append(0)
            self._newest.append(-1)
            self._held.append([])
            self._subs.append(self.create_subscription(cls, topic.name, self._callback(i), qos))
        self.create_timer(0.1, self._release_stale, clock=self._steady)
        self._ready_timer = self.create_timer(READY_POLL, self._announce_when_matched,
                                              clock=self._steady)

    def matched(self) -> bool:
        """Each relayed topic's subscription has matched a publisher, on this side."""
        return all(sub.get_publisher_count() > 0 for sub in self._subs)

    def _announce_when_matched(self) -> None:
        """Say ``ready`` once :meth:`matched` (polled every READY_POLL of wall time)."""
        if self._ready_pub is None and self.matched():
            self._ready_pub = announce_ready(self)
            self.destroy_timer(self._ready_timer)

    def _callback(self, index: int) -> Callable[[Any], None]:
        def callback(m: Any) -> None:
            self._receive(index, m)
        return callback

    def _fate(self, index: int, m: Any) -> str:
        header = getattr(m, "header", None)
        if header is not None:
            ns = time_ns(header.stamp)
            return fate(self.config.faults, self._stream, ns, ns_to_seconds(ns))
        key = self._index[index]
        self._index[index] += 1
        if not in_window(self.config.faults, ns_to_seconds(self.get_clock().now().nanoseconds)):
            return PASS
        return fate(self.config.faults, self._stream, key)

    def _receive(self, index: int, m: Any) -> None:
        kind = self._fate(index, m)
        header = getattr(m, "header", None)
        ns = time_ns(header.stamp) if header is not None else None
        if ns is None or ns > self._newest[index]:
            self.counts[kind] += 1
            if ns is not None:
                self._newest[index] = ns
        # else the simulator's tick 0 again (published once more while it is unanswered,
        # for a reader that matched late): the same stamp, so the same fate, counted once
        pub = self._pubs[index]
        if kind == DROP:
            return
        if kind == DELAY:
            self._later(pub, m)
            return
        if kind == REORDER:
            self._held[index].append((self._steady.now().nanoseconds, m))
            return
        pub.publish(m)
        if kind == DUPLICATE:
            pub.publish(m)
        self._release(index)

    def _release(self, index: int) -> None:
        """Publish the messages held for reordering on topic ``index``, oldest first."""
        held, self._held[index] = self._held[index], []
        for _at, m in held:
            self._pubs[index].publish(m)

    def _release_stale(self) -> None:
        """A held message whose next one has not come within REORDER_HOLD goes out."""
        now = self._steady.now().nanoseconds
        for index, held in enumerate(self._held):
            if held and now - held[0][0] > REORDER_HOLD * 1e9:
                self._release(index)

    def _later(self, pub: Any, m: Any) -> None:
        """Publish ``m`` after ``delay`` [s] of wall time (a one-shot timer)."""
        if self.config.faults.delay <= 0.0:
            pub.publish(m)
            return
        timer: list[Any] = []

        def fire() -> None:
            self.destroy_timer(timer[0])
            pub.publish(m)
        timer.append(self.create_timer(self.config.faults.delay, fire, clock=self._steady))

    def summary(self) -> str:
        """One line: the messages relayed and their fates."""
        c = self.counts
        return (f"fault_relay: {sum(c.values())} messages: {c[PASS]} passed, {c[DROP]} "
                f"dropped, {c[DUPLICATE]} duplicated, {c[DELAY]} delayed, {c[REORDER]} "
                f"reordered")


def _summary(node: FaultRelayNode) -> int:
    print(node.summary(), flush=True)
    return 0


def main(args: list[str] | None = None) -> int:
    """Console script ``fault_relay``."""
    return run_node(FaultRelayNode, args, name="fault_relay", after=_summary)


if __name__ == "__main__":
    raise SystemExit(main())
