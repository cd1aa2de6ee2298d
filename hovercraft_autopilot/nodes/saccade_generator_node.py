"""``saccade_generator`` node: the saccadic system (paper section 3.2) over ROS topics.

Owns the heading set-point.  On each ``compass`` reading stamped t:

1. the newest complete optic-flow set (``eye/*``, 8 facets, one stamp) stamped strictly
   before t that has not been used yet goes to
   :meth:`~hovercraft_autopilot.saccade.SaccadeGenerator.on_optic_flow` (a saccade may fire);
2. the heading error at t gives the saccade lock (|psi_set - psi| > 2 deg);
3. publishes ``saccade/active`` (Bool) and then ``heading_setpoint`` (Vector3Stamped, stamped
   t, ``vector.z`` [rad]).

The generator's start time (the ISI timer of the start-up) is the stamp of the first
compass reading it answers, and its first set-point the one the heading lock holds
(``heading_lock/setpoint``, latched) if it holds one (the generator was restarted
mid-flight), else ``initial_setpoint`` (:mod:`~hovercraft_autopilot.nodes.resume`).

With ``fused_heading`` (heading_lock.fused_heading's value: beyond the paper, off by
default) the heading it reads and ticks on is the heading lock's fused heading
(``heading_lock/heading``, stamped like the compass reading it fuses) in place of the
compass, as the batch autopilot's saccade generator reads the observer's heading: every
"compass reading" below is then a fused heading, and a raw compass reading is not used.  A
silent fused heading is a silent compass: no tick, no set-point.  A fused heading that
comes while ``fused_heading`` is false (the heading lock fuses, this node was not told) is
not used either, with a throttled warning naming the switch.

An optic-flow set that arrives after a compass reading stamped later than
the set has been handled is late: it is still used, at the next reading, with a warning
(a lockstep run then differs from the batch runner).  A compass reading stamped like the
last one (a simulator publishing a tick again) is answered with the same two messages.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import Vector3Stamped
from std_msgs.msg import Bool

from hovercraft_autopilot.conventions import HEADING_SETPOINT, SACCADE_ACTIVE
from hovercraft_autopilot.messages import (
    bool_msg,
    read_yaw,
    stamp_seconds,
    time_ns,
    yaw_msg,
)
from hovercraft_autopilot.nodes.clock import follow_clock
from hovercraft_autopilot.nodes.inputs import HeadingSource, InputGuard, OpticFlowInput
from hovercraft_autopilot.nodes.lean_node import LeanNode
from hovercraft_autopilot.nodes.parameters import build_dataclass, declare_all, watch_parameters
from hovercraft_autopilot.nodes.process import run_node
from hovercraft_autopilot.nodes.qos import QOS_DEFAULT
from hovercraft_autopilot.nodes.readiness import announce_ready
from hovercraft_autopilot.nodes.resume import SetpointResume
from hovercraft_autopilot.params import check_value
from hovercraft_autopilot.saccade import SaccadeGenerator, SaccadeParams
from hovercraft_autopilot.schemas import INITIAL_SETPOINT
from hovercraft_autopilot.schemas import saccade_generator as declarations
from hovercraft_autopilot.timing import StampedBuffer, flow_is_fresh, ns_to_seconds


@dataclass(frozen=True)
class SaccadeConfig:
    """Everything the node is configured with."""

    saccade: SaccadeParams
    initial_setpoint: float
    fused_heading: bool = False     #: read heading_lock/heading in place of the compass


def _build(get: Callable[[str], Any]) -> SaccadeConfig:
    setpoint = get("initial_setpoint")
    check_value("saccade_generator", "initial_setpoint", setpoint, INITIAL_SETPOINT)
    return SaccadeConfig(build_dataclass(SaccadeParams, get), float(setpoint),
                         bool(get("fused_heading")))


def warm_kernels(config: SaccadeConfig) -> None:
    """Compile, or load from the cache, the kernels of a reading, on a throwaway core and
    buffer (a flow strong enough to fire a saccade, then a weak one)."""
    core = SaccadeGenerator(config.initial_setpoint, config.saccade, 0.0)
    flows: StampedBuffer[tuple[float, ...]] = StampedBuffer()
    used = -math.inf
    for t, of in ((0.0, (20.0,) * 8), (1.0, (0.1,) * 8)):
        flows.push(t, of)
        newest = flows.before(t + 0.01)
        if newest is not None and flow_is_fresh(newest[0], used, t + 0.01):
            used = newest[0]
            core.on_optic_flow(newest[0], newest[1])
        core.on_heading(config.initial_setpoint)


class SaccadeGeneratorNode(LeanNode):
    """Optic flow + compass -> saccade lock and heading set-point, one per compass reading."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("saccade_generator", **kwargs)
        declare_all(self, declarations())
        self.config = watch_parameters(self, _build, self._apply)
        follow_clock(self)
        warm_kernels(self.config)
        self.core: SaccadeGenerator | None = None
        self.guard = InputGuard(self)
        self._of: StampedBuffer[tuple[float, ...]] = StampedBuffer()
        self._of_used = -math.inf
        self.last_ns: int | None = None
        self._last_out: tuple[tuple[Any, Any], ...] = ()
        self.pub_active = self.create_publisher(Bool, SACCADE_ACTIVE, QOS_DEFAULT)
        self.pub_setpoint = self.create_publisher(Vector3Stamped, HEADING_SETPOINT,
                                                  QOS_DEFAULT)
        self.eye = OpticFlowInput(self, self.guard, self._on_optic_flow)
        # before the compass: the executor serves subscriptions in creation order, so the
        # heading lock's latched set-point is taken before a reading that came with it
        self.resume = SetpointResume(self)
        self.heading = HeadingSource(self, self.config.fused_heading, self.guard,
                                     self._on_compass)
        self.ready_pub = announce_ready(self)

    def _apply(self, config: SaccadeConfig) -> None:
        """New thresholds take effect at the next reading."""
        self.config = config
        if self.core is not None:
            self.core.params = config.saccade

    def _on_optic_flow(self, ns: int, of: tuple[float, ...]) -> None:
        if self.last_ns is not None and ns < self.last_ns:
            self.guard.warn("late_optic_flow",
                            f"optic-flow set stamped {ns_to_seconds(ns)!r} s arrived after the "
                            f"compass reading stamped {ns_to_seconds(self.last_ns)!r} s")
        self._of.push(ns_to_seconds(ns), of)

    def _on_compass(self, m: Vector3Stamped) -> None:
        heading, reason = read_yaw(m)
        if heading is None:
            self.guard.drop(self.heading.topic, reason)
            return
        ns = time_ns(m.header.stamp)
        if ns == self.last_ns:          # the same reading again: answer as before
            for pub, msg in self._last_out:
                pub.publish(msg)
            return
        if self.last_ns is not None and ns < self.last_ns:
            self.guard.drop(self.heading.topic, f"stamp {stamp_seconds(m.header.stamp)!r} s "
                            "is not newer than the last reading")
            return
        t = stamp_seconds(m.header.stamp)
        if self.core is None:
            start = self.resume.start_setpoint(self.config.initial_setpoint)
            if start is None:       # the heading lock's set-point is on its way
                return
            self.core = SaccadeGenerator(start, self.config.saccade, t)
        self.last_ns = ns
        newest = self._of.before(t)
        if newest is not None and flow_is_fresh(newest[0], self._of_used, t):
            self._of_used = newest[0]
            event = self.core.on_optic_flow(newest[0], newest[1])
            if event is not None:
                self.get_logger().info(
                    f"saccade at {event.t:.3f} s: {math.degrees(event.amplitude):+.1f} deg "
                    f"(incidence {math.degrees(event.incidence):+.1f} deg), set-point "
                    f"{math.degrees(event.setpoint_after):.1f} deg")
        lock = self.core.on_heading(heading)
        self._last_out = ((self.pub_active, bool_msg(lock)),
                          (self.pub_setpoint, yaw_msg(ns, self.core.setpoint)))
        for pub, msg in self._last_out:
            pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Console script ``saccade_generator``."""
    return run_node(SaccadeGeneratorNode, args, name="saccade_generator")


if __name__ == "__main__":
    raise SystemExit(main())
