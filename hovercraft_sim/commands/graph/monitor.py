"""The flight monitor: a small node in ``hovercraft graph``'s own process that follows the
ground truth, the set-point and the outcome, releases the paused simulator once the graph
is connected, and makes the run's summary from what it received."""


from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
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

# --- monitor -------------------------------------------------------------------------------

class FlightMonitor:
    """Follows the flight from this process: ground truth, set-points and the outcome."""

    def __init__(self, domain_id: int, deadlines: bool = False,
                 ros_args: list[str] | None = None, events: bool = False) -> None:
        """``deadlines``: also follow ``cmd_wrench`` and ``thrust_arbiter/active`` to count
        missed control deadlines and watchdog trips (realtime mode; see
        :meth:`deadline_report`).  ``ros_args``: the context's arguments (``--ros-args
        --params-file ...`` for nodes composed into it); ``events``: spin with rclpy's
        events executor (C++), which the composed graph's nodes share, instead of the
        single-threaded Python executor."""
        import rclpy
        from geometry_msgs.msg import Vector3Stamped, WrenchStamped
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile
        from std_msgs.msg import String

        from hovercraft_autopilot.nodes.common import QOS_DEFAULT, QOS_LATCHED

        self.context = rclpy.Context()
        rclpy.init(args=ros_args or [], context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("graph_monitor", namespace=NAMESPACE,
                                      context=self.context)
        deep = QoSProfile(depth=100_000, reliability=QOS_DEFAULT.reliability,
                          durability=QOS_DEFAULT.durability)
        self.poses: list[tuple[int, float, float, float]] = []
        self.setpoints: list[tuple[int, float]] = []
        self.arrivals: list[float] = []      #: wall time [s] each pose arrived
        self.first_arrival: dict[int, float] = {}   #: stamp [ns] -> first arrival [s]
        self.outcome: str | None = None
        self.odom_sub = self.node.create_subscription(Odometry, topics.ODOM,
                                                      self._received(self._on_odom, events),
                                                      deep)
        self.node.create_subscription(Vector3Stamped, topics.HEADING_SETPOINT, self._on_setpoint,
                                      deep)
        self.node.create_subscription(String, topics.OUTCOME, self._on_outcome, QOS_LATCHED)
        from hovercraft_autopilot.nodes.diagnostics import DiagnosticsCollector

        self.diagnostics = DiagnosticsCollector(self.node)
        #: stamp [ns] -> when the middleware of this process received it [ns, system clock]
        self.odom_received: dict[int, int] = {}
        self.cmd_received: dict[int, int] = {}
        self.active: list[str] = []          #: thrust_arbiter/active, every change
        #: the arbiter's stall watchdog firing before the outcome arrived; one after it is
        #: the end of the flight (the simulator stops ticking, the nodes are still up)
        self.stalls_in_flight = 0
        self.node.create_subscription(String, topics.ARBITER_ACTIVE, self._on_active,
                                      QOS_LATCHED)
        if deadlines:
            self.node.create_subscription(WrenchStamped, topics.CMD_WRENCH,
                                          self._received(self._on_cmd, events), deep)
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

    @staticmethod
    def _received(callback: Callable[[Any, Any], None], events: bool) -> Callable[..., None]:
        """``callback(message, info)`` as a subscription callback.  The events executor
        hands over no message info: there (one process, no socket between the nodes) the
        receive time is the time the callback runs, on the same system clock."""
        if not events:
            return callback
        return lambda m: callback(m, {"received_timestamp": time.time_ns()})

    def _on_odom(self, m: Any, info: Any) -> None:
        from hovercraft_autopilot.messages import odom_yaw, time_ns

        p = m.pose.pose.position
        ns = time_ns(m.header.stamp)
        if self._deadlines:
            self.odom_received.setdefault(ns, int(info["received_timestamp"]))
        self.poses.append((ns, p.x, p.y, odom_yaw(m)))
        self.arrivals.append(time.monotonic())
        if ns not in self.first_arrival:
            self.first_arrival[ns] = self.arrivals[-1]

    def _on_active(self, m: Any) -> None:
        self.active.append(m.data)
        if m.data == STALLED and self.outcome is None:
            self.stalls_in_flight += 1

    def _on_cmd(self, m: Any, info: Any) -> None:
        from hovercraft_autopilot.messages import time_ns

        self.cmd_received.setdefault(time_ns(m.header.stamp), int(info["received_timestamp"]))

    def deadline_report(self) -> tuple[int, int, int]:
        """(missed, periods, watchdog trips) of a realtime flight.

        Period k missed its deadline when the ``cmd_wrench`` stamped t_k had not reached
        this process before the ground truth of tick k+1 (the simulator then stepped with an
        older command); both times are the middleware's receive times, so this process's
        own (lowered) priority does not count.  A watchdog trip is a change of
        ``thrust_arbiter/active`` to idle after it had been commanding."""
        ticks = sorted(self.odom_received)
        missed = 0
        for stamp, following in itertools.pairwise(ticks):
            at = self.cmd_received.get(stamp)
            if at is None or at > self.odom_received[following]:
                missed += 1
        trips = sum(1 for before, after in itertools.pairwise(self.active)
                    if after.startswith("idle") and not before.startswith("idle")
                    and after != SHUT_DOWN)
        return missed, max(len(ticks) - 1, 0), trips

    def _on_setpoint(self, m: Any) -> None:
        from hovercraft_autopilot.messages import time_ns

        self.setpoints.append((time_ns(m.header.stamp), m.vector.z))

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
            last = self.arrivals[-1] if self.arrivals else 0.0
            self.spin(0.05)
            if (self.arrivals[-1] if self.arrivals else 0.0) == last and \
                    time.monotonic() - last > quiet:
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

    def release(self, check: Callable[[], None], deadline: float) -> None:
        """Once this monitor receives the simulator's ground truth (its own subscription has
        matched, so it misses no tick), set the simulator's ``paused`` to false.  ``check``
        raises GraphError when a node died meanwhile."""
        from rcl_interfaces.msg import Parameter as ParameterMsg
        from rcl_interfaces.msg import ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        client = self.node.create_client(SetParameters, f"{NAMESPACE}/simulator/set_parameters")
        while self.odom_sub.get_publisher_count() < 1 or not client.service_is_ready():
            check()
            if time.monotonic() > deadline:
                raise GraphError("the simulator did not connect within 60 s")
            self.spin(0.05)
        value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=False)
        request = SetParameters.Request(parameters=[ParameterMsg(name="paused", value=value)])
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

        from hovercraft_autopilot.nodes.common import close_node

        self.executor.shutdown()
        close_node(self.node, self.context)
        rclpy.try_shutdown(context=self.context)

    def result(self, plan: RunPlan, outcome: str) -> FlightResult:
        """The flight's summary, from the ground truth and set-points received."""
        poses = sorted(set(self.poses))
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


