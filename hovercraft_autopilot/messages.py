"""Conversions between plain values and the standard ROS 2 messages of msg_conventions.md.

Used at the edges only: by the nodes, by the batch runner when it writes a bag, and by the
bag tools.  Builders take SI values and integer nanosecond stamps; readers validate what
arrives (NaN, infinities, out-of-band values) and return ``None`` with a reason instead of
a bad value, so that nothing invalid reaches a core.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import BatteryState, Imu, Range
from std_msgs.msg import Bool, Float64, String

from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.thrusters import Command
from hovercraft_autopilot.timing import NS_PER_S, stamp_to_seconds

BASE_FRAME = "base_link"
WORLD_FRAME = "world"


def facet_frame(name: str) -> str:
    """Frame id of a facet, e.g. ``facet_left_30``."""
    return f"facet_{name}"


def to_time(ns: int) -> Time:
    """Integer nanoseconds to builtin_interfaces/Time."""
    sec, nsec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nsec)


def time_ns(stamp: Time) -> int:
    """builtin_interfaces/Time to integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def stamp_seconds(stamp: Time) -> float:
    """builtin_interfaces/Time to seconds, the one conversion used everywhere."""
    return stamp_to_seconds(stamp.sec, stamp.nanosec)


def clock_msg(ns: int) -> Clock:
    """/clock message."""
    return Clock(clock=to_time(ns))


def range_msg(ns: int, facet: int, value: float, delta_phi: float, lo: float, hi: float,
              variance: float) -> Range:
    """One LMS reading as sensor_msgs/Range (see msg_conventions.md)."""
    m = Range()
    m.header.stamp = to_time(ns)
    m.header.frame_id = facet_frame(FACET_NAMES[facet])
    m.radiation_type = Range.INFRARED
    m.field_of_view = float(delta_phi)
    m.min_range = float(lo)
    m.max_range = float(hi)
    m.range = float(value)
    m.variance = float(variance)
    return m


def imu_msg(ns: int, yaw_rate: float, variance: float = 0.0) -> Imu:
    """The rate gyro as sensor_msgs/Imu: only angular_velocity.z is provided."""
    m = Imu()
    m.header.stamp = to_time(ns)
    m.header.frame_id = BASE_FRAME
    m.orientation_covariance[0] = -1.0
    m.linear_acceleration_covariance[0] = -1.0
    m.angular_velocity.z = float(yaw_rate)
    for i in (0, 4, 8):
        m.angular_velocity_covariance[i] = float(variance)
    return m


def battery_msg(ns: int, voltage: float) -> BatteryState:
    """The battery's voltage [V] as sensor_msgs/BatteryState, as a small craft's ADC on its
    2S LiPo reads it: ``voltage`` only, every unmeasured quantity NaN (as the message
    defines it), ``present`` true, technology LiPo; frame ``base_link``."""
    m = BatteryState()
    m.header.stamp = to_time(ns)
    m.header.frame_id = BASE_FRAME
    m.voltage = float(voltage)
    nan = math.nan
    m.temperature = m.current = m.charge = m.capacity = m.design_capacity = nan
    m.percentage = nan
    m.power_supply_status = BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
    m.power_supply_health = BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN
    m.power_supply_technology = BatteryState.POWER_SUPPLY_TECHNOLOGY_LIPO
    m.present = True
    return m


def yaw_msg(ns: int, yaw: float, frame: str = WORLD_FRAME) -> Vector3Stamped:
    """A heading (compass reading or set-point) [rad] as Vector3Stamped (vector.z)."""
    m = Vector3Stamped()
    m.header.stamp = to_time(ns)
    m.header.frame_id = frame
    m.vector.z = float(yaw)
    return m


def wrench_msg(ns: int, cmd: Command) -> WrenchStamped:
    """A thrust command [N, N m] in base_link."""
    m = WrenchStamped()
    m.header.stamp = to_time(ns)
    m.header.frame_id = BASE_FRAME
    m.wrench.force.x = float(cmd.fx)
    m.wrench.force.y = float(cmd.fy)
    m.wrench.torque.z = float(cmd.tz)
    return m


