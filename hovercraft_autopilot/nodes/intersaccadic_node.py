"""``intersaccadic`` node: the dual optic-flow regulator (paper section 3.1) over ROS topics.

On each complete optic-flow set (``eye/*``: the 8 facets with one stamp t), once the
``heading_setpoint`` and ``compass`` topics have delivered a reading stamped t or later (so
that the newest reading before t is known for sure):

* the layer is inhibited while the saccadic system turns the craft: |psi_set - psi| > 2 deg,
  from the ``heading_setpoint`` and ``compass`` readings stamped strictly before t (the
  newest of each), or when either is still unknown;
* a frozen set (``eye_check.stuck_refreshes``, :mod:`hovercraft_autopilot.eye_check`; off
  by default) is not taken: no command, and the arbiter's intersaccadic input lapses;
* :meth:`~hovercraft_autopilot.intersaccadic.DualOFRegulator.update` gives u_f and u_s;
* publishes ``intersaccadic/cmd``: a WrenchStamped stamped t with ``force.x`` = 2 K_T U_batt
  u_f and ``force.y`` = K_T U_batt u_s [N] (base_link).

With ``fused_heading`` (heading_lock.fused_heading's value: beyond the paper, off by
default) the heading of the inhibition is the heading lock's fused heading
(``heading_lock/heading``) in place of the compass, as the batch autopilot's inhibition
reads the observer's heading: "compass" above and below then means the fused heading, and
a raw compass reading is not used.  A silent fused heading is a silent compass: the set
waits, and the layer is inhibited while no heading is known.

A set-point or compass reading that arrives after an optic-flow set stamped later than it
has been handled is late: a warning says so (a lockstep run then differs from the batch
runner).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import Vector3Stamped, WrenchStamped

from hovercraft_autopilot.conventions import HEADING_SETPOINT, INTERSACCADIC_CMD
from hovercraft_autopilot.eye_check import EyeCheck, EyeCheckParams
from hovercraft_autopilot.intersaccadic import DualOFRegulator, IntersaccadicParams
from hovercraft_autopilot.messages import read_yaw, time_ns, wrench_msg
from hovercraft_autopilot.nodes.clock import follow_clock
from hovercraft_autopilot.nodes.inputs import HeadingSource, InputGuard, OpticFlowInput
from hovercraft_autopilot.nodes.lean_node import LeanNode
from hovercraft_autopilot.nodes.parameters import (
    build_dataclass,
    declare_all,
    retune,
    watch_parameters,
)
from hovercraft_autopilot.nodes.process import run_node
from hovercraft_autopilot.nodes.qos import QOS_DEFAULT
from hovercraft_autopilot.nodes.readiness import announce_ready
from hovercraft_autopilot.params import check_value
from hovercraft_autopilot.saccade import SaccadeParams
from hovercraft_autopilot.schemas import EYE_RATE_SPEC
from hovercraft_autopilot.schemas import intersaccadic as declarations
from hovercraft_autopilot.thrusters import ThrusterParams, to_command
from hovercraft_autopilot.timing import StampedBuffer, eye_period, inhibition, ns_to_seconds


@dataclass(frozen=True)
class IntersaccadicConfig:
    """Everything the node is configured with."""

    intersaccadic: IntersaccadicParams
    thrusters: ThrusterParams
    inhibit_error: float    #: saccade_end_error [rad], the saccade generator's
    of_period: float        #: [s] the eye's refresh period (1 / eye_rate)
    eye_check: EyeCheckParams   #: the frozen-eye detector
    fused_heading: bool = False     #: read heading_lock/heading in place of the compass


def _build(get: Callable[[str], Any]) -> IntersaccadicConfig:
    end_error = SaccadeParams(saccade_end_error=get("saccade_end_error"))
    check_value("intersaccadic", "eye_rate", get("eye_rate"), EYE_RATE_SPEC)
    return IntersaccadicConfig(build_dataclass(IntersaccadicParams, get),
                               build_dataclass(ThrusterParams, get, "thrusters."),
                               end_error.saccade_end_error, eye_period(get("eye_rate")),
                               build_dataclass(EyeCheckParams, get, "eye_check."),
                               bool(get("fused_heading")))


#: values kept by the node's set-point and heading buffers: deep enough for the readings
#: that come while a set is completed and held (a buffer's depth is part of its record's
#: type, so the warm-up's buffers have it too)
BUFFER_DEPTH = 64


def warm_kernels(config: IntersaccadicConfig) -> None:
    """Compile, or load from the cache, the kernels of a set, on a throwaway core and
    buffer (of the node's depth: another depth is another record type, compiled apart)."""
    core = DualOFRegulator(config.intersaccadic, config.of_period)
    buffer: StampedBuffer[float] = StampedBuffer(BUFFER_DEPTH)
    for t in (0.0, 0.1):
        buffer.push(t, 0.1)
    buffer.latest()
    before = buffer.before(0.1)
    out = None
    for t, clamp in ((0.0, bool(inhibition(False, 0.0, 0.0, config.inhibit_error))),
                     (0.1, bool(inhibition(True, before[1] if before else 0.0, 0.5,
                                           config.inhibit_error))),
                     (0.2, False)):
        out = core.update(t, (1.0,) * 8, clamp)
    to_command(out.u_f, out.u_s, 0.0, config.thrusters)
    EyeCheck(config.eye_check).is_frozen((1.0,) * 8)      # the frozen-eye detector's


class IntersaccadicNode(LeanNode):
    """Optic-flow set -> surge and sway forces, clamped to zero during saccades."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("intersaccadic", **kwargs)
        declare_all(self, declarations())
        self.config = watch_parameters(self, _build, self._apply)
        follow_clock(self)
        warm_kernels(self.config)
        self.core = DualOFRegulator(self.config.intersaccadic, self.config.of_period)
        self.guard = InputGuard(self)
        self.eye_check = EyeCheck(self.config.eye_check)
        self._setpoints: StampedBuffer[float] = StampedBuffer(BUFFER_DEPTH)
        self._headings: StampedBuffer[float] = StampedBuffer(BUFFER_DEPTH)
        self._pending: tuple[int, tuple[float, ...]] | None = None
        self._processed_ns: int | None = None
        self.pub = self.create_publisher(WrenchStamped, INTERSACCADIC_CMD, QOS_DEFAULT)
        self.create_subscription(Vector3Stamped, HEADING_SETPOINT, self._on_setpoint,
                                 QOS_DEFAULT)
        self.heading = HeadingSource(self, self.config.fused_heading, self.guard,
                                     self._on_compass)
        self._last_msg: WrenchStamped | None = None
        self.eye = OpticFlowInput(self, self.guard, self._on_optic_flow, self._on_replay)
        self.ready_pub = announce_ready(self)

    def _apply(self, config: IntersaccadicConfig) -> None:
        """New gains take effect at the next set; the regulators keep their states."""
        fresh = DualOFRegulator(config.intersaccadic, config.of_period)
        self.core.params = fresh.params
        retune(self.core.forward, fresh.forward, ("gain", "tau", "lo", "hi"))
        retune(self.core.side, fresh.side, ("gain", "a", "T"))
        self.eye_check.params = config.eye_check
        self.config = config

    def _on_setpoint(self, m: Vector3Stamped) -> None:
        self._store(HEADING_SETPOINT, self._setpoints, m)

    def _on_compass(self, m: Vector3Stamped) -> None:
        self._store(self.heading.topic, self._headings, m)

    def _store(self, topic: str, buffer: StampedBuffer[float], m: Vector3Stamped) -> None:
        value, reason = read_yaw(m)
        if value is None:
            self.guard.drop(topic, reason)
            return
        ns = time_ns(m.header.stamp)
        used = self._processed_ns
        if used is not None and ns < used:
            self.guard.warn(f"late_{topic}",
                            f"{topic} stamped {ns_to_seconds(ns)!r} s arrived after the "
                            f"optic-flow set stamped {ns_to_seconds(used)!r} s")
        if not buffer.push(ns_to_seconds(ns), value):
            self.guard.drop(topic, f"stamp {ns_to_seconds(ns)!r} s is older than the last one")
        self._try_pending()

    def _on_optic_flow(self, ns: int, of: tuple[float, ...]) -> None:
        """A complete set: held until both the set-point and the compass have delivered a
        reading stamped at or after it, so that "the newest before" is final (each topic
        arrives in order).  A newer set arriving first releases the held one as it is."""
        if self._pending is not None:
            self._process(*self._pending)
        self._pending = (ns, of)
        self._try_pending()

    def _try_pending(self) -> None:
        if self._pending is None:
            return
        t = ns_to_seconds(self._pending[0])
        newest = (self._setpoints.latest(), self._headings.latest())
        if all(n is not None and n[0] >= t for n in newest):
            self._process(*self._pending)

    def _process(self, ns: int, of: tuple[float, ...]) -> None:
        self._pending = None
        self._processed_ns = ns
        if self.eye_check.is_frozen(of):
            self.guard.warn("frozen_eye", f"optic-flow set stamped {ns_to_seconds(ns)!r} s is "
                            "frozen (a facet repeats its reading): not taken "
                            f"({self.eye_check.frozen} so far)")
            return
        t = ns_to_seconds(ns)
        sp = self._setpoints.before(t)
        hd = self._headings.before(t)
        clamp = bool(inhibition(sp is not None and hd is not None,
                                0.0 if sp is None else float(sp[1]),
                                0.0 if hd is None else float(hd[1]), self.config.inhibit_error))
        out = self.core.update(t, of, clamp)
        self._last_msg = wrench_msg(ns, to_command(out.u_f, out.u_s, 0.0, self.config.thrusters))
        self.pub.publish(self._last_msg)

    def _on_replay(self, ns: int) -> None:
        """The last set again (a tick published again): the same command."""
        if self._last_msg is not None and time_ns(self._last_msg.header.stamp) == ns:
            self.pub.publish(self._last_msg)


def main(args: list[str] | None = None) -> int:
    """Console script ``intersaccadic``."""
    return run_node(IntersaccadicNode, args, name="intersaccadic")


if __name__ == "__main__":
    raise SystemExit(main())
