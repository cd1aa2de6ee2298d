"""``/diagnostics`` of the simulator and the arbiter: counts, levels, messages."""

from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from ros_harness import ros_harness
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from hovercraft_autopilot.conventions import DIAGNOSTICS as TOPIC
from hovercraft_autopilot.messages import clock_msg, wrench_msg
from hovercraft_autopilot.nodes.diagnostics import QOS, Counter, DiagnosticsCollector
from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode
from hovercraft_autopilot.thrusters import Command

pytestmark = pytest.mark.ros

T0 = 1_000_000_000
TICK = 10_000_000


def values(status: DiagnosticStatus) -> dict[str, int]:
    return {kv.key: int(kv.value) for kv in status.values}


def newest(arrays: list, name: str) -> DiagnosticStatus | None:
    for array in reversed(arrays):
        for status in array.status:
            if status.name == name:
                return status
    return None


def test_counter_levels_follow_the_last_period() -> None:
    c = Counter("watchdog", {"trips": 0})
    assert c.status("n").level == DiagnosticStatus.OK
    c.add("trips", 3)
    s = c.status("n")
    assert (s.level, s.message, values(s)) == (DiagnosticStatus.WARN, "3 trips", {"trips": 3})
    s = c.status("n")                 # nothing new: OK again, the total kept
    assert (s.level, values(s)) == (DiagnosticStatus.OK, {"trips": 3})
    assert s.name == "n: watchdog" and s.hardware_id == "hovercraft"


class _NoSubscriptions:
    def create_subscription(self, *args, **kwargs) -> None:
        return None


def test_summary_tells_the_stalls_of_the_flight_from_the_one_after_its_end() -> None:
    collector = DiagnosticsCollector(_NoSubscriptions())
    watchdog = Counter("watchdog", {"trips": 4, "stalls": 1}).status("hovercraft/thrust_arbiter")
    deadlines = Counter("control deadlines", {"ticks": 900, "missed": 2, "zero_thrust": 0})
    collector._on_array(DiagnosticArray(status=[watchdog,
                                                deadlines.status("hovercraft/simulator")]))
    assert collector.summary().splitlines() == [
        "watchdog trips: 4 (stalls: 1)",
        "missed control deadlines: 2 of 900 ticks (0 at zero thrust)"]
    assert collector.summary(0).splitlines()[0] == \
        "watchdog trips: 4 (stalls: 0 during the flight, 1 after its end)"
    assert collector.summary(1).splitlines()[0] == "watchdog trips: 4 (stalls: 1 during the flight)"
    assert DiagnosticsCollector(_NoSubscriptions()).summary().splitlines()[0] == \
        "watchdog trips: unknown (no diagnostics received)"


def test_optic_flow_range_levels() -> None:
    from hovercraft_sim.nodes.simulator_node import _of_level, _of_message

    assert _of_level({"left_15_below": 4, "left_15_saturated": 0}) == DiagnosticStatus.OK
    assert _of_level({"left_15_below": 0, "right_90_saturated": 1}) == DiagnosticStatus.WARN
    assert _of_message({"right_90_saturated": 1, "left_15_below": 2}) == \
        "saturated: right_90; below the band: left_15"


def test_arbiter_reports_watchdog_trips() -> None:
    with ros_harness() as h:
        node = h.add(ThrustArbiterNode(context=h.context, parameter_overrides=[
            Parameter("use_sim_time", value=True)]))
        diag = h.collect(DiagnosticArray, TOPIC, QOS)
        clock = h.publisher(Clock, "/clock")
        hl = h.publisher(WrenchStamped, "heading_lock/cmd")
        lock = h.publisher(Bool, "saccade/active")
        h.connect(clock, hl, lock)
        lock.publish(Bool(data=False))
        for k in range(3):
            clock.publish(clock_msg(T0 + k * TICK))
            h.spin_for(0.02)
            hl.publish(wrench_msg(T0 + k * TICK, Command(0.0, 0.0, 0.1)))
            h.spin_for(0.02)
        for k in range(3, 10):                  # heading_lock stops: the watchdog trips
            clock.publish(clock_msg(T0 + k * TICK))
            h.spin_for(0.03)
        assert node.watchdog.counts["trips"] >= 5
        name = "thrust_arbiter: watchdog"
        assert h.spin_until(lambda: (s := newest(diag, name)) is not None
                            and values(s)["trips"] >= 5, timeout=30.0)
        status = newest(diag, name)
        assert status.level == DiagnosticStatus.ERROR      # idle: heading_lock not live
        assert "trips" in status.message


def test_simulator_reports_missed_deadlines_and_facets_below_their_band(corridor_1m) -> None:
    from hovercraft_sim.nodes.simulator_node import SimulatorNode

    with ros_harness() as h:
        diag = h.collect(DiagnosticArray, TOPIC, QOS)
        cmd = h.publisher(WrenchStamped, "cmd_wrench")
        sim = h.add(SimulatorNode(corridor_1m, context=h.context, parameter_overrides=[
            Parameter("start_x", value=4.5), Parameter("start_y", value=1.0),
            Parameter("start_psi", value=1.5707963267948966)]))
        h.connect(cmd)
        cmd.publish(wrench_msg(T0, Command(0.0, 0.0, 0.0)))     # one command, then none
        name = "simulator: control deadlines"
        assert h.spin_until(lambda: (s := newest(diag, name)) is not None
                            and values(s)["zero_thrust"] > 0, timeout=30.0)
        status = newest(diag, name)
        assert status.level == DiagnosticStatus.ERROR
        v = values(status)
        assert 0 < v["zero_thrust"] <= v["missed"] <= v["ticks"]
        # at rest every facet reads no flow: below its band, which is not a fault
        of = newest(diag, "simulator: optic flow range")
        assert of.level == DiagnosticStatus.OK and values(of)["left_15_below"] >= 1
        assert sim.of_range.counts["right_90_saturated"] == 0
