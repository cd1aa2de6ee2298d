"""``player`` node: publish a recorded bag on its topics, with its timing and QoS.

The counterpart of ``ros2 bag play`` (rosbag2 is not on PyPI): one publisher per played
topic, typed from the bag's schema names and offered with the QoS recorded in the channel
metadata (:func:`hovercraft_sim.player.playback_qos`; latched topics stay latched), CDR
bytes published as they were recorded, paced by log time (:class:`hovercraft_sim.player.Player`).
With ``clock`` > 0 it publishes the playback time on ``/clock`` at that rate [Hz], so that
nodes started with ``use_sim_time:=true`` follow the bag.

Parameters (all read-only): ``bag`` (directory or .mcap), ``rate``, ``start_offset`` [s],
``loop``, ``topics`` (full names; none: all), ``remap`` (``/from:=/to`` items), ``clock``
[Hz], ``delay`` [s], ``wait_for_subscribers`` [s].  SIGINT/SIGTERM stop the playback
between two messages.
"""

from __future__ import annotations

import signal
import sys
import threading
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from hovercraft_autopilot.errors import HovercraftError
from hovercraft_autopilot.messages import clock_msg
from hovercraft_autopilot.params import Declared, ParamSpec
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.reader import BagReader
from hovercraft_sim.bag.schema import message_class
from hovercraft_sim.errors import BagError
from hovercraft_sim.player import (
    CLOCK_TOPIC,
    Player,
    PlayOptions,
    PlayStats,
    parse_remaps,
    playback_qos,
)


def qos_profile(qos: QosSpec) -> QoSProfile:
    """An rclpy QoSProfile for a recorded offer (unknown depth: see playback_qos)."""
    q = playback_qos(qos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if q.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=max(q.depth, 1),
        reliability=(ReliabilityPolicy.BEST_EFFORT if q.reliability == "best_effort"
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if q.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE))


_SCALARS: tuple[tuple[str, Any, str], ...] = (
    ("bag", "", "bag directory or .mcap file to play"),
    ("rate", 1.0, "playback speed factor (2.0: twice as fast)"),
    ("start_offset", 0.0, "start this far into the bag [s]"),
    ("loop", False, "play again from start_offset at the end"),
    ("clock", 0.0, "publish the playback time on /clock at this rate [Hz]; 0: do not"),
    ("delay", 0.0, "wall time to wait before the first message [s]"),
    ("wait_for_subscribers", 0.0, "then wait up to this long [s] until every played topic has "
     "a subscriber"),
)
_ARRAYS: tuple[tuple[str, str], ...] = (
    ("topics", "topics to play (full names); none given: every topic"),
    ("remap", "topic remappings, each /from:=/to"),
)


def declarations(_values: Any = None) -> list[Declared]:
    """Every parameter of the node (what it declares)."""
    return [*(Declared(name, default, ParamSpec(description), read_only=True)
              for name, default, description in _SCALARS),
            *(Declared(name, None, ParamSpec(description), read_only=True, kind=list)
              for name, description in _ARRAYS)]


class PlayerNode(Node):
    """Publishers for a bag's topics; :meth:`play` runs the playback."""

    def __init__(self, bag: str | None = None, options: PlayOptions | None = None,
                 **kwargs: Any) -> None:
        """``bag`` and ``options`` replace the parameters (in-process use, e.g. the CLI)."""
        super().__init__("player", **kwargs)
        for name, default, description in _SCALARS:
            self.declare_parameter(name, default, ParameterDescriptor(description=description,
                                                                      read_only=True))
        for name, description in _ARRAYS:
            self.declare_parameter(name, Parameter.Type.STRING_ARRAY, ParameterDescriptor(
                description=description, type=ParameterType.PARAMETER_STRING_ARRAY,
                read_only=True))
        path = bag if bag is not None else self.get_parameter("bag").value
        if not path:
            raise BagError("parameter bag: give the bag directory to play (-p bag:=DIR)")
        self.options = options if options is not None else self._options()
        self.reader = BagReader(path)
        self.player = Player(self.reader, self.options, self._publish, self._publish_clock,
                             ready=self._subscribed)
        self.publishers_by_topic: dict[str, Any] = {}
        for recorded, published in list(self.player.topics.items()):
            info = self.reader.topics[recorded]
            try:
                cls = message_class(info.msg_type)
            except BagError as e:
                if info.msg_type.endswith("TFMessage"):
                    # tf2_msgs is not among the ROS wheels on PyPI: where it is missing,
                    # nothing here could subscribe to /tf either.
                    self.get_logger().warn(f"not playing {recorded}: {e}")
                    del self.player.topics[recorded]
                    continue
                raise BagError(f"{self.reader.path}: topic {recorded!r}: {e}") from e
            self.publishers_by_topic[published] = self.create_publisher(
                cls, published, qos_profile(info.qos))
        self._clock_pub = None
        if self.options.clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, 10)

    def _array(self, name: str) -> list[str]:
        try:
            return list(self.get_parameter(name).value or [])
        except ParameterUninitializedException:
            return []

    def _options(self) -> PlayOptions:
        topics = self._array("topics")
        return PlayOptions(rate=float(self.get_parameter("rate").value),
                           start=float(self.get_parameter("start_offset").value),
                           loop=bool(self.get_parameter("loop").value),
                           topics=tuple(topics) if topics else None,
                           remap=parse_remaps(self._array("remap")),
                           clock_hz=float(self.get_parameter("clock").value),
                           delay=float(self.get_parameter("delay").value),
                           wait_for_subscribers=float(
                               self.get_parameter("wait_for_subscribers").value))

    def _subscribed(self) -> bool:
        return all(p.get_subscription_count() > 0 for p in self.publishers_by_topic.values())

    def _publish(self, topic: str, data: bytes) -> None:
        pub = self.publishers_by_topic.get(topic)
        if pub is not None:
            pub.publish(data)

    def _publish_clock(self, ns: int) -> None:
        assert self._clock_pub is not None
        self._clock_pub.publish(clock_msg(ns))

    def play(self, stop: Any = None) -> PlayStats:
        """Play until the end (or, looping, until ``stop()`` is true or rclpy shuts down)."""
        def stopped() -> bool:
            return (stop is not None and stop()) or not rclpy.ok(context=self.context)

        return self.player.run(stopped)


def play_bag(bag: str, options: PlayOptions, args: list[str] | None = None) -> PlayStats:
    """Init rclpy in a context of its own, play ``bag`` until the end or SIGINT/SIGTERM, shut
    down.  Used by ``hovercraft bag play``."""
    context = rclpy.Context()
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    stopping = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stopping.set())
                for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        node = PlayerNode(bag, options, context=context)
        return node.play(stopping.is_set)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def main(args: list[str] | None = None) -> int:
    """Console script ``player``.  Exit code 0, or 1 on a bad bag or parameter."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stopping = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stopping.set())
    node = None
    code = 0
    try:
        node = PlayerNode()
        stats = node.play(stopping.is_set)
        median, worst = stats.lateness_summary()
        print(f"player: published {sum(stats.published.values())} messages on "
              f"{len(stats.published)} topics (lateness median {median * 1e3:.2f} ms, worst "
              f"{worst * 1e3:.2f} ms)", file=sys.stderr)
    except ExternalShutdownException:
        pass
    except (HovercraftError, ParameterException) as e:
        print(f"player: error: {e}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
