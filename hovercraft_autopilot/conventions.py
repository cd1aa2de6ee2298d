"""The names of the ROS graph (msg_conventions.md): namespace, topics, their types and QoS.

One table for everything that names a topic: the nodes publish and subscribe under these
names, the recorder and the batch runner write bags with them, ``hovercraft graph`` waits
for them, the live view and the bag tools read them.  Plain Python (no rclpy, no
hovercraft_sim), so that the cores' users, the autopilot nodes and the simulator's tools can
all import it; QoS is given as plain fields that each user turns into its own profile
(:class:`hovercraft_sim.bag.QosSpec` for bags, rclpy ``QoSProfile`` in the nodes).

Topic names are relative (the graph runs in :data:`NAMESPACE`); ``/clock`` and
``/diagnostics`` are global.
"""

from __future__ import annotations

from typing import NamedTuple

from hovercraft_autopilot.facets import FACET_NAMES

#: Namespace ``hovercraft graph`` starts every node in.
NAMESPACE = "/hovercraft"

CLOCK = "/clock"                              #: simulated time (global)
DIAGNOSTICS = "/diagnostics"                  #: diagnostic_msgs/DiagnosticArray (global)
IMU = "imu"                                   #: rate gyro
COMPASS = "compass"                           #: heading [rad]
BATTERY = "battery"                           #: the battery's voltage [V]
FUSED_HEADING = "heading_lock/heading"        #: the heading lock's fused heading [rad]
HEADING_SETPOINT = "heading_setpoint"         #: the saccade generator's set-point [rad]
SACCADE_ACTIVE = "saccade/active"             #: the saccadic lock
INTERSACCADIC_CMD = "intersaccadic/cmd"       #: surge and sway forces [N]
HEADING_LOCK_CMD = "heading_lock/cmd"         #: yaw torque [N m]
CMD_WRENCH = "cmd_wrench"                     #: the arbitrated command [N, N m]
LIFT_FAN = "lift_fan"                         #: lift fan control signal [-]
ARBITER_ACTIVE = "thrust_arbiter/active"      #: winning source per axis (latched)
ODOM = "ground_truth/odom"                    #: ground truth (viewers, recorder only)
TRANSFORM = "ground_truth/transform"          #: world -> base_link
FACET_TRANSFORMS = "facet_transforms"         #: base_link -> facet_<name> (latched)
WALLS = "walls"                               #: wall polylines (latched)
OUTCOME = "sim/outcome"                       #: how the flight ended (latched)

TRANSFORM_TYPE = "geometry_msgs/msg/TransformStamped"

#: Every node of the package, by the name it runs under (its parameter file section); what
#: each declares: :data:`hovercraft_sim.sim.schemas.SCHEMAS`.
NODE_NAMES = ("simulator", "saccade_generator", "intersaccadic", "heading_lock",
              "thrust_arbiter", "recorder", "player", "live_view", "fault_relay")


def facet_topic(name: str) -> str:
    """Relative topic of a facet, e.g. ``eye/left_30``."""
    return f"eye/{name}"


def full_name(topic: str, namespace: str = NAMESPACE) -> str:
    """Fully qualified name of a relative topic (a global one such as ``/clock`` stays)."""
    return topic if topic.startswith("/") else f"{namespace}/{topic}"


class Topic(NamedTuple):
    """One topic of the graph: relative name, type, and the QoS its publisher offers
    (always reliable and keep-last; ``latched``: transient local)."""

    name: str
    type: str
    latched: bool = False
    depth: int = 10              #: history depth [messages]


#: Every topic of the graph in msg_conventions.md's order (``/diagnostics`` apart: it is
#: not recorded).
GRAPH_TOPICS: tuple[Topic, ...] = (
    Topic(CLOCK, "rosgraph_msgs/msg/Clock"),
    *(Topic(facet_topic(n), "sensor_msgs/msg/Range") for n in FACET_NAMES),
    Topic(IMU, "sensor_msgs/msg/Imu"),
    Topic(COMPASS, "geometry_msgs/msg/Vector3Stamped"),
    Topic(BATTERY, "sensor_msgs/msg/BatteryState"),
    Topic(FUSED_HEADING, "geometry_msgs/msg/Vector3Stamped"),
    Topic(HEADING_SETPOINT, "geometry_msgs/msg/Vector3Stamped"),
    Topic(SACCADE_ACTIVE, "std_msgs/msg/Bool"),
    Topic(INTERSACCADIC_CMD, "geometry_msgs/msg/WrenchStamped"),
    Topic(HEADING_LOCK_CMD, "geometry_msgs/msg/WrenchStamped"),
    Topic(CMD_WRENCH, "geometry_msgs/msg/WrenchStamped"),
    Topic(LIFT_FAN, "std_msgs/msg/Float64"),
    Topic(ARBITER_ACTIVE, "std_msgs/msg/String", latched=True, depth=1),
    Topic(ODOM, "nav_msgs/msg/Odometry"),
    Topic(TRANSFORM, TRANSFORM_TYPE),
    Topic(FACET_TRANSFORMS, TRANSFORM_TYPE, latched=True, depth=len(FACET_NAMES)),
    Topic(WALLS, "visualization_msgs/msg/MarkerArray", latched=True, depth=1),
    Topic(OUTCOME, "std_msgs/msg/String", latched=True, depth=1),
)

#: The nodes that read the heading lock's fused heading (``FUSED_HEADING``) in place of the
#: compass when ``heading_lock.fused_heading`` is on: their ``fused_heading`` parameter,
#: which ``hovercraft graph`` and the launch file set from the heading lock's.
FUSED_HEADING_READERS = ("saccade_generator", "intersaccadic")

#: Endpoints the autopilot nodes show once they are up: relative topic -> (publishers,
#: subscribers).  ``hovercraft graph`` starts the simulator only when the graph shows them.
AUTOPILOT_ENDPOINTS: dict[str, tuple[int, int]] = {
    HEADING_SETPOINT: (1, 2), SACCADE_ACTIVE: (1, 1), HEADING_LOCK_CMD: (1, 1),
    INTERSACCADIC_CMD: (1, 1), CMD_WRENCH: (1, 0), LIFT_FAN: (1, 0),
    COMPASS: (0, 3), FUSED_HEADING: (1, 2), IMU: (0, 1), BATTERY: (0, 1),
    facet_topic(FACET_NAMES[0]): (0, 2),
}
