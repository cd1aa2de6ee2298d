"""``thrust_arbiter`` node: priority arbitration of the thrust commands (Fig. 2b).

Like twist_mux: command inputs with a priority and a timeout, lock topics (std_msgs/Bool)
that mask lower priorities while engaged, all configured by parameters::

    input_names: [heading_lock, intersaccadic]
    topics.heading_lock: {topic: heading_lock/cmd, priority: 200, timeout: 0.015,
                          axes: [tz], required: true, strict: false}
    topics.intersaccadic: {topic: intersaccadic/cmd, priority: 100, timeout: 0.2083,
                           axes: [fx, fy], required: false, strict: true}
    lock_names: [saccade]
    locks.saccade: {topic: saccade/active, priority: 150, timeout: 0.0}

(the defaults: :func:`~hovercraft_autopilot.arbiter.paper_arbiter`).  Unlike twist_mux, it
arbitrates per axis and publishes zero thrust when no input is live (or a ``required`` one
is not).  A message of a non-strict input stamped t triggers an arbitration at t: publishes
``lift_fan`` (Float64, Table II) and then ``cmd_wrench`` stamped t, once: the same message
again (a tick published again) gets the same answer, but one that comes after the watchdog
has commanded at t or later is only held for the next arbitration.  A strict input (one at
another rate, the 12 Hz intersaccadic command) is used from the next arbitration on.  The
winning sources go to ``thrust_arbiter/active`` (latched, on change).

Diagnostics (``/diagnostics``, 1 Hz): ``thrust_arbiter: watchdog`` counts the watchdog's
trips (zero commands because the triggering input was late), stalls, and per input the
times it fell silent (``silent_<input>``: live at one arbitration, timed out at a later
one, e.g. ``silent_intersaccadic`` when the eye stops and with it the intersaccadic
command, whose axes then get zero thrust); the message names every input that is silent
now and since when; ``dropped_battery`` (battery readings refused) and ``battery_cut`` (1
once the cut-off has latched, the message then naming it); WARN after a trip or a dropped
reading, while an input is silent or while the cut-off holds, ERROR while a required input
is not live.

Fail safe: a timer on the node's clock (simulated time with use_sim_time) arbitrates at
every control period in which no triggering command has come for longer than the shortest
trigger timeout, so a dead heading lock gives zero thrust within two control periods; when
commands stop altogether (the clock stops with the simulator, or a real craft's inputs
die), one zero command is published after ``stall_timeout`` of wall time (not counting
the time this process was not run: :mod:`~hovercraft_autopilot.nodes.wall_guard`), and
another one when the node shuts down, which the node waits to see acknowledged by every subscriber
(:data:`SHUTDOWN_ACK_TIMEOUT`) before it exits.  Those zeros repeat the last command's
stamp: they answer no tick (in lockstep mode a slow node looks like a stopped clock, and
the simulator steps only on a command stamped like its tick).

Battery cut-off (``battery.cutoff`` > 0, :class:`~hovercraft_autopilot.arbiter.BatteryParams`,
beyond the paper): the node reads the battery's voltage on ``battery``
(sensor_msgs/BatteryState, its ``voltage``; a non-finite or negative one is dropped with a
warning, like every input) and each arbitration at t applies the newest reading stamped at
or before t with the batch engine's rule (:func:`~hovercraft_autopilot.arbiter.battery_cut`):
below the cut-off, latched, no translation (fx = fy = 0, no source on those axes) while the
heading lock's torque goes on.  No reading yet (no battery topic): no cut-off.  The latch
is cleared with the rest of the state at ``activate`` and when the node starts following
a simulator's clock.

Managed (:class:`~hovercraft_autopilot.nodes.managed.ManagedNode`, msg_conventions.md
"Bring-up"): nothing is published before ``activate`` and inputs are ignored until then;
``deactivate`` publishes one zero command and silences the node; ``autostart`` (default
true) configures and activates it at start.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Bool, Float64, String

from hovercraft_autopilot.arbiter import (
    AXES,
    BATTERY,
    BATTERY_STATE,
    SHUT_DOWN,
    STALLED,
    Arbitration,
    BatteryParams,
    InputSpec,
    LockSpec,
    ThrustArbiter,
    battery_cut,
)
from hovercraft_autopilot.conventions import (
    ARBITER_ACTIVE,
    CMD_WRENCH,
    LIFT_FAN,
)
from hovercraft_autopilot.conventions import BATTERY as BATTERY_TOPIC
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.messages import (
    float_msg,
    read_battery,
    read_wrench,
    string_msg,
    time_ns,
    wrench_msg,
)
from hovercraft_autopilot.nodes.clock import follow_clock
from hovercraft_autopilot.nodes.diagnostics import ERROR, OK, WARN, Counter, DiagnosticsPublisher
from hovercraft_autopilot.nodes.inputs import InputGuard
from hovercraft_autopilot.nodes.managed import INACTIVE, ManagedNode
from hovercraft_autopilot.nodes.parameters import (
    build_dataclass,
    declare_all,
    declared_names,
    watch_parameters,
)
from hovercraft_autopilot.nodes.process import run_node
from hovercraft_autopilot.nodes.qos import QOS_DEFAULT, QOS_LATCHED
from hovercraft_autopilot.nodes.wall_guard import WallSilence
from hovercraft_autopilot.params import check_value
from hovercraft_autopilot.records import RecordedParams
from hovercraft_autopilot.schemas import ARBITER_PERIOD, STALL_TIMEOUT
from hovercraft_autopilot.schemas import thrust_arbiter as declarations
from hovercraft_autopilot.thrusters import ZERO, Command, ThrusterParams, lift_fan_command
from hovercraft_autopilot.timing import StampedBuffer, ns_to_seconds

#: [s] of wall time the last zero command may take to be acknowledged by every (reliable)
#: subscriber before the node exits: a writer that exits at once can leave it undelivered
#: to some of them (the thruster driver among them), well within the nodes' stop deadline
SHUTDOWN_ACK_TIMEOUT = 1.0


@dataclass(frozen=True)
class ArbiterConfig:
    """Everything the node is configured with."""

    inputs: tuple[InputSpec, ...]
    locks: tuple[LockSpec, ...]
    topics: dict[str, str]
    thrusters: ThrusterParams
    control_period: float
    stall_timeout: float
    battery: BatteryParams = field(default_factory=BatteryParams)

    def arbiter(self) -> ThrustArbiter:
        """A fresh core with these inputs and locks."""
        return ThrustArbiter(list(self.inputs), list(self.locks))


def _build(get: Callable[[str], Any]) -> ArbiterConfig:
    inputs = []
    topics: dict[str, str] = {}
    for name in get("input_names"):
        key = f"topics.{name}"
        inputs.append(InputSpec(name, int(get(f"{key}.priority")), float(get(f"{key}.timeout")),
                                tuple(get(f"{key}.axes")), bool(get(f"{key}.required")),
                                bool(get(f"{key}.strict"))))
        topics[name] = get(f"{key}.topic")
    locks = []
    for name in get("lock_names"):
        key = f"locks.{name}"
        locks.append(LockSpec(name, int(get(f"{key}.priority")), float(get(f"{key}.timeout"))))
        topics[name] = get(f"{key}.topic")
    if not inputs:
        raise ParameterError("input_names: at least one input is needed")
    for name, spec in (("control_period", ARBITER_PERIOD), ("stall_timeout", STALL_TIMEOUT)):
        check_value("thrust_arbiter", name, get(name), spec)
    config = ArbiterConfig(tuple(inputs), tuple(locks), topics,
                           build_dataclass(ThrusterParams, get, "thrusters."),
                           float(get("control_period")), float(get("stall_timeout")),
                           build_dataclass(BatteryParams, get, "battery."))
    config.arbiter()   # refuses duplicate names
    return config


class BatteryWatch:
    """The battery cut-off of the node: its readings by stamp and the core's record of
    the rule (:func:`~hovercraft_autopilot.arbiter.battery_cut`), the batch engine's."""

    def __init__(self, params: BatteryParams) -> None:
        self._states = np.zeros(1, BATTERY_STATE)
        self.params = params
        self.reset()

    params = RecordedParams(BATTERY)

    def reset(self) -> None:
        """No reading, no cut-off."""
        self._states[0]["voltage"] = np.nan
        self._states[0]["cut"] = False
        self.readings: StampedBuffer[float] = StampedBuffer()

    def push(self, stamp: float, voltage: float) -> bool:
        """A reading [V] stamped ``stamp`` [s]; False when older than the newest one."""
        return self.readings.push(stamp, voltage)

    @property
    def voltage(self) -> float:
        """The reading the last arbitration used [V] (NaN: none)."""
        return float(self._states[0]["voltage"])

    def cut(self, t: float) -> bool:
        """Whether the cut-off holds at an arbitration at ``t`` [s], with the newest
        reading stamped at or before ``t``."""
        reading = self.readings.usable(t, False)
        if reading is not None:
            self._states[0]["voltage"] = reading[1]
        return bool(battery_cut(self._states[0], self._records[0]))


