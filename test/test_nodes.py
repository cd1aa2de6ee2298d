"""Node-level tests: each node in an in-process executor, fed crafted messages.

The expected values are worked out by hand from the paper's gains (Table I, section 2.2),
not by calling the cores: an oracle independent of the code under test.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_harness import ros_harness
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Bool, Float64, String
from visualization_msgs.msg import MarkerArray

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.intersaccadic import DualOFRegulator, IntersaccadicParams
from hovercraft_autopilot.messages import (
    clock_msg,
    imu_msg,
    range_msg,
    time_ns,
    wrench_msg,
    yaw_msg,
)
from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode
from hovercraft_autopilot.nodes.intersaccadic_node import IntersaccadicNode
from hovercraft_autopilot.nodes.qos import QOS_LATCHED
from hovercraft_autopilot.nodes.saccade_generator_node import SaccadeGeneratorNode
from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode
from hovercraft_autopilot.thrusters import Command
from hovercraft_sim.errors import GraphError
from hovercraft_sim.nodes.simulator_node import SimulatorNode

pytestmark = pytest.mark.ros

DEG = math.pi / 180.0
T0 = 1_000_000_000            # tick 0 [ns]
TICK = 10_000_000             # control period [ns]
#: Section 2.2: K_T = 0.094 N/V, U_batt = 8.2 V, r = 0.095 m.
SURGE_GAIN = 2 * 0.094 * 8.2  # N per unit u_f
SWAY_GAIN = 0.094 * 8.2
YAW_GAIN = 2 * 0.094 * 8.2 * 0.095
CONFIG = Path(__file__).resolve().parents[1] / "config" / "hovercraft.yaml"


def of_set(pubs: list, ns: int, values: list[float], skip: int | None = None) -> None:
    """Publish one optic-flow set (8 facets, one stamp), optionally leaving one facet out."""
    for i, pub in enumerate(pubs):
        if i != skip:
            pub.publish(range_msg(ns, i, values[i], 0.01, 0.0, 10.0, 0.0))


def eye_publishers(h) -> list:
    return [h.publisher(Range, f"eye/{n}") for n in FACET_NAMES]


# --- heading_lock --------------------------------------------------------------------------

def test_heading_lock_commands_the_torque_of_table_i() -> None:
    with ros_harness() as h:
        node = h.add(HeadingLockNode(context=h.context))
        imu, compass = h.publisher(Imu, "imu"), h.publisher(Vector3Stamped, "compass")
        setpoint = h.publisher(Vector3Stamped, "heading_setpoint")
        out = h.collect(WrenchStamped, "heading_lock/cmd")
        h.connect(imu, compass, setpoint)
        imu.publish(imu_msg(T0, 0.0))
        compass.publish(yaw_msg(T0, 0.30))
        h.spin_for(0.2)
        assert out == [], "no command before the set-point of the tick"
        setpoint.publish(yaw_msg(T0, 0.31))
        assert h.spin_until(lambda: len(out) == 1)
        # Outer loop: rate set-point = K_psi K_c e / K_g (e = 0.01 rad); inner PI on the
        # gyro volts K_g (rate_sp - r) = K_psi K_c e: u = K_1 (tau_1 + dt / 2) K_psi K_c e for
        # the first sample (trapezoid from rest).
        k_c = 9.17e-3 / DEG
        u = 30.0 * (0.33 + 0.005) * 0.7546 * k_c * 0.01   # K_psi = 0.7546 (docs/model.md)
        m = out[0]
        assert time_ns(m.header.stamp) == T0
        assert m.header.frame_id == "base_link"
        assert m.wrench.torque.z == pytest.approx(u * YAW_GAIN, rel=1e-9)
        assert (m.wrench.force.x, m.wrench.force.y) == (0.0, 0.0)
        assert node.guard.dropped == {}


@pytest.mark.parametrize(("topic", "bad"), [
    ("imu", math.nan), ("imu", math.inf), ("imu", 1e3),
    ("compass", math.nan), ("compass", -math.inf), ("compass", 100.0),
    ("heading_setpoint", math.nan),
], ids=["imu-nan", "imu-inf", "imu-out-of-band", "compass-nan", "compass-inf",
        "compass-out-of-band", "setpoint-nan"])
def test_heading_lock_drops_bad_messages(topic: str, bad: float) -> None:
    with ros_harness() as h:
        node = h.add(HeadingLockNode(context=h.context))
        pubs = {"imu": h.publisher(Imu, "imu"),
                "compass": h.publisher(Vector3Stamped, "compass"),
                "heading_setpoint": h.publisher(Vector3Stamped, "heading_setpoint")}
        out = h.collect(WrenchStamped, "heading_lock/cmd")
        h.connect(*pubs.values())
        for name, pub in pubs.items():
            value = bad if name == topic else 0.1
            pub.publish(imu_msg(T0, value) if name == "imu" else yaw_msg(T0, value))
        assert h.spin_until(lambda: node.guard.dropped.get(topic) == 1)
        h.spin_for(0.1)
        assert out == [], "a bad reading must not reach the core"
        for name, pub in pubs.items():       # the next tick, all valid: one command
            pub.publish(imu_msg(T0 + TICK, 0.1) if name == "imu" else yaw_msg(T0 + TICK, 0.1))
        assert h.spin_until(lambda: len(out) == 1)
        assert math.isfinite(out[0].wrench.torque.z)


# --- saccade_generator ---------------------------------------------------------------------

def test_saccade_generator_publishes_lock_then_setpoint_per_compass_reading() -> None:
    with ros_harness() as h:
        h.add(SaccadeGeneratorNode(context=h.context, parameter_overrides=[
            Parameter("initial_setpoint", value=90.0 * DEG)]))
        compass = h.publisher(Vector3Stamped, "compass")
        setpoints = h.collect(Vector3Stamped, "heading_setpoint")
        locks = h.collect(Bool, "saccade/active")
        h.connect(compass)
        compass.publish(yaw_msg(T0, 45.0 * DEG))          # 45 deg off: aligning, locked
        compass.publish(yaw_msg(T0 + TICK, 89.0 * DEG))   # within 2 deg: free
        assert h.spin_until(lambda: len(setpoints) == 2 and len(locks) == 2)
        assert [time_ns(m.header.stamp) for m in setpoints] == [T0, T0 + TICK]
        assert [m.vector.z for m in setpoints] == [pytest.approx(90.0 * DEG)] * 2
        assert [m.data for m in locks] == [True, False]


def test_saccade_fires_from_the_flow_before_the_tick_after_the_isi() -> None:
    """Eq. 10 trigger, Eq. 15 incidence, side from the 45 deg facets: with equal 30 deg
    facets (incidence 0) and more flow on the right, the set-point turns +90 deg."""
    isi_ns = 2_250_000_000
    flow = [0.4, 0.4, 0.5, 0.5, 0.3, 0.6, 0.2, 0.2]   # L15+R15 = 0.8 rad/s > 35 deg/s
    with ros_harness() as h:
        h.add(SaccadeGeneratorNode(context=h.context, parameter_overrides=[
            Parameter("initial_setpoint", value=0.0)]))
        compass = h.publisher(Vector3Stamped, "compass")
        eye = eye_publishers(h)
        setpoints = h.collect(Vector3Stamped, "heading_setpoint")
        h.connect(compass, *eye)
        compass.publish(yaw_msg(T0, 0.0))                 # t0: the ISI timer starts
        h.spin_until(lambda: len(setpoints) == 1)
        early = T0 + isi_ns - 10 * TICK                    # before the minimum ISI: no saccade
        of_set(eye, early, flow)
        h.spin_for(0.1)
        compass.publish(yaw_msg(early + TICK, 0.0))
        h.spin_until(lambda: len(setpoints) == 2)
        t1 = T0 + isi_ns + 5 * TICK
        of_set(eye, t1, flow)
        h.spin_for(0.1)
        compass.publish(yaw_msg(t1, 0.0))                 # same stamp: not yet visible
        compass.publish(yaw_msg(t1 + TICK, 0.0))          # next tick: fires
        assert h.spin_until(lambda: len(setpoints) == 4)
        values = [m.vector.z for m in setpoints]
        assert values[:3] == [0.0, 0.0, 0.0]
        assert values[3] == pytest.approx(90.0 * DEG, abs=1e-12)


# --- intersaccadic -------------------------------------------------------------------------

def _intersaccadic(h, **overrides):
    params = [Parameter("inhibit", value="outputs")] + \
        [Parameter(k, value=v) for k, v in overrides.items()]
    node = h.add(IntersaccadicNode(context=h.context, parameter_overrides=params))
    sp = h.publisher(Vector3Stamped, "heading_setpoint")
    compass = h.publisher(Vector3Stamped, "compass")
    eye = eye_publishers(h)
    out = h.collect(WrenchStamped, "intersaccadic/cmd")
    h.connect(sp, compass, *eye)
    return node, sp, compass, eye, out


def test_intersaccadic_forward_thrust_when_no_flow() -> None:
    """No flow at all: the forward error is the whole 130 deg/s set-point; the PI's first
    sample from rest (Tustin, one eye period dt = 1/12 s) is K (tau_2 + dt / 2) e with
    K = K_2 forward_scale = 0.14 * 0.3288 (under u_f_max); no wall followed: u_s = 0."""
    with ros_harness() as h:
        _, sp, compass, eye, out = _intersaccadic(h)
        sp.publish(yaw_msg(T0, 1.0))
        compass.publish(yaw_msg(T0, 1.0))
        h.spin_for(0.1)
        of_set(eye, T0 + TICK, [0.0] * 8)
        h.spin_for(0.2)
        assert out == [], "held until the set-point and compass of its tick have come"
        sp.publish(yaw_msg(T0 + TICK, 0.0))         # of the set's own tick: not used (the
        compass.publish(yaw_msg(T0 + TICK, 2.0))    # 2 rad error would inhibit the layer)
        assert h.spin_until(lambda: len(out) == 1)
        m = out[0]
        assert time_ns(m.header.stamp) == T0 + TICK
        u_f = 0.14 * 0.3288 * (7.0 + 0.5 / 12.0) * 130.0 * DEG
        assert m.wrench.force.x == pytest.approx(u_f * SURGE_GAIN, rel=1e-9)
        assert m.wrench.force.y == 0.0
        assert m.wrench.torque.z == 0.0


def test_intersaccadic_inhibited_during_a_saccade_and_before_any_setpoint() -> None:
    with ros_harness() as h:
        _, sp, compass, eye, out = _intersaccadic(h)
        of_set(eye, T0, [0.0] * 8)                         # no set-point known before it
        sp.publish(yaw_msg(T0, 1.0))
        compass.publish(yaw_msg(T0, 1.0))
        assert h.spin_until(lambda: len(out) == 1)
        sp.publish(yaw_msg(T0 + TICK, 1.0))
        compass.publish(yaw_msg(T0 + TICK, 1.0 + 10.0 * DEG))   # 10 deg off: saccade
        h.spin_for(0.1)
        of_set(eye, T0 + 2 * TICK, [0.0] * 8)
        sp.publish(yaw_msg(T0 + 2 * TICK, 1.0))
        compass.publish(yaw_msg(T0 + 2 * TICK, 1.0))
        assert h.spin_until(lambda: len(out) == 2)
        assert [(m.wrench.force.x, m.wrench.force.y) for m in out] == [(0.0, 0.0)] * 2


@pytest.mark.parametrize("bad", [math.nan, math.inf, -0.5, 20.0],
                         ids=["nan", "inf", "negative", "above-max-range"])
def test_intersaccadic_drops_bad_range_and_the_incomplete_set(bad: float) -> None:
    with ros_harness() as h:
        node, sp, compass, eye, out = _intersaccadic(h)
        sp.publish(yaw_msg(T0, 1.0))
        compass.publish(yaw_msg(T0, 1.0))
        h.spin_for(0.1)
        values = [0.1] * 8
        values[3] = bad
        of_set(eye, T0 + TICK, values)
        assert h.spin_until(lambda: node.guard.dropped.get("eye/right_30") == 1)
        of_set(eye, T0 + 2 * TICK, [0.1] * 8, skip=5)      # incomplete: never handed over
        sp.publish(yaw_msg(T0 + 2 * TICK, 1.0))
        compass.publish(yaw_msg(T0 + 2 * TICK, 1.0))
        h.spin_for(0.2)
        assert out == []
        of_set(eye, T0 + 3 * TICK, [0.1] * 8)
        sp.publish(yaw_msg(T0 + 3 * TICK, 1.0))
        compass.publish(yaw_msg(T0 + 3 * TICK, 1.0))
        assert h.spin_until(lambda: len(out) == 1)
        assert time_ns(out[0].header.stamp) == T0 + 3 * TICK


# --- thrust_arbiter ------------------------------------------------------------------------

def _arbiter(h):
    node = h.add(ThrustArbiterNode(context=h.context, parameter_overrides=[
        Parameter("use_sim_time", value=True)]))
    hl = h.publisher(WrenchStamped, "heading_lock/cmd")
    isi = h.publisher(WrenchStamped, "intersaccadic/cmd")
    lock = h.publisher(Bool, "saccade/active")
    cmds = h.collect(WrenchStamped, "cmd_wrench")
    lifts = h.collect(Float64, "lift_fan")
    active = h.collect(String, "thrust_arbiter/active", QOS_LATCHED)
    h.connect(hl, isi, lock)
    return node, hl, isi, lock, cmds, lifts, active


def _wrench(m: WrenchStamped) -> tuple[float, float, float]:
    return (m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z)


def test_arbiter_composes_yaw_and_translation_and_honours_the_saccade_lock() -> None:
    with ros_harness() as h:
        _, hl, isi, lock, cmds, lifts, active = _arbiter(h)
        lock.publish(Bool(data=False))
        isi.publish(wrench_msg(T0, Command(1.0, 0.2, 0.0)))
        isi.publish(wrench_msg(T0 + TICK, Command(0.5, 0.5, 0.0)))   # same tick: not yet
        h.spin_for(0.1)
        hl.publish(wrench_msg(T0 + TICK, Command(0.0, 0.0, 0.05)))
        assert h.spin_until(lambda: len(cmds) == 1 and len(lifts) == 1)
        assert time_ns(cmds[0].header.stamp) == T0 + TICK
        assert _wrench(cmds[0]) == (1.0, 0.2, 0.05)
        assert lifts[0].data == pytest.approx(0.42)           # u_f >= 0: Table II's 42 %
        lock.publish(Bool(data=True))
        h.spin_for(0.1)
        hl.publish(wrench_msg(T0 + 2 * TICK, Command(0.0, 0.0, -0.05)))
        assert h.spin_until(lambda: len(cmds) == 2)
        assert _wrench(cmds[1]) == (0.0, 0.0, -0.05)          # the lock masks fx, fy
        assert h.spin_until(lambda: len(active) >= 2)
        assert active[0].data == "fx,fy:intersaccadic tz:heading_lock"
        assert active[-1].data == "tz:heading_lock"


def test_arbiter_lift_fan_follows_braking() -> None:
    with ros_harness() as h:
        _, hl, isi, _lock, _cmds, lifts, _ = _arbiter(h)
        isi.publish(wrench_msg(T0, Command(-0.03 * SURGE_GAIN, 0.0, 0.0)))  # u_f = -3 %
        h.spin_for(0.1)
        hl.publish(wrench_msg(T0 + TICK, Command(0.0, 0.0, 0.0)))
        assert h.spin_until(lambda: len(lifts) == 1)
        assert lifts[0].data == pytest.approx(0.39)


def test_arbiter_zero_thrust_within_two_periods_when_heading_lock_stops() -> None:
    with ros_harness() as h:
        _, hl, isi, lock, cmds, _, active = _arbiter(h)
        clock = h.publisher(Clock, "/clock")
        h.connect(clock)
        lock.publish(Bool(data=False))
        isi.publish(wrench_msg(T0, Command(1.0, 0.0, 0.0)))
        for k in range(1, 4):
            clock.publish(clock_msg(T0 + k * TICK))
            h.spin_for(0.02)
            hl.publish(wrench_msg(T0 + k * TICK, Command(0.0, 0.0, 0.1)))
            assert h.spin_until(lambda k=k: len(cmds) == k)
        assert _wrench(cmds[-1]) == (1.0, 0.0, 0.1)
        last = T0 + 3 * TICK                      # heading_lock stops here
        for k in range(4, 8):
            clock.publish(clock_msg(T0 + k * TICK))
            h.spin_for(0.05)
        late = [m for m in cmds if time_ns(m.header.stamp) > last]
        assert late, "the arbiter must command when its required input stops"
        assert time_ns(late[0].header.stamp) <= last + 2 * TICK
        assert all(_wrench(m) == (0.0, 0.0, 0.0) for m in late)
        assert active[-1].data == "idle (heading_lock not live)"


def test_arbiter_holds_a_late_heading_lock_command_for_the_next_tick() -> None:
    """The watchdog answers a tick whose heading-lock command is late; the late command
    arriving afterwards (stamped like that tick) is not answered a second time, and it is
    live: the watchdog does not trip at the next tick, whose command answers it."""
    with ros_harness() as h:
        node, hl, isi, lock, cmds, _, _ = _arbiter(h)
        clock = h.publisher(Clock, "/clock")
        h.connect(clock)
        lock.publish(Bool(data=False))
        isi.publish(wrench_msg(T0, Command(1.0, 0.0, 0.0)))
        for k in range(1, 4):
            clock.publish(clock_msg(T0 + k * TICK))
            h.spin_for(0.02)
            hl.publish(wrench_msg(T0 + k * TICK, Command(0.0, 0.0, 0.1)))
            assert h.spin_until(lambda k=k: len(cmds) == k)
        for k in (4, 5):                          # the heading lock falls two ticks behind
            clock.publish(clock_msg(T0 + k * TICK))
            h.spin_for(0.05)
        assert h.spin_until(lambda: len(cmds) == 4)
        assert time_ns(cmds[3].header.stamp) == T0 + 5 * TICK
        assert _wrench(cmds[3]) == (0.0, 0.0, 0.0)
        assert node.watchdog.counts["trips"] == 1
        for k in (4, 5):                          # ... and catches up
            hl.publish(wrench_msg(T0 + k * TICK, Command(0.0, 0.0, 0.2)))
        h.spin_for(0.1)
        assert len(cmds) == 4, "a tick the watchdog answered is not answered again"
        clock.publish(clock_msg(T0 + 6 * TICK))
        h.spin_for(0.05)
        assert node.watchdog.counts["trips"] == 1, "the late command is live"
        hl.publish(wrench_msg(T0 + 6 * TICK, Command(0.0, 0.0, 0.3)))
        assert h.spin_until(lambda: len(cmds) == 5)
        assert time_ns(cmds[4].header.stamp) == T0 + 6 * TICK
        assert _wrench(cmds[4]) == (1.0, 0.0, 0.3)
        hl.publish(wrench_msg(T0 + 6 * TICK, Command(0.0, 0.0, 0.3)))   # the tick again
        assert h.spin_until(lambda: len(cmds) == 6)
        assert cmds[5] == cmds[4], "a tick published again gets the same answer"
        h.spin_for(0.05)
        assert len(cmds) == 6


def test_arbiter_drops_a_nan_wrench() -> None:
    with ros_harness() as h:
        node, hl, _, _, cmds, _, _ = _arbiter(h)
        bad = wrench_msg(T0, Command(0.0, 0.0, 0.0))
        bad.wrench.torque.z = math.nan
        hl.publish(bad)
        assert h.spin_until(lambda: node.guard.dropped.get("heading_lock/cmd") == 1)
        h.spin_for(0.1)
        assert cmds == []


def test_arbiter_publishes_zero_when_shut_down() -> None:
    with ros_harness() as h:
        node, hl, _, _, cmds, _, _ = _arbiter(h)
        hl.publish(wrench_msg(T0, Command(0.0, 0.0, 0.1)))
        assert h.spin_until(lambda: len(cmds) == 1)
        node.close()
        assert h.spin_until(lambda: len(cmds) == 2)
        assert _wrench(cmds[1]) == (0.0, 0.0, 0.0)


def test_arbiter_waits_until_its_last_zero_is_acknowledged(capfd) -> None:
    """A writer that exits right after publishing can leave its last message undelivered
    to some subscribers: the shutdown zero is waited for, and a warning names the topic
    that a subscriber did not acknowledge."""
    from hovercraft_autopilot.nodes.thrust_arbiter_node import SHUTDOWN_ACK_TIMEOUT

    with ros_harness() as h:
        node, _, _, _, cmds, _, _ = _arbiter(h)
        waited: list[tuple[str, int]] = []
        for pub in (node.pub_cmd, node.pub_lift, node.pub_active):
            def wait(timeout, pub=pub, real=pub.wait_for_all_acked):
                waited.append((pub.topic_name, timeout.nanoseconds))
                return real(timeout)
            pub.wait_for_all_acked = wait
        node.close()
        assert [t for t, _ in waited] == ["/cmd_wrench", "/lift_fan", "/thrust_arbiter/active"]
        assert all(0 <= ns <= SHUTDOWN_ACK_TIMEOUT * 1e9 for _, ns in waited)
        assert "not acknowledged" not in capfd.readouterr().err
        node.pub_cmd.wait_for_all_acked = lambda timeout: False      # a deaf subscriber
        node.close()
        assert "the last zero command on /cmd_wrench was not acknowledged" in \
            capfd.readouterr().err
        assert h.spin_until(lambda: len(cmds) == 2)


# --- simulator -----------------------------------------------------------------------------

def test_simulator_alone_publishes_every_sensor_at_its_rate(corridor_1m) -> None:
    with ros_harness() as h:
        sim = h.add(SimulatorNode(corridor_1m, context=h.context, parameter_overrides=[
            Parameter("start_x", value=4.5), Parameter("start_y", value=2.0),
            Parameter("start_psi", value=90.0 * DEG), Parameter("real_time_factor", value=4.0)]))
        eye = [h.collect(Range, f"eye/{n}") for n in FACET_NAMES]
        imu = h.collect(Imu, "imu")
        compass = h.collect(Vector3Stamped, "compass")
        odom = h.collect(Odometry, "ground_truth/odom")
        clock = h.collect(Clock, "/clock")
        walls = h.collect(MarkerArray, "walls", QOS_LATCHED)
        assert h.spin_until(lambda: len(imu) >= 200, timeout=60.0)
        h.spin_for(0.05)
        assert walls and len(walls[0].markers) == len(corridor_1m.wall_polylines()) + 1
        span = (time_ns(imu[-1].header.stamp) - time_ns(imu[0].header.stamp)) * 1e-9
        n_of = len(eye[0])
        assert n_of == pytest.approx(12.0 * span, abs=2)                 # 12 Hz
        # Each facet's subscription matches the simulator's publisher on its own schedule
        # (discovery takes longer on a loaded machine), and the last set may be in flight
        # when the spin ends: compare the sets inside the span that every facet heard.
        stamps = [{time_ns(m.header.stamp) for m in facet} for facet in eye]
        first = max(min(s) for s in stamps)
        last = min(max(s) for s in stamps)
        assert last - first >= 1e9, "every facet heard at least a second of the eye"
        shared = [{t for t in s if first <= t <= last} for s in stamps]
        assert all(s == shared[0] for s in shared), "one stamp per set, all 8 facets"
        assert len(compass) >= 200 and len(odom) >= 200 and len(clock) >= 200
        m = imu[0]
        assert m.orientation_covariance[0] == -1.0
        assert m.linear_acceleration_covariance[0] == -1.0
        r = eye[2][0]
        assert r.header.frame_id == "facet_left_30" and r.min_range < r.max_range
        # zero thrust: the craft stays where it started
        assert odom[-1].pose.pose.position.x == 4.5 and odom[-1].pose.pose.position.y == 2.0
        assert sim.outcome is None


def test_simulator_lockstep_waits_for_the_command_of_the_tick(corridor_1m) -> None:
    with ros_harness() as h:
        sim = h.add(SimulatorNode(corridor_1m, context=h.context, parameter_overrides=[
            Parameter("mode", value="lockstep"), Parameter("start_x", value=4.5),
            Parameter("start_y", value=2.0), Parameter("start_psi", value=90.0 * DEG),
            Parameter("start_timeout", value=0.0), Parameter("start_delay", value=0.0),
            Parameter("lockstep_timeout", value=0.3),
            Parameter("wait_for_intersaccadic", value=False)]))
        cmd = h.publisher(WrenchStamped, "cmd_wrench")
        lift = h.publisher(Float64, "lift_fan")
        odom = h.collect(Odometry, "ground_truth/odom")
        h.connect(cmd, lift)

        def ticks() -> list[int]:
            return sorted({time_ns(m.header.stamp) for m in odom})

        assert h.spin_until(lambda: len(odom) == 2)               # tick 0, then once more
        assert odom[0] == odom[1], "tick 0 is published again as it was built"
        assert ticks() == [T0], "lockstep: no second tick before the command"
        lift.publish(Float64(data=0.42))
        cmd.publish(wrench_msg(T0, Command(SURGE_GAIN, 0.0, 0.0)))
        assert h.spin_until(lambda: ticks() == [T0, T0 + TICK])
        assert odom[-1].twist.twist.linear.x > 0.0                # full forward thrust
        bad = wrench_msg(T0 + TICK, Command(0.0, 0.0, 0.0))
        bad.wrench.force.x = math.inf
        lift.publish(Float64(data=0.42))
        cmd.publish(bad)
        assert h.spin_until(lambda: sim.guard.dropped.get("cmd_wrench") == 1)
        h.spin_for(0.1)
        assert len(ticks()) == 2, "a bad command never reaches the dynamics"
        # nothing valid for the tick: the flight fails after lockstep_timeout of wall time,
        # naming what is missing, rather than fly on with a command the batch never gave
        with pytest.raises(GraphError, match=r"lockstep: no cmd_wrench stamped "
                                             r"t = [0-9.]+ s within 0\.3 s of wall time"):
            h.spin_for(3.0)
        assert len(ticks()) == 2 and sim.outcome is None


def test_simulator_ignores_a_wall_clock_command_until_one_comes_in_simulated_time(
        corridor_1m) -> None:
    """An arbiter that has not discovered /clock yet stamps with the wall clock: at a start
    that is no fault (no warning, nothing applied); once commands come in simulated time,
    a command from the future is dropped with a warning."""
    wall = 1_797_600_000 * 10**9
    with ros_harness() as h:
        sim = h.add(SimulatorNode(corridor_1m, context=h.context, parameter_overrides=[
            Parameter("mode", value="lockstep"), Parameter("start_x", value=4.5),
            Parameter("start_y", value=2.0), Parameter("start_psi", value=90.0 * DEG),
            Parameter("start_timeout", value=0.0), Parameter("start_delay", value=0.0),
            Parameter("lockstep_timeout", value=5.0),
            Parameter("wait_for_intersaccadic", value=False)]))
        cmd = h.publisher(WrenchStamped, "cmd_wrench")
        lift = h.publisher(Float64, "lift_fan")
        odom = h.collect(Odometry, "ground_truth/odom")
        h.connect(cmd, lift)
        assert h.spin_until(lambda: len(odom) >= 1)
        cmd.publish(wrench_msg(wall, Command(SURGE_GAIN, 0.0, 0.0)))
        assert h.spin_until(lambda: sim._n_wrench == 1)
        assert "cmd_wrench" not in sim.guard.dropped and sim._wrench is None
        lift.publish(Float64(data=0.42))
        cmd.publish(wrench_msg(T0, Command(0.0, 0.0, 0.0)))
        assert h.spin_until(lambda: sim._n_wrench == 2)
        cmd.publish(wrench_msg(wall, Command(SURGE_GAIN, 0.0, 0.0)))
        assert h.spin_until(lambda: sim.guard.dropped.get("cmd_wrench") == 1)
        assert sim._wrench[0] <= T0 + TICK


# --- parameters ----------------------------------------------------------------------------

def test_invalid_parameter_is_refused_with_a_reason() -> None:
    with ros_harness() as h:
        node = h.add(IntersaccadicNode(context=h.context))
        result = node.set_parameters([Parameter("k2", value=-1.0)])[0]
        assert not result.successful and "k2" in result.reason
        result = node.set_parameters([Parameter("inhibit", value="sometimes")])[0]
        assert not result.successful and "'sometimes'" in result.reason
        assert node.get_parameter("inhibit").value != "sometimes"
        before = node.core.forward.gain
        result = node.set_parameters([Parameter("k2", value=0.2)])[0]
        assert result.successful
        # applied to the running core: its forward PI has the gain a core built with it has
        expected = DualOFRegulator(IntersaccadicParams(k2=0.2)).forward.gain
        assert node.core.forward.gain == expected != before


def test_invalid_parameter_is_refused_over_the_parameter_service() -> None:
    with ros_harness() as h:
        h.add(HeadingLockNode(context=h.context))
        client = h.probe.create_client(SetParameters, "/heading_lock/set_parameters")
        assert h.spin_until(client.service_is_ready)
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.0)
        future = client.call_async(SetParameters.Request(
            parameters=[ParameterMsg(name="k_g", value=value)]))
        assert h.spin_until(future.done)
        result = future.result().results[0]
        assert not result.successful and "k_g" in result.reason


def test_invalid_parameter_at_start_is_refused() -> None:
    with ros_harness() as h, pytest.raises(ParameterError,
                                           match=r"^heading_lock\.k1: -3\.0 is below"):
        HeadingLockNode(context=h.context, parameter_overrides=[Parameter("k1", value=-3.0)])


@pytest.mark.parametrize("cls", [SaccadeGeneratorNode, IntersaccadicNode, HeadingLockNode,
                                 ThrustArbiterNode, SimulatorNode],
                         ids=lambda c: c.__name__)
def test_config_file_loads_and_holds_every_parameter_at_its_default(cls) -> None:
    with ros_harness() as h:
        plain = cls(context=h.context)
        loaded = cls(context=h.context, cli_args=["--ros-args", "--params-file", str(CONFIG)])
        try:
            # every declared parameter, a managed node's bring-up (autostart) included
            names = set(plain._parameters) - {"use_sim_time", "start_type_description_service"}
            text = CONFIG.read_text()
            for name in sorted(names):
                assert loaded.get_parameter(name).value == plain.get_parameter(name).value
                assert f"{name.split('.')[-1]}:" in text, f"{name} missing from the config"
            assert loaded.get_parameter("use_sim_time").value is True
        finally:
            plain.destroy_node()
            loaded.destroy_node()
