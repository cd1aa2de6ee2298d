"""What every node of the graph shares: parameters, QoS, input checks and ``main``.

* Parameters come from the cores' dataclasses (:mod:`hovercraft_autopilot.params`): each
  field becomes a ROS parameter with its default (the paper's value) and a
  ParameterDescriptor (description with the unit, range).  A value set at run time is
  checked by building the dataclass with it; a :class:`ParameterError` refuses the change
  with its message as the reason.
* QoS per msg_conventions.md: reliable, volatile, keep last 10; latched topics reliable,
  transient local, keep last 1.
* Incoming messages are checked with the readers of :mod:`hovercraft_autopilot.messages`;
  an invalid one is dropped with a throttled warning naming the topic and the bad value
  (:class:`InputGuard`).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Range

from hovercraft_autopilot.errors import HovercraftError, ParameterError
from hovercraft_autopilot.facets import FACET_NAMES, N_FACETS
from hovercraft_autopilot.messages import facet_topic, read_range, stamp_seconds, time_ns
from hovercraft_autopilot.params import ParamSpec, build, flatten

T = TypeVar("T")

#: Every topic but the latched ones (REP 2003: publishers reliable).
QOS_DEFAULT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: Latched topics (walls, outcome, active source).
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

_FLOAT_MAX = sys.float_info.max
_INT_MAX = 2**62


# --- nodes ---------------------------------------------------------------------------------

class LeanNode(Node):
    """A Node whose publishers and subscriptions carry no default QoS-event handlers.

    rclpy adds two event handlers (incompatible QoS, incompatible type) to every endpoint,
    and the executor rebuilds its wait set with all of them at every wake-up: for the
    simulator's 16 endpoints that was most of a control tick's CPU time.  Without them a
    QoS mismatch is not logged by the node (``ros2 topic info -v`` still shows it).
    """

    def create_publisher(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("event_callbacks",
                          SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)


# --- parameters ----------------------------------------------------------------------------

def descriptor(spec: ParamSpec, value: Any, read_only: bool = False) -> ParameterDescriptor:
    """A ParameterDescriptor for a parameter of default ``value`` described by ``spec``."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    d = ParameterDescriptor(description=f"{spec.description}{unit}", read_only=read_only)
    if (spec.lo is None and spec.hi is None) or isinstance(value, bool):
        return d
    if isinstance(value, int):
        lo = -_INT_MAX if spec.lo is None else int(spec.lo)
        hi = _INT_MAX if spec.hi is None else int(spec.hi)
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
    elif isinstance(value, float):
        lo = -_FLOAT_MAX if spec.lo is None else float(spec.lo)
        hi = _FLOAT_MAX if spec.hi is None else float(spec.hi)
        d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    d.additional_constraints = (f"{'-inf' if spec.lo is None else spec.lo!r} <= value <= "
                                f"{'inf' if spec.hi is None else spec.hi!r}{unit}")
    return d


def declare(node: Node, name: str, default: Any, spec: ParamSpec,
            read_only: bool = False) -> Any:
    """Declare one parameter (its type is the default's) and return its value."""
    return node.declare_parameter(name, default, descriptor(spec, default, read_only)).value


def declare_dataclass(node: Node, cls: type, prefix: str = "", read_only: bool = False) -> None:
    """Declare a ROS parameter for every field of the parameter dataclass ``cls`` (nested
    groups as ``group.field``, names as :func:`~hovercraft_autopilot.params.flatten`)."""
    for name, default, spec in flatten(cls, prefix):
        declare(node, name, default, spec, read_only)


def build_dataclass(cls: type[T], get: Callable[[str], Any], prefix: str = "") -> T:
    """Build ``cls`` from parameter values (``get(name)``); ParameterError if refused."""
    return build(cls, {name: get(prefix + name) for name, _, _ in flatten(cls)})


def watch_parameters(node: Node, build: Callable[[Callable[[str], Any]], T],
                     apply: Callable[[T], None] | None = None) -> T:
    """Validate the node's parameters now and at every change.

    ``build(get)`` turns parameter values into the node's configuration and raises
    :class:`ParameterError` (or ValueError) on a bad combination.  A change is refused with
    that error as the reason; an accepted one is passed to ``apply``.  Returns the initial
    configuration (raises ParameterError naming the node if the declared values are bad).
    """
    def current(name: str) -> Any:
        try:
            return node.get_parameter(name).value
        except ParameterUninitializedException:    # declared by type, with no default
            return None

    try:
        config = build(current)
    except (ParameterError, ValueError) as e:
        raise ParameterError(f"{node.get_fully_qualified_name()}: {e}") from e

    def on_set(params: list[Parameter]) -> SetParametersResult:
        proposed = {p.name: p.value for p in params}

        def get(name: str) -> Any:
            return proposed[name] if name in proposed else current(name)

        try:
            build(get)
        except (ParameterError, ValueError) as e:
            return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    def on_applied(_params: list[Parameter]) -> None:
        if apply is not None:
            apply(build(current))

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(on_applied)
    return config


