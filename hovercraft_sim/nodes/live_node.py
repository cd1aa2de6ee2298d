"""``live_view`` node: a Foxglove WebSocket server that streams the flight as it happens.

``hovercraft graph --live`` starts it beside the other nodes (``python -m
hovercraft_sim.nodes.live_node``; alone: the ``live_view`` console script).  It subscribes (raw CDR,
never deserialized but for the transforms) to the topics a viewer needs (:data:`TOPICS`:
walls, ground-truth pose, optic flow, commands, set-points, diagnostics) and logs each
message on a Foxglove channel of the same name, with encoding ``cdr`` and the ``ros2msg``
schema a bag carries (:func:`hovercraft_sim.bag.schema.message_definition`), stamped with the
receive time on the node's clock (simulated time in the graph), as the recorder logs it:
never decreasing, and one clock for the whole stream: what arrives while a simulated clock
has not started yet (reads 0: the latched walls and static transforms, the first eye set)
is held and logged at the clock's first reading, never at the wall clock's.
The transforms are streamed as tf has them, on ``/tf`` and ``/tf_static``
(tf2_msgs/msg/TFMessage, :mod:`hovercraft_sim.data.tf`).  So the live stream and a recorded bag
have the same topics, types and schemas, and open in the same Foxglove layout
(``config/foxglove_layout.json``).

Latched topics (walls, the static transforms, the arbiter's active source, the outcome)
are sent again every ``latched_period`` [s] of wall time, so that a viewer that connects
late still draws the walls and the facets.

Needs the ``foxglove-sdk`` package (``pip install 'saccadic_hovercraft[live]'``).
Parameters: ``host`` (default 127.0.0.1), ``port`` (8765; 0: any free one).  Once the
server listens, its address (``ws://host:port``, the port it bound) is logged and published
on ``live_view/url`` (latched), where ``hovercraft graph`` reads it to print it.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import TransformStamped
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from hovercraft_autopilot.conventions import (
    ARBITER_ACTIVE,
    CMD_WRENCH,
    COMPASS,
    DIAGNOSTICS,
    FACET_TRANSFORMS,
    FUSED_HEADING,
    HEADING_LOCK_CMD,
    HEADING_SETPOINT,
    INTERSACCADIC_CMD,
    LIFT_FAN,
    ODOM,
    OUTCOME,
    SACCADE_ACTIVE,
    TRANSFORM,
    TRANSFORM_TYPE,
    WALLS,
    facet_topic,
    full_name,
)
from hovercraft_autopilot.errors import HovercraftError
from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.nodes.lean_node import LeanNode
from hovercraft_autopilot.nodes.parameters import declare_read_only
from hovercraft_autopilot.nodes.process import run_node
from hovercraft_autopilot.nodes.readiness import announce_url
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.schema import message_class, message_definition
from hovercraft_sim.data.foxglove_layout import INSTALL_HINT
from hovercraft_sim.data.recording import TF_BAG_TOPICS, TOPICS
from hovercraft_sim.data.tf import TF_TOPICS, StaticTransforms, tf_message_cdr_of_transform
from hovercraft_sim.sim.schemas import LIVE_VIEW_SCALARS
from hovercraft_sim.sim.schemas import live_view as live_view_schema

#: Relative topics the live view streams (their types and QoS: recording.TOPICS), and the
#: global /diagnostics.
STREAMED = (WALLS, ODOM, TRANSFORM, FACET_TRANSFORMS,
            *(facet_topic(n) for n in FACET_NAMES), COMPASS, FUSED_HEADING, HEADING_SETPOINT,
            SACCADE_ACTIVE, INTERSACCADIC_CMD, HEADING_LOCK_CMD, CMD_WRENCH, LIFT_FAN,
            ARBITER_ACTIVE, OUTCOME)
DIAGNOSTICS_TOPIC = (DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", QosSpec())


def streamed_topics(namespace: str) -> dict[str, tuple[str, QosSpec]]:
    """{full topic name: (type, QoS)} the live view subscribes to in ``namespace``."""
    ns = namespace.rstrip("/")
    by_name = {t: (msg_type, qos) for t, msg_type, qos in TOPICS}
    out = {full_name(t, ns) if ns else f"/{t}": by_name[t] for t in STREAMED}
    out[DIAGNOSTICS_TOPIC[0]] = DIAGNOSTICS_TOPIC[1:]
    return out


class LiveViewNode(LeanNode):
    """Graph topics -> Foxglove channels (see the module docstring)."""

    publishes_on_close = False      #: close() only stops the server (after a shutdown too)

    def __init__(self, **kwargs: Any) -> None:
        try:
            import foxglove
        except ImportError as e:
            raise HovercraftError(INSTALL_HINT) from e
        self._foxglove = foxglove
        super().__init__("live_view", **kwargs)
        declare_read_only(self, live_view_schema())
        host, port, period = (self.get_parameter(n).value for n, _, _ in LIVE_VIEW_SCALARS)
        try:
            self.server = foxglove.start_server(name="hovercraft", host=host, port=int(port))
        except (RuntimeError, OSError, ValueError) as e:
            raise HovercraftError(f"live_view: cannot serve on {host}:{port}: {e}") from e
        self.channels: dict[str, Any] = {}
        self._latched: dict[str, bytes] = {}
        self._held: list[tuple[str, bool, str | None, bytes]] = []
        self._last_log = 0
        self._static = StaticTransforms()
        tf_topics = {full_name(t, self.get_namespace().rstrip("/")): tf
                     for t, tf in TF_TOPICS.items()}
        for topic, msg_type, _qos in TF_BAG_TOPICS:
            self._channel(topic, msg_type)
        for topic, (msg_type, qos) in streamed_topics(self.get_namespace()).items():
            self._channel(topic, msg_type)
            latched = qos.durability == "transient_local"
            profile = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=max(qos.depth, 10),
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                else DurabilityPolicy.VOLATILE)
            self.create_subscription(
                message_class(msg_type), topic,
                self._callback(topic, latched, tf_topics.get(topic)
                               if msg_type == TRANSFORM_TYPE else None),
                profile, raw=True)
        self.create_timer(period, self._resend_latched,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        # the server listens once start_server has returned: its port is the one bound
        # (another than the parameter's with port 0)
        self.url = f"ws://{host}:{self.server.port}"
        self.url_pub = announce_url(self, self.url)
        self.get_logger().info(f"live view: {self.url} "
                               "(Foxglove: open connection, Foxglove WebSocket)")

    def _channel(self, topic: str, msg_type: str) -> None:
        foxglove = self._foxglove
        schema = foxglove.Schema(name=msg_type, encoding="ros2msg",
                                 data=message_definition(msg_type).encode())
        self.channels[topic] = foxglove.Channel(topic, message_encoding="cdr",
                                                schema=schema)

    def _now(self) -> int | None:
        """The log time [ns]: the node's clock, never decreasing; None while a simulated
        clock has not started (reads 0)."""
        now = self.get_clock().now().nanoseconds
        if now <= 0:
            return None
        self._last_log = max(now, self._last_log)
        return self._last_log

    def _callback(self, topic: str, latched: bool, tf_topic: str | None) -> Any:
        def on_message(data: bytes) -> None:
            now = self._now()
            if now is None:
                self._held.append((topic, latched, tf_topic, bytes(data)))
                return
            self._flush_held(now)
            self._log(topic, latched, tf_topic, bytes(data), now)
        return on_message

    def _flush_held(self, now: int) -> None:
        """What arrived before the clock started, logged at its first reading ``now``."""
        held, self._held = self._held, []
        for item in held:
            self._log(*item, now)

    def _log(self, topic: str, latched: bool, tf_topic: str | None, data: bytes,
             now: int) -> None:
        self.channels[topic].log(data, log_time=now)
        if latched:
            self._latched[topic] = data
        if tf_topic is None:
            return
        if tf_topic == "/tf_static":
            cdr = self._static.add([deserialize_message(data, TransformStamped)])
            self._latched[tf_topic] = cdr
        else:
            cdr = tf_message_cdr_of_transform(data)
        self.channels[tf_topic].log(cdr, log_time=now)

    def _resend_latched(self) -> None:
        now = self._now()
        if now is None:
            return
        self._flush_held(now)
        for topic, data in self._latched.items():
            self.channels[topic].log(data, log_time=now)

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()


def main(args: list[str] | None = None) -> int:
    """Console script ``live_view``: serve until SIGINT or SIGTERM (exit code 1, one line,
    when foxglove-sdk is missing or the port is taken)."""
    return run_node(LiveViewNode, args, name="live_view")


if __name__ == "__main__":
    raise SystemExit(main())
