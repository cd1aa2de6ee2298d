"""``simulator`` node: the world, the hovercraft's dynamics (2 kHz) and its sensors.

A thin adapter over :class:`hovercraft_sim.sim.simulator.Simulator`, the batch runner's
simulator.  At each control tick k (stamp t_k = clock_origin + k / control_rate) it
publishes, in this order: ``battery`` (the battery's voltage, sensor_msgs/BatteryState, at
every tick while the battery's disturbance models it: the voltage the batch engine hands
the autopilot's cut-off at that tick; none for the ideal battery, which the batch engine
does not read either), the 8 ``eye/*`` Range readings (when the eye refreshes, 12 Hz),
``imu`` (gyro), ``compass``, ``ground_truth/odom``, ``ground_truth/transform`` (world ->
base_link) and ``/clock``.  Then it integrates one
control period with the thrust command (``cmd_wrench``, base_link, N and N m) and the lift
fan signal (``lift_fan``):

* ``mode: realtime``: paced by the wall clock, one tick every control period /
  ``real_time_factor``, with the newest command; zero thrust when the newest one is older
  than ``command_timeout`` (simulated time) or none has come.  With ``wait_for_graph``
  (``hovercraft graph``) tick 0 waits for its command as in lockstep mode and the pacing
  starts with its answer: tick 1 comes one period after it.  Whatever a graph does once,
  at its first messages (a composed recorder registers every topic of the bag then), is
  paid while the craft is at rest at tick 0, not out of the first ticks' deadlines.
  While tick 0 is unanswered it is published again every :data:`START_RETRY`, as built,
  as in lockstep mode (for a reader that matched late: a relay of ``--faults`` forked with
  the graph's other nodes missed it, and with it the flight's first command); unanswered
  after :data:`FIRST_ANSWER_WAIT` of wall time (the arbiter's watchdog, on the simulated
  clock, cannot answer while it holds), the pacing starts anyway, with a warning;
* ``mode: lockstep``: waits for the command stamped t_k (and the lift fan signal published
  just before it; after an eye refresh also for the ``intersaccadic/cmd`` stamped t_k), so
  a run is the batch runner's run whatever the machine's load and however long a node
  takes: no rule of this mode reads the wall clock but one guard.  When nothing comes for
  a tick within ``lockstep_timeout`` of wall time (a node died or hangs), the flight fails:
  the node stops with an error naming the missing command (exit code 1; composed, the
  run's error), rather than fly on with a command the batch runner would not have given.
  Before tick 0 it waits (at most ``start_timeout``) until the graph is connected; tick 0
  is published twice, the second time 0.25 s later, exactly as built, for a node that
  matched late (discovery is per side: the simulator's publishers can match a subscriber
  before that subscriber has matched them), and once more every 0.25 s while tick 0 is
  still unanswered, for a node that missed both: every node answers a repeated stamp as
  it did the first time, so the flight is the same; only tick 0 is ever repeated, and
  twice unless a node matched more than 0.25 s late.

Diagnostics (``/diagnostics``, 1 Hz and at the end): ``simulator: control deadlines``
counts the ticks stepped without their own command (realtime: an older command, or zero
thrust past ``command_timeout``; lockstep: a ``lockstep_timeout``), from the first command
on; ``simulator: optic flow range`` counts per facet the readings below the facet's band
(reads 0) and saturated (reads ``max_range``); WARN on a saturation.

Its parameters are ``SimParams``' fields, the disturbances of a craft that is not ideal
included (``disturbances.<name>``, :mod:`hovercraft_sim.sim.disturbances`, every one off
by default): the readings it publishes are the disturbed ones, as the batch runner's, so
a bag of a disturbed flight replays as any other.

``paused`` holds everything (``hovercraft graph`` starts the simulator paused and releases
it once every node has said it is ready and its monitor hears the ground truth).  The
node is managed (:class:`~hovercraft_autopilot.nodes.managed.ManagedNode`): its kernels
are compiled at ``configure`` (then it says so on ``ready``); until ``activate`` its
thruster-driver side takes no command and it does not tick; ``deactivate`` drops the held
command and holds the flight; ``autostart`` (default true) configures and activates it.

A flight ends when the craft exits, collides, leaves the world or after ``duration``
(``timed_out``; 0: never).  The simulator then publishes the final ground truth and clock,
latches ``sim/outcome`` and stops: no more sensor readings, the clock holds.  The walls are
latched on ``walls`` (MarkerArray) at start, and the 8 static base_link -> facet_*
transforms on ``facet_transforms`` (:mod:`hovercraft_sim.data.tf`); where tf2_msgs is
importable (a full ROS 2 install) also on ``/tf_static``, and world -> base_link on ``/tf``
at every tick, for tf2 and RViz.  Run alone, it flies the
S-turn in realtime with zero thrust: every sensor topic at its rate, like turtlesim.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import TransformStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import BatteryState, Imu, Range
from std_msgs.msg import Float64, String
from visualization_msgs.msg import MarkerArray

from hovercraft_autopilot.conventions import (
    BATTERY,
    CLOCK,
    CMD_WRENCH,
    COMPASS,
    FACET_TRANSFORMS,
    IMU,
    INTERSACCADIC_CMD,
    LIFT_FAN,
    ODOM,
    OUTCOME,
    TRANSFORM,
    WALLS,
    facet_topic,
)
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import FACET_AZIMUTHS, FACET_NAMES
from hovercraft_autopilot.messages import (
    battery_msg,
    clock_msg,
    imu_msg,
    odom_msg,
    range_msg,
    read_float,
    read_wrench,
    string_msg,
    time_ns,
    yaw_msg,
)
from hovercraft_autopilot.nodes.diagnostics import ERROR, OK, WARN, Counter, DiagnosticsPublisher
from hovercraft_autopilot.nodes.inputs import InputGuard
from hovercraft_autopilot.nodes.managed import ManagedNode
from hovercraft_autopilot.nodes.parameters import (
    build_dataclass,
    declare_all,
    declared_names,
    watch_parameters,
)
from hovercraft_autopilot.nodes.process import run_node
from hovercraft_autopilot.nodes.qos import QOS_DEFAULT, QOS_LATCHED, incompatible
from hovercraft_autopilot.params import check_value
from hovercraft_autopilot.thrusters import ZERO, Command
from hovercraft_autopilot.timing import ns_to_seconds
from hovercraft_sim.data.markers import walls_marker_array
from hovercraft_sim.data.tf import TfBroadcaster, base_link_msg, facet_msgs
from hovercraft_sim.errors import GraphError, WorldError
from hovercraft_sim.sim.eye import Reading, of_band
from hovercraft_sim.sim.schemas import SIMULATOR_RUN
from hovercraft_sim.sim.schemas import simulator as declarations
from hovercraft_sim.sim.simulator import SimParams, Simulator, deadline_text
from hovercraft_sim.world.base import StartPose, World
from hovercraft_sim.world.loading import load_world

MODES = ("realtime", "lockstep")
#: facet_transforms: latched, the 8 static transforms kept for late subscribers
QOS_FACETS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=8,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: wall time [s] after which tick 0 is published again while its command is missing
#: (lockstep; realtime while waiting for the graph)
START_RETRY = 0.25
#: realtime, waiting for the graph: wall time [s] tick 0 waits for its command before the
#: pacing starts regardless (what a graph does once at its first messages took 25-50 ms
#: composed on a quiet machine; a lost message would otherwise hold the start for good)
FIRST_ANSWER_WAIT = 1.0
#: A command stamped this far [ns] ahead of simulated time is in another clock (the wall
#: clock of an arbiter that has not discovered /clock yet: decades ahead), not late.
OTHER_CLOCK_NS = 60 * 10**9

@dataclass(frozen=True)
class SimulatorConfig:
    """Everything the node is configured with."""

    sim: SimParams
    world: str
    start_x: float
    start_y: float
    start_psi: float
    start_setpoint: float
    seed: int
    mode: str
    real_time_factor: float
    command_timeout: float
    lockstep_timeout: float
    wait_for_graph: bool
    wait_for_intersaccadic: bool
    start_timeout: float
    start_delay: float
    await_subscribers: str
    duration: float
    paused: bool


def _deadline_level(window: dict[str, int]) -> int:
    return ERROR if window.get("zero_thrust") else WARN if window.get("missed") else OK


def _deadline_message(window: dict[str, int]) -> str:
    return (f"{window.get('missed', 0)} of {window.get('ticks', 0)} ticks without their own "
            f"command ({window.get('zero_thrust', 0)} at zero thrust)")


def _of_level(window: dict[str, int]) -> int:
    """WARN when a facet saturated (the flow, hence the nearness, is underestimated); a
    reading below the band ("no flow detected": no wall in sight, or too slow) is normal."""
    return WARN if any(v for k, v in window.items() if k.endswith("_saturated")) else OK


def _of_message(window: dict[str, int]) -> str:
    out = []
    for kind, text in (("saturated", "saturated"), ("below", "below the band")):
        facets = [k[:-len(kind) - 1] for k, v in window.items() if k.endswith(kind) and v]
        if facets:
            out.append(f"{text}: {', '.join(facets)}")
    return "; ".join(out) or "every facet within its band"


def _build(get: Callable[[str], Any]) -> SimulatorConfig:
    mode = get("mode")
    if mode not in MODES:
        raise ParameterError(f"mode: {mode!r} is not one of {', '.join(MODES)}")
    values = {name: get(name) for name, *_ in SIMULATOR_RUN}
    for name, _, spec, _ in SIMULATOR_RUN:
        check_value("simulator", name, values[name], spec)
    return SimulatorConfig(sim=build_dataclass(SimParams, get), **values)


class SimulatorNode(ManagedNode):
    """World + hovercraft + eye + gyro + compass, publishing at every control tick."""

    def __init__(self, world: World | None = None, **kwargs: Any) -> None:
        """``world``: use this world instead of loading the ``world`` parameter."""
        super().__init__("simulator", **kwargs)
        declared = declared_names(self)     # autostart, by ManagedNode
        declare_all(self, [d for d in declarations() if d.name not in declared])
        self._given_world = world
        self._worlds: dict[str, World] = {}
        self.config = watch_parameters(self, self._build, self._apply)
        c = self.config
        self.world = self._world(c.world)
        self.start_pose = StartPose(c.start_x, c.start_y, c.start_psi, c.start_setpoint)
        self.sim = Simulator(self.world, self.start_pose, c.sim, c.seed)
        eye = c.sim.eye
        self._bands = [of_band(az, eye) for az in FACET_AZIMUTHS]
        self._imu_variance = c.sim.gyro_noise ** 2
        self._n_ticks = round(c.duration * c.sim.control_rate) if c.duration > 0 else None
        self.guard = InputGuard(self)
        self.outcome: str | None = None
        self._wrench: tuple[int, Command] | None = None
        self._lift: float | None = None
        self._n_wrench = 0
        self._in_sim_time = False    #: a command stamped in simulated time has arrived
        self._wall_clock_noted = False
        self._n_lift = 0
        #: realtime mode: periods stepped, and those stepped without their own command
        self.realtime_periods = 0
        self.missed_deadlines = 0
        self._started = False
        self._pacing = False        #: realtime: the wall-clock pacing has started
        self._tick_msgs: list[tuple[Any, Any]] = []
        self._replayed = False      # lockstep: tick 0 has been published a second time
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._started_at = self._steady.now()
        self._since = self._steady.now()     # wall time of the last tick or of readiness
        self._sent = self._steady.now()     # lockstep: wall time tick 0 was last published
        self._ready_at: float | None = None
        self.pub_eye = [self.create_publisher(Range, facet_topic(n), QOS_DEFAULT)
                        for n in FACET_NAMES]
        self.pub_battery = self.create_publisher(BatteryState, BATTERY, QOS_DEFAULT)
        self.pub_imu = self.create_publisher(Imu, IMU, QOS_DEFAULT)
        self.pub_compass = self.create_publisher(Vector3Stamped, COMPASS, QOS_DEFAULT)
        self.pub_odom = self.create_publisher(Odometry, ODOM, QOS_DEFAULT)
        self.pub_clock = self.create_publisher(ClockMsg, CLOCK, QOS_DEFAULT)
        self.pub_walls = self.create_publisher(MarkerArray, WALLS, QOS_LATCHED)
        self.pub_tf = self.create_publisher(TransformStamped, TRANSFORM,
                                            QOS_DEFAULT)
        self.pub_tf_static = self.create_publisher(TransformStamped, FACET_TRANSFORMS,
                                                   QOS_FACETS)
        self.pub_outcome = self.create_publisher(String, OUTCOME, QOS_LATCHED)
        self.sub_cmd = self.create_subscription(WrenchStamped, CMD_WRENCH, self._on_cmd,
                                                QOS_DEFAULT)
        self.sub_lift = self.create_subscription(Float64, LIFT_FAN, self._on_lift, QOS_DEFAULT)
        self._isi_ns: int | None = None
        self._eye_tick = False
        if c.mode == "lockstep" and c.wait_for_intersaccadic:
            self.create_subscription(WrenchStamped, INTERSACCADIC_CMD, self._on_intersaccadic,
                                     QOS_DEFAULT)
        self.pub_walls.publish(walls_marker_array(self.world, self.sim.stamp_ns(0)))
        facets = facet_msgs(self.sim.stamp_ns(0))
        for m in facets:
            self.pub_tf_static.publish(m)
        self.tf2 = TfBroadcaster(self)      # /tf, /tf_static where tf2_msgs is installed
        self.tf2.publish_static(facets)
        self.get_logger().info(
            f"world {self.world.name}, start ({self.start_pose.x:.3f} m, "
            f"{self.start_pose.y:.3f} m, {math.degrees(self.start_pose.psi):.1f} deg), "
            f"set-point {math.degrees(self.start_pose.psi_set):.1f} deg, seed {c.seed}, "
            f"{c.mode}")
        self.deadlines = Counter("control deadlines", {"ticks": 0, "missed": 0, "zero_thrust": 0},
                                 level=_deadline_level, message=_deadline_message)
        self.of_range = Counter("optic flow range", {f"{n}_{k}": 0 for n in FACET_NAMES
                                                     for k in ("below", "saturated")},
                                level=_of_level, message=_of_message)
        # stamped in simulated time, as every other message of the simulator (its own
        # clock is the wall clock: it paces itself by it)
        self.diagnostics = DiagnosticsPublisher(self, [self.deadlines, self.of_range],
                                                stamp=self.sim.stamp_ns)
        self._timer = None
        if not (c.mode == "realtime" and not c.wait_for_graph):
            self._timer = self.create_timer(0.02, self._on_watch, clock=self._steady)
        self.start()

    # --- lifecycle (:class:`~hovercraft_autopilot.nodes.managed.ManagedNode`) ---------------

    def warm(self) -> None:
        c = self.config
        warm_kernels(self.world, self.start_pose, c.sim, c.seed)

    def activate(self) -> None:
        """The thruster driver's side takes commands from now on (none from before), and the
        flight starts or goes on (realtime without waiting for the graph: at once)."""
        self._wrench = None
        self._lift = None
        self._since = self._steady.now()      # no lockstep guard for the inactive time
        c = self.config
        if not self._started and c.mode == "realtime" and not c.wait_for_graph \
                and not c.paused:
            self.is_active = True
            self._start()

    def deactivate(self) -> None:
        """No more commands applied (zero thrust) and no more ticks: the flight holds."""
        self._wrench = None
        self._lift = None

    # --- configuration ---------------------------------------------------------------------

    def _world(self, name: str) -> World:
        """The world of the ``world`` parameter (loaded once per name), or the one given."""
        if self._given_world is not None:
            return self._given_world
        if name not in self._worlds:
            self._worlds[name] = load_world(name)
        return self._worlds[name]

    def _build(self, get: Callable[[str], Any]) -> SimulatorConfig:
        """The configuration, refused as ``hovercraft run`` refuses it: a world that does not
        load, a start outside the world's bounds or with the hull touching a wall (the same
        text as ``--start``'s, under the parameters' names)."""
        config = _build(get)
        try:
            world = self._world(config.world)
        except WorldError as e:
            raise ParameterError(f"world: {e}") from e
        hull = config.sim.hovercraft
        problem = world.start_problem(config.start_x, config.start_y, config.start_psi,
                                      hull.length, hull.width)
        if problem is None:
            return config
        xmin, ymin, xmax, ymax = world.bounds
        names = [n for n, v, lo, hi in (("start_x", config.start_x, xmin, xmax),
                                        ("start_y", config.start_y, ymin, ymax))
                 if not lo <= v <= hi] or ["start_x", "start_y", "start_psi"]
        raise ParameterError(f"{', '.join(names)}: {problem}")

    def _apply(self, config: SimulatorConfig) -> None:
        old = self.config
        self.config = config
        self._n_ticks = round(config.duration * config.sim.control_rate) \
            if config.duration > 0 else None
        if config.mode == "realtime" and config.real_time_factor != old.real_time_factor \
                and self.outcome is None and self._pacing and self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = self._realtime_timer()
        if old.paused and not config.paused:
            self._since = self._steady.now()      # no lockstep timeout for the pause
            self._try_lockstep()

    def _realtime_timer(self) -> Any:
        c = self.config
        period = 1.0 / (c.sim.control_rate * c.real_time_factor)
        return self.create_timer(period, self._on_realtime_tick, clock=self._steady)

    # --- inputs ----------------------------------------------------------------------------

    def _on_cmd(self, m: WrenchStamped) -> None:
        if not self.is_active:
            return          # the thruster driver is not active: nothing is applied
        self._n_wrench += 1
        cmd, reason = read_wrench(m)
        if cmd is None:
            self.guard.drop(CMD_WRENCH, reason)
            return
        ns = time_ns(m.header.stamp)
        now = self.sim.stamp_ns()
        if ns > now and not self._in_sim_time and ns - now > OTHER_CLOCK_NS:
            # An arbiter started before this simulator stamps with the wall clock until it
            # has discovered /clock, which under load can take longer than the first tick:
            # not a fault at a start, so logged once, not warned of.
            if not self._wall_clock_noted:
                self._wall_clock_noted = True
                self.get_logger().info(f"{CMD_WRENCH} stamped {ns_to_seconds(ns)!r} s, not "
                                       "in simulated time: ignored until its publisher "
                                       "follows /clock")
            return
        if ns > now:
            self.guard.drop(CMD_WRENCH, f"stamp {ns_to_seconds(ns)!r} s is later than the "
                            f"simulated time {ns_to_seconds(now)!r} s")
            return
        self._in_sim_time = True
        if self._wrench is None or ns >= self._wrench[0]:
            self._wrench = (ns, cmd)
        self._try_lockstep()
        self._try_pace()

    def _on_lift(self, m: Float64) -> None:
        if not self.is_active:
            return
        self._n_lift += 1
        value, reason = read_float(m, 0.0, 1.0)
        if value is None:
            self.guard.drop(LIFT_FAN, reason)
        self._lift = value
        self._try_lockstep()
        self._try_pace()

    # --- ticks -----------------------------------------------------------------------------

    def _publish_tick(self) -> None:
        """Publish the sensor readings (and ground truth, clock) of the current tick."""
        frame = self.sim.sense()
        ns = frame.stamp_ns
        out: list[tuple[Any, Any]] = []
        voltage = self.sim.battery_voltage()
        if voltage is not None:     # first: the arbiter has it before the tick's command
            out.append((self.pub_battery, battery_msg(ns, voltage)))
        if frame.of is not None:
            variance = self.sim.eye.variance(frame.of)
            dphi = self.sim.eye.dphi
            for i, pub in enumerate(self.pub_eye):
                lo, hi = self._bands[i]
                status = frame.of_status[i] if frame.of_status is not None else Reading.OK
                if status == Reading.TOO_FAST:
                    self.of_range.add(f"{FACET_NAMES[i]}_saturated")
                elif status != Reading.OK:
                    self.of_range.add(f"{FACET_NAMES[i]}_below")
                out.append((pub, range_msg(ns, i, frame.of[i], dphi[i], lo, hi, variance[i])))
        self._eye_tick = frame.of is not None
        out.append((self.pub_imu, imu_msg(ns, frame.yaw_rate, self._imu_variance)))
        out.append((self.pub_compass, yaw_msg(ns, frame.heading)))
        out += self._truth(ns)
        self._tick_msgs = out
        self._republish()

    def _republish(self, again: bool = False) -> None:
        """(Re)publish the messages of the current tick, as they were built (``again``:
        tick 0 repeated, which does not restart the lockstep guard's wait)."""
        for pub, msg in self._tick_msgs:
            pub.publish(msg)
        self._sent = self._steady.now()
        if not again:
            self._since = self._sent

    def _truth(self, ns: int) -> list[tuple[Any, Any]]:
        s = self.sim.craft.state
        base_link = base_link_msg(ns, s.x, s.y, s.psi)
        tf2 = [(self.tf2.pub_tf, self.tf2.message([base_link]))] if self.tf2.available else []
        return [(self.pub_odom, odom_msg(ns, s.x, s.y, s.psi, s.v_f, s.v_s, s.r)),
                (self.pub_tf, base_link), *tf2,
                (self.pub_clock, clock_msg(ns))]

    def _step(self, cmd: Command, lift: float | None) -> None:
        """Integrate the current control period, then publish the next tick or the end."""
        nominal = self.config.sim.hovercraft.thrusters.lift_fan_nominal
        outcome = self.sim.step(cmd, nominal if lift is None else lift)
        self.deadlines.add("ticks")
        if outcome is None and self._n_ticks is not None and self.sim.k >= self._n_ticks:
            outcome = "timed_out"
        if outcome is None:
            self._publish_tick()
            return
        self.outcome = outcome
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        for pub, msg in self._truth(self.sim.stamp_ns()):
            pub.publish(msg)
        self.pub_outcome.publish(string_msg(outcome))
        self.diagnostics.publish()
        self.get_logger().info(f"flight ended: {outcome} after "
                               f"{self.sim.k / self.config.sim.control_rate:.2f} s")
        if self.config.mode == "realtime":
            self.get_logger().info(deadline_text(self.missed_deadlines, self.realtime_periods))

    def _on_realtime_tick(self) -> None:
        if self.outcome is not None or self.config.paused or not self.is_active:
            return
        cmd, lift = ZERO, None
        now = self.sim.stamp_ns()
        self.realtime_periods += 1
        if self._wrench is None or self._wrench[0] < now:
            self.missed_deadlines += 1        # stepping without this tick's own command
        if self._wrench is not None and \
                ns_to_seconds(now - self._wrench[0]) <= self.config.command_timeout:
            cmd, lift = self._wrench[1], self._lift
            if self._wrench[0] < now:
                self.deadlines.add("missed")     # the tick's own command came too late
        elif self._wrench is not None:
            self.deadlines.add("missed")
            self.deadlines.add("zero_thrust")
        self._step(cmd, lift)

    def _connected(self) -> bool:
        """Every sensor topic and the ground truth have a subscriber, the commands a
        publisher; with ``await_subscribers``, each sensor and ground-truth publisher sees a
        subscription of every node named and has matched every compatible subscription it
        sees (:meth:`_matched_awaited`)."""
        publishers = (*self.pub_eye, self.pub_imu, self.pub_compass, self.pub_odom)
        return (all(p.get_subscription_count() > 0 for p in publishers)
                and self.sub_cmd.get_publisher_count() > 0
                and self.sub_lift.get_publisher_count() > 0
                and self._matched_awaited(publishers))

    def _matched_awaited(self, publishers: tuple[Any, ...]) -> bool:
        """Whether each of ``publishers`` has matched the subscriptions of every node of
        ``await_subscribers``.  Another process's view of the graph (the graph's monitor
        saw the recorder's subscriptions) does not say that this node's writers have
        matched them (discovery is per participant), and a volatile writer sends nothing to
        a reader it has not matched: the recorder would miss tick 0.  So the subscription
        must be in this node's own view, and the writer's matched count must reach every
        QoS-compatible subscription of that view.  Read only before tick 0."""
        names = {n.strip() for n in self.config.await_subscribers.split(",") if n.strip()}
        if not names:
            return True
        for pub in publishers:
            subs = self.get_subscriptions_info_by_topic(pub.topic_name)
            if not names <= {info.node_name for info in subs}:
                return False
            compatible = [info for info in subs
                          if incompatible(pub.qos_profile, info.qos_profile) is None]
            if pub.get_subscription_count() < len(compatible):
                return False
        return True

    def _start(self) -> None:
        """Tick 0; in realtime mode the wall-clock pacing starts with it, or, waiting for
        the graph, with its answer (:meth:`_try_pace`)."""
        self._started = True
        self._started_at = self._steady.now()
        self._publish_tick()
        if self.config.mode == "realtime" and not self.config.wait_for_graph:
            self._pace()

    def _pace(self) -> None:
        """Realtime: the wall-clock pacing starts, tick 1 one period from now."""
        self._pacing = True
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._timer = self._realtime_timer()

    def _try_pace(self) -> None:
        """Realtime, waiting for the graph: tick 0's command (and its lift fan signal) has
        come, so the pacing starts."""
        c = self.config
        if c.mode == "realtime" and self._started and not self._pacing and \
                self.outcome is None and not c.paused and self.is_active and \
                self.sim.k == 0 and self._command_ready():
            self._pace()

    def _await_answer(self, waited: float) -> None:
        """Realtime, before the pacing: tick 0 again every :data:`START_RETRY` while it is
        unanswered, and the pacing regardless once it has waited :data:`FIRST_ANSWER_WAIT`
        for its command (``waited``: wall time [s] since tick 0 was first published)."""
        if waited > FIRST_ANSWER_WAIT:
            self.get_logger().warn(f"tick 0 unanswered after {waited:.1f} s: starting the "
                                   "clock anyway (zero thrust until a command comes)")
            self._pace()
        elif (self._steady.now() - self._sent).nanoseconds * 1e-9 > START_RETRY:
            self._republish(again=True)     # for a reader that matched late

    def _on_watch(self) -> None:
        """Before tick 0: start once the graph is connected.  Realtime: until tick 0 is
        answered (:meth:`_await_answer`).  Lockstep: tick 0 again while it is unanswered,
        the guard when a tick's command does not come."""
        c = self.config
        if self.outcome is not None or c.paused or not self.is_active:
            self._since = self._steady.now()   # a hold is not a wait for a command
            return
        waited = (self._steady.now() - self._since).nanoseconds * 1e-9
        if not self._started:
            at_once = c.mode == "realtime" and not c.wait_for_graph
            if self._ready_at is None and (at_once or self._connected() or
                                           waited > c.start_timeout):
                if waited > c.start_timeout:
                    self.get_logger().warn(f"graph not connected after {waited:.1f} s: "
                                           "starting anyway")
                self._ready_at = waited
            if self._ready_at is not None and (at_once or waited - self._ready_at >= c.start_delay):
                self._start()
            return
        if c.mode == "realtime":        # the watch runs until the pacing starts
            self._await_answer(waited)
            return
        since_sent = (self._steady.now() - self._sent).nanoseconds * 1e-9
        if self.sim.k == 0 and since_sent > START_RETRY and waited <= c.lockstep_timeout:
            # Tick 0 once more, as it was built, for a node that matched late, and again
            # every START_RETRY while it is unanswered (a node that missed it twice: else
            # the graph would wait for it until the guard).  Every node answers a repeated
            # stamp with what it published for it, so this changes nothing for the others,
            # and the guard still counts from tick 0's first publication.
            self._replayed = True
            self._republish(again=True)
            self._try_lockstep()
            return
        if waited > c.lockstep_timeout:
            t = ns_to_seconds(self.sim.stamp_ns())
            missing = INTERSACCADIC_CMD if self._command_ready() else CMD_WRENCH
            raise GraphError(f"lockstep: no {missing} stamped t = {t!r} s within "
                             f"{c.lockstep_timeout} s of wall time (lockstep_timeout): "
                             "a node died or hangs; the flight cannot go on as the "
                             "batch runner's")

    def _command_ready(self) -> bool:
        """The command of the current tick and its lift fan signal are in hand."""
        return (self._wrench is not None and self._wrench[0] == self.sim.stamp_ns()
                and self._n_lift >= self._n_wrench)

    def _try_lockstep(self) -> None:
        c = self.config
        if c.mode != "lockstep" or not self._started or self.outcome is not None or \
                c.paused or not self.is_active:
            return
        if not self._command_ready() or (self.sim.k == 0 and not self._replayed):
            return
        now = self.sim.stamp_ns()
        if c.wait_for_intersaccadic and self._eye_tick and (self._isi_ns is None or
                                                            self._isi_ns < now):
            return
        self._step(self._wrench[1], self._lift)  # type: ignore[index]

    def _on_intersaccadic(self, m: WrenchStamped) -> None:
        if not self.is_active:
            return
        cmd, reason = read_wrench(m)
        if cmd is None:
            self.guard.drop(INTERSACCADIC_CMD, reason)
            return
        ns = time_ns(m.header.stamp)
        self._isi_ns = ns if self._isi_ns is None else max(self._isi_ns, ns)
        self._try_lockstep()


def warm_kernels(world: World, start: StartPose, params: SimParams, seed: int) -> None:
    """Compile, or load from the cache, the kernels of a tick (sensing with an eye refresh,
    one control period's integration, the outcome checks), on a throwaway simulator."""
    sim = Simulator(world, start, params, seed)
    for _ in range(2):
        frame = sim.sense()
        if frame.of is not None:
            sim.eye.variance(frame.of)
        sim.step(ZERO, params.hovercraft.thrusters.lift_fan_nominal)
    sim.stamp_ns()


def main(args: list[str] | None = None) -> int:
    """Console script ``simulator``."""
    return run_node(SimulatorNode, args, name="simulator")


if __name__ == "__main__":
    raise SystemExit(main())
