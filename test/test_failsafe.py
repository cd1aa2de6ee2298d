"""Fail safe: where an input goes bad beyond what the autopilot can hold, the craft stops
rather than runs.

A dead eye: no optic flow reaches the autopilot after ``t_fail`` (the eye's topics fall
silent in the graph; here, the cores the nodes run get no OF set): the intersaccadic
command is no longer refreshed, the arbiter's intersaccadic input times out (2.5 eye
periods after the last OF set), fx and fy are zero from then on, and the craft coasts
to rest under friction while the heading lock holds its heading.  A flat battery: every
thruster's force is K_T U_batt u (Eq. 1), so a battery sagging from U_batt to 0 V scales
the forces the craft gets by U(t) / U_batt; the craft slows with it.  The flights are
stepped with the nodes' classes (:class:`~hovercraft_autopilot.autopilot.Autopilot`, the
simulator's :class:`~hovercraft_sim.sim.simulator.Simulator`), on every paper corridor and
at several failure times.  The graph's side: the arbiter and the heading lock as nodes,
their diagnostics naming the input that went silent.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import pytest

from hovercraft_autopilot.arbiter import BatteryParams
from hovercraft_autopilot.autopilot import Autopilot, AutopilotParams
from hovercraft_autopilot.thrusters import Command
from hovercraft_autopilot.timing import eye_period, ns_to_seconds
from hovercraft_sim.runs.reproduce.experiments import EXPERIMENTS
from hovercraft_sim.sim.simulator import Simulator
from hovercraft_sim.world.loading import load_world

#: the paper's corridors that a flight leaves through the exit (not the steady state's)
CORRIDORS = [(e.world, e.start_set) for e in EXPERIMENTS if e.key != "steady"]
FAIL_TIMES = (3.0, 6.0, 9.0, 12.0, 15.0)
#: [m/s] below this the craft is at rest
REST = 1e-3
#: a wall touched at less than this share of the speed the craft had when the input failed
#: is a touch, not a collision at speed
SOFT_TOUCH = 0.2


@dataclass
class Failed:
    """How a flight with a failed input ended."""

    outcome: str            #: "rest" when it came to rest inside the corridor
    t_end: float            #: [s] since the start
    v_fail: float           #: [m/s] the speed when the input failed
    v_end: float            #: [m/s] the speed at the end (at the wall, for a collision)
    last_of: float          #: [s] since the start: the last OF set the autopilot got
    isi_timeout: float      #: [s] the arbiter's timeout of the intersaccadic command
    commands: list[tuple[float, Command]]   #: (t since the start [s], command) after t_fail
    sources: str            #: the arbiter's sources at the end
    battery_cut: bool = False   #: the arbiter's battery cut-off held at the end


def fly_failing(world_name: str, start_set: str, t_fail: float, *, duration: float = 40.0,
                eye_dies: bool = True, battery: Callable[[float], float] | None = None,
                cutoff: float = 0.0) -> Failed:
    """Fly the first pose of ``start_set`` with the eye silent from ``t_fail`` [s] on
    (``eye_dies``) and/or the forces scaled by ``battery(t - t_fail)`` (U / U_batt), the
    autopilot reading the voltage U (the ``battery`` topic) with the arbiter's cut-off at
    ``cutoff`` [V] (0: off)."""
    world = load_world(world_name)
    start = world.start_sets[start_set].poses[0]
    sim = Simulator(world, start, None, 0)
    p = sim.params
    t0 = ns_to_seconds(sim.stamp_ns(0))
    pilot = Autopilot(start.psi_set, AutopilotParams(battery=BatteryParams(cutoff=cutoff)),
                      1.0 / p.control_rate, t0=t0,
                      of_period=eye_period(p.eye.refresh_rate))
    v_fail = math.nan
    last_of = math.nan
    isi_timeout = pilot.arbiter.inputs["intersaccadic"].timeout
    commands: list[tuple[float, Command]] = []
    out = None
    for _ in range(round(duration * p.control_rate)):
        frame = sim.sense()
        t = frame.t - t0
        failed = t >= t_fail
        if failed and math.isnan(v_fail):
            v_fail = math.hypot(frame.state.v_f, frame.state.v_s)
        of = None if failed and eye_dies else frame.of
        if of is not None:
            last_of = t
        s = battery(t - t_fail) if failed and battery is not None else 1.0
        if battery is not None:
            pilot.battery(s * p.hovercraft.thrusters.u_batt)
        out = pilot.tick(frame.t, frame.yaw_rate, frame.heading, of)
        cmd = out.command
        if failed:
            commands.append((t, cmd))
            if battery is not None:
                cmd = Command(cmd.fx * s, cmd.fy * s, cmd.tz * s)
        ended = sim.step(cmd, out.lift_fan)
        if ended is not None:
            s = sim.craft.state
            return Failed(ended, t, v_fail, math.hypot(s.v_f, s.v_s), last_of, isi_timeout,
                          commands, out.arbitration.describe(), out.battery_cut)
    s = sim.craft.state
    assert out is not None
    return Failed("rest", duration, v_fail, math.hypot(s.v_f, s.v_s), last_of, isi_timeout,
                  commands, out.arbitration.describe(), out.battery_cut)


def safe(f: Failed) -> bool:
    """At rest inside the corridor, or at a wall at a small share of its speed."""
    if f.outcome == "rest":
        return f.v_end < REST
    return f.outcome == "collided" and f.v_end <= SOFT_TOUCH * f.v_fail


@pytest.mark.parametrize("world,start_set", CORRIDORS, ids=[w for w, _ in CORRIDORS])
def test_a_dead_eye_stops_the_craft_without_a_collision_at_speed(world: str,
                                                                 start_set: str) -> None:
    for t_fail in FAIL_TIMES:
        f = fly_failing(world, start_set, t_fail)
        assert f.outcome in ("rest", "collided"), (t_fail, f.outcome)
        assert safe(f), (t_fail, f.outcome, f.v_fail, f.v_end)
        assert f.isi_timeout == pytest.approx(2.5 * eye_period())
        assert t_fail - eye_period() - 1e-9 <= f.last_of < t_fail
        # the intersaccadic command timed out in the arbiter: no translation from then on
        late = [c for t, c in f.commands if t > f.last_of + f.isi_timeout + 1e-9]
        assert late and all(c.fx == 0.0 and c.fy == 0.0 for c in late), t_fail
        assert f.sources == "tz:heading_lock"           # the arbiter says who is left


def test_coasting_follows_the_friction_law() -> None:
    """The oracle: with no thrust but the heading lock's, the speed decays as
    exp(-zeta t / m) (Eqs. 1a-1b without their thrust; zeta at the nominal lift fan)."""
    from hovercraft_sim.sim.simulator import SimParams

    hp = SimParams().hovercraft
    t_fail = 6.0
    f = fly_failing("lmaze_1.0", "fig4", t_fail, duration=t_fail + 3.0)
    assert f.outcome == "rest"
    coast = f.t_end - (f.last_of + f.isi_timeout)
    predicted = f.v_fail * math.exp(-hp.zeta / hp.mass * coast)
    assert f.v_end == pytest.approx(predicted, rel=0.15), (f.v_end, predicted)


def battery_to_flat(seconds: float) -> Callable[[float], float]:
    """U / U_batt falling linearly to 0 over ``seconds`` [s] after the failure."""
    return lambda t: max(0.0, 1.0 - t / seconds)


#: [V] the arbiter's battery cut-off of the fail-safe file (config/fail_safe.yaml): a 2S
#: LiPo at 3.5 V a cell, the issue's flat end of a sag (measured: 6.8 V also keeps every
#: flight safe, 6.4 V lets 2 of 35 touch at 20 % and more of their speed)
CUTOFF = 7.0


@functools.cache
def flat_battery_flights(cutoff: float = 0.0) -> list[tuple[str, float, Failed]]:
    """Every corridor's flat-battery flights (flown once per cut-off for the tests that
    read them)."""
    return [(world, t_fail, fly_failing(world, start_set, t_fail, eye_dies=False,
                                        battery=battery_to_flat(4.0), cutoff=cutoff))
            for world, start_set in CORRIDORS for t_fail in FAIL_TIMES]


def test_a_flat_battery_ends_every_flight() -> None:
    """With no force left the craft stops: every flight exits, or ends at rest or at a
    wall (the soft or hard touches are the next test's)."""
    for world, t_fail, f in flat_battery_flights():
        assert f.outcome in ("rest", "collided", "exited"), (world, t_fail, f.outcome)
        if f.outcome == "rest":
            assert f.v_end < REST, (world, t_fail, f.v_end)


def test_a_flat_battery_slows_the_craft_to_rest_without_a_collision_at_speed() -> None:
    """The battery sags from U_batt to 0 V over 4 s; the arbiter reads its voltage and
    cuts the translation below 7.0 V (battery.cutoff), 0.6 s into the sag: every flight
    exits, comes to rest or touches a wall softly, and the cut-off says so."""
    flights = flat_battery_flights(CUTOFF)
    unsafe = [(world, t_fail, f.outcome, round(f.v_fail, 3), round(f.v_end, 3))
              for world, t_fail, f in flights if f.outcome != "exited" and not safe(f)]
    assert unsafe == []
    for world, t_fail, f in flights:
        cut = [c for t, c in f.commands if t > t_fail + 4.0 * (1.0 - CUTOFF / 8.2) + 0.011]
        assert all(c.fx == 0.0 and c.fy == 0.0 for c in cut), (world, t_fail)
        assert f.battery_cut and f.sources in ("tz:heading_lock", "idle"), (world, f.sources)


def test_without_the_cut_off_a_flat_battery_runs_crafts_into_walls() -> None:
    """The ablation: with the cut-off off (the defaults) the autopilot keeps commanding
    the full forces while the heading lock loses its authority: 2 of the 35 flights hit a
    wall at speed (bend45 from 9 s at 93 % of its speed, u_turn from 12 s)."""
    unsafe = [(world, t_fail) for world, t_fail, f in flat_battery_flights()
              if f.outcome != "exited" and not safe(f)]
    assert len(unsafe) >= 1, unsafe


# --- the nodes: which input went bad --------------------------------------------------------

T0 = 1_000_000_000            # tick 0 [ns]
TICK = 10_000_000             # control period [ns]


def _newest(arrays: list, suffix: str):
    for array in reversed(arrays):
        for status in array.status:
            if status.name.endswith(suffix):
                return status
    return None


@pytest.mark.ros
def test_the_arbiter_names_the_input_that_fell_silent() -> None:
    """The eye stops, and with it the intersaccadic command: once it has timed out the
    arbiter's fx and fy are zero, the heading lock's torque goes on, and its diagnostics
    count ``silent_intersaccadic`` and name it (WARN, not ERROR: the input is not
    required)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import WrenchStamped
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Bool

    from hovercraft_autopilot.conventions import DIAGNOSTICS
    from hovercraft_autopilot.messages import clock_msg, time_ns, wrench_msg
    from hovercraft_autopilot.nodes.diagnostics import QOS
    from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode

    with ros_harness() as h:
        node = h.add(ThrustArbiterNode(context=h.context, parameter_overrides=[
            Parameter("use_sim_time", value=True)]))
        clock = h.publisher(Clock, "/clock")
        hl = h.publisher(WrenchStamped, "heading_lock/cmd")
        isi = h.publisher(WrenchStamped, "intersaccadic/cmd")
        lock = h.publisher(Bool, "saccade/active")
        cmds = h.collect(WrenchStamped, "cmd_wrench")
        diag = h.collect(DiagnosticArray, DIAGNOSTICS, QOS)
        h.connect(clock, hl, isi, lock)
        lock.publish(Bool(data=False))
        last_isi = 0
        for k in range(1, 41):                      # 0.4 s; the eye stops at tick 10
            ns = T0 + k * TICK
            clock.publish(clock_msg(ns))
            if k <= 10 and k % 8 == 1:              # about the eye's 12 Hz
                isi.publish(wrench_msg(ns, Command(0.5, 0.01, 0.0)))
                last_isi = ns
            h.spin_for(0.01)
            hl.publish(wrench_msg(ns, Command(0.0, 0.0, 0.02)))
            assert h.spin_until(lambda k=k: len(cmds) >= k)
        timeout = round(node.config.inputs[1].timeout * 1e9) \
            if node.config.inputs[1].name == "intersaccadic" else None
        assert timeout is not None
        live = [c for c in cmds if time_ns(c.header.stamp) <= last_isi + timeout]
        dead = [c for c in cmds if time_ns(c.header.stamp) > last_isi + timeout + TICK]
        assert live[-1].wrench.force.x == 0.5
        assert dead and all((c.wrench.force.x, c.wrench.force.y, c.wrench.torque.z)
                            == (0.0, 0.0, 0.02) for c in dead)
        assert node.watchdog.counts["silent_intersaccadic"] == 1
        assert node.watchdog.counts["silent_heading_lock"] == 0
        before = len(diag)
        node.diagnostics.publish()
        assert h.spin_until(lambda: len(diag) > before)
        status = _newest(diag[before:], "thrust_arbiter: watchdog")
        assert status.level == DiagnosticStatus.WARN
        assert "intersaccadic silent since" in status.message, status.message
        assert "heading_lock" not in status.message


@pytest.mark.ros
def test_the_heading_lock_names_a_silent_gyro() -> None:
    """The gyro stops: the compass ticks go unpaired (no command), counted, and the
    diagnostics name the imu as silent."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from hovercraft_autopilot.conventions import DIAGNOSTICS
    from hovercraft_autopilot.messages import clock_msg, imu_msg, yaw_msg
    from hovercraft_autopilot.nodes.diagnostics import QOS
    from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode

    with ros_harness() as h:
        node = h.add(HeadingLockNode(context=h.context, parameter_overrides=[
            Parameter("use_sim_time", value=True)]))
        clock = h.publisher(Clock, "/clock")
        imu, compass = h.publisher(Imu, "imu"), h.publisher(Vector3Stamped, "compass")
        setpoint = h.publisher(Vector3Stamped, "heading_setpoint")
        out = h.collect(WrenchStamped, "heading_lock/cmd")
        diag = h.collect(DiagnosticArray, DIAGNOSTICS, QOS)
        h.connect(clock, imu, compass, setpoint)
        for k in range(30):                         # the gyro stops at tick 5
            ns = T0 + k * TICK
            clock.publish(clock_msg(ns))
            if k < 5:
                imu.publish(imu_msg(ns, 0.0))
            compass.publish(yaw_msg(ns, 0.3))
            setpoint.publish(yaw_msg(ns, 0.3))
            h.spin_for(0.01)
        assert h.spin_until(lambda: node.unpaired >= 20)
        assert 4 <= len(out) <= 5                   # a command per paired tick only
        assert node.inputs.counts["unpaired"] == node.unpaired
        assert set(node.silent_now()) == {"imu"}
        before = len(diag)
        node.diagnostics.publish()
        assert h.spin_until(lambda: len(diag) > before)
        status = _newest(diag[before:], "heading_lock: inputs")
        assert status.level == DiagnosticStatus.WARN
        assert "imu silent since" in status.message and "unpaired" in status.message


# --- the simulator's own eye failures (hovercraft_sim.sim.disturbances), batch engine ------

def _eye_failure_flights(mode: str, *extra: tuple[str, object]
                         ) -> list[tuple[str, float, str, float, float]]:
    """(world, failure time, outcome, speed at the end [m/s], speed at the failure [m/s])
    of the first pose of every paper corridor with every facet failing as ``mode`` from
    each of FAIL_TIMES on, with the parameters ``extra`` set too."""
    import numpy as np

    from hovercraft_sim.runs.batch import FlightJob, WorldSpec, fly_many

    jobs = []
    for world, start_set in CORRIDORS:
        p = load_world(world).start_sets[start_set].poses[0]
        for t_fail in FAIL_TIMES:
            jobs.append(FlightJob(WorldSpec(source=world), (p.x, p.y, p.psi, p.psi_set), 0,
                                  40.0, None, (("simulator.disturbances.eye_fail_facet", "all"),
                                               ("simulator.disturbances.eye_failure", mode),
                                               ("simulator.disturbances.eye_failure_time",
                                                t_fail), *extra), keep_log=True))
    flown = fly_many(jobs, workers=1, progress=False)
    out = []
    for f in flown:
        t_fail = f.job.set_params[2][1]
        log = f.result.log
        k = int(np.searchsorted(log.t, t_fail))
        out.append((f.job.world.source, t_fail, f.result.outcome, f.end_speed,
                    math.hypot(log.v_f[k], log.v_s[k])))
    return out


def _unsafe(flights: list[tuple[str, float, str, float, float]]) -> list[tuple]:
    """The flights that neither came to rest nor touched a wall softly (:func:`safe`'s
    rule: at most SOFT_TOUCH of the speed at the failure)."""
    return [(w, t, o, round(v, 3), round(v0, 3)) for w, t, o, v, v0 in flights
            if not (o == "timed_out" and v < REST)
            and not (o == "collided" and v <= SOFT_TOUCH * v0)]


def test_an_eye_that_goes_off_stops_the_craft() -> None:
    """Every facet reads NaN from the failure on (PX4's ``off``): the batch autopilot reads
    such a set as no set, as the nodes' input guard does (hovercraft_autopilot.eye_check),
    the intersaccadic command lapses and the craft coasts to rest, as with the dead eye
    above: at rest, or (s_turn from 3 s: 0.079 m/s from 0.62 m/s, as the dead eye's) a
    soft touch; never a wall at speed, and most flights at rest."""
    flights = _eye_failure_flights("off")
    assert _unsafe(flights) == []
    rest = sum(o == "timed_out" for _, _, o, _, _ in flights)
    assert rest >= len(flights) - 2, rest


#: the frozen-eye detector as config/robust.yaml sets it
STUCK_REFRESHES = 2


def _stuck_with_detector() -> list[tuple[str, float, str, float, float]]:
    return _eye_failure_flights(
        "stuck", ("intersaccadic.eye_check.stuck_refreshes", STUCK_REFRESHES))


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured: with the frozen-eye detector on (stuck_refreshes 2) 34 of 35 flights come "
    "to rest; s_turn from 3 s touches its wall at 0.138 m/s, 22 % of its 0.62 m/s at the "
    "failure (the soft-touch bound is 20 %; the dead eye's same flight: 0.079 m/s): the "
    "detector needs three equal sets, 0.17 s at 12 Hz, before the arbiter's 0.21 s "
    "timeout starts, and the craft then coasts; with stuck_refreshes 1 every flight is "
    "safe (34 at rest), but held drops then read as frozen (robust.yaml with fail_safe.yaml "
    "under 30 % lost readings on the paper corridors: 94.4 % against 96.5 % with 2)"))
