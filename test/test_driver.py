"""The driver contract of a real hovercraft (msg_conventions.md, "Driver contract").

A fake driver publishes what real sensors would: a gyro and a compass stamped by their own
clocks (other rates, offsets), an eye driver that publishes best effort (SensorDataQoS), a
sensor that goes silent.  The autopilot nodes must pair the readings by nearest stamp
within the stated tolerance, warn when they do not pair, receive best-effort sensors, log a
QoS incompatibility and fail safe to zero thrust.
"""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_harness import ros_harness
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Bool, Float64, String

from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.messages import (
    clock_msg,
    imu_msg,
    range_msg,
    time_ns,
    wrench_msg,
    yaw_msg,
)
from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode, nearest
from hovercraft_autopilot.nodes.intersaccadic_node import IntersaccadicNode
from hovercraft_autopilot.nodes.qos import QOS_DEFAULT, QOS_LATCHED
from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode
from hovercraft_autopilot.thrusters import Command

pytestmark = pytest.mark.ros

T0 = 1_000_000_000
MS = 1_000_000
DEG = math.pi / 180.0
#: Section 2.2: 2 K_T U_batt r [N m per unit u_psi]; the first PI sample from rest (see
#: test_nodes.py): u = K_1 (tau_1 + dt / 2) K_psi K_c e, plus -K_1 (tau_1 + dt/2) K_g r
YAW_GAIN = 2 * 0.094 * 8.2 * 0.095
K_C, K_G = 9.17e-3 / DEG, 5e-3 / DEG


def test_nearest_reading_rules() -> None:
    gyro = [(10, 0.1), (20, 0.2), (30, 0.3)]
    assert nearest(gyro, 20) == ((20, 0.2), True)
    assert nearest(gyro, 24) == ((20, 0.2), True)
    assert nearest(gyro, 26) == ((30, 0.3), True)
    assert nearest(gyro, 25) == ((20, 0.2), True), "a tie goes to the earlier reading"
    assert nearest(gyro, 31) == ((30, 0.3), False), "the next reading may be nearer"
    assert nearest(gyro, 5) == ((10, 0.1), True)
    assert nearest([], 5) == (None, False)


@pytest.mark.parametrize(("gyro_period_ms", "gyro_offset_ms"), [(5, 1), (10, 3), (10, -4)],
                         ids=["200Hz+1ms", "100Hz+3ms", "100Hz-4ms"])
def test_heading_lock_pairs_a_gyro_of_another_rate_and_offset(gyro_period_ms: int,
                                                              gyro_offset_ms: int) -> None:
    with ros_harness() as h:
        node = h.add(HeadingLockNode(context=h.context))
        imu = h.publisher(Imu, "imu", qos_profile_sensor_data)
        compass = h.publisher(Vector3Stamped, "compass")
        setpoint = h.publisher(Vector3Stamped, "heading_setpoint")
        out = h.collect(WrenchStamped, "heading_lock/cmd")
        h.connect(compass, setpoint)
        h.connect(imu)                                 # once the node went best effort
        ticks = [T0 + k * 10 * MS for k in range(10)]
        g = T0 + gyro_offset_ms * MS
        for t in ticks:
            # The gyro reads r = 0.02 rad/s, except the one reading nearest to tick 5
            # (0.5 rad/s): the command of tick 5 shows which reading was paired.
            while g <= t + 10 * MS:
                near5 = abs(g - ticks[5]) <= gyro_period_ms * MS / 2 and g - ticks[5] != \
                    gyro_period_ms * MS / 2
                imu.publish(imu_msg(g, 0.5 if near5 else 0.02))
                g += gyro_period_ms * MS
            h.spin_for(0.005)
            compass.publish(yaw_msg(t, 0.30))
            setpoint.publish(yaw_msg(t, 0.30))
            h.spin_for(0.01)
        assert h.spin_until(lambda: len(out) == len(ticks)), \
            f"{len(out)} commands for {len(ticks)} ticks; warnings {node.guard.warned}"
        assert [time_ns(m.header.stamp) for m in out] == ticks
        assert node.unpaired == 0
        torques = [m.wrench.torque.z for m in out]
        # zero heading error, a positive yaw rate: a negative torque, larger at tick 5
        assert all(tz < 0 for tz in torques)
        assert torques[5] < 5 * torques[4] < 0
        assert any("best effort" in w for w in node.qos_warnings)


