"""The fused heading in the node graph (``heading_lock.fused_heading``, config/fail_safe.yaml).

The heading lock node publishes the gyro-bias observer's heading on ``heading_lock/heading``
and the saccade generator and the intersaccadic node read it in place of the compass, in
the batch autopilot's order (its step 0), so that:

* a lockstep graph with robust.yaml, fail_safe.yaml and the realistic craft (compass noise
  and bias, gyro bias and noise among its disturbances) flies the batch runner's flight
  bit for bit, and its bag holds the fused headings the batch bag holds;
* a batch bag of a fused flight holds them too, and replays with them;
* the nodes learn the switch from the heading lock's (``hovercraft graph`` and the launch
  file set it), and a file that gives them another value is refused naming it;
* a node whose fused heading is silent behaves as with a silent compass, and a fused
  heading a node was not told to read is not read (a warning says so).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
NS = "/hovercraft"
#: the flight: bend45 from a Fig. 3 start, robust.yaml with fail_safe.yaml on the realistic
#: craft (a saccade at the bend; the fused heading drives the lock, the set-points and the
#: inhibition from tick 0)
WORLD, POSE, DURATION = "bend45", (4.6, 0.35, 75.0), 8.0
LAYERS = [str(CONFIG / "robust.yaml"), str(CONFIG / "fail_safe.yaml"),
          str(CONFIG / "realistic_craft.yaml")]


def merged_file(tmp_path: Path, layers: list[str]) -> str:
    """The parameter files ``layers`` merged as ``--params`` layers them, as one file (the
    batch side of ``lockstep_equals_batch`` reads one)."""
    from hovercraft_sim.commands.graph.plan import write_params_file
    from hovercraft_sim.data.config import read_params

    sections = read_params(layers)[0]
    path = tmp_path / "merged.yaml"
    write_params_file({node: values for node, values in sections.items() if node != "**"},
                      path)
    return str(path)


# --- the switch ----------------------------------------------------------------------------

def test_the_graph_couples_the_readers_switch_to_the_heading_locks() -> None:
    """``hovercraft graph`` sets the saccade generator's and the intersaccadic node's
    ``fused_heading`` from the heading lock's, on and off; the defaults read the compass."""
    from hovercraft_sim.commands.graph.plan import fused_heading_readers

    on = {"heading_lock": {"gyro_bias_bandwidth": 0.3, "fused_heading": True},
          "intersaccadic": {"eye_check.stuck_refreshes": 2}}
    assert fused_heading_readers(on) == {
        "saccade_generator": {"fused_heading": True},
        "intersaccadic": {"eye_check.stuck_refreshes": 2, "fused_heading": True}}
    assert fused_heading_readers({}) == {"saccade_generator": {"fused_heading": False},
                                         "intersaccadic": {"fused_heading": False}}


@pytest.mark.parametrize("node", ["saccade_generator", "intersaccadic"])
@pytest.mark.parametrize("fused", [True, False], ids=["heading_lock_fuses", "it_does_not"])
def test_a_reader_told_otherwise_than_the_heading_lock_is_refused_naming_it(
        tmp_path: Path, node: str, fused: bool) -> None:
    """A file whose reader's ``fused_heading`` is not the heading lock's is refused by every
    command that reads it (run, graph, the launch file), naming the file, node and value;
    the same value as the heading lock's is accepted."""
    from hovercraft_autopilot.errors import ParameterError
    from hovercraft_sim.data.config import load_params

    doc = {"/**/heading_lock": {"ros__parameters": {"gyro_bias_bandwidth": 0.3,
                                                    "fused_heading": fused}},
           f"/**/{node}": {"ros__parameters": {"fused_heading": not fused}}}
    path = tmp_path / "mixed.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ParameterError, match=rf"^{path}: {node}\.fused_heading: "
                       rf"{not fused} is not heading_lock\.fused_heading \({fused}\)"):
        load_params(str(path))
    doc[f"/**/{node}"]["ros__parameters"]["fused_heading"] = fused
    path.write_text(yaml.safe_dump(doc))
    assert load_params(str(path))[1].heading_lock.fused_heading is fused


def test_the_heading_lock_fuses_and_refuses_the_switch_at_run_time() -> None:
    """``fused_heading`` is read-only in the three nodes (the readers subscribe from the
    start): the heading lock no longer refuses it, but it cannot be flipped in flight."""
    from hovercraft_autopilot import schemas

    for node in ("heading_lock", "saccade_generator", "intersaccadic"):
        (d,) = [d for d in schemas.AUTOPILOT_SCHEMAS[node]() if d.name == "fused_heading"]
        assert d.default is False and d.read_only, node


