"""The flight monitor: a small node in ``hovercraft graph``'s own process that follows the
ground truth, the set-point and the outcome, releases the paused simulator once the graph
is connected, and makes the run's summary from what it received."""


from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

from hovercraft_autopilot import conventions as topics
from hovercraft_autopilot.arbiter import SHUT_DOWN, STALLED
from hovercraft_autopilot.conventions import AUTOPILOT_ENDPOINTS, GRAPH_TOPICS, NAMESPACE, full_name
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.saccade import SaccadeEvent, SaccadeParams
from hovercraft_sim.commands.graph.plan import RunPlan
from hovercraft_sim.commands.graph.processes import RECORDER_NODE, check_stop
from hovercraft_sim.errors import GraphError
from hovercraft_sim.sim.flight import FlightResult

#: [s] of wall time the nodes may take to start, connect and say they are ready (with an
#: empty kernel cache on a loaded machine, compiling takes minutes: docs/architecture.md)
START_WAIT = 600.0
#: [messages] keep-last depth of the monitor's per-tick subscriptions (the ground truth,
#: the set-point): 60 s of ticks at 100 Hz.  The monitor runs at a lowered priority and on
#: a loaded machine its callbacks run behind the flight; what has not been taken yet waits
#: in the middleware's history, so the depth bounds the memory of that backlog (the
#: history does not allocate its depth in advance: docs/benchmarks.md, "Soak of the
#: realtime graph").  A monitor more than 60 s behind loses ground truth: the summary says
#: how many ticks it lost (:attr:`PoseLog.lost`), never flies through it silently.
TICK_DEPTH = 6000