def test_heading_lock_warns_when_the_gyro_is_beyond_the_tolerance() -> None:
    with ros_harness() as h:
        node = h.add(HeadingLockNode(context=h.context))
        imu, compass = h.publisher(Imu, "imu"), h.publisher(Vector3Stamped, "compass")
        setpoint = h.publisher(Vector3Stamped, "heading_setpoint")
        out = h.collect(WrenchStamped, "heading_lock/cmd")
        h.connect(imu, compass, setpoint)
        for k in range(3):
            t = T0 + k * 30 * MS                        # a 33 Hz compass, a gyro 6 ms after
            imu.publish(imu_msg(t + 6 * MS, 0.0))       # it: beyond the 5 ms tolerance
            compass.publish(yaw_msg(t, 0.30))
            setpoint.publish(yaw_msg(t, 0.30))
            h.spin_for(0.02)
        assert h.spin_until(lambda: node.unpaired >= 2)
        assert out == []
        assert node.guard.warned.get("unpaired", 0) >= 2


def test_best_effort_eye_driver_reaches_the_intersaccadic_node() -> None:
    with ros_harness() as h:
        node = h.add(IntersaccadicNode(context=h.context))
        eye = [h.publisher(Range, f"eye/{n}", qos_profile_sensor_data) for n in FACET_NAMES]
        compass = h.publisher(Vector3Stamped, "compass", qos_profile_sensor_data)
        setpoint = h.publisher(Vector3Stamped, "heading_setpoint")
        out = h.collect(WrenchStamped, "intersaccadic/cmd")
        h.connect(*eye, compass, setpoint)
        for k in range(3):
            t = T0 + k * 83 * MS
            for i, pub in enumerate(eye):
                pub.publish(range_msg(t, i, 0.0, 0.01, 0.0, 10.0, 0.0))
            for pub in (compass, setpoint):
                pub.publish(yaw_msg(t + MS, 90 * DEG))
            h.spin_for(0.02)
        assert h.spin_until(lambda: len(out) >= 2), "best-effort sensors delivered nothing"
        warned = " ".join(node.qos_warnings)
        assert "eye/left_15" in warned and "compass" in warned


def test_the_qos_check_reads_no_peer_while_every_peer_is_matched() -> None:
    """The periodic QoS check reads the peers' QoS (some 0.1 ms a topic) only for an
    endpoint the graph shows an unmatched peer of: with every peer matched it reads none;
    with an incompatible subscriber on cmd_wrench it reads that topic's."""
    with ros_harness() as h:
        node = h.add(ThrustArbiterNode(context=h.context))
        cmds = h.collect(WrenchStamped, "cmd_wrench")
        pub = next(p for p in node.publishers if p.topic_name.endswith("/cmd_wrench"))
        assert h.spin_until(lambda: pub.get_subscription_count() == 1)
        read: list[str] = []
        for name in ("get_publishers_info_by_topic", "get_subscriptions_info_by_topic"):
            original = getattr(node, name)

            def counted(topic, *a, _original=original, **k):
                read.append(topic)
                return _original(topic, *a, **k)
            setattr(node, name, counted)
        node._check_qos()
        assert read == [], read
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        h.collect(WrenchStamped, "cmd_wrench", latched)
        assert h.spin_until(lambda: node.count_subscribers(pub.topic_name) == 2)
        node._check_qos()
        assert read == [pub.topic_name], read
        assert any("cmd_wrench" in w for w in node.qos_warnings)
        del cmds


def test_a_qos_incompatibility_is_logged_naming_the_topic() -> None:
    with ros_harness() as h:
        node = h.add(ThrustArbiterNode(context=h.context))
        # A latched subscriber cannot hear a volatile publisher: cmd_wrench is volatile.
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        h.collect(WrenchStamped, "cmd_wrench", latched)
        assert h.spin_until(lambda: any("cmd_wrench" in w for w in node.qos_warnings))
        text = next(w for w in node.qos_warnings if "cmd_wrench" in w)
        assert "/probe" in text and "transient_local" in text and "volatile" in text