# --- the batch bag and its replay ----------------------------------------------------------

def batch_flight(path: str):
    """The flight of the graph test below, flown by the batch runner: (world, result, sim,
    autopilot parameters)."""
    from hovercraft_sim.data.config import load_params
    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.world import StartPose, load_world

    sim, ap = load_params(path)
    world = load_world(WORLD)
    start = StartPose(POSE[0], POSE[1], math.radians(POSE[2]), world.corridor_axis)
    return world, fly(world, start, seed=0, duration=DURATION, sim_params=sim,
                      autopilot_params=ap), sim, ap


def test_a_fused_flights_bag_holds_the_fused_heading_and_replays_with_it(
        tmp_path: Path) -> None:
    """The batch bag of a fused flight holds one fused heading a tick, stamped like the
    compass, off the compass by the observer's filtering (the realistic craft's 1 deg of
    compass noise); the replay with the flight's parameters computes the same headings and
    commands exactly, and with the raw compass it diverges on every topic it drives."""
    import dataclasses

    import numpy as np

    from hovercraft_sim.bag import BagReader
    from hovercraft_sim.data.recording import write_flight_bag
    from hovercraft_sim.data.replay import replay_autopilot

    world, result, sim, ap = batch_flight(merged_file(tmp_path, LAYERS))
    bag = write_flight_bag(result, world, tmp_path / "bag", sim, autopilot_params=ap)
    fused = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m.vector.z
             for topic, _, m in BagReader(bag).messages() if topic == f"{NS}/heading_lock/heading"}
    log = result.log
    assert sorted(fused) == [int(s) for s in log.stamp_ns]
    gap = np.array([math.remainder(fused[int(s)] - c, 2 * math.pi)
                    for s, c in zip(log.stamp_ns, log.compass, strict=True)])
    assert 0.0 < np.abs(gap[100:]).max() < math.radians(5.0)
    report = replay_autopilot(bag, ap, 1.0 / sim.control_rate,
                              of_period=1.0 / sim.eye.refresh_rate)
    by_topic = {t.topic: t for t in report.topics}
    assert not report.diverged(), report.text()
    assert by_topic[f"{NS}/heading_lock/heading"].compared == len(log.stamp_ns)
    raw = dataclasses.replace(ap, heading_lock=dataclasses.replace(ap.heading_lock,
                                                                   fused_heading=False))
    report = replay_autopilot(bag, raw, 1.0 / sim.control_rate,
                              of_period=1.0 / sim.eye.refresh_rate)
    by_topic = {t.topic: t for t in report.topics}
    assert by_topic[f"{NS}/heading_lock/heading"].recorded_only == len(log.stamp_ns)
    assert by_topic[f"{NS}/heading_lock/cmd"].first_divergence_ns is not None


# --- the nodes, one at a time --------------------------------------------------------------

T0 = 1_000_000_000            # tick 0 [ns]
TICK = 10_000_000             # control period [ns]