def test_a_stuck_eye_stops_the_craft() -> None:
    """Every facet repeats its last reading from the failure on: the frozen-eye detector
    (eye_check.stuck_refreshes) reads the sets as frozen, the intersaccadic command lapses
    and the craft coasts to rest."""
    assert _unsafe(_stuck_with_detector()) == []


def test_the_frozen_eye_detector_stops_the_crafts_a_stuck_eye_flies_on() -> None:
    """The ablation: with the detector off (the defaults, the paper's reading) most
    flights with a stuck eye run on blind into a wall (26 of 35 measured); with it on, at
    most one touches a wall and every other comes to rest."""
    off = _unsafe(_eye_failure_flights("stuck"))
    flights = _stuck_with_detector()
    on = _unsafe(flights)
    assert len(off) >= 20, off
    assert len(on) <= 1, on
    assert sum(o == "timed_out" and v < REST for _, _, o, v, _ in flights) \
        >= len(flights) - 1


@pytest.mark.ros
@pytest.mark.parametrize("stuck_refreshes,commands", [(0, 5), (2, 2)], ids=["off", "on"])
def test_the_intersaccadic_node_skips_a_frozen_eye(stuck_refreshes: int,
                                                   commands: int) -> None:
    """Five sets equal bit for bit: with eye_check.stuck_refreshes 2 the third and later
    are frozen and get no command (the arbiter's input then lapses), counted and warned;
    with the detector off (the default) each gets its command."""
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness
    from test_nodes import eye_publishers, of_set

    from hovercraft_autopilot.messages import yaw_msg
    from hovercraft_autopilot.nodes.intersaccadic_node import IntersaccadicNode

    with ros_harness() as h:
        node = h.add(IntersaccadicNode(context=h.context, parameter_overrides=[
            Parameter("eye_check.stuck_refreshes", value=stuck_refreshes)]))
        sp = h.publisher(Vector3Stamped, "heading_setpoint")
        compass = h.publisher(Vector3Stamped, "compass")
        eye = eye_publishers(h)
        out = h.collect(WrenchStamped, "intersaccadic/cmd")
        h.connect(sp, compass, *eye)
        for k in range(5):
            ns = T0 + 8 * k * TICK
            sp.publish(yaw_msg(ns, 1.0))
            compass.publish(yaw_msg(ns, 1.0))
            h.spin_for(0.05)
            of_set(eye, ns + TICK, [0.3, 0.3, 0.2, 0.2, 0.1, 0.1, 0.05, 0.05])
            h.spin_for(0.05)
        sp.publish(yaw_msg(T0 + 40 * TICK, 1.0))
        compass.publish(yaw_msg(T0 + 40 * TICK, 1.0))
        h.spin_for(0.3)
        assert len(out) == commands
        assert node.eye_check.frozen == 5 - commands
        assert node.guard.warned.get("frozen_eye", 0) == 5 - commands
