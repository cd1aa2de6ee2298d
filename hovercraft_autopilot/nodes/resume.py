"""What a restarted saccade generator resumes from: the set-point the heading lock holds.

The saccade generator owns the heading set-point; when its process dies and is started
again mid-flight it knows nothing of the flight, and its ``initial_setpoint`` parameter is
the start corridor's axis: flown from it, the craft turns back after a bend
(docs/faults.md).  The one peer that holds the flight's set-point while the generator is
gone is its consumer, the heading lock, which keeps the set-point of every tick.  So the
heading lock publishes the set-point it holds on :data:`HELD_SETPOINT`
(geometry_msgs/Vector3Stamped, latched: reliable, transient local, keep last 1): at its
start "none yet" (``vector.z`` NaN, stamp 0), then the newest set-point each time it
changes (a saccade: a few messages a flight), stamped like the set-point it came with.  A
generator that starts reads it before answering its first compass reading
(:class:`SetpointResume`):

* the heading lock holds a set-point: the generator starts from it (resumes the flight);
* it holds none yet (a flight's start): from ``initial_setpoint``;
* no heading lock on the graph: from ``initial_setpoint``;
* the heading lock is matched but its latched message has not arrived yet, or it is not
  discovered yet while another consumer of the set-point is (a graph in flight): the
  reading is not answered (the heading lock computes nothing for it, the arbiter's
  watchdog commands zero) and the next decides, until :data:`WAIT_READINGS` readings
  and :data:`WAIT_WALL` seconds of wall time have passed, then ``initial_setpoint`` with a
  warning.  Both bounds: discovery and the latched message's delivery take wall time, and
  a restarted process meets a burst of compass readings queued during its start (10 in
  2 ms under load: a count alone let the generator give up before the heading lock was
  discovered and fly the start corridor's axis after a bend).

Why not the compass: at a flight's start the set-point (the corridor's axis) is not the
heading (the paper's starts are 15-45 deg off it), and after a restart in a saccade the
heading is between the old set-point and the new one; only a set-point says where the craft
was told to go.  A generator restarted together with the heading lock starts from
``initial_setpoint``.  The ISI timer starts again at the first reading answered (no
saccade in the ISI after a restart, as after a start).
"""

from __future__ import annotations

import math
import time
from typing import Any

from geometry_msgs.msg import Vector3Stamped

from hovercraft_autopilot.conventions import HEADING_SETPOINT
from hovercraft_autopilot.messages import time_ns, yaw_msg
from hovercraft_autopilot.nodes.qos import QOS_LATCHED

#: the topic, relative to the graph's namespace
HELD_SETPOINT = "heading_lock/setpoint"
#: its type
HELD_SETPOINT_TYPE = "geometry_msgs/msg/Vector3Stamped"
#: the nodes that consume the generator's set-point in the graph
CONSUMERS = ("heading_lock", "intersaccadic")
#: compass readings a starting generator leaves unanswered at least while the heading lock's
#: latched set-point is on its way (0.1 s at 100 Hz) ...
WAIT_READINGS = 10
#: ... and wall time [s] it waits at least, from the first reading left unanswered (a
#: peer's discovery is in wall time; a graph under load discovered the heading lock 0.3-0.9 s
#: after a restarted node's start: docs/faults.md); then it starts from ``initial_setpoint``
WAIT_WALL = 2.0


class HeldSetpoint:
    """The heading lock's side: publishes the set-point it holds (latched) when it
    changes, and "none yet" at its start."""

    def __init__(self, node: Any) -> None:
        self._pub = node.create_publisher(Vector3Stamped, HELD_SETPOINT, QOS_LATCHED)
        self.value: float | None = None
        self._pub.publish(yaw_msg(0, math.nan))

    def hold(self, ns: int, value: float) -> None:
        """The set-point stamped ``ns`` [ns] is ``value`` [rad]: published if it changed."""
        if value != self.value:
            self.value = value
            self._pub.publish(yaw_msg(ns, value))


class SetpointResume:
    """The saccade generator's side: where its first set-point comes from."""

    def __init__(self, node: Any) -> None:
        self._node = node
        self._sub = node.create_subscription(Vector3Stamped, HELD_SETPOINT, self._on_held,
                                             QOS_LATCHED)
        self.held: tuple[int, float] | None = None     #: (stamp [ns], set-point [rad])
        self._waited = 0
        self._since: float | None = None      #: monotonic time of the first unanswered [s]

    def _in_a_graph(self) -> bool:
        """Whether a consumer of the generator's set-point (the heading lock, the
        intersaccadic node) is on the graph: then a heading lock is expected, and one not
        discovered yet is waited for (the participants of a running graph are discovered
        one after the other: under load a restarted generator knew the intersaccadic node
        and the simulator before the heading lock)."""
        topic = self._node.resolve_topic_name(HEADING_SETPOINT)
        return any(info.node_name in CONSUMERS
                   for info in self._node.get_subscriptions_info_by_topic(topic))

    def _on_held(self, m: Vector3Stamped) -> None:
        self.held = (time_ns(m.header.stamp), float(m.vector.z))

    def start_setpoint(self, initial: float) -> float | None:
        """The generator's first set-point [rad] (``initial``: its parameter), or None
        while the heading lock's latched set-point is on its way (leave the reading
        unanswered)."""
        log = self._node.get_logger()
        if self.held is not None:
            ns, value = self.held
            if math.isfinite(value):
                log.info(f"resuming from the set-point the heading lock holds: "
                         f"{math.degrees(value):.1f} deg (stamped {ns * 1e-9:.3f} s)")
                return value
            return initial
        now = time.monotonic()
        waiting = self._waited < WAIT_READINGS or \
            (self._since is not None and now - self._since < WAIT_WALL)
        if (self._sub.get_publisher_count() > 0 or self._in_a_graph()) and waiting:
            if not self._waited:
                self._since = now
                log.info("the heading lock's held set-point has not come yet (the graph "
                         "is being discovered): the first reading waits for it")
            self._waited += 1
            return None
        if self._waited:
            log.warn(f"the heading lock's held set-point did not come within "
                     f"{self._waited} readings and {WAIT_WALL:g} s: starting from "
                     f"initial_setpoint {math.degrees(initial):.1f} deg")
        return initial
