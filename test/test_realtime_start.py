"""A clean realtime start (issue #25; docs/benchmarks.md, "A clean realtime start").

Realtime mode paces the flight by the wall clock, so whatever a graph does once, at its
first messages, came out of the first ticks' deadlines: composed, the recorder registers
every topic of its bag at its first message on it and writes the latched messages it held
at the clock's first reading, some 25 ms of work at tick 0 on the one executor, and the
first 1-4 ticks were stepped without their command (the watchdog fell to idle in half the
flights).  Waiting for the graph (``hovercraft graph``), tick 0 now waits for its command as
in lockstep mode and the pacing starts with its answer:

* the simulator alone: no tick 1 while tick 0 is unanswered, tick 0 stepped with its own
  command once it comes; unanswered after ``FIRST_ANSWER_WAIT`` (a lost message), the
  pacing starts anyway, with a warning, tick 0 published once (a fault relay between the
  nodes sees each message of the flight once);
* the composed graph, recorded, from the issue's start in bend45: every tick of its first
  2 s has its command and the watchdog never falls to idle.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from ros_harness import ros_harness
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Float64

from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.messages import time_ns, wrench_msg
from hovercraft_autopilot.thrusters import Command
from hovercraft_sim.commands.graph import reserve_domain
from hovercraft_sim.nodes import simulator_node
from hovercraft_sim.nodes.simulator_node import SimulatorNode

pytestmark = pytest.mark.ros
DEG = math.pi / 180.0
T0 = 1_000_000_000            # tick 0 [ns]
TICK = 10_000_000             # control period [ns]
SURGE_GAIN = 2 * 0.094 * 8.2  # N per unit u_f


def waiting_simulator(h, world) -> tuple[SimulatorNode, list, object, object]:
    """A realtime simulator that waits for the graph, with every sensor topic subscribed and
    both command topics published by the harness: (node, odometry received, cmd_wrench
    publisher, lift_fan publisher)."""
    for name in FACET_NAMES:
        h.collect(Range, f"eye/{name}")
    h.collect(Imu, "imu")
    h.collect(Vector3Stamped, "compass")
    odom = h.collect(Odometry, "ground_truth/odom")
    cmd = h.publisher(WrenchStamped, "cmd_wrench")
    lift = h.publisher(Float64, "lift_fan")
    sim = h.add(SimulatorNode(world, context=h.context, parameter_overrides=[
        Parameter("mode", value="realtime"), Parameter("wait_for_graph", value=True),
        Parameter("start_x", value=4.5), Parameter("start_y", value=2.0),
        Parameter("start_psi", value=90.0 * DEG), Parameter("start_delay", value=0.0),
        Parameter("start_timeout", value=60.0)]))
    h.connect(cmd, lift)
    return sim, odom, cmd, lift


def ticks(odom: list) -> list[int]:
    """The stamps [ns] of the ticks received, each once, in order."""
    return sorted({time_ns(m.header.stamp) for m in odom})


def test_realtime_tick_0_waits_for_its_command(corridor_1m, monkeypatch) -> None:
    monkeypatch.setattr(simulator_node, "FIRST_ANSWER_WAIT", 60.0, raising=False)
    with ros_harness() as h:
        sim, odom, cmd, lift = waiting_simulator(h, corridor_1m)
        assert h.spin_until(lambda: len(odom) >= 1, timeout=60.0)
        h.spin_for(0.5)         # 50 control periods without an answer
        assert ticks(odom) == [T0], "realtime: no tick 1 before tick 0's command"
        assert sim.realtime_periods == 0
        lift.publish(Float64(data=0.42))
        cmd.publish(wrench_msg(T0, Command(SURGE_GAIN, 0.0, 0.0)))
        assert h.spin_until(lambda: T0 + TICK in ticks(odom), timeout=30.0)
        tick_1 = next(m for m in odom if time_ns(m.header.stamp) == T0 + TICK)
        assert tick_1.twist.twist.linear.x > 0.0, "tick 0 stepped with its own command"
        # tick 0 had its own command; the later ticks have none from this harness
        assert sim.realtime_periods >= 1
        assert sim.missed_deadlines == sim.realtime_periods - 1


def test_an_unanswered_tick_0_starts_the_clock_after_a_while(corridor_1m, capfd,
                                                              monkeypatch) -> None:
    monkeypatch.setattr(simulator_node, "FIRST_ANSWER_WAIT", 0.5, raising=False)
    with ros_harness() as h:
        sim, odom, _, _ = waiting_simulator(h, corridor_1m)
        assert h.spin_until(lambda: T0 + TICK in ticks(odom), timeout=60.0), \
            "the pacing starts after FIRST_ANSWER_WAIT without an answer"
        # tick 0 again every START_RETRY (0.25 s) while unanswered, as it was built
        first = [m for m in odom if time_ns(m.header.stamp) == T0]
        assert 2 <= len(first) <= 1 + int(0.5 / simulator_node.START_RETRY), len(first)
        assert all(m == first[0] for m in first)
        assert re.search(r"tick 0 unanswered after 0\.\d s: starting the clock anyway",
                         capfd.readouterr().err)
        assert sim.missed_deadlines == sim.realtime_periods >= 1


@pytest.mark.slow
def test_a_composed_realtime_start_gives_every_tick_its_command(tmp_path: Path) -> None:
    """The composed graph, recorded (its recorder's first writes on the one executor), the
    issue's start: the first 2 s, every tick with its own command, the watchdog never idle,
    by the graph's summary (``/diagnostics``) and the simulator's own count, which includes
    ticks stepped before any command came."""
    with reserve_domain(None) as domain:
        proc = subprocess.run(
            [sys.executable, "-m", "hovercraft_sim.commands.graph", "--composed", "--world",
             "bend45", "--start", "4.6,0.35,75", "--mode", "realtime", "--duration", "2",
             "--domain-id", str(domain), "--out", str(tmp_path / "run")],
            capture_output=True, text=True, timeout=600)
    assert proc.returncode == 1, proc.stderr        # timed out: not an exit
    assert "outcome: timed_out after 2.00 s" in proc.stdout, proc.stdout
    assert "watchdog trips: 0 (stalls: 0 during the flight" in proc.stdout, proc.stdout
    assert "realtime: 0 of 200 control periods missed their deadline (0.00 %); watchdog " \
           "fell to idle 0 times" in proc.stdout, proc.stdout
    assert re.search(r"\[hovercraft\.simulator\]: realtime: 0 of 200 control periods missed "
                     r"their deadline", proc.stderr), proc.stderr