def retune(target: object, fresh: object, attributes: Sequence[str]) -> None:
    """Copy the gains ``attributes`` of a freshly built filter onto ``target``, which keeps
    its state (integral, last sample): how a run-time parameter change reaches a core."""
    for name in attributes:
        setattr(target, name, getattr(fresh, name))


# --- inputs --------------------------------------------------------------------------------

class InputGuard:
    """Drops invalid messages: counts them per topic and warns, throttled per topic."""

    def __init__(self, node: Node, throttle: float = 1.0) -> None:
        self._node = node
        self._throttle = throttle
        self._loggers: dict[str, Any] = {}
        self.dropped: dict[str, int] = {}

    def drop(self, topic: str, reason: str) -> None:
        """Record and report one dropped message on ``topic``."""
        self.dropped[topic] = self.dropped.get(topic, 0) + 1
        logger = self._loggers.get(topic)
        if logger is None:
            child = topic.strip("/").replace("/", "_") or "input"
            logger = self._loggers[topic] = self._node.get_logger().get_child(child)
        logger.warn(f"dropped a message on {topic}: {reason}",
                    throttle_duration_sec=self._throttle)

    def warn(self, key: str, text: str) -> None:
        """A throttled warning that is not about a dropped message (``key`` throttles)."""
        logger = self._loggers.get(key)
        if logger is None:
            logger = self._loggers[key] = self._node.get_logger().get_child(key)
        logger.warn(text, throttle_duration_sec=self._throttle)


class OpticFlowInput:
    """Subscribes to the 8 ``eye/*`` topics and hands over complete sets.

    A set is complete when every facet has delivered a valid reading with one stamp; it is
    then passed to ``on_set(stamp_ns, of)`` (``of``: 8 values [rad/s] in FACET_NAMES order),
    in stamp order.  A set that never completes (a facet's reading was invalid and dropped,
    or lost) never reaches the core; a set older than the last one handed over is dropped.
    The last set received again (a tick published again) calls ``on_replay(stamp_ns)`` once,
    at its last facet.
    """

    def __init__(self, node: Node, guard: InputGuard,
                 on_set: Callable[[int, tuple[float, ...]], None],
                 on_replay: Callable[[int], None] | None = None, pending: int = 4) -> None:
        self._guard = guard
        self._on_set = on_set
        self._on_replay = on_replay
        self._pending: dict[int, list[float | None]] = {}
        self._max_pending = pending
        self.last_ns: int | None = None
        self.subscriptions = [
            node.create_subscription(Range, facet_topic(name),
                                     self._callback(i, facet_topic(name)), QOS_DEFAULT)
            for i, name in enumerate(FACET_NAMES)]

    def _callback(self, index: int, topic: str) -> Callable[[Range], None]:
        def callback(m: Range) -> None:
            self._receive(index, topic, m)
        return callback

    def _receive(self, index: int, topic: str, m: Range) -> None:
        value, reason = read_range(m)
        if value is None:
            self._guard.drop(topic, reason)
            return
        ns = time_ns(m.header.stamp)
        if ns == self.last_ns:
            if index == N_FACETS - 1 and self._on_replay is not None:
                self._on_replay(ns)
            return
        if self.last_ns is not None and ns < self.last_ns:
            self._guard.drop(topic, f"stamp {stamp_seconds(m.header.stamp)!r} s is not newer "
                             "than the last complete optic-flow set")
            return
        row = self._pending.setdefault(ns, [None] * N_FACETS)
        row[index] = value
        if all(v is not None for v in row):
            for old in [s for s in self._pending if s <= ns]:
                del self._pending[old]
            self.last_ns = ns
            self._on_set(ns, tuple(row))  # type: ignore[arg-type]
        elif len(self._pending) > self._max_pending:
            del self._pending[min(self._pending)]


# --- main ----------------------------------------------------------------------------------

def _interrupt(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Init rclpy, spin the node made by ``factory`` until SIGINT/SIGTERM/SIGHUP or an external
    shutdown, then shut down cleanly.  The node's ``close()`` (if any) runs while the
    context is still valid, so that it can publish a last message (a zero command).
    Returns the process exit code: 0, or 1 when the configuration is refused."""
    # rclpy's own handlers shut the context down before a `finally` could publish.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGTERM, _interrupt)
    signal.signal(signal.SIGHUP, _interrupt)       # a closed terminal
    node: Node | None = None
    executor = SingleThreadedExecutor()
    code = 0
    try:
        node = factory()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (HovercraftError, ParameterException) as e:
        print(f"error: {e}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None and rclpy.ok():
                close()
            executor.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
    return code