class PoseLog:
    """The ground truth received, one row a message in compact arrays: stamp [ns], x, y
    [m], yaw [rad] and the wall time it arrived [s, monotonic].  32 + 8 bytes a tick,
    against some 470 bytes in tuples, lists and dicts (a 30-minute flight: 7 MB, not 85)."""

    CHUNK = 4096        #: rows a chunk; the arrays grow by whole chunks

    def __init__(self) -> None:
        import numpy as np

        self._np = np
        self._done: list[Any] = []           # full chunks
        self._rows = np.empty(self.CHUNK, POSE_ROW)
        self._n = 0

    def append(self, ns: int, x: float, y: float, psi: float, arrival: float) -> None:
        """One message's row."""
        if self._n == self.CHUNK:
            self._done.append(self._rows)
            self._rows = self._np.empty(self.CHUNK, POSE_ROW)
            self._n = 0
        self._rows[self._n] = (ns, x, y, psi, arrival)
        self._n += 1

    def __len__(self) -> int:
        return len(self._done) * self.CHUNK + self._n

    def first_stamp(self) -> int | None:
        """The stamp [ns] of the first row, None before any."""
        if self._done:
            return int(self._done[0]["ns"][0])
        return int(self._rows["ns"][0]) if self._n else None

    def last_stamp(self) -> int | None:
        """The stamp [ns] of the newest row, None before any."""
        if self._n:
            return int(self._rows["ns"][self._n - 1])
        return int(self._done[-1]["ns"][-1]) if self._done else None

    def rows(self) -> Any:
        """Every row, in arrival order (a structured array of :data:`POSE_ROW`)."""
        return self._np.concatenate([*self._done, self._rows[:self._n]])

    def ticks(self) -> Any:
        """One row per stamp, in stamp order, each with its first arrival (tick 0 comes
        again while it is unanswered)."""
        rows = self.rows()
        order = self._np.lexsort((rows["arrival"], rows["ns"]))
        rows = rows[order]
        first = self._np.ones(len(rows), bool)
        first[1:] = rows["ns"][1:] != rows["ns"][:-1]
        return rows[first]

    def lost(self) -> int:
        """Ticks missing between the first and the last stamp received (a monitor that
        fell further behind than its history's depth), from the first period seen."""
        ticks = self.ticks()
        if len(ticks) < 3:
            return 0
        period = int(ticks["ns"][2] - ticks["ns"][1])
        if period <= 0:
            return 0
        return int((ticks["ns"][-1] - ticks["ns"][0]) // period) + 1 - len(ticks)

    def poses(self) -> list[tuple[int, float, float, float]]:
        """(stamp [ns], x, y, yaw) per tick, in stamp order."""
        t = self.ticks()
        return list(zip(t["ns"].tolist(), t["x"].tolist(), t["y"].tolist(),
                        t["psi"].tolist(), strict=True))


#: one row of :class:`PoseLog`
POSE_ROW = [("ns", "i8"), ("x", "f8"), ("y", "f8"), ("psi", "f8"), ("arrival", "f8")]

# --- monitor -------------------------------------------------------------------------------

class FlightMonitor:
    """Follows the flight from this process: ground truth, set-points and the outcome."""

    def __init__(self, domain_id: int, deadlines: bool = False,
                 ros_args: list[str] | None = None, events: bool = False) -> None:
        """``deadlines``: a realtime flight, whose summary counts the watchdog trips
        (:meth:`watchdog_trips`) and the missed control deadlines (the simulator's count).
        ``ros_args``: the context's arguments (``--ros-args
        --params-file ...`` for nodes composed into it); ``events``: spin with rclpy's
        events executor (C++), which the composed graph's nodes share, instead of the
        single-threaded Python executor."""
        import rclpy
        from geometry_msgs.msg import Vector3Stamped
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile
        from std_msgs.msg import String

        from hovercraft_autopilot.nodes.qos import QOS_DEFAULT, QOS_LATCHED

        self.context = rclpy.Context()
        rclpy.init(args=ros_args or [], context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("graph_monitor", namespace=NAMESPACE,
                                      context=self.context)
        deep = QoSProfile(depth=TICK_DEPTH, reliability=QOS_DEFAULT.reliability,
                          durability=QOS_DEFAULT.durability)
        self.poses = PoseLog()
        #: (stamp [ns], set-point [rad]) of the first set-point and of each change: the
        #: set-point steps only at a saccade (:func:`saccades_from_setpoints`)
        self.setpoints: list[tuple[int, float]] = []
        self.last_arrival = 0.0              #: wall time [s] the newest pose arrived
        self.outcome: str | None = None
        self.odom_sub = self.node.create_subscription(Odometry, topics.ODOM, self._on_odom,
                                                      deep)
        #: subscriptions of others on this node that the simulator's writer must have
        #: matched before the clock starts, as the ground truth's (the fault scheduler's
        #: /clock: :func:`~.faults.follow_clock`)
        self.matched: list[Any] = []
        self.node.create_subscription(Vector3Stamped, topics.HEADING_SETPOINT, self._on_setpoint,
                                      deep)
        self.node.create_subscription(String, topics.OUTCOME, self._on_outcome, QOS_LATCHED)
        from hovercraft_autopilot.nodes.diagnostics import DiagnosticsCollector

        self.diagnostics = DiagnosticsCollector(self.node)
        from hovercraft_autopilot.nodes.readiness import ReadyCollector

        self.ready = ReadyCollector(self.node, on_url=live_view_line)
        self.active: list[str] = []          #: thrust_arbiter/active, every change in flight
        #: the arbiter's stall watchdog firing after the release and before the outcome
        #: arrived; one after it is the end of the flight (the simulator stops ticking,
        #: the nodes are still up)
        self.stalls_in_flight = 0
        #: when :meth:`release` first asked the simulator to start [ns, system clock]
        self.released_at: int | None = None
        # every change, not the newest alone: the callbacks of this lowered-priority
        # process may run a second behind, and a keep-last 1 history then holds only the
        # last of the changes that came meanwhile (the idle falls were undercounted: 1
        # against the bench's 5 in one flight)
        changes = QoSProfile(depth=1000, reliability=QOS_LATCHED.reliability,
                             durability=QOS_LATCHED.durability)
        self.node.create_subscription(
            String, topics.ARBITER_ACTIVE,
            # two parameters, or rclpy hands over the message alone
            self._on_active if events else (lambda m, info: self._on_active(m, info)),
            changes)
        # The missed deadlines are the simulator's count (``/diagnostics``: the ticks it
        # stepped without their own command), so the monitor does not follow cmd_wrench:
        # a third fewer callbacks and no per-tick record of it.
        self._deadlines = deadlines
        #: the endpoints :meth:`connected` waits for (``--faults`` moves some to its relays)
        self.endpoints = dict(AUTOPILOT_ENDPOINTS)
        self._events = events
        if events:
            from rclpy.experimental import EventsExecutor

            self.executor = EventsExecutor(context=self.context)
        else:
            self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_odom(self, m: Any) -> None:
        from hovercraft_autopilot.messages import odom_yaw, time_ns

        p = m.pose.pose.position
        self.last_arrival = time.monotonic()
        self.poses.append(time_ns(m.header.stamp), p.x, p.y, odom_yaw(m), self.last_arrival)

    def _on_active(self, m: Any, info: dict[str, Any] | None = None) -> None:
        """A change of the arbiter's active source; ``info``: its message info (the
        single-threaded executor's; rclpy's events executor hands the message alone)."""
        if self.outcome is not None:
            return      # after the flight: the simulator stops ticking, the arbiter stalls
        self.active.append(m.data)
        if m.data != STALLED or self.released_at is None:
            return
        # A stall before the clock started is the arbiter waiting for the release with
        # tick 0's command answered (on a loaded machine the release came 2.1 s after it
        # once), not one of the flight.  Judged by its send time, since this process may
        # hand it over after the release; or, on the events executor (which hands messages
        # over in the order they came), by whether a tick after the first came before it.
        if info is not None:
            in_flight = int(info["source_timestamp"]) >= self.released_at
        else:
            first, last = self.poses.first_stamp(), self.poses.last_stamp()
            in_flight = first is not None and last is not None and last > first
        if in_flight:
            self.stalls_in_flight += 1

    def watchdog_trips(self) -> int:
        """The watchdog trips of a realtime flight: changes of ``thrust_arbiter/active`` to
        idle after it had been commanding (not its shut-down or deactivated idle)."""
        from hovercraft_autopilot.nodes.managed import INACTIVE

        return sum(1 for before, after in itertools.pairwise(self.active)
                   if after.startswith("idle") and not before.startswith("idle")
                   and after not in (SHUT_DOWN, INACTIVE))

    def _on_setpoint(self, m: Any) -> None:
        from hovercraft_autopilot.messages import time_ns

        value = m.vector.z
        if not self.setpoints or value != self.setpoints[-1][1]:
            self.setpoints.append((time_ns(m.header.stamp), value))

    def _on_outcome(self, m: Any) -> None:
        self.outcome = m.data

    def spin(self, seconds: float) -> None:
        """Handle what arrives for ``seconds`` of wall time.  On the events executor, which
        composed nodes share, a callback that raised is a GraphError naming it (the
        composed counterpart of a node's process dying)."""
        end = time.monotonic() + seconds
        while True:
            check_stop()
            left = end - time.monotonic()
            if left <= 0:
                return
            try:
                self.executor.spin_once(timeout_sec=min(left, 0.05))
            except Exception as e:
                if not self._events:
                    raise
                raise GraphError(f"a node's callback failed: {type(e).__name__}: {e}") from e

    def spin_until_quiet(self, quiet: float) -> None:
        """Handle what arrives until nothing has for ``quiet`` seconds of wall time (the
        simulator publishes nothing after the outcome; this drains the queue)."""
        while True:
            last = self.last_arrival
            self.spin(0.05)
            if self.last_arrival == last and time.monotonic() - last > quiet:
                return

    def connected(self, recording: bool) -> bool:
        """Whether the graph shows every autopilot endpoint (and the recorder's)."""
        for topic, (pubs, subs) in self.endpoints.items():
            full = f"{NAMESPACE}/{topic}"
            if self.node.count_publishers(full) < pubs or \
                    self.node.count_subscribers(full) < subs:
                return False
        if recording:
            # The recorder by name: a count could be met by any other subscriber on the
            # domain (a user's viewer, a test's probe) before the recorder has subscribed,
            # and the bag would then miss the flight's first ticks.
            for topic, *_ in GRAPH_TOPICS:
                subs = self.node.get_subscriptions_info_by_topic(full_name(topic, NAMESPACE))
                if not any(info.node_name == RECORDER_NODE[0] for info in subs):
                    return False
        return True

    def release(self, check: Callable[[], None], deadline: float,
                ready: Sequence[str] = ()) -> None:
        """Once every node of ``ready`` has said it is ready (its kernels compiled or
        loaded: :mod:`~hovercraft_autopilot.nodes.readiness`) and this monitor receives the
        simulator's ground truth (its own subscription has matched, so it misses no tick,
        and each of :attr:`matched`),
        set the simulator's ``paused`` to false: the clock starts.  ``check`` raises
        GraphError when a node died meanwhile."""
        from rcl_interfaces.msg import Parameter as ParameterMsg
        from rcl_interfaces.msg import ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        client = self.node.create_client(SetParameters, f"{NAMESPACE}/simulator/set_parameters")
        while any(sub.get_publisher_count() < 1 for sub in (self.odom_sub, *self.matched)) \
                or not client.service_is_ready() or self.ready.missing(ready):
            check()
            if time.monotonic() > deadline:
                missing = self.ready.missing(ready)
                raise GraphError(f"not ready within {START_WAIT:g} s: " + (
                    ", ".join(missing) if missing else "the simulator did not connect"))
            self.spin(0.05)
        value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=False)
        request = SetParameters.Request(parameters=[ParameterMsg(name="paused", value=value)])
        self.released_at = time.time_ns()
        future = client.call_async(request)
        sent = time.monotonic()
        while not future.done():
            if time.monotonic() > deadline:
                raise GraphError("the simulator did not answer its set_parameters service")
            if time.monotonic() - sent > 1.0:
                # The answer is lost while the service's reply path is still being
                # discovered: ask again (un-pausing twice is un-pausing).
                future = client.call_async(request)
                sent = time.monotonic()
            self.spin(0.05)
        result = future.result().results[0]
        if not result.successful:
            raise GraphError(f"the simulator refused to start: {result.reason}")
        self.node.destroy_client(client)

    def close(self) -> None:
        """Tear down in the order that Fast DDS tolerates."""
        import rclpy

        from hovercraft_autopilot.nodes.process import close_node

        self.executor.shutdown()
        close_node(self.node, self.context)
        rclpy.try_shutdown(context=self.context)

    def result(self, plan: RunPlan, outcome: str) -> FlightResult:
        """The flight's summary, from the ground truth and set-points received."""
        poses = self.poses.poses()
        if len(poses) < 1:
            raise GraphError("no ground truth received from the simulator")
        path = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in itertools.pairwise(poses))
        period_ns = poses[1][0] - poses[0][0] if len(poses) > 1 else 10_000_000
        steps = (poses[-1][0] - poses[0][0]) // period_ns
        elapsed = steps / (1e9 / period_ns)
        world = plan.world
        min_wall = min(world.wall_distance(x, y) for _, x, y, _ in poses)
        s = plan.start
        return FlightResult(
            world=world.name, start=(s.x, s.y, s.psi, s.psi_set), seed=plan.seed,
            outcome=outcome, duration=elapsed,
            mean_speed=path / elapsed if elapsed > 0 else 0.0,
            min_wall_distance=min_wall, saccades=saccades_from_setpoints(self.setpoints))


def live_view_line(url: str) -> None:
    """Print where the live view listens (when it does: :data:`~hovercraft_autopilot.nodes.
    readiness.LIVE_URL`)."""
    print(f"live view: {url} (Foxglove: open connection, Foxglove WebSocket; layout "
          "config/foxglove_layout.json)", flush=True)


def saccades_from_setpoints(setpoints: list[tuple[int, float]],
                            turn_base: float = SaccadeParams().turn_base) -> list[SaccadeEvent]:
    """The saccades seen as steps of the heading set-point (stamp [ns], set-point [rad]).

    Amplitude: the wrapped step; side: its sign; incidence: side * turn_base - amplitude;
    ``t``: the stamp of the first set-point after the step [s]."""
    from hovercraft_autopilot.timing import ns_to_seconds

    events = []
    ordered = sorted(set(setpoints))
    for (_, before), (ns, after) in itertools.pairwise(ordered):
        amplitude = wrap_angle(after - before)
        if abs(amplitude) > 1e-9:
            side = 1 if amplitude > 0 else -1
            events.append(SaccadeEvent(ns_to_seconds(ns), side, side * turn_base - amplitude,
                                       amplitude, before, after, math.nan))
    return events


