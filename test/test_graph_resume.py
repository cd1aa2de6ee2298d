"""A restarted saccade generator resumes from the set-point the heading lock holds
(``heading_lock/setpoint``, latched: :mod:`hovercraft_autopilot.nodes.resume`); the flight
in the realtime graph is in test_faults.py."""

from __future__ import annotations

import math
import time

import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.parameter import Parameter
from ros_harness import ros_harness

from hovercraft_autopilot.messages import time_ns, yaw_msg
from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode
from hovercraft_autopilot.nodes.qos import QOS_LATCHED
from hovercraft_autopilot.nodes.resume import HELD_SETPOINT, WAIT_READINGS, WAIT_WALL
from hovercraft_autopilot.nodes.saccade_generator_node import SaccadeGeneratorNode

S = 1_000_000_000
INITIAL = math.pi / 2.0          #: the corridor's axis
HELD = 2.6                       #: a set-point after a bend [rad]


def test_the_heading_lock_holds_its_newest_set_point_latched() -> None:
    with ros_harness() as h:
        h.add(HeadingLockNode(context=h.context))
        early = h.collect(Vector3Stamped, HELD_SETPOINT, QOS_LATCHED)
        setpoints = h.publisher(Vector3Stamped, "heading_setpoint")
        h.connect(setpoints)
        assert h.spin_until(lambda: len(early) == 1)
        assert math.isnan(early[0].vector.z), "at its start: none yet"
        for k, value in ((1, 1.0), (2, 1.0), (3, 2.0), (4, 2.0)):
            setpoints.publish(yaw_msg(k * S, value))
            h.spin_for(0.05)
        assert h.spin_until(lambda: len(early) == 3)
        h.spin_for(0.2)
        assert [(time_ns(m.header.stamp), m.vector.z) for m in early[1:]] == \
            [(1 * S, 1.0), (3 * S, 2.0)], "published when it changes, stamped like it"
        late = h.collect(Vector3Stamped, HELD_SETPOINT, QOS_LATCHED)
        assert h.spin_until(lambda: len(late) == 1)
        h.spin_for(0.2)
        assert [(time_ns(m.header.stamp), m.vector.z) for m in late] == [(3 * S, 2.0)]


def first_setpoints(held: float | None, readings: int = 3) -> list[tuple[int, float]]:
    """A generator started (``initial_setpoint`` the corridor's axis) with a peer holding
    ``held`` on the latched topic (None: no peer at all; NaN: "none yet"); the set-points it
    answers ``readings`` compass readings with, (stamp [ns], set-point [rad])."""
    overrides = [Parameter("initial_setpoint", value=INITIAL)]
    with ros_harness() as h:
        peer = None
        if held is not None:
            peer = h.publisher(Vector3Stamped, HELD_SETPOINT, QOS_LATCHED)
            peer.publish(yaw_msg(7 * S, held))
        node = h.add(SaccadeGeneratorNode(context=h.context, parameter_overrides=overrides))
        if held is not None:
            assert h.spin_until(lambda: node.resume.held is not None)
        out = h.collect(Vector3Stamped, "heading_setpoint")
        compass = h.publisher(Vector3Stamped, "compass")
        h.connect(compass)
        for k in range(readings):
            compass.publish(yaw_msg(10 * S + k * 10_000_000, 2.5))
            h.spin_for(0.03)
        h.spin_until(lambda: len(out) >= 1, timeout=5.0)
        h.spin_for(0.2)
        return [(time_ns(m.header.stamp), m.vector.z) for m in out]


@pytest.mark.parametrize(("held", "expected"), [(HELD, HELD), (math.nan, INITIAL),
                                                (None, INITIAL)],
                         ids=["held", "none-yet", "no-heading-lock"])
def test_a_starting_generator_takes_the_held_set_point_if_there_is_one(held, expected) -> None:
    out = first_setpoints(held)
    assert len(out) == 3, "every reading answered"
    assert [z for _, z in out] == [expected] * 3


def test_a_held_set_point_on_its_way_is_waited_for_a_few_readings_and_seconds() -> None:
    """The heading lock matched but its latched message not (yet) there: the first
    readings go unanswered, at least WAIT_READINGS of them and WAIT_WALL seconds (a burst
    of queued readings does not end the wait), then the generator starts from its
    parameter, warning."""
    overrides = [Parameter("initial_setpoint", value=INITIAL)]
    with ros_harness() as h:
        h.publisher(Vector3Stamped, HELD_SETPOINT, QOS_LATCHED)       # never publishes
        node = h.add(SaccadeGeneratorNode(context=h.context, parameter_overrides=overrides))
        assert h.spin_until(lambda: node.resume._sub.get_publisher_count() > 0)
        out = h.collect(Vector3Stamped, "heading_setpoint")
        compass = h.publisher(Vector3Stamped, "compass")
        h.connect(compass)
        stamps = [10 * S + k * 10_000_000 for k in range(WAIT_READINGS + 40)]
        for ns in stamps[:WAIT_READINGS + 2]:               # a burst: within a few ms
            compass.publish(yaw_msg(ns, 2.5))
        h.spin_for(0.1)
        assert out == [], "a burst of readings does not end the wait"
        start = time.monotonic()
        answered_at = None
        for ns in stamps[WAIT_READINGS + 2:]:
            compass.publish(yaw_msg(ns, 2.5))
            h.spin_for(0.1)
            if out and answered_at is None:
                answered_at = time.monotonic()
        assert answered_at is not None, "the wait ends"
        assert answered_at - start >= WAIT_WALL - 0.2
        h.spin_for(0.2)
        got = [time_ns(m.header.stamp) for m in out]
        assert got == stamps[len(stamps) - len(got):], "answered from then on, in order"
        assert len(stamps) - len(got) >= WAIT_READINGS + 2
        assert all(m.vector.z == INITIAL for m in out)
