"""``heading_lock`` node: the cascade heading controller (paper section 2.3) over ROS topics.

Subscribes to ``imu`` (gyro), ``compass`` and ``heading_setpoint``; once the three readings
of one control tick (the same stamp t) are in hand, runs
:meth:`~hovercraft_autopilot.heading_lock.HeadingLock.update` once and publishes
``heading_lock/cmd``: a WrenchStamped stamped t with only ``torque.z`` = 2 K_T U_batt r u_psi
[N m] (base_link).  Each tick is computed once; readings older than the last computed tick
are ignored, and a set-point stamped like it (a tick published again) is answered with the
same command.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from sensor_msgs.msg import Imu

from hovercraft_autopilot.heading_lock import HeadingLock, HeadingLockParams
from hovercraft_autopilot.messages import read_imu, read_yaw, time_ns, wrench_msg
from hovercraft_autopilot.nodes.common import (
    QOS_DEFAULT,
    InputGuard,
    LeanNode,
    build_dataclass,
    declare,
    declare_dataclass,
    follow_clock,
    retune,
    run_node,
    watch_parameters,
)
from hovercraft_autopilot.params import ParamSpec
from hovercraft_autopilot.thrusters import ThrusterParams, to_command

CONTROL_PERIOD = ParamSpec("control period: the heading lock's sample time", "s", 1e-4, 1.0)


@dataclass(frozen=True)
class HeadingLockConfig:
    """Everything the node is configured with."""

    heading_lock: HeadingLockParams
    thrusters: ThrusterParams
    control_period: float


def _build(get: Callable[[str], Any]) -> HeadingLockConfig:
    return HeadingLockConfig(build_dataclass(HeadingLockParams, get),
                             build_dataclass(ThrusterParams, get, "thrusters."),
                             float(get("control_period")))


class HeadingLockNode(LeanNode):
    """Gyro + compass + set-point of one tick -> one yaw-torque command."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("heading_lock", **kwargs)
        declare_dataclass(self, HeadingLockParams)
        declare_dataclass(self, ThrusterParams, "thrusters.")
        declare(self, "control_period", 0.01, CONTROL_PERIOD, read_only=True)
        self.config = watch_parameters(self, _build, self._apply)
        follow_clock(self)
        self.core = HeadingLock(self.config.heading_lock)
        self.guard = InputGuard(self)
        self._inputs: dict[int, dict[str, float]] = {}
        self.last_ns: int | None = None
        self._last_msg: WrenchStamped | None = None
        self.pub = self.create_publisher(WrenchStamped, "heading_lock/cmd", QOS_DEFAULT)
        self.create_subscription(Imu, "imu", self._on_imu, QOS_DEFAULT)
        self.create_subscription(Vector3Stamped, "compass", self._on_compass, QOS_DEFAULT)
        self.create_subscription(Vector3Stamped, "heading_setpoint", self._on_setpoint,
                                 QOS_DEFAULT)

    def _apply(self, config: HeadingLockConfig) -> None:
        """New gains take effect at the next tick; the PI keeps its integral."""
        fresh = HeadingLock(config.heading_lock)
        self.core.params = fresh.params
        retune(self.core.rate_pi, fresh.rate_pi, ("gain", "tau", "lo", "hi"))
        self.config = config

    def _on_imu(self, m: Imu) -> None:
        value, reason = read_imu(m)
        if value is None:
            self.guard.drop("imu", reason)
            return
        self._store(time_ns(m.header.stamp), "yaw_rate", value)

    def _on_compass(self, m: Vector3Stamped) -> None:
        value, reason = read_yaw(m)
        if value is None:
            self.guard.drop("compass", reason)
            return
        self._store(time_ns(m.header.stamp), "heading", value)

    def _on_setpoint(self, m: Vector3Stamped) -> None:
        value, reason = read_yaw(m)
        if value is None:
            self.guard.drop("heading_setpoint", reason)
            return
        self._store(time_ns(m.header.stamp), "setpoint", value)

    def _store(self, ns: int, key: str, value: float) -> None:
        if self.last_ns is not None and ns <= self.last_ns:
            if ns == self.last_ns and key == "setpoint" and self._last_msg is not None:
                self.pub.publish(self._last_msg)     # the tick again: the same answer
            return
        row = self._inputs.setdefault(ns, {})
        row[key] = value
        if len(row) < 3:
            if len(self._inputs) > 8:
                del self._inputs[min(self._inputs)]
            return
        for old in [s for s in self._inputs if s <= ns]:
            del self._inputs[old]
        self.last_ns = ns
        c = self.config
        u_psi = self.core.update(row["setpoint"], row["heading"], row["yaw_rate"],
                                 c.control_period)
        self._last_msg = wrench_msg(ns, to_command(0.0, 0.0, u_psi, c.thrusters))
        self.pub.publish(self._last_msg)


def main(args: list[str] | None = None) -> int:
    """Console script ``heading_lock``."""
    return run_node(HeadingLockNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