def test_a_silent_gyro_gives_zero_thrust() -> None:
    sim_time = [Parameter("use_sim_time", value=True)]
    with ros_harness() as h:
        h.add(HeadingLockNode(context=h.context, parameter_overrides=sim_time))
        h.add(ThrustArbiterNode(context=h.context, parameter_overrides=sim_time))
        clock = h.publisher(Clock, "/clock")
        imu, compass = h.publisher(Imu, "imu"), h.publisher(Vector3Stamped, "compass")
        setpoint = h.publisher(Vector3Stamped, "heading_setpoint")
        lock = h.publisher(Bool, "saccade/active")
        cmds = h.collect(WrenchStamped, "cmd_wrench")
        active = h.collect(String, "thrust_arbiter/active", QOS_LATCHED)
        h.connect(clock, imu, compass, setpoint, lock)
        lock.publish(Bool(data=False))
        silent_from = T0 + 5 * 10 * MS
        for k in range(12):
            t = T0 + k * 10 * MS
            clock.publish(clock_msg(t))
            if t < silent_from:
                imu.publish(imu_msg(t + MS, 0.0))
            compass.publish(yaw_msg(t, 0.30))
            setpoint.publish(yaw_msg(t, 0.40))
            h.spin_for(0.03)
        h.spin_for(0.1)
        live = [m for m in cmds if m.wrench.torque.z != 0.0]
        assert live, "the paired ticks command a torque"
        late = [m for m in cmds if time_ns(m.header.stamp) > silent_from]
        assert late and all(m.wrench.torque.z == 0.0 and m.wrench.force.x == 0.0
                            for m in late)
        assert active[-1].data == "idle (heading_lock not live)"


# --- managed nodes: a real craft's thrust comes only from a node activated on purpose ------

#: [s] a bring-up waits for a lifecycle service's answer before it asks again
ANSWER_WAIT = 2.0


class Lifecycle:
    """A managed node's standard lifecycle services (``/<node>/get_state``,
    ``/<node>/change_state``) called from the probe, as ``ros2 lifecycle`` does: one client
    per service, kept.  The server's answer to a client whose response reader its reply
    writer has not matched yet (a participant that joined just now: discovery is per side)
    can be lost, so a call unanswered after :data:`ANSWER_WAIT` is asked again, and an
    unanswered transition (which may have been carried out) is followed by a reading of the
    state before it is asked again."""

    def __init__(self, h, node_name: str, attempts: int = 15) -> None:
        self.h, self.attempts = h, attempts
        self.get = h.probe.create_client(GetState, f"/{node_name}/get_state")
        self.change = h.probe.create_client(ChangeState, f"/{node_name}/change_state")
        assert h.spin_until(lambda: self.get.service_is_ready() and
                            self.change.service_is_ready()), \
            f"no lifecycle services of /{node_name}"

    def _call(self, client, request):
        """The answer to one call, or None after :data:`ANSWER_WAIT`."""
        future = client.call_async(request)
        if self.h.spin_until(future.done, ANSWER_WAIT):
            return future.result()
        client.remove_pending_request(future)
        return None

    def state(self) -> str:
        """The node's lifecycle state (a query changes nothing: asked until answered)."""
        for _ in range(self.attempts):
            answer = self._call(self.get, GetState.Request())
            if answer is not None:
                return answer.current_state.label
        raise AssertionError(f"get_state unanswered {self.attempts} times")

    def transition(self, transition_id: int, label: str) -> None:
        """Carry out ``transition_id``, which must succeed, until the node is in ``label``."""
        for _ in range(self.attempts):
            answer = self._call(self.change,
                                ChangeState.Request(transition=Transition(id=transition_id)))
            if answer is not None:
                assert answer.success, transition_id
                return
            if self.state() == label:
                return
        raise AssertionError(f"transition {transition_id} unanswered {self.attempts} times")


