"""In-process ROS 2 harness for the node tests: own domain id, own context, a probe node.

Tear-down follows the order that Fast DDS tolerates: executor.shutdown(), every node's
destroy_node(), rclpy.shutdown(context=...).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from hovercraft_autopilot.nodes.qos import QOS_DEFAULT
from hovercraft_sim.commands.graph import reserve_domain

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


class Harness:
    """Nodes under test and a probe node that publishes crafted messages and collects."""

    def __init__(self, context: rclpy.Context) -> None:
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.probe = rclpy.create_node("probe", context=context)
        self.nodes: list[Node] = [self.probe]
        self.executor.add_node(self.probe)

    def add(self, node: Node) -> Any:
        """Spin ``node`` in the harness's executor; returns it."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def publisher(self, msg_type: type, topic: str, qos: Any = QOS_DEFAULT) -> Any:
        """A probe publisher."""
        return self.probe.create_publisher(msg_type, topic, qos)

    def collect(self, msg_type: type, topic: str, qos: Any = QOS_DEFAULT) -> list:
        """A list that fills with every message received on ``topic``."""
        received: list = []
        self.probe.create_subscription(msg_type, topic, received.append, qos)
        return received

    def spin_until(self, done: Callable[[], bool], timeout: float = 30.0) -> bool:
        """Spin until ``done()`` or ``timeout`` [s] of wall time; returns done().  The timeout
        only bounds a wait for what should come: generous, since a loaded machine can delay
        discovery and delivery by seconds, and a met condition returns at once."""
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
        return done()

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        self.spin_until(lambda: False, seconds)

    def connect(self, *publishers: Any, subscribers: int = 1) -> None:
        """Wait until every publisher has ``subscribers`` matched subscriptions."""
        assert self.spin_until(lambda: all(p.get_subscription_count() >= subscribers
                                           for p in publishers)), "publishers not matched"
        self.spin_for(0.05)

    def close(self) -> None:
        """Tear down in order."""
        self.executor.shutdown()
        for node in reversed(self.nodes):
            node.destroy_node()
        rclpy.shutdown(context=self.context)


@contextlib.contextmanager
def ros_harness(domain_id: int | None = None) -> Iterator[Harness]:
    """A harness on ``domain_id``, or on a domain id of its own."""
    with reserve_domain(domain_id) as domain:
        context = rclpy.Context()
        rclpy.init(args=[], context=context, domain_id=domain)
        harness = Harness(context)
        try:
            yield harness
        finally:
            harness.close()
