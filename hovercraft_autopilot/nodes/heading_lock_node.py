"""``heading_lock`` node: the cascade heading controller (paper section 2.3) over ROS topics.

Subscribes to ``imu`` (gyro), ``compass`` and ``heading_setpoint``.  A control tick is the
stamp t of a compass reading; the saccade generator stamps its set-point like the compass
reading it answers.  Once the compass reading and the set-point of t are in hand, the gyro
reading nearest to t is paired with them: the one stamped t exactly (the simulator stamps
its sensors alike), or else the nearest of the newest one stamped before t and the first
one stamped after t (so the node waits for that one), provided it lies within
``sensor_tolerance`` of t; otherwise the tick is skipped with a throttled warning naming
both stamps (no command: the arbiter's watchdog then commands zero thrust).  It runs
:meth:`~hovercraft_autopilot.heading_lock.HeadingLock.update` once and publishes
``heading_lock/cmd``: a WrenchStamped stamped t with only ``torque.z`` = 2 K_T U_batt r u_psi
[N m] (base_link).  Each tick is computed once; readings older than the last computed tick
are ignored, and a set-point stamped like it (a tick published again) is answered with the
same command.  It publishes the set-point it holds on ``heading_lock/setpoint`` (latched,
when it changes): what a restarted saccade generator resumes from
(:mod:`~hovercraft_autopilot.nodes.resume`).

Diagnostics (``/diagnostics``, 1 Hz): ``heading_lock: inputs`` counts the readings dropped
per input (``dropped_imu``, ``dropped_compass``, ``dropped_setpoint``: not finite, or
older than the last) and the ticks skipped for want of a gyro reading (``unpaired``); its
message names each input silent now (``imu``, ``compass``: no reading for longer than
:data:`SILENT_PERIODS` control periods of the node's clock after one came), since the
last reading's stamp; WARN after a drop or a skipped tick in the last second or while an
input is silent.  A silent compass leaves the tick without its clock: no command comes, and
the arbiter's watchdog zeroes the thrust (``thrust_arbiter: watchdog``).

With ``fused_heading`` (beyond the paper; off by default) the node is also the graph's
heading fusion, in the batch autopilot's order (:func:`~hovercraft_autopilot.autopilot.
autopilot_tick`, step 0): once the compass reading of t and its gyro pairing are known, it
steps the gyro-bias observer once (:meth:`~hovercraft_autopilot.heading_lock.HeadingLock.
fuse`) and publishes the fused heading psi_hat on ``heading_lock/heading`` (Vector3Stamped
stamped t, ``vector.z`` [rad], as the compass), which the saccade generator and the
intersaccadic node read in place of the compass; the saccade generator answers it with the
set-point of t, and the tick's command is computed from that set-point, psi_hat and the
fused rate (the gyro less the bias estimate).  A compass reading stamped like the last one
fused (the tick published again) is answered with the same fused heading.  A tick without
its gyro pairing is neither fused nor commanded: the saccade generator, which ticks on the
fused heading, then skips it too, as on a silent compass.  The publisher exists in either
mode (the graph's endpoints do not depend on the switch); without ``fused_heading`` it
publishes nothing.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from sensor_msgs.msg import Imu

from hovercraft_autopilot.conventions import (
    COMPASS,
    FUSED_HEADING,
    HEADING_LOCK_CMD,
    HEADING_SETPOINT,
    IMU,
)
from hovercraft_autopilot.heading_lock import HeadingLock, HeadingLockParams
from hovercraft_autopilot.messages import read_imu, read_yaw, time_ns, wrench_msg, yaw_msg
from hovercraft_autopilot.nodes.clock import follow_clock
from hovercraft_autopilot.nodes.diagnostics import OK, WARN, Counter, DiagnosticsPublisher
from hovercraft_autopilot.nodes.inputs import InputGuard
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
from hovercraft_autopilot.nodes.resume import HeldSetpoint
from hovercraft_autopilot.params import check_value
from hovercraft_autopilot.schemas import SENSOR_TOLERANCE
from hovercraft_autopilot.schemas import heading_lock as declarations
from hovercraft_autopilot.thrusters import ThrusterParams, to_command
from hovercraft_autopilot.timing import ns_to_seconds

#: gyro readings kept for pairing (0.16 s at 200 Hz)
GYRO_DEPTH = 32
#: an input with no reading for longer than this many control periods is silent
SILENT_PERIODS = 10


@dataclass(frozen=True)
class HeadingLockConfig:
    """Everything the node is configured with."""

    heading_lock: HeadingLockParams
    thrusters: ThrusterParams
    control_period: float
    sensor_tolerance: float


def _build(get: Callable[[str], Any]) -> HeadingLockConfig:
    check_value("heading_lock", "sensor_tolerance", get("sensor_tolerance"), SENSOR_TOLERANCE)
    return HeadingLockConfig(build_dataclass(HeadingLockParams, get),
                             build_dataclass(ThrusterParams, get, "thrusters."),
                             float(get("control_period")), float(get("sensor_tolerance")))


def nearest(gyro: Sequence[tuple[int, float]],
            t_ns: int) -> tuple[tuple[int, float] | None, bool]:
    """The gyro reading (stamp [ns], yaw rate) nearest to ``t_ns`` among readings in stamp
    order: the one stamped ``t_ns``, else the nearer of the newest before and the first
    after it (the earlier one on a tie); and whether that is final (a reading at or after
    ``t_ns`` has come).  Not final: the newest before (or None)."""
    before = None
    for reading in gyro:
        if reading[0] == t_ns:
            return reading, True
        if reading[0] > t_ns:
            if before is None or reading[0] - t_ns < t_ns - before[0]:
                return reading, True
            return before, True
        before = reading
    return before, False


def warm_kernels(config: HeadingLockConfig) -> None:
    """Compile, or load from the cache, the kernels of a tick, on a throwaway core."""
    core = HeadingLock(config.heading_lock)
    u_psi = 0.0
    for heading in (0.0, 0.5):
        core.fuse(heading, 0.2, config.control_period)          # fused_heading's
        u_psi = core.update(0.1, heading, 0.2, config.control_period)
    to_command(0.0, 0.0, u_psi, config.thrusters)


class HeadingLockNode(LeanNode):
    """Gyro + compass + set-point of one tick -> one yaw-torque command."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("heading_lock", **kwargs)
        declare_all(self, declarations())
        self.config = watch_parameters(self, _build, self._apply)
        follow_clock(self)
        warm_kernels(self.config)
        self.core = HeadingLock(self.config.heading_lock)
        self.guard = InputGuard(self)
        self._inputs: dict[int, dict[str, float]] = {}     # tick -> compass, set-point
        self._gyro: deque[tuple[int, float]] = deque(maxlen=GYRO_DEPTH)
        self.last_ns: int | None = None
        self._last_msg: WrenchStamped | None = None
        #: fused_heading: the stamp [ns] and message of the last fused heading published
        self.fused_ns: int | None = None
        self._last_fused: Vector3Stamped | None = None
        self.unpaired = 0          #: ticks skipped for want of a gyro reading near enough
        #: stamp [ns] of the newest valid reading of each watched input
        self.last_reading: dict[str, int] = {}
        self.inputs = Counter("inputs", {"dropped_imu": 0, "dropped_compass": 0,
                                         "dropped_setpoint": 0, "unpaired": 0},
                              level=self._level, message=self._message)
        self.pub = self.create_publisher(WrenchStamped, HEADING_LOCK_CMD, QOS_DEFAULT)
        self.pub_fused = self.create_publisher(Vector3Stamped, FUSED_HEADING, QOS_DEFAULT)
        #: the set-point it holds, latched, for a restarted saccade generator
        self.held = HeldSetpoint(self)
        self.create_sensor_subscription(Imu, IMU, self._on_imu)
        self.create_sensor_subscription(Vector3Stamped, COMPASS, self._on_compass)
        self.create_subscription(Vector3Stamped, HEADING_SETPOINT, self._on_setpoint,
                                 QOS_DEFAULT)
        self.diagnostics = DiagnosticsPublisher(self, [self.inputs])
        self.ready_pub = announce_ready(self)

    def silent_now(self) -> dict[str, float]:
        """{input: stamp [s] of its last reading} of the watched inputs silent now: one
        came, and none for longer than :data:`SILENT_PERIODS` control periods."""
        now = self.get_clock().now().nanoseconds
        limit = round(SILENT_PERIODS * self.config.control_period * 1e9)
        return {name: ns_to_seconds(ns) for name, ns in self.last_reading.items()
                if now - ns > limit}

    def _level(self, window: dict[str, int]) -> int:
        return WARN if any(window.values()) or self.silent_now() else OK

    def _message(self, window: dict[str, int]) -> str:
        counts = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in window.items() if v)
        silent = "; ".join(f"{name} silent since {t:.3f} s"
                           for name, t in self.silent_now().items())
        return "; ".join(part for part in (counts, silent) if part) or "ok"

    def _drop(self, topic: str, key: str, reason: str) -> None:
        self.inputs.add(f"dropped_{key}")
        self.guard.drop(topic, reason)

    def _apply(self, config: HeadingLockConfig) -> None:
        """New gains take effect at the next tick; the PI keeps its integral."""
        fresh = HeadingLock(config.heading_lock)
        self.core.params = fresh.params
        retune(self.core.rate_pi, fresh.rate_pi, ("gain", "tau", "lo", "hi"))
        self.config = config

    def _on_imu(self, m: Imu) -> None:
        value, reason = read_imu(m)
        if value is None:
            self._drop(IMU, "imu", reason)
            return
        ns = time_ns(m.header.stamp)
        if self._gyro and ns == self._gyro[-1][0]:
            return          # the tick published again (lockstep's tick 0): already held
        if self._gyro and ns < self._gyro[-1][0]:
            self._drop(IMU, "imu", f"stamp {ns_to_seconds(ns)!r} s is older than the last "
                       "reading")
            return
        self.last_reading["imu"] = ns
        self._gyro.append((ns, value))
        self._run_ready()

    def _on_compass(self, m: Vector3Stamped) -> None:
        value, reason = read_yaw(m)
        if value is None:
            self._drop(COMPASS, "compass", reason)
            return
        ns = time_ns(m.header.stamp)
        self.last_reading["compass"] = max(ns, self.last_reading.get("compass", ns))
        self._store(ns, "heading", value)

    def _on_setpoint(self, m: Vector3Stamped) -> None:
        value, reason = read_yaw(m)
        if value is None:
            self._drop(HEADING_SETPOINT, "setpoint", reason)
            return
        ns = time_ns(m.header.stamp)
        self.held.hold(ns, value)
        self._store(ns, "setpoint", value)

    def _store(self, ns: int, key: str, value: float) -> None:
        if key == "heading" and self.fused_ns is not None and ns <= self.fused_ns:
            if ns == self.fused_ns and self._last_fused is not None:
                self.pub_fused.publish(self._last_fused)   # the tick again: the same heading
            return
        if self.last_ns is not None and ns <= self.last_ns:
            if ns == self.last_ns and key == "setpoint" and self._last_msg is not None:
                self.pub.publish(self._last_msg)     # the tick again: the same answer
            return
        self._inputs.setdefault(ns, {})[key] = value
        if len(self._inputs) > 8:
            del self._inputs[min(self._inputs)]
        self._run_ready()

    def _run_ready(self) -> None:
        """Compute the ticks whose compass reading, set-point and gyro pairing are known, in
        stamp order (``fused_heading``: first fuse those whose compass reading and gyro
        pairing are known, in stamp order)."""
        if self.config.heading_lock.fused_heading:
            self._fuse_ready()
            for ns in sorted(ns for ns, row in self._inputs.items()
                             if "fused" in row and "setpoint" in row):
                row = self._inputs.pop(ns)
                self._compute(ns, row["setpoint"], *row["fused"])
            return
        complete = [ns for ns, row in self._inputs.items() if len(row) == 2]
        for ns in sorted(complete):
            gyro = self._pair(ns, max(complete))
            if gyro is None:
                return
            row = self._inputs.pop(ns)
            if gyro:
                self._compute(ns, row["setpoint"], row["heading"], gyro[1])

    def _fuse_ready(self) -> None:
        """Fuse, in stamp order, each tick whose compass reading and gyro pairing are known,
        and publish its fused heading (a tick without its pairing is dropped)."""
        waiting = [ns for ns, row in self._inputs.items()
                   if "heading" in row and "fused" not in row]
        for ns in sorted(waiting):
            gyro = self._pair(ns, max(waiting))
            if gyro is None:
                return
            if not gyro:
                del self._inputs[ns]
                continue
            row = self._inputs[ns]
            row["fused"] = self.core.fuse(row["heading"], gyro[1], self.config.control_period)
            self.fused_ns = ns
            self._last_fused = yaw_msg(ns, row["fused"][0])
            self.pub_fused.publish(self._last_fused)

    def _pair(self, ns: int, newest_ns: int) -> tuple[int, float] | tuple[()] | None:
        """The gyro reading paired with the compass reading stamped ``ns`` [ns]; None: not
        known yet (the first reading after it is still due, and no compass reading stamped
        more than the tolerance later, ``newest_ns``, says it is lost); ``()``: none within
        the tolerance (counted and warned: no command for this tick)."""
        tolerance_ns = round(self.config.sensor_tolerance * 1e9)
        gyro, final = nearest(self._gyro, ns)
        if not final and newest_ns - ns <= tolerance_ns:
            return None                     # the first reading after the tick is still due
        # Not final but a compass reading stamped more than the tolerance later is in:
        # a gyro reading that has not come by now is lost or silent.
        if gyro is None or abs(gyro[0] - ns) > tolerance_ns:
            self.unpaired += 1
            self.inputs.add("unpaired")
            near = "none" if gyro is None else f"{ns_to_seconds(gyro[0])!r} s"
            self.guard.warn("unpaired", f"no imu reading within {self.config.sensor_tolerance}"
                            f" s of the compass reading stamped {ns_to_seconds(ns)!r} s "
                            f"(nearest: {near}): no command for this tick")
            return ()
        return gyro

    def _compute(self, ns: int, setpoint: float, heading: float, yaw_rate: float) -> None:
        for old in [s for s in self._inputs if s <= ns]:
            del self._inputs[old]
        self.last_ns = ns
        c = self.config
        u_psi = self.core.update(setpoint, heading, yaw_rate, c.control_period)
        self._last_msg = wrench_msg(ns, to_command(0.0, 0.0, u_psi, c.thrusters))
        self.pub.publish(self._last_msg)


def main(args: list[str] | None = None) -> int:
    """Console script ``heading_lock``."""
    return run_node(HeadingLockNode, args, name="heading_lock")


if __name__ == "__main__":
    raise SystemExit(main())
