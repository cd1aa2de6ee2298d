"""Readiness: a node says, once, that it can answer a tick at once.

A node whose callbacks run compiled kernels (the four autopilot nodes and the simulator)
compiles them, or loads them from numba's cache, in its constructor, on a throwaway copy of
its core (its ``warm_kernels``), and then publishes its name on ``ready`` (std_msgs/String,
latched: reliable, transient local, keep last 1 per publisher, so a late subscriber gets
every node's).  ``hovercraft graph`` starts the clock (releases the paused simulator) only
once every node of the flight has said so: no first tick waits for a compiler, which in
lockstep mode would only cost time and in realtime mode would cost the first ticks'
commands (docs/benchmarks.md, "A clean realtime start").  A real craft's bring-up reads
the same topic, or the managed nodes' lifecycle states (msg_conventions.md, "Bring-up").
"""

from __future__ import annotations

from typing import Any

from rclpy.qos import HistoryPolicy, QoSProfile
from std_msgs.msg import String

from hovercraft_autopilot.nodes.qos import QOS_LATCHED

#: the topic, relative to the graph's namespace
READY = "ready"
#: its type
READY_TYPE = "std_msgs/msg/String"
#: where the live view listens, once it does (std_msgs/String ``ws://host:port``, latched):
#: the port the server really bound, also when it was asked for any free one (port 0)
LIVE_URL = "live_view/url"


def warm_message_edge() -> None:
    """Load the kernels the message readers call (the heading's wrap in ``read_yaw``): a
    node's warm-up covers its core, and without this the first compass reading or
    set-point of its flight loaded the wrap from numba's cache in its callback (2-30 ms;
    test_graph_ready.py)."""
    from hovercraft_autopilot.messages import read_yaw, yaw_msg

    read_yaw(yaw_msg(0, 0.5))


def announce_ready(node: Any) -> Any:
    """Publish the node's name on :data:`READY` (latched), once the message edge's kernels
    are loaded too (:func:`warm_message_edge`); returns the publisher, which the node keeps
    for as long as it lives (a destroyed publisher's sample is not kept)."""
    warm_message_edge()
    pub = node.create_publisher(String, READY, QOS_LATCHED)
    pub.publish(String(data=node.get_name()))
    return pub


def announce_url(node: Any, url: str) -> Any:
    """Publish ``url`` on :data:`LIVE_URL` (latched); returns the publisher to keep."""
    pub = node.create_publisher(String, LIVE_URL, QOS_LATCHED)
    pub.publish(String(data=url))
    return pub


class ReadyCollector:
    """The names received on :data:`READY` (the other side: the graph's monitor)."""

    def __init__(self, node: Any, on_url: Any = None) -> None:
        """``on_url(url)``: called with the live view's address when it comes."""
        self.names: set[str] = set()
        self.url: str | None = None
        self._on_url = on_url
        # a history of its own per publisher, deep enough for every node's name at once
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=32,
                         reliability=QOS_LATCHED.reliability, durability=QOS_LATCHED.durability)
        node.create_subscription(String, READY, self._on_ready, qos)
        node.create_subscription(String, LIVE_URL, self._on_live_url, QOS_LATCHED)

    def _on_ready(self, m: String) -> None:
        self.names.add(m.data)

    def _on_live_url(self, m: String) -> None:
        if m.data != self.url:
            self.url = m.data
            if self._on_url is not None:
                self._on_url(m.data)

    def missing(self, expected: Any) -> list[str]:
        """The names of ``expected`` that have not said they are ready, in its order."""
        return [n for n in expected if n not in self.names]
