"""The fused heading in the node graph (``heading_lock.fused_heading``, config/fail_safe.yaml).

The heading lock node publishes the gyro-bias observer's heading on ``heading_lock/heading``
and the saccade generator and the intersaccadic node read it in place of the compass, in
the batch autopilot's order (its step 0), so that:

* a lockstep graph with robust.yaml, fail_safe.yaml and the realistic craft (compass noise
  and bias, gyro bias and noise among its disturbances) flies the batch runner's flight
  bit for bit, and its bag holds the fused headings the batch bag holds;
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
    holds every pose), flies the batch runner's flight bit for bit, and the fused heading
    is what flies it (the flight differs from the same graph on the raw compass)."""
    from test_graph import lockstep_equals_batch

    from hovercraft_sim.data.config import load_params
    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.world import StartPose, load_world

    path = merged_file(tmp_path, LAYERS)
    sim, ap = load_params(path)
    assert ap.heading_lock.fused_heading and sim.disturbances.compass_noise > 0.0
    world = load_world(WORLD)
    start = StartPose(POSE[0], POSE[1], math.radians(POSE[2]), world.corridor_axis)
    import dataclasses
    raw = dataclasses.replace(ap, heading_lock=dataclasses.replace(ap.heading_lock,
                                                                   fused_heading=False))
    fused = fly(world, start, seed=0, duration=DURATION, sim_params=sim, autopilot_params=ap)
    unfused = fly(world, start, seed=0, duration=DURATION, sim_params=sim,
                  autopilot_params=raw)
    assert list(fused.log.x) != list(unfused.log.x)
    assert len(fused.saccades) >= 1
    lockstep_equals_batch(tmp_path, WORLD, POSE, DURATION, path, layout=["--composed"])