def heading_lock_ticks(h, clock, cmd, ks: range) -> None:
    """Heading-lock commands (torque) of ticks ``ks``, each after its clock."""
    for k in ks:
        t = T0 + k * 10 * MS
        clock.publish(clock_msg(t))
        cmd.publish(wrench_msg(t, Command(0.0, 0.0, 0.01)))
        h.spin_for(0.03)


def test_the_arbiter_commands_nothing_before_activate_and_a_zero_at_deactivate() -> None:
    """autostart false: unconfigured, then inactive: heading-lock commands and its clock
    come, nothing is published on cmd_wrench; activated through the standard service it
    commands; deactivated, it publishes one zero wrench and falls silent."""
    overrides = [Parameter("use_sim_time", value=True), Parameter("autostart", value=False)]
    with ros_harness() as h:
        node = h.add(ThrustArbiterNode(context=h.context, parameter_overrides=overrides))
        clock = h.publisher(Clock, "/clock")
        cmd = h.publisher(WrenchStamped, "heading_lock/cmd")
        cmds = h.collect(WrenchStamped, "cmd_wrench")
        lift = h.collect(Float64, "lift_fan")
        h.connect(clock, cmd)
        arbiter = Lifecycle(h, "thrust_arbiter")
        assert arbiter.state() == "unconfigured"
        heading_lock_ticks(h, clock, cmd, range(0, 5))
        arbiter.transition(Transition.TRANSITION_CONFIGURE, "inactive")
        assert arbiter.state() == "inactive"
        heading_lock_ticks(h, clock, cmd, range(5, 10))
        h.spin_for(0.2)
        assert cmds == [] and lift == [], "nothing commanded before activate"
        arbiter.transition(Transition.TRANSITION_ACTIVATE, "active")
        assert arbiter.state() == "active"
        heading_lock_ticks(h, clock, cmd, range(10, 15))
        assert h.spin_until(lambda: any(m.wrench.torque.z != 0.0 for m in cmds))
        # what came while inactive was not held for the active node: its first command
        # answers a command received while active
        assert min(time_ns(m.header.stamp) for m in cmds) >= T0 + 10 * 10 * MS
        before = len(cmds)
        arbiter.transition(Transition.TRANSITION_DEACTIVATE, "inactive")
        assert arbiter.state() == "inactive"
        assert h.spin_until(lambda: len(cmds) > before)
        zero = cmds[before]
        assert (zero.wrench.force.x, zero.wrench.force.y, zero.wrench.torque.z) == (0.0,) * 3
        assert time_ns(zero.header.stamp) == time_ns(cmds[before - 1].header.stamp), \
            "the zero repeats the last command's stamp: it answers no new tick"
        heading_lock_ticks(h, clock, cmd, range(15, 20))
        h.spin_for(0.2)
        assert len(cmds) == before + 1, "silent once deactivated"
        assert node.is_active is False


@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_node_process_serves_the_lifecycle_services_on_either_executor(executor: str) -> None:
    """The thrust arbiter as ``ros2 run`` starts it (its own process, autostart false),
    spinning on the executor HOVERCRAFT_EXECUTOR names: ``ros2 lifecycle``'s services
    configure and activate it, and SIGINT ends it with exit code 0.  The probe asks again
    when an answer does not come (:class:`Lifecycle`: a fresh participant's first answer was lost
    once in a loaded suite run, the events case, 30 s unanswered), reading the state
    before it asks for a transition again."""
    import os
    import signal
    import subprocess
    import sys

    from hovercraft_autopilot.nodes.process import EXECUTOR_ENV
    from hovercraft_sim.commands.graph import reserve_domain

    with reserve_domain(None) as domain:
        proc = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_autopilot.nodes.thrust_arbiter_node",
             "--ros-args", "-p", "autostart:=false"],
            env={**os.environ, "ROS_DOMAIN_ID": str(domain), EXECUTOR_ENV: executor},
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        states: list[str] = []
        failure: AssertionError | None = None
        try:
            with ros_harness(domain) as h:
                arbiter = Lifecycle(h, "thrust_arbiter")
                states.append(arbiter.state())
                for step, after in ((Transition.TRANSITION_CONFIGURE, "inactive"),
                                    (Transition.TRANSITION_ACTIVATE, "active")):
                    arbiter.transition(step, after)
                    states.append(arbiter.state())
        except AssertionError as e:
            failure = e
        finally:
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=30)
    assert failure is None, f"{failure}; the node's stderr:\n{err}"
    assert states == ["unconfigured", "inactive", "active"], err
    assert proc.returncode == 0, err


