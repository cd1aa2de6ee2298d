"""The battery's reading in the node graph (issue #27): the simulator publishes the voltage
the batch engine hands the autopilot (``battery``, sensor_msgs/BatteryState), the
thrust_arbiter applies the core's cut-off to it, and a lockstep graph with a sagging battery
flies the batch runner's flight, the cut-off firing at the same tick."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hovercraft_autopilot.thrusters import Command

T0 = 1_000_000_000            # tick 0 [ns]
TICK = 10_000_000             # control period [ns]

#: a battery sagging from 8.2 V to 6.0 V in 3 s under the fail-safe cut-off (7.0 V): the
#: voltage crosses it 1.64 s into the flight; the heading lock (fused_heading) stays off,
#: the graph's heading lock refusing it
SAG_PARAMS = """\
/**/simulator:
  ros__parameters:
    disturbances:
      battery_start: 8.2
      battery_end: 6.0
      battery_duration: 3.0
/**/thrust_arbiter:
  ros__parameters:
    battery:
      cutoff: 7.0
"""


def test_the_battery_reading_is_float32_as_its_message_carries_it() -> None:
    """The batch engine's reading is the topic's (float32), so both cut at one tick."""
    from hovercraft_sim.sim.simulator import Simulator
    from hovercraft_sim.world import StartPose, load_world

    world = load_world("bend45")
    sim = Simulator(world, StartPose(4.6, 0.35, math.radians(75.0), world.corridor_axis),
                    _sag_params()[0], 0)
    readings = []
    for _ in range(200):
        v = sim.battery_voltage()
        assert v is not None
        readings.append(v)
        sim.sense()
        sim.step(Command(0.0, 0.0, 0.0), 0.4)
    assert readings[0] == float(np.float32(8.2))
    assert all(float(np.float32(v)) == v for v in readings)
    assert readings == sorted(readings, reverse=True) and readings[-1] < readings[0]


def _sag_params(tmp: Path | None = None):
    import tempfile

    from hovercraft_sim.data.config import load_params

    directory = Path(tmp or tempfile.mkdtemp())
    path = directory / "battery_sag.yaml"
    path.write_text(SAG_PARAMS)
    return (*load_params(str(path)), path)


def _arbiter(h, cutoff: float):
    from rclpy.parameter import Parameter

    from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode

    return h.add(ThrustArbiterNode(context=h.context, parameter_overrides=[
        Parameter("use_sim_time", value=True), Parameter("battery.cutoff", value=cutoff)]))


@pytest.mark.ros
def test_the_arbiter_cuts_the_translation_after_a_low_battery_reading() -> None:
    """Readings above the cut-off: the intersaccadic command goes through; one below it
    (7.0 V): no translation from that tick on, latched when the voltage recovers, while
    the heading lock's torque goes on."""
    from geometry_msgs.msg import WrenchStamped
    from ros_harness import ros_harness
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import BatteryState
    from std_msgs.msg import Bool, String

    from hovercraft_autopilot.messages import battery_msg, clock_msg, wrench_msg

    with ros_harness() as h:
        node = _arbiter(h, 7.0)
        clock = h.publisher(Clock, "/clock")
        hl = h.publisher(WrenchStamped, "heading_lock/cmd")
        isi = h.publisher(WrenchStamped, "intersaccadic/cmd")
        lock = h.publisher(Bool, "saccade/active")
        battery = h.publisher(BatteryState, "battery")
        cmds = h.collect(WrenchStamped, "cmd_wrench")
        active = h.collect(String, "thrust_arbiter/active")
        h.connect(clock, hl, isi, lock, battery)
        lock.publish(Bool(data=False))
        volts = {k: 7.4 if k < 10 else 6.9 if k < 15 else 7.5 for k in range(1, 21)}
        for k in range(1, 21):
            ns = T0 + k * TICK
            clock.publish(clock_msg(ns))
            battery.publish(battery_msg(ns, volts[k]))
            if k % 8 == 1:
                isi.publish(wrench_msg(ns, Command(0.5, 0.01, 0.0)))
            h.spin_for(0.01)
            hl.publish(wrench_msg(ns, Command(0.0, 0.0, 0.02)))
            assert h.spin_until(lambda k=k: len(cmds) >= k)
        got = [(c.wrench.force.x, c.wrench.force.y, c.wrench.torque.z) for c in cmds]
        assert got[1:9] == [(0.5, 0.01, 0.02)] * 8          # ticks 2-9: 7.4 V
        assert got[9:] == [(0.0, 0.0, 0.02)] * 11            # 6.9 V at tick 10, latched
        assert node.battery.voltage == pytest.approx(7.5)
        assert node.watchdog.counts["battery_cut"] == 1
        assert "battery below the cut-off 7.0 V since 1.100 s" in node.watchdog.message({})
        assert h.spin_until(lambda: active and active[-1].data == "tz:heading_lock")


