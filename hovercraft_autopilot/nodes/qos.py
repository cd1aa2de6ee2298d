"""QoS per msg_conventions.md: reliable, volatile, keep last 10; latched topics reliable,
transient local, keep last 1; and the request-versus-offered rules a node checks its
endpoints against."""

from __future__ import annotations

from typing import Any

from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Every topic but the latched ones (REP 2003: publishers reliable).
QOS_DEFAULT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: Latched topics (walls, outcome, active source).
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def incompatible(offered: QoSProfile, requested: QoSProfile) -> str | None:
    """The policy that keeps a publisher offering ``offered`` from a subscription requesting
    ``requested`` (DDS request-versus-offered rules for reliability and durability)."""
    if requested.reliability == ReliabilityPolicy.RELIABLE and \
            offered.reliability == ReliabilityPolicy.BEST_EFFORT:
        return "reliability"
    if requested.durability == DurabilityPolicy.TRANSIENT_LOCAL and \
            offered.durability == DurabilityPolicy.VOLATILE:
        return "durability"
    return None


def policy_text(qos: QoSProfile, policy: str) -> str:
    value = qos.reliability if policy == "reliability" else qos.durability
    return f"is {value.name.lower()}"


def all_peers_matched(node: Any, endpoint: Any) -> bool:
    """Whether the middleware has matched ``endpoint`` (a publisher or a subscription of
    ``node``) with every endpoint of the other side that ``node``'s view of the graph shows
    on its topic: two counts, a few microseconds.  A reader matches every writer it is
    QoS-compatible with, so then none of them is incompatible, and reading their QoS
    (some 0.1 ms a topic) would find nothing."""
    if isinstance(endpoint, Publisher):
        return endpoint.get_subscription_count() == node.count_subscribers(endpoint.topic_name)
    return endpoint.get_publisher_count() == node.count_publishers(endpoint.topic_name)