def odom_msg(ns: int, x: float, y: float, psi: float, v_f: float, v_s: float,
             r: float) -> Odometry:
    """Ground truth: pose in world, twist in base_link."""
    m = Odometry()
    m.header.stamp = to_time(ns)
    m.header.frame_id = WORLD_FRAME
    m.child_frame_id = BASE_FRAME
    m.pose.pose.position.x = float(x)
    m.pose.pose.position.y = float(y)
    m.pose.pose.orientation.z = math.sin(0.5 * psi)
    m.pose.pose.orientation.w = math.cos(0.5 * psi)
    m.twist.twist.linear.x = float(v_f)
    m.twist.twist.linear.y = float(v_s)
    m.twist.twist.angular.z = float(r)
    return m


def bool_msg(value: bool) -> Bool:
    """std_msgs/Bool."""
    return Bool(data=bool(value))


def float_msg(value: float) -> Float64:
    """std_msgs/Float64."""
    return Float64(data=float(value))


def string_msg(text: str) -> String:
    """std_msgs/String."""
    return String(data=text)


def odom_yaw(m: Odometry) -> float:
    """Yaw [rad] of an Odometry's orientation (planar quaternion)."""
    q = m.pose.pose.orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


# --- readers: validate at the edge -------------------------------------------------------

def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def read_range(m: Range) -> tuple[float | None, str]:
    """The OF value [rad/s] of a Range, or (None, reason) when invalid."""
    v = m.range
    if not _finite(v, m.max_range):
        return None, f"range {v!r} is not finite"
    if v < 0.0:
        return None, f"range {v!r} is negative"
    if m.max_range > 0.0 and v > m.max_range * (1.0 + 1e-6):
        return None, f"range {v!r} above max_range {m.max_range!r}"
    return float(v), ""


def read_imu(m: Imu) -> tuple[float | None, str]:
    """Yaw rate [rad/s] of an Imu, or (None, reason)."""
    v = m.angular_velocity.z
    if not _finite(v):
        return None, f"angular_velocity.z {v!r} is not finite"
    if abs(v) > 100.0:
        return None, f"angular_velocity.z {v!r} rad/s is out of band (|v| > 100)"
    return float(v), ""


def read_yaw(m: Vector3Stamped) -> tuple[float | None, str]:
    """Heading [rad] of a Vector3Stamped (vector.z), wrapped to [-pi, pi), or (None, reason)."""
    v = m.vector.z
    if not _finite(v):
        return None, f"vector.z {v!r} is not finite"
    if abs(v) > 4.0 * math.pi:
        return None, f"vector.z {v!r} rad is out of band (|yaw| > 4 pi)"
    return wrap_angle(v), ""


def read_battery(m: BatteryState) -> tuple[float | None, str]:
    """The voltage [V] of a BatteryState, or (None, reason) when not finite or negative."""
    v = m.voltage
    if not _finite(v):
        return None, f"voltage {v!r} is not finite"
    if v < 0.0:
        return None, f"voltage {v!r} V is negative"
    return float(v), ""


def read_wrench(m: WrenchStamped, limit: float = 1e3) -> tuple[Command | None, str]:
    """The command of a WrenchStamped, or (None, reason) when non-finite or absurd."""
    f, t = m.wrench.force, m.wrench.torque
    values = (f.x, f.y, t.z)
    if not _finite(*values, f.z, t.x, t.y):
        return None, "wrench has a non-finite field"
    if any(abs(v) > limit for v in values):
        return None, f"wrench {values!r} exceeds {limit} N / N m"
    return Command(float(f.x), float(f.y), float(t.z)), ""


def read_float(m: Float64, lo: float, hi: float) -> tuple[float | None, str]:
    """A Float64 within [lo, hi], or (None, reason)."""
    v = m.data
    if not _finite(v) or not lo <= v <= hi:
        return None, f"data {v!r} not a finite value in [{lo}, {hi}]"
    return float(v), ""