@pytest.mark.ros
@pytest.mark.parametrize("voltage", [math.nan, math.inf, -1.0], ids=["nan", "inf", "negative"])
def test_a_bad_battery_reading_is_dropped_at_the_edge(voltage: float) -> None:
    """A NaN, infinite or negative voltage is dropped, counted and never reaches the
    cut-off: the craft flies on; with no reading at all there is no cut-off."""
    from geometry_msgs.msg import WrenchStamped
    from ros_harness import ros_harness
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import BatteryState

    from hovercraft_autopilot.conventions import BATTERY
    from hovercraft_autopilot.messages import battery_msg, clock_msg, read_battery, wrench_msg

    value, reason = read_battery(battery_msg(T0, voltage))
    assert value is None and f"voltage {voltage!r}" in reason, reason
    with ros_harness() as h:
        node = _arbiter(h, 100.0)        # any reading would be below it
        clock = h.publisher(Clock, "/clock")
        hl = h.publisher(WrenchStamped, "heading_lock/cmd")
        isi = h.publisher(WrenchStamped, "intersaccadic/cmd")
        battery = h.publisher(BatteryState, "battery")
        cmds = h.collect(WrenchStamped, "cmd_wrench")
        h.connect(clock, hl, isi, battery)
        for k in range(1, 6):
            ns = T0 + k * TICK
            clock.publish(clock_msg(ns))
            if k > 2:
                battery.publish(battery_msg(ns, voltage))
            if k == 1:
                isi.publish(wrench_msg(ns, Command(0.5, 0.0, 0.0)))
            h.spin_for(0.01)
            hl.publish(wrench_msg(ns, Command(0.0, 0.0, 0.02)))
            assert h.spin_until(lambda k=k: len(cmds) >= k)
        assert h.spin_until(lambda: node.guard.dropped.get(BATTERY, 0) == 3)
        assert [c.wrench.force.x for c in cmds[1:]] == [0.5] * 4
        assert math.isnan(node.battery.voltage)
        assert node.watchdog.counts["dropped_battery"] == 3
        assert node.watchdog.counts["battery_cut"] == 0


@pytest.mark.ros
@pytest.mark.slow
def test_lockstep_graph_with_a_sagging_battery_flies_the_batch_runners_flight(
        tmp_path: Path) -> None:
    """bend45 with the battery sagging through the 7.0 V cut-off: the graph (the simulator
    publishing ``battery``, the arbiter cutting on it) flies the batch runner's flight bit
    for bit, and the cut-off fires in it (the craft coasts: no translation from 1.64 s)."""
    from test_graph import lockstep_equals_batch

    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.world import StartPose, load_world

    sim, ap, path = _sag_params(tmp_path)
    world = load_world("bend45")
    start = StartPose(4.6, 0.35, math.radians(75.0), world.corridor_axis)
    batch = fly(world, start, seed=0, duration=4.0, sim_params=sim, autopilot_params=ap)
    log = batch.log
    t = (log.stamp_ns - log.stamp_ns[0]) * 1e-9
    cut = t >= 1.65
    assert np.any(np.asarray(log.fx)[~cut] != 0.0), "the craft thrusts before the cut-off"
    assert np.all(np.asarray(log.fx)[cut] == 0.0), "and not after it"
    lockstep_equals_batch(tmp_path, "bend45", (4.6, 0.35, 75.0), 4.0, str(path))


def test_a_sagging_batterys_bag_replays_with_the_cut_off() -> None:
    """A batch bag of a flight through the cut-off holds the battery's readings, and the
    replay hands them to the arbiter: its commands are the recorded ones exactly; the
    same bag without the topic (an older bag) gives no cut-off, and the replay diverges
    where the cut-off fired."""
    import tempfile

    from hovercraft_sim.bag import BagReader
    from hovercraft_sim.data.recording import write_flight_bag
    from hovercraft_sim.data.replay import replay_autopilot
    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.world import StartPose, load_world

    tmp = Path(tempfile.mkdtemp())
    sim, ap, _ = _sag_params(tmp)
    world = load_world("bend45")
    start = StartPose(4.6, 0.35, math.radians(75.0), world.corridor_axis)
    result = fly(world, start, seed=0, duration=2.5, sim_params=sim, autopilot_params=ap)
    bag = write_flight_bag(result, world, tmp / "bag", sim_params=sim)
    assert BagReader(bag).topics["/hovercraft/battery"].count == len(result.log.x)
    report = replay_autopilot(bag, ap, tolerance=0.0)
    assert not report.diverged(), report.text()
    assert all(d.max_abs_diff == 0.0 and d.compared > 0 for d in report.topics), report.topics
    # the same flight's bag without readings (as an older bag): no cut-off in the replay,
    # which then commands translation where the recorded flight had the cut-off's zero
    from dataclasses import replace

    from hovercraft_sim.sim.disturbances import DisturbanceParams

    unread = write_flight_bag(result, world, tmp / "unread",
                              sim_params=replace(sim, disturbances=DisturbanceParams()))
    assert "/hovercraft/battery" not in BagReader(unread).topics
    blind = replay_autopilot(unread, ap, tolerance=0.0)
    first = blind.first_divergence()
    assert first is not None and first[0] == int(result.log.stamp_ns[164]), blind.text()