def test_the_simulator_applies_no_command_before_activate() -> None:
    """The simulator's thruster-driver side is managed too: with autostart false it neither
    ticks nor takes a command until activated through the standard services."""
    from nav_msgs.msg import Odometry

    from hovercraft_sim.nodes.simulator_node import SimulatorNode

    overrides = [Parameter("autostart", value=False), Parameter("start_x", value=0.5),
                 Parameter("start_y", value=0.35), Parameter("start_psi", value=0.785)]
    with ros_harness() as h:
        sim = h.add(SimulatorNode(context=h.context, parameter_overrides=overrides))
        cmd = h.publisher(WrenchStamped, "cmd_wrench")
        odom = h.collect(Odometry, "ground_truth/odom")
        h.connect(cmd)
        cmd.publish(wrench_msg(0, Command(1.0, 0.0, 0.0)))
        h.spin_for(0.5)
        assert odom == [] and sim._n_wrench == 0, "no tick, no command taken"
        simulator = Lifecycle(h, "simulator")
        assert simulator.state() == "unconfigured"
        simulator.transition(Transition.TRANSITION_CONFIGURE, "inactive")
        simulator.transition(Transition.TRANSITION_ACTIVATE, "active")
        assert simulator.state() == "active"
        assert h.spin_until(lambda: len(odom) >= 10), "realtime: it flies once active"
        simulator.transition(Transition.TRANSITION_DEACTIVATE, "inactive")
        h.spin_for(0.2)
        n = len(odom)
        h.spin_for(0.5)
        assert len(odom) == n, "inactive: the flight holds"


def test_the_simulator_holds_tick_0_for_the_subscribers_it_awaits() -> None:
    """``await_subscribers``: every sensor topic and the ground truth subscribed by the probe
    (as a fault relay's reader would be) and the commands published, the simulator holds
    tick 0 while the node it awaits is not on the graph; once that node subscribes, tick 0
    comes, and that node receives it (a volatile writer sends nothing to a reader it has
    not matched: a bag's recorder would have missed it)."""
    import rclpy
    from nav_msgs.msg import Odometry

    from hovercraft_sim.nodes.simulator_node import SimulatorNode

    overrides = [Parameter("wait_for_graph", value=True), Parameter("start_delay", value=0.0),
                 Parameter("await_subscribers", value="recorder"),
                 Parameter("start_x", value=0.5), Parameter("start_y", value=0.35),
                 Parameter("start_psi", value=0.785)]
    sensors = [(Range, f"eye/{n}") for n in FACET_NAMES] + [
        (Imu, "imu"), (Vector3Stamped, "compass"), (Odometry, "ground_truth/odom")]
    with ros_harness() as h:
        sim = h.add(SimulatorNode(context=h.context, parameter_overrides=overrides))
        odom = h.collect(Odometry, "ground_truth/odom")
        for msg_type, topic in sensors[:-1]:
            h.collect(msg_type, topic)
        cmd, lift = h.publisher(WrenchStamped, "cmd_wrench"), h.publisher(Float64, "lift_fan")
        h.connect(cmd, lift)
        assert h.spin_until(lambda: sim.pub_odom.get_subscription_count() >= 1)
        h.spin_for(1.0)
        assert odom == [] and not sim._started, "tick 0 before the awaited node subscribed"
        recorder = h.add(rclpy.create_node("recorder", context=h.context))
        got: dict[str, list] = {topic: [] for _, topic in sensors}
        for msg_type, topic in sensors:
            recorder.create_subscription(msg_type, topic, got[topic].append, QOS_DEFAULT)
        assert h.spin_until(lambda: odom), "no tick 0 once the awaited node subscribed"
        first = time_ns(odom[0].header.stamp)
        assert h.spin_until(lambda: all(got.values()))
        assert all(time_ns(m[0].header.stamp) == first for m in got.values()), \
            {t: time_ns(m[0].header.stamp) for t, m in got.items()}
