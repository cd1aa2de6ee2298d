"""The node base of the graph: :class:`LeanNode`, without rclpy's per-endpoint QoS-event
handlers, checking its endpoints' QoS against the graph instead."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hovercraft_autopilot.nodes.qos import (
    QOS_DEFAULT,
    all_peers_matched,
    incompatible,
    policy_text,
)

#: parameters rclpy declares on every node itself
_ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")


class LeanNode(Node):
    """A Node whose publishers and subscriptions carry no default QoS-event handlers, and
    that checks its endpoints' QoS against the graph instead.

    rclpy adds two event handlers (incompatible QoS, incompatible type) to every endpoint,
    and the executor rebuilds its wait set with all of them at every wake-up: for the
    simulator's 16 endpoints that was most of a control tick's CPU time.  Instead, every
    ``qos_check_period`` [s] of wall time the node compares the QoS of each of its endpoints
    with the endpoints the graph shows on the same topic and logs each incompatibility once
    (a warning naming the topic, the other node and the policies; also kept in
    :attr:`qos_warnings`).  A sensor subscription (:meth:`create_sensor_subscription`) that
    finds a best-effort publisher (a driver using ``SensorDataQoS``) is made best effort,
    so that it receives from both kinds of publisher.

    The parameters given to the node (parameter files, ``-p``, ``parameter_overrides``) are
    kept in :attr:`given_parameters` (name -> Parameter): rclpy has no public accessor for
    its overrides, so the node is made with ``automatically_declare_parameters_from_overrides``
    and reads them back as parameters, before it declares any of its own
    (:mod:`~hovercraft_autopilot.nodes.parameters` declares each again with its descriptor).
    ``use_sim_time`` counts as given when true (rclpy declares it false otherwise).
    """

    def __init__(self, *args: Any, qos_check_period: float = 0.5, **kwargs: Any) -> None:
        self._endpoints: list[list[Any]] = []     # [kind, endpoint, sensor callback or None]
        self.qos_warnings: list[str] = []
        self._qos_seen: set[tuple[str, str, str]] = set()
        kwargs.setdefault("automatically_declare_parameters_from_overrides", True)
        super().__init__(*args, **kwargs)
        names = self.list_parameters([], 0).names
        self.given_parameters: dict[str, Parameter] = {
            name: self.get_parameter(name) for name in names
            if name not in _ROS_PARAMETERS or (name == "use_sim_time" and
                                               self.get_parameter(name).value is True)}
        self.create_timer(qos_check_period, self._check_qos,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def create_publisher(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        pub = super().create_publisher(*args, **kwargs)
        self._endpoints.append(["publisher", pub, None])
        return pub

    def create_subscription(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("event_callbacks",
                          SubscriptionEventCallbacks(use_default_callbacks=False))
        sub = super().create_subscription(*args, **kwargs)
        self._endpoints.append(["subscription", sub, None])
        return sub

    def create_sensor_subscription(self, msg_type: type, topic: str,
                                   callback: Callable[[Any], None]) -> Any:
        """A sensor input: reliable (QOS_DEFAULT) while its publishers are, best effort
        (keep last 10) once a best-effort publisher shows up.  Returns the subscription
        (another object after such a change)."""
        sub = self.create_subscription(msg_type, topic, callback, QOS_DEFAULT)
        self._endpoints[-1][2] = (msg_type, topic, callback)
        return sub

    def _check_qos(self) -> None:
        """Compare each endpoint's QoS with the other side's on the graph (see the class),
        for the endpoints the graph shows an unmatched peer of: an incompatible endpoint is
        never matched, and reading every peer's QoS costs some 0.1 ms a topic (3 ms every
        check for the simulator's endpoints, which in a composed graph share the control
        tick's one thread)."""
        for entry in list(self._endpoints):
            kind, endpoint, sensor = entry
            if all_peers_matched(self, endpoint):
                continue
            topic = endpoint.topic_name
            mine = endpoint.qos_profile
            if kind == "publisher":
                others = self.get_subscriptions_info_by_topic(topic)
                pairs = [(mine, o.qos_profile, o) for o in others]
            else:
                others = self.get_publishers_info_by_topic(topic)
                pairs = [(o.qos_profile, mine, o) for o in others]
            for offered, requested, other in pairs:
                if other.node_name == self.get_name() and \
                        other.node_namespace == self.get_namespace():
                    continue
                problem = incompatible(offered, requested)
                if problem is None:
                    continue
                if sensor is not None and problem == "reliability":
                    self._make_best_effort(entry, other)
                    break
                key = (topic, f"{other.node_namespace.rstrip('/')}/{other.node_name}", problem)
                if key in self._qos_seen:
                    continue
                self._qos_seen.add(key)
                side = "subscription" if kind == "publisher" else "publisher"
                self._qos_warn(
                    f"QoS incompatible on {topic}: the {side} of {key[1]} "
                    f"{policy_text(offered if kind == 'subscription' else requested, problem)}, "
                    f"this {kind} "
                    f"{policy_text(requested if kind == 'subscription' else offered, problem)}: "
                    "no message passes between them")

    def _make_best_effort(self, entry: list[Any], other: Any) -> None:
        msg_type, topic, callback = entry[2]
        old = entry[1]
        self._qos_warn(f"QoS: {other.node_namespace.rstrip('/')}/{other.node_name} publishes "
                       f"{old.topic_name} best effort: subscribing best effort")
        best_effort = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                 reliability=ReliabilityPolicy.BEST_EFFORT,
                                 durability=DurabilityPolicy.VOLATILE)
        sub = Node.create_subscription(
            self, msg_type, topic, callback, best_effort,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
        self.destroy_subscription(old)
        entry[1] = sub
        entry[2] = None

    def _qos_warn(self, text: str) -> None:
        self.qos_warnings.append(text)
        self.get_logger().warn(text)
