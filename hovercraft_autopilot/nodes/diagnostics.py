"""``/diagnostics`` (diagnostic_msgs/DiagnosticArray) of the simulator and the arbiter.

Each node keeps cumulative counters of what went wrong (missed control deadlines,
watchdog trips, facets out of their LMS range) in :class:`Counter` objects; a
:class:`DiagnosticsPublisher` publishes one DiagnosticStatus per counter every ``period``
[s] of wall time (and when asked, e.g. at the end of a flight), as diagnostic_updater does:
``name`` ``<node's full name without the leading slash>: <what>``
(``hovercraft/simulator: control deadlines`` in the graph's namespace), ``hardware_id``
``hovercraft``, the level of the last period (OK: nothing happened in it; otherwise the
counter's level), a message, and the values
(every count since the start, as text).  :class:`DiagnosticsCollector` is the other side:
it keeps the newest status per name (``hovercraft graph``'s summary).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hovercraft_autopilot.conventions import DIAGNOSTICS
from hovercraft_autopilot.messages import to_time

HARDWARE_ID = "hovercraft"
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


@dataclass
class Counter:
    """Counts of one concern (``what``), e.g. ``{"missed": 3, "zero_thrust": 1}``.

    ``level(window)`` gives the level from the counts added since the last report (the
    default: WARN when any count grew); ``message(window)`` the text.
    """

    what: str
    counts: dict[str, int]
    level: Callable[[dict[str, int]], int] = lambda w: WARN if any(w.values()) else OK
    message: Callable[[dict[str, int]], str] = lambda w: (
        ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in w.items() if v) or "ok")
    _reported: dict[str, int] = field(default_factory=dict)

    def add(self, key: str, n: int = 1) -> None:
        """Count ``n`` more of ``key``."""
        self.counts[key] = self.counts.get(key, 0) + n

    def status(self, node_name: str) -> DiagnosticStatus:
        """The status of the period since the last call."""
        window = {k: v - self._reported.get(k, 0) for k, v in self.counts.items()}
        self._reported = dict(self.counts)
        return DiagnosticStatus(
            level=self.level(window), name=f"{node_name}: {self.what}",
            message=self.message(window), hardware_id=HARDWARE_ID,
            values=[KeyValue(key=k, value=str(v)) for k, v in self.counts.items()])


class DiagnosticsPublisher:
    """Publishes the node's counters on ``/diagnostics`` every ``period`` [s] (wall)."""

    def __init__(self, node: Node, counters: Sequence[Counter], period: float = 1.0,
                 stamp: Callable[[], int | None] | None = None) -> None:
        """``stamp()``: the header stamp [ns] of the next array, None: not yet (the
        default: the node's clock, None while a simulated clock reads 0)."""
        self._node = node
        self._stamp = stamp if stamp is not None else self._clock_stamp
        self.counters = list(counters)
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, QOS)
        self._name = node.get_fully_qualified_name().lstrip("/")
        node.create_timer(period, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _clock_stamp(self) -> int | None:
        now = self._node.get_clock().now().nanoseconds
        return now if now > 0 else None

    def publish(self) -> None:
        """One DiagnosticArray with a status per counter, stamped by ``stamp`` (in the clock
        of the node's other messages); none while there is no stamp yet (the counts are
        cumulative: the next array has them)."""
        ns = self._stamp()
        if ns is None:
            return
        msg = DiagnosticArray()
        msg.header.stamp = to_time(ns)
        msg.status = [c.status(self._name) for c in self.counters]
        self._pub.publish(msg)


def level_name(level: int) -> str:
    """``OK``, ``WARN``, ``ERROR`` or ``STALE``."""
    return {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}.get(level, str(level))


class DiagnosticsCollector:
    """Keeps the newest DiagnosticStatus per name received on ``/diagnostics``."""

    def __init__(self, node: Node) -> None:
        self.latest: dict[str, DiagnosticStatus] = {}
        self.arrivals: dict[str, int] = {}     #: name -> number of statuses received
        node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_array, QOS)

    def _on_array(self, msg: Any) -> None:
        for status in msg.status:
            self.latest[status.name] = status
            self.arrivals[status.name] = self.arrivals.get(status.name, 0) + 1

    def count(self, name_suffix: str, key: str) -> int | None:
        """The newest value of ``key`` in the status whose name ends with ``name_suffix``
        (e.g. ``"simulator: control deadlines"``), None when none came."""
        for name, status in self.latest.items():
            if name.endswith(name_suffix):
                for kv in status.values:
                    if kv.key == key:
                        return int(kv.value)
        return None

    def wait_for_update(self, spin: Callable[[float], None], suffixes: Sequence[str],
                        timeout: float) -> bool:
        """Spin (``spin(seconds)``) until a status whose name ends with each of ``suffixes``
        has arrived again, at most ``timeout`` [s] of wall time; returns whether all did."""
        import time

        def arrivals(suffix: str) -> int:
            return sum(n for name, n in self.arrivals.items() if name.endswith(suffix))

        before = {s: arrivals(s) for s in suffixes}
        end = time.monotonic() + timeout
        while any(arrivals(s) <= before[s] for s in suffixes):
            if time.monotonic() > end:
                return False
            spin(0.05)
        return True

    def summary(self, stalls_in_flight: int | None = None) -> str:
        """The lines of ``hovercraft graph``'s summary: watchdog trips, missed deadlines.

        ``stalls_in_flight``: the stalls seen before the flight's outcome, when the caller
        followed them (the arbiter's count also holds the stall of a graph that outlives
        its flight by its stall timeout: the simulator stops ticking at the outcome)."""
        trips = self.count("thrust_arbiter: watchdog", "trips")
        stalls = self.count("thrust_arbiter: watchdog", "stalls")
        stalls_text = str(stalls)
        if stalls is not None and stalls_in_flight is not None:
            after = stalls - stalls_in_flight
            stalls_text = f"{stalls_in_flight} during the flight" + (
                f", {after} after its end" if after > 0 else "")
        missed = self.count("simulator: control deadlines", "missed")
        zero = self.count("simulator: control deadlines", "zero_thrust")
        ticks = self.count("simulator: control deadlines", "ticks")
        unknown = "unknown (no diagnostics received)"
        return ("watchdog trips: " + (unknown if trips is None else
                                      f"{trips} (stalls: {stalls_text})") + "\n"
                "missed control deadlines: " + (unknown if missed is None else
                                                f"{missed} of {ticks} ticks "
                                                f"({zero} at zero thrust)"))