def battery_applied(result: Arbitration, cut: bool) -> Arbitration:
    """``result`` with the battery cut-off applied: no translation (fx = fy = 0, no
    source on those axes), the torque as arbitrated."""
    if not cut or result.reason:
        return result
    sources = {a: (None if a in ("fx", "fy") else result.sources.get(a)) for a in AXES}
    return Arbitration(Command(0.0, 0.0, result.command.tz), sources, result.reason,
                       result.engaged)


def warm_kernels(config: ArbiterConfig) -> None:
    """Compile, or load from the cache, the kernels of an arbitration, on a throwaway core."""
    core = config.arbiter()
    for t in (0.0, 0.01):
        for spec in config.inputs:
            core.submit(spec.name, t, ZERO)
        for lock in config.locks:
            core.set_lock(lock.name, t, t > 0.0)
        result = core.arbitrate(t)
        battery = BatteryWatch(BatteryParams(cutoff=1.0))
        battery.push(t, 0.5)
        battery_applied(result, battery.cut(t)).describe()
        for spec in config.inputs:     # the silent-input watch of every arbitration
            core.live(spec.name, t)
        lift_fan_command(0.0, t > 0.0, config.thrusters)


class ThrustArbiterNode(ManagedNode):
    """Heading-lock and intersaccadic commands, saccade lock -> one wrench per control tick."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("thrust_arbiter", **kwargs)
        self._declare()
        self.config = watch_parameters(self, _build, self._apply)
        c = self.config
        self.core = c.arbiter()
        self.battery = BatteryWatch(c.battery)
        self._cut_at: float | None = None    # [s] the arbitration the cut-off latched at
        self.guard = InputGuard(self)
        self.trigger_timeout = min(i.timeout for i in c.inputs if not i.strict) \
            if any(not i.strict for i in c.inputs) else c.control_period * 1.5
        self._locks: dict[str, bool] = {}
        self._last_trigger: float | None = None    # newest stamp of a triggering command [s]
        self._clock_ref: float | None = None       # first clock reading seen [s]
        self.last_ns: int | None = None            # stamp of the last command published
        #: stamp of the triggering command the last command published answers (None when
        #: the last one is the watchdog's, the stall zero or the shutdown zero)
        self._answered_ns: int | None = None
        self._last_out: tuple[tuple[Any, Any], ...] = ()
        self._last_cmd = ZERO
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._silence = WallSilence(self._wall_now(), min(0.1, c.stall_timeout / 2.0))
        self.active = ""
        # the kernels before any endpoint: a simulator that sees this node's endpoints can
        # start at once (its own start rule), and no first command waits for a compiler
        warm_kernels(self.config)
        # lifecycle publishers: nothing is published before activate, nor after deactivate
        self.pub_lift = self.create_lifecycle_publisher(Float64, LIFT_FAN, QOS_DEFAULT)
        self.pub_cmd = self.create_lifecycle_publisher(WrenchStamped, CMD_WRENCH, QOS_DEFAULT)
        self.pub_active = self.create_lifecycle_publisher(String, ARBITER_ACTIVE, QOS_LATCHED)
        # The battery, the locks, then the strict inputs: the executor serves subscriptions
        # in creation order, so a reading, a lock or an earlier strict command that arrived
        # with a triggering command is applied before it.
        self.create_sensor_subscription(BatteryState, BATTERY_TOPIC, self._on_battery)
        for lock in c.locks:
            self.create_subscription(Bool, c.topics[lock.name], self._lock_callback(lock.name),
                                     QOS_DEFAULT)
        for spec in sorted(c.inputs, key=lambda i: not i.strict):
            self.create_subscription(WrenchStamped, c.topics[spec.name],
                                     self._input_callback(spec), QOS_DEFAULT)
        self.create_timer(c.control_period, self._on_period)
        self.create_timer(self._silence.period, self._on_stall_check,
                          clock=self._steady)
        self._clock_check = follow_clock(self, self._on_clock_switch)
        #: input name -> time [s] it fell silent (timed out after being live); None: live
        self.silent: dict[str, float | None] = {}
        #: input name -> the time [s] of the silence whose end was last logged
        self._back: dict[str, float] = {}
        self.watchdog = Counter("watchdog", {"trips": 0, "stalls": 0,
                                             **{f"silent_{i.name}": 0 for i in c.inputs},
                                             "dropped_battery": 0, "battery_cut": 0},
                                level=self._level, message=self._message)
        self.diagnostics = DiagnosticsPublisher(self, [self.watchdog],
                                                stamp=self._diagnostics_stamp)
        self.start()

    # --- lifecycle (:class:`~hovercraft_autopilot.nodes.managed.ManagedNode`) -------------

    def activate(self) -> None:
        """A clean start: what came before activation does not count."""
        self._on_clock_switch()
        self._locks.clear()
        self._last_cmd = ZERO
        self._silence.heard(self._wall_now())
        self.active = ""

    def deactivate(self) -> None:
        """A zero wrench (and lift fan), then silence."""
        self._publish_zero(INACTIVE)

    def _level(self, window: dict[str, int]) -> int:
        """ERROR while a required input is not live, WARN after a trip in the period or
        while an input is silent."""
        if self.active.startswith("idle (") and self.active not in (SHUT_DOWN, INACTIVE):
            return ERROR
        return WARN if any(window.values()) or self.silent_now() or self._cut_at is not None \
            else OK

    def silent_now(self) -> dict[str, float]:
        """{input: time [s] it fell silent} of the inputs silent now."""
        return {name: t for name, t in self.silent.items() if t is not None}

    def _message(self, window: dict[str, int]) -> str:
        counts = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in window.items() if v)
        silent = "; ".join(f"{name} silent since {t:.3f} s (its axes at zero thrust)"
                           for name, t in self.silent_now().items())
        cut = "" if self._cut_at is None else (
            f"battery below the cut-off {self.battery.params.cutoff} V since {self._cut_at:.3f} s "
            "(no translation)")
        return "; ".join(part for part in (counts, silent, cut) if part) or "ok"

    def _follow_inputs(self, t: float) -> None:
        """At an arbitration at ``t`` [s]: an input live before and timed out now fell
        silent (counted once, until it is live again)."""
        for spec in self.config.inputs:
            live = self.core.live(spec.name, t)
            if live:
                self.silent[spec.name] = None
            elif spec.name in self.silent and self.silent[spec.name] is None:
                self.silent[spec.name] = t
                self.watchdog.add(f"silent_{spec.name}")
                # info, not a warning: a realtime start under load lapses an input for a
                # period or two; the status says whether it stays silent
                self.get_logger().info(f"{self.config.topics[spec.name]} has fallen silent "
                                       f"at {t:.3f} s: zero thrust on its axes "
                                       f"({', '.join(spec.axes)})")

    def _log_back(self, name: str, topic: str, t: float) -> None:
        """The first command of an input that fell silent, as this node received it (its
        stamp ``t`` [s]): once per silence, the moment a restarted node rejoins."""
        since = self.silent.get(name)
        if since is not None and self._back.get(name) != since:
            self._back[name] = since
            after = "no arbitration" if self.last_ns is None else \
                f"the arbitration at {ns_to_seconds(self.last_ns):.6f} s"
            self.get_logger().info(f"{topic} is back (silent since {since:.3f} s): its "
                                   f"first command, stamped {t:.6f} s, came after {after}")

    def _on_clock_switch(self) -> None:
        """Wall clock -> simulated time: forget what was stamped with the wall clock (the
        watchdog's zero commands), or every simulated stamp would look old."""
        self.core = self.config.arbiter()
        self.battery.reset()
        self._cut_at = None
        self.silent = {}
        self._back = {}
        self._last_trigger = None
        self._clock_ref = None
        self.last_ns = None
        self._answered_ns = None
        self._last_out = ()

    def _declare(self) -> None:
        # first what the others depend on: the period (the heading lock's default timeout)
        # and the names of the inputs and locks
        names = [d for d in declarations()
                 if d.name in ("control_period", "input_names", "lock_names")]
        declare_all(self, names)
        values = {d.name: self.get_parameter(d.name).value for d in names}
        declared = declared_names(self)
        declare_all(self, [d for d in declarations(values) if d.name not in declared])

    def _apply(self, config: ArbiterConfig) -> None:
        """Only the thruster constants (lift fan), the stall timeout and the battery
        cut-off change at run time."""
        self.config = config
        if hasattr(self, "battery"):
            self.battery.params = config.battery

    def _on_battery(self, m: BatteryState) -> None:
        if not self.is_active:
            return
        voltage, reason = read_battery(m)
        t = ns_to_seconds(time_ns(m.header.stamp))
        if voltage is None or not self.battery.push(t, voltage):
            self.guard.drop(BATTERY_TOPIC, reason or
                            f"stamp {t!r} s is older than the last reading")
            self.watchdog.add("dropped_battery")

    def _lock_callback(self, name: str) -> Callable[[Bool], None]:
        def callback(m: Bool) -> None:
            if self.is_active:
                self._locks[name] = bool(m.data)
        return callback

    def _input_callback(self, spec: InputSpec) -> Callable[[WrenchStamped], None]:
        topic = self.config.topics[spec.name]

        def callback(m: WrenchStamped) -> None:
            if not self.is_active:
                return          # not commanding: nothing is held for a later activation
            cmd, reason = read_wrench(m)
            if cmd is None:
                self.guard.drop(topic, reason)
                return
            settled = self._sync_clock()
            ns = time_ns(m.header.stamp)
            t = ns_to_seconds(ns)
            if spec.strict and self.last_ns is not None and ns < self.last_ns:
                self.guard.warn(f"late_{spec.name}",
                                f"{topic} stamped {t!r} s arrived after the arbitration at "
                                f"{ns_to_seconds(self.last_ns)!r} s")
            if not self.core.submit(spec.name, t, cmd):
                self.guard.drop(topic, f"stamp {t!r} s is older than the last command")
                return
            self._log_back(spec.name, topic, t)
            clock = self.get_clock().now().nanoseconds
            if settled and clock > 0 and abs(clock - ns) > 60 * 10**9:
                self.guard.warn("clock", f"the clock ({ns_to_seconds(clock):.3f} s) and the "
                                f"stamp of {topic} ({t:.3f} s) disagree: is use_sim_time set?")
            if spec.strict:
                return
            # A triggering command is live whether or not it is answered: the watchdog
            # judges lateness by it, or one late command would keep it tripping every tick.
            self._last_trigger = t if self._last_trigger is None else max(
                self._last_trigger, t)
            if ns == self._answered_ns:
                for pub, msg in self._last_out:       # the tick again: the same answer
                    pub.publish(msg)
                return
            # A command the watchdog (or the stall zero) has already answered at this stamp
            # or later is held for the next arbitration: one command per stamp.
            if self._arbitrate(ns):
                self._answered_ns = ns
        return callback

    def _arbitrate(self, ns: int) -> bool:
        """Arbitrate at ``ns`` [ns] and publish lift fan, command and active sources;
        False when ``ns`` is not newer than the last arbitration."""
        if self.last_ns is not None and ns <= self.last_ns:
            return False
        t = ns_to_seconds(ns)
        for name, engaged in self._locks.items():
            self.core.set_lock(name, t, engaged)
        cut = self.battery.cut(t)
        result = battery_applied(self.core.arbitrate(t), cut)
        if cut and self._cut_at is None:
            self._cut_at = t
            self.watchdog.add("battery_cut")
            self.get_logger().warn(f"battery at {self.battery.voltage:.3f} V below the "
                                   f"cut-off {self.battery.params.cutoff} V at {t:.3f} s: "
                                   "no translation from now on (latched)")
        self._follow_inputs(t)
        self._publish(ns, result.command, result.describe(), "saccade" in result.engaged)
        return True

    def _publish(self, ns: int, cmd: Command, active: str, saccade: bool = False) -> None:
        th = self.config.thrusters
        lift = lift_fan_command(cmd.fx / th.surge_gain, saccade, th)
        self._last_out = ((self.pub_lift, float_msg(lift)),
                          (self.pub_cmd, wrench_msg(ns, cmd)))
        for pub, msg in self._last_out:
            pub.publish(msg)
        self.last_ns = max(ns, self.last_ns or ns)
        self._answered_ns = None
        self._last_cmd = cmd
        self._silence.heard(self._wall_now())
        if active != self.active:
            self.active = active
            self.pub_active.publish(string_msg(active))

    def _sync_clock(self) -> bool:
        """Before stamping or judging a stamp: follow the simulator's /clock at once if one
        has appeared since the last graph check, so that no command a simulator receives
        is stamped with the wall clock (decades after its simulated time).  False while the
        node follows the clock but has not found a /clock publisher yet."""
        return self._clock_check is None or self._clock_check()

    def _other_clock(self, now: float) -> bool:
        """The triggering inputs are stamped in another clock than the node's (simulated
        time, whose /clock this node has not discovered yet) [s]."""
        return self._last_trigger is not None and abs(now - self._last_trigger) > 60.0

    def _diagnostics_stamp(self) -> int | None:
        """/diagnostics in the clock of the commands: none while a simulated clock has not
        started (reads 0) or a simulator's /clock has appeared but is not followed yet."""
        settled = self._sync_clock()
        now = self.get_clock().now().nanoseconds
        if now <= 0 or (not settled and self._other_clock(ns_to_seconds(now))):
            return None
        return now

    def _on_period(self) -> None:
        """Watchdog on the node's clock: zero thrust when the triggering inputs are late."""
        if not self.is_active:
            return
        settled = self._sync_clock()
        now_ns = self.get_clock().now().nanoseconds
        if now_ns <= 0:
            return
        now = ns_to_seconds(now_ns)
        if not settled and self._other_clock(now):
            return          # no zero in the wall clock for a simulator: wait for its /clock
        if self._clock_ref is None:
            self._clock_ref = now
        ref = self._last_trigger if self._last_trigger is not None else self._clock_ref
        if now - ref > self.trigger_timeout and self._arbitrate(now_ns):
            self.watchdog.add("trips")

    def _wall_now(self) -> float:
        """The steady clock [s]."""
        return self._steady.now().nanoseconds * 1e-9

    def _on_stall_check(self) -> None:
        """Wall-clock watchdog: one zero command once every command has stopped (it
        repeats the last command's stamp, so that in lockstep mode, where a slow node looks
        like a stopped clock, it answers no tick: the simulator steps only on a command
        stamped like its tick).  The silence leaves out the time this process was not run
        at all (:mod:`~hovercraft_autopilot.nodes.wall_guard`)."""
        idle = self._silence.check(self._wall_now())     # every period, to see gaps
        if not self.is_active:
            return
        if self._last_cmd == ZERO or idle < self.config.stall_timeout:
            return
        if not self._sync_clock() and self._other_clock(
                ns_to_seconds(self.get_clock().now().nanoseconds)):
            return
        self.get_logger().warn(f"no command for {idle:.1f} s: zero thrust (and "
                               f"{self._silence.left_out_of_silence:.1f} s more in which "
                               "this process was not run)")
        self.watchdog.add("stalls")
        self._publish_zero(STALLED)

    def _publish_zero(self, active: str) -> None:
        """A zero command stamped like the last command (none yet: the node's clock, unless
        that is the wall clock while the inputs are in simulated time: then 0)."""
        if self.last_ns is not None:
            self._publish(self.last_ns, ZERO, active)
            return
        settled = self._sync_clock()
        now = self.get_clock().now().nanoseconds
        if not settled and self._other_clock(ns_to_seconds(now)):
            now = 0
        self._publish(now, ZERO, active)

    def close(self) -> None:
        """On shutdown: a last zero command, waited for until every subscriber has
        acknowledged it (at most :data:`SHUTDOWN_ACK_TIMEOUT`; a warning if not); none
        when the node is not active (it commanded nothing, or its deactivation did)."""
        if not self.is_active:
            return
        self._publish_zero(SHUT_DOWN)
        end = self._steady.now() + Duration(seconds=SHUTDOWN_ACK_TIMEOUT)
        for pub in (self.pub_cmd, self.pub_lift, self.pub_active):
            left = end - self._steady.now()
            if not pub.wait_for_all_acked(max(left, Duration(seconds=0))):
                self.get_logger().warn(f"the last zero command on {pub.topic_name} was not "
                                       f"acknowledged by every subscriber within "
                                       f"{SHUTDOWN_ACK_TIMEOUT} s")
                return


def main(args: list[str] | None = None) -> int:
    """Console script ``thrust_arbiter``."""
    return run_node(ThrustArbiterNode, args, name="thrust_arbiter")


if __name__ == "__main__":
    raise SystemExit(main())