@pytest.mark.ros
def test_the_heading_lock_node_publishes_the_observers_heading_then_commands_on_it() -> None:
    """Compass and gyro of t: the node publishes the fused heading of t (the core's
    ``fuse``, the batch tick's step 0) before any set-point; the set-point of t then gives
    the command the batch autopilot's heading lock gives on the fused heading and rate.  A
    compass reading stamped like the last fused one is answered with the same heading; a
    tick without its gyro reading is neither fused nor commanded."""
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness
    from sensor_msgs.msg import Imu

    from hovercraft_autopilot.conventions import (
        COMPASS,
        FUSED_HEADING,
        HEADING_LOCK_CMD,
        HEADING_SETPOINT,
        IMU,
    )
    from hovercraft_autopilot.heading_lock import HeadingLock, HeadingLockParams
    from hovercraft_autopilot.messages import imu_msg, time_ns, yaw_msg
    from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode
    from hovercraft_autopilot.thrusters import ThrusterParams, to_command

    oracle = HeadingLock(HeadingLockParams(gyro_bias_bandwidth=0.3, fused_heading=True))
    readings = [(0.30, 0.05, 0.2), (0.32, 0.04, 0.2), (0.29, 0.06, 0.25)]  # compass, gyro, sp
    with ros_harness() as h:
        node = h.add(HeadingLockNode(context=h.context, parameter_overrides=[
            Parameter("gyro_bias_bandwidth", value=0.3),
            Parameter("fused_heading", value=True)]))
        imu, compass = h.publisher(Imu, IMU), h.publisher(Vector3Stamped, COMPASS)
        setpoint = h.publisher(Vector3Stamped, HEADING_SETPOINT)
        fused = h.collect(Vector3Stamped, FUSED_HEADING)
        cmds = h.collect(WrenchStamped, HEADING_LOCK_CMD)
        h.connect(imu, compass, setpoint)
        expected = []
        for k, (heading, rate, sp) in enumerate(readings):
            ns = T0 + k * TICK
            imu.publish(imu_msg(ns, rate))
            compass.publish(yaw_msg(ns, heading))
            assert h.spin_until(lambda k=k: len(fused) == k + 1)
            h.spin_for(0.05)
            assert len(cmds) == k, "no command before the set-point of the tick"
            psi_hat, r_hat = oracle.fuse(heading, rate, 0.01)
            assert (time_ns(fused[-1].header.stamp), fused[-1].vector.z) == (ns, psi_hat)
            if k == 0:
                compass.publish(yaw_msg(ns, heading))         # tick 0 again
                assert h.spin_until(lambda: len(fused) == 2)
                assert fused[1].vector.z == fused[0].vector.z
                del fused[1]
            setpoint.publish(yaw_msg(ns, sp))
            assert h.spin_until(lambda k=k: len(cmds) == k + 1)
            expected.append(to_command(0.0, 0.0, oracle.update(sp, psi_hat, r_hat, 0.01),
                                       ThrusterParams()).tz)
        assert [c.wrench.torque.z for c in cmds] == expected
        # a compass reading whose gyro reading never comes (a later tick's is in): skipped
        compass.publish(yaw_msg(T0 + 3 * TICK, 0.3))
        imu.publish(imu_msg(T0 + 5 * TICK, 0.05))
        compass.publish(yaw_msg(T0 + 5 * TICK, 0.3))
        assert h.spin_until(lambda: len(fused) == 4)
        assert time_ns(fused[3].header.stamp) == T0 + 5 * TICK
        assert node.unpaired == 1


@pytest.mark.ros
@pytest.mark.parametrize("fused", [True, False], ids=["fused", "compass"])
def test_the_saccade_generator_ticks_on_the_heading_its_switch_names(fused: bool) -> None:
    """With ``fused_heading`` the saccade generator answers each fused heading with the
    set-point of its stamp and takes no compass reading (a silent fused heading: no
    set-point, as a silent compass); without it, the compass's, and a fused heading that
    comes anyway is not taken and warned about."""
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness

    from hovercraft_autopilot.conventions import COMPASS, FUSED_HEADING, HEADING_SETPOINT
    from hovercraft_autopilot.messages import time_ns, yaw_msg
    from hovercraft_autopilot.nodes.saccade_generator_node import SaccadeGeneratorNode

    with ros_harness() as h:
        node = h.add(SaccadeGeneratorNode(context=h.context, parameter_overrides=[
            Parameter("initial_setpoint", value=0.5), Parameter("fused_heading", value=fused)]))
        compass = h.publisher(Vector3Stamped, COMPASS)
        heading = h.publisher(Vector3Stamped, FUSED_HEADING)
        setpoints = h.collect(Vector3Stamped, HEADING_SETPOINT)
        h.connect(compass, heading)
        compass.publish(yaw_msg(T0, 0.5))
        heading.publish(yaw_msg(T0 + TICK, 0.5))
        assert h.spin_until(lambda: len(setpoints) == 1)
        h.spin_for(0.3)
        assert [time_ns(m.header.stamp) for m in setpoints] == [T0 + TICK if fused else T0]
        assert node.guard.warned.get("unread_fused_heading", 0) == (0 if fused else 1)


