"""Input guards: incoming messages are checked with the readers of
:mod:`hovercraft_autopilot.messages`; an invalid one is dropped with a throttled warning
naming the topic and the bad value (:class:`InputGuard`).  And the optic-flow assembly: the
8 ``eye/*`` facets of one stamp handed over as one set (:class:`OpticFlowInput`).  And the
heading a node reads: the compass, or the heading lock's fused heading
(:class:`HeadingSource`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from geometry_msgs.msg import Vector3Stamped
from rclpy.node import Node
from sensor_msgs.msg import Range

from hovercraft_autopilot.conventions import COMPASS, FUSED_HEADING, facet_topic
from hovercraft_autopilot.facets import FACET_NAMES, N_FACETS
from hovercraft_autopilot.messages import read_range, stamp_seconds, time_ns
from hovercraft_autopilot.nodes.lean_node import LeanNode
from hovercraft_autopilot.nodes.qos import QOS_DEFAULT


class InputGuard:
    """Drops invalid messages: counts them per topic and warns, throttled per topic."""

    def __init__(self, node: Node, throttle: float = 1.0) -> None:
        self._node = node
        self._throttle = throttle
        self._loggers: dict[str, Any] = {}
        self.dropped: dict[str, int] = {}
        self.warned: dict[str, int] = {}       #: warnings (throttled or not) per key

    def drop(self, topic: str, reason: str) -> None:
        """Record and report one dropped message on ``topic``."""
        self.dropped[topic] = self.dropped.get(topic, 0) + 1
        logger = self._loggers.get(topic)
        if logger is None:
            child = topic.strip("/").replace("/", "_") or "input"
            logger = self._loggers[topic] = self._node.get_logger().get_child(child)
        logger.warn(f"dropped a message on {topic}: {reason}",
                    throttle_duration_sec=self._throttle)

    def warn(self, key: str, text: str) -> None:
        """A throttled warning that is not about a dropped message (``key`` throttles)."""
        self.warned[key] = self.warned.get(key, 0) + 1
        logger = self._loggers.get(key)
        if logger is None:
            logger = self._loggers[key] = self._node.get_logger().get_child(key)
        logger.warn(text, throttle_duration_sec=self._throttle)


class OpticFlowInput:
    """Subscribes to the 8 ``eye/*`` topics and hands over complete sets.

    A set is complete when every facet has delivered a valid reading with one stamp; it is
    then passed to ``on_set(stamp_ns, of)`` (``of``: 8 values [rad/s] in FACET_NAMES order),
    in stamp order.  A set that never completes (a facet's reading was invalid and dropped,
    or lost) never reaches the core; a set older than the last one handed over is dropped.
    The last set received again (a tick published again) calls ``on_replay(stamp_ns)`` once,
    at its last facet.
    """

    def __init__(self, node: Node, guard: InputGuard,
                 on_set: Callable[[int, tuple[float, ...]], None],
                 on_replay: Callable[[int], None] | None = None, pending: int = 4) -> None:
        self._guard = guard
        self._on_set = on_set
        self._on_replay = on_replay
        self._pending: dict[int, list[float | None]] = {}
        self._max_pending = pending
        self.last_ns: int | None = None
        create = node.create_sensor_subscription if isinstance(node, LeanNode) else \
            (lambda t, topic, cb: node.create_subscription(t, topic, cb, QOS_DEFAULT))
        self.subscriptions = [create(Range, facet_topic(name), self._callback(i, facet_topic(name)))
                              for i, name in enumerate(FACET_NAMES)]

    def _callback(self, index: int, topic: str) -> Callable[[Range], None]:
        def callback(m: Range) -> None:
            self._receive(index, topic, m)
        return callback

    def _receive(self, index: int, topic: str, m: Range) -> None:
        value, reason = read_range(m)
        if value is None:
            self._guard.drop(topic, reason)
            return
        ns = time_ns(m.header.stamp)
        if ns == self.last_ns:
            if index == N_FACETS - 1 and self._on_replay is not None:
                self._on_replay(ns)
            return
        if self.last_ns is not None and ns < self.last_ns:
            self._guard.drop(topic, f"stamp {stamp_seconds(m.header.stamp)!r} s is not newer "
                             "than the last complete optic-flow set")
            return
        row = self._pending.setdefault(ns, [None] * N_FACETS)
        row[index] = value
        if all(v is not None for v in row):
            for old in [s for s in self._pending if s <= ns]:
                del self._pending[old]
            self.last_ns = ns
            self._on_set(ns, tuple(row))  # type: ignore[arg-type]
        elif len(self._pending) > self._max_pending:
            del self._pending[min(self._pending)]


class HeadingSource:
    """The heading a node reads: ``compass``, or with ``fused`` the heading lock's fused
    heading ``heading_lock/heading`` (its ``fused_heading`` parameter).

    It subscribes to both topics whatever the switch, so that the graph's endpoints do not
    depend on it, and hands the chosen one's messages to ``on_heading``.  The other topic's
    are not used: a compass reading with ``fused`` is dropped silently (the fused heading
    stands for it); a fused heading without ``fused`` means the heading lock fuses and this
    node was not told: it is not used either (no silent mix of the two headings), and a
    throttled warning names the switch (``warned["unread_fused_heading"]`` counts them).
    """

    def __init__(self, node: LeanNode, fused: bool, guard: InputGuard,
                 on_heading: Callable[[Vector3Stamped], None]) -> None:
        self.fused = fused
        #: the topic whose messages reach ``on_heading``
        self.topic = FUSED_HEADING if fused else COMPASS
        self._guard = guard
        self._name = node.get_name()
        ignore = self._unread_compass if fused else on_heading
        node.create_sensor_subscription(Vector3Stamped, COMPASS, ignore)
        node.create_subscription(Vector3Stamped, FUSED_HEADING,
                                 on_heading if fused else self._unread_fused, QOS_DEFAULT)

    def _unread_compass(self, _m: Vector3Stamped) -> None:
        """A raw compass reading: the fused heading stands for it."""

    def _unread_fused(self, _m: Vector3Stamped) -> None:
        self._guard.warn("unread_fused_heading",
                         f"{FUSED_HEADING}: the heading lock publishes its fused heading but "
                         f"{self._name}.fused_heading is false: this node reads the raw "
                         "compass (set fused_heading as heading_lock.fused_heading)")