@pytest.mark.ros
def test_the_intersaccadic_node_inhibits_on_the_fused_heading() -> None:
    """With ``fused_heading`` the inhibition's heading is the fused one: a set waits for a
    fused heading stamped at or after it (a compass reading does not release it: a silent
    fused heading is a silent compass); a fused heading 10 deg off the set-point inhibits
    the layer while the compass agrees with it, and the other way round it does not."""
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness
    from sensor_msgs.msg import Range
    from test_nodes import of_set

    from hovercraft_autopilot.conventions import (
        COMPASS,
        FUSED_HEADING,
        HEADING_SETPOINT,
        INTERSACCADIC_CMD,
        facet_topic,
    )
    from hovercraft_autopilot.facets import FACET_NAMES
    from hovercraft_autopilot.messages import yaw_msg
    from hovercraft_autopilot.nodes.intersaccadic_node import IntersaccadicNode

    off = math.radians(10.0)
    with ros_harness() as h:
        h.add(IntersaccadicNode(context=h.context, parameter_overrides=[
            Parameter("inhibit", value="outputs"), Parameter("fused_heading", value=True)]))
        eye = [h.publisher(Range, facet_topic(n)) for n in FACET_NAMES]
        compass = h.publisher(Vector3Stamped, COMPASS)
        heading = h.publisher(Vector3Stamped, FUSED_HEADING)
        setpoint = h.publisher(Vector3Stamped, HEADING_SETPOINT)
        cmds = h.collect(WrenchStamped, INTERSACCADIC_CMD)
        h.connect(compass, heading, setpoint, *eye)
        # tick 0: the fused heading 10 deg off, the compass on the set-point
        setpoint.publish(yaw_msg(T0, 0.0))
        compass.publish(yaw_msg(T0, 0.0))
        heading.publish(yaw_msg(T0, off))
        h.spin_for(0.1)
        of_set(eye, T0 + TICK, [0.0] * 8)
        setpoint.publish(yaw_msg(T0 + TICK, 0.0))
        compass.publish(yaw_msg(T0 + TICK, off))
        h.spin_for(0.3)
        assert cmds == [], "the set waits for the fused heading, not the compass"
        heading.publish(yaw_msg(T0 + TICK, 0.0))     # tick 1: the other way round
        assert h.spin_until(lambda: len(cmds) == 1)
        h.spin_for(0.1)
        of_set(eye, T0 + 2 * TICK, [0.0] * 8)
        setpoint.publish(yaw_msg(T0 + 2 * TICK, 0.0))
        heading.publish(yaw_msg(T0 + 2 * TICK, 0.0))
        assert h.spin_until(lambda: len(cmds) == 2)
        forces = [(m.wrench.force.x, m.wrench.force.y) for m in cmds]
        assert forces[0] == (0.0, 0.0)                  # inhibited by the fused heading
        assert forces[1][0] > 0.0                       # free: no flow, full forward thrust


# --- the graph -----------------------------------------------------------------------------

@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.lockstep
def test_lockstep_graph_with_the_fused_heading_flies_the_batch_runners_flight(
        tmp_path: Path) -> None:
    """robust.yaml + fail_safe.yaml + realistic_craft.yaml: the graph, composed (its bag
    holds every pose), flies the batch runner's flight bit for bit, the fused heading is
    what flies it (the batch flight on the raw compass is another), and the recorder's
    fused headings are the batch bag's, bit for bit.  (The nodes as separate processes fly
    it bit for bit too, 312 s of wall time for the 8 s at a load of 21 on 2 cores; at such
    loads the arbiter's 2 s wall-time stall watchdog fires between ticks, which
    lockstep_equals_batch counts as a failure, so the processes are not this test's.)"""
    import dataclasses

    from test_graph import lockstep_equals_batch

    from hovercraft_autopilot.messages import time_ns
    from hovercraft_sim.bag import BagReader
    from hovercraft_sim.data.recording import write_flight_bag
    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.world import StartPose

    path = merged_file(tmp_path, LAYERS)
    world, fused, sim, ap = batch_flight(path)
    assert ap.heading_lock.fused_heading and sim.disturbances.compass_noise > 0.0
    raw = dataclasses.replace(ap, heading_lock=dataclasses.replace(ap.heading_lock,
                                                                   fused_heading=False))
    unfused = fly(world, StartPose(*fused.start), seed=0, duration=DURATION, sim_params=sim,
                  autopilot_params=raw)
    assert list(fused.log.x) != list(unfused.log.x)
    assert len(fused.saccades) >= 1
    lockstep_equals_batch(tmp_path, WORLD, POSE, DURATION, path,
                          layout=["--composed", "--wall-timeout", "800"], timeout=900.0)
    (meta,) = (tmp_path / "run").glob("*/metadata.yaml")
    topic = f"{NS}/heading_lock/heading"
    graph = [(time_ns(m.header.stamp), m.vector.z)
             for t, _, m in BagReader(meta.parent).messages() if t == topic]
    bag = write_flight_bag(fused, world, tmp_path / "batch", sim, autopilot_params=ap)
    batch = [(time_ns(m.header.stamp), m.vector.z)
             for t, _, m in BagReader(bag).messages() if t == topic]
    # every tick's once, in order (tick 0 is published twice, and answered each time)
    assert list(dict.fromkeys(graph)) == batch and len(graph) > len(batch)
