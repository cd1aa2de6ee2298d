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
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Range

from hovercraft_autopilot.conventions import CLOCK, facet_topic
from hovercraft_autopilot.errors import HovercraftError, ParameterError
from hovercraft_autopilot.facets import FACET_NAMES, N_FACETS
from hovercraft_autopilot.messages import read_range, stamp_seconds, time_ns
from hovercraft_autopilot.params import Declared, ParamSpec, build, coerce, declared, flatten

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
    """

    def __init__(self, *args: Any, qos_check_period: float = 0.5, **kwargs: Any) -> None:
        self._endpoints: list[list[Any]] = []     # [kind, endpoint, sensor callback or None]
        self.qos_warnings: list[str] = []
        self._qos_seen: set[tuple[str, str, str]] = set()
        super().__init__(*args, **kwargs)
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
        """Compare each endpoint's QoS with the other side's on the graph (see the class)."""
        for entry in list(self._endpoints):
            kind, endpoint, sensor = entry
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
                problem = _incompatible(offered, requested)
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
                    f"{_policy(offered if kind == 'subscription' else requested, problem)}, "
                    f"this {kind} "
                    f"{_policy(requested if kind == 'subscription' else offered, problem)}: "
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


def _incompatible(offered: QoSProfile, requested: QoSProfile) -> str | None:
    """The policy that keeps a publisher offering ``offered`` from a subscription requesting
    ``requested`` (DDS request-versus-offered rules for reliability and durability)."""
    if requested.reliability == ReliabilityPolicy.RELIABLE and \
            offered.reliability == ReliabilityPolicy.BEST_EFFORT:
        return "reliability"
    if requested.durability == DurabilityPolicy.TRANSIENT_LOCAL and \
            offered.durability == DurabilityPolicy.VOLATILE:
        return "durability"
    return None


def _policy(qos: QoSProfile, policy: str) -> str:
    value = qos.reliability if policy == "reliability" else qos.durability
    return f"is {value.name.lower()}"


# --- time ----------------------------------------------------------------------------------

def follow_clock(node: Node, on_switch: Callable[[], None] | None = None,
                 period: float = 0.1) -> Callable[[], bool] | None:
    """Follow simulated time whenever a simulator publishes ``/clock``.

    When ``use_sim_time`` was given (a parameter file, ``-p``, a launch file), the node
    keeps it and this does nothing (returns None).  Otherwise the node starts on the wall
    clock (a real craft's drivers stamp with it) and checks the graph every ``period`` [s] of
    wall time; as soon as ``/clock`` has a publisher it sets ``use_sim_time`` to true, logs it
    and calls ``on_switch`` (a node that keeps stamps of the wall clock forgets them there).
    Returns the check itself, for a node to call before it stamps anything with its clock:
    it switches at once if a simulator has appeared since the last check, so that nothing
    is stamped with the wall clock once a /clock publisher is known; it returns whether the
    node follows simulated time."""
    # rclpy keeps the overrides of the command line and parameter files here; it has no
    # public accessor for "was this parameter given".
    overrides = getattr(node, "_parameter_overrides", {})
    if "use_sim_time" in overrides:
        return None
    steady = Clock(clock_type=ClockType.STEADY_TIME)
    timer: Any = None
    switched: list[bool] = []

    def check() -> bool:
        if switched:
            return True
        if node.count_publishers(CLOCK) < 1:
            return False
        switched.append(True)
        timer.cancel()
        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
        node.get_logger().info("/clock has a publisher: following simulated time "
                               "(use_sim_time: true)")
        if on_switch is not None:
            on_switch()
        return True

    timer = node.create_timer(period, check, clock=steady)
    return check


# --- parameters ----------------------------------------------------------------------------

def descriptor(spec: ParamSpec, value: Any, read_only: bool = False,
               dynamic: bool = True) -> ParameterDescriptor:
    """A ParameterDescriptor for a parameter of default ``value`` described by ``spec``.

    The range is stated in ``additional_constraints`` and checked by the node's own
    validator (:func:`~hovercraft_autopilot.params.coerce`), not by rclpy's
    ``floating_point_range``: rclpy would refuse an out-of-range value (and an integer where
    a double is declared) with messages of its own, before the node could.  So a value gets
    the same verdict and the same message in a node, in ``hovercraft run`` and in
    ``hovercraft graph``.  ``dynamic``: the type is checked by that validator too."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    d = ParameterDescriptor(description=f"{spec.description}{unit}", read_only=read_only,
                            dynamic_typing=dynamic)
    if (spec.lo is None and spec.hi is None) or isinstance(value, bool):
        return d
    d.additional_constraints = (f"{'-inf' if spec.lo is None else spec.lo!r} <= value <= "
                                f"{'inf' if spec.hi is None else spec.hi!r}{unit}")
    return d


_ROS_TYPES = {str: Parameter.Type.STRING, int: Parameter.Type.INTEGER,
              float: Parameter.Type.DOUBLE, bool: Parameter.Type.BOOL,
              list: Parameter.Type.STRING_ARRAY}


def declare_all(node: Node, declarations: Sequence[Declared]) -> None:
    """Declare every parameter of ``declarations`` (see :class:`~hovercraft_autopilot.params.
    Declared`) and remember them for :func:`watch_parameters`'s validation.  One without a
    default is declared by its type and must be given (ParameterError otherwise)."""
    table = node.__dict__.setdefault("_declared", {})
    overrides = getattr(node, "_parameter_overrides", {})
    for d in declarations:
        table[d.name] = d
        given = overrides.get(d.name)
        if d.type is float and given is not None and given.type_ == Parameter.Type.INTEGER:
            # ``k2: 1`` in a parameter file: the double 1.0, as hovercraft run reads it
            overrides[d.name] = Parameter(d.name, Parameter.Type.DOUBLE, float(given.value))
        if d.default is not None:
            node.declare_parameter(d.name, d.default, descriptor(d.spec, d.default, d.read_only))
            continue
        desc = descriptor(d.spec, None, d.read_only, dynamic=False)
        if node.declare_parameter(d.name, _ROS_TYPES[d.type], desc).value is None:
            raise ParameterError(f"{node.get_name()}.{d.name}: not set (it has no default)")


def declare_read_only(node: Node, declarations: Sequence[Declared]) -> None:
    """Declare the read-only parameters of a node that checks its own values once at start
    (recorder, player, live view): each with its schema's description, typed by its
    default (rclpy refuses another type), a list without a default as a string array."""
    for d in declarations:
        desc = ParameterDescriptor(description=d.spec.description, read_only=True)
        if d.default is None:
            desc.type = ParameterType.PARAMETER_STRING_ARRAY
            node.declare_parameter(d.name, Parameter.Type.STRING_ARRAY, desc)
        else:
            node.declare_parameter(d.name, d.default, desc)


def declare(node: Node, name: str, default: Any, spec: ParamSpec,
            read_only: bool = False) -> Any:
    """Declare one parameter (its type is the default's) and return its value."""
    declare_all(node, [Declared(name, default, spec, read_only)])
    return node.get_parameter(name).value


def declare_dataclass(node: Node, cls: type, prefix: str = "", read_only: bool = False) -> None:
    """Declare a ROS parameter for every field of the parameter dataclass ``cls`` (nested
    groups as ``group.field``, names as :func:`~hovercraft_autopilot.params.flatten`)."""
    declare_all(node, declared(cls, prefix, read_only))


def build_dataclass(cls: type[T], get: Callable[[str], Any], prefix: str = "") -> T:
    """Build ``cls`` from parameter values (``get(name)``); ParameterError if refused."""
    return build(cls, {name: get(prefix + name) for name, _, _ in flatten(cls)})


#: parameters every rclpy node has, and the prefix of rclpy's QoS overrides
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")
QOS_OVERRIDES = "qos_overrides."


def unknown_overrides(node: Node) -> list[str]:
    """Names given to the node (``--params-file``, ``-p``, overrides) that it does not
    declare: misspelt or meant for another node."""
    # rclpy keeps the overrides here; it has no public accessor for them
    overrides = getattr(node, "_parameter_overrides", {})
    return sorted(n for n in overrides
                  if not node.has_parameter(n) and not n.startswith(QOS_OVERRIDES))


def watch_parameters(node: Node, build: Callable[[Callable[[str], Any]], T],
                     apply: Callable[[T], None] | None = None) -> T:
    """Validate the node's parameters now and at every change.

    Each value of a parameter declared with :func:`declare_all` is first checked with
    :func:`~hovercraft_autopilot.params.coerce` (type, finite, range; an integer where a
    double is declared is taken as that double), the validator of ``hovercraft run`` and
    ``hovercraft graph`` too.  ``build(get)`` then turns the values into the node's
    configuration and raises :class:`ParameterError` (or ValueError) on a bad combination.
    A change is refused with that error as the reason; an accepted one is passed to
    ``apply``.  A parameter given to the node that it does not declare is refused at start.
    Returns the initial configuration (raises ParameterError if the values are bad).
    """
    owner = node.get_name()
    table: dict[str, Declared] = node.__dict__.setdefault("_declared", {})

    def checked(name: str, value: Any) -> Any:
        d = table.get(name)
        return value if d is None or value is None else coerce(owner, d, value)

    def current(name: str) -> Any:
        try:
            return checked(name, node.get_parameter(name).value)
        except ParameterUninitializedException:    # declared by type, with no default
            return None

    def named(error: Exception) -> str:
        """The one error format, ``<node>.<name>: <problem>``: a message of ``build`` that
        starts with its parameters' names (``mode: ...``, ``start_x, start_y: ...``) gets the
        node's name in front; one naming no parameter, ``<node>: <problem>``."""
        text = str(error)
        if text.startswith(f"{owner}."):
            return text
        head, sep, _rest = text.partition(": ")
        if sep and all(n.strip() in table or node.has_parameter(n.strip())
                       for n in head.split(",")):
            return f"{owner}.{text}"
        return f"{owner}: {text}"

    unknown = unknown_overrides(node)
    if unknown:
        raise ParameterError(f"{owner}: unknown parameter {unknown[0]!r} (not one of the "
                             "node's; see config/hovercraft.yaml)")
    try:
        config = build(current)
    except (ParameterError, ValueError) as e:
        raise ParameterError(named(e)) from e

    def as_declared(params: list[Parameter]) -> list[Parameter]:
        """An integer set where a double is declared becomes that double (so that the
        parameter keeps its type); the rest is checked in on_set."""
        out = []
        for p in params:
            d = table.get(p.name)
            if d is not None and d.type is float and p.type_ == Parameter.Type.INTEGER:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    def on_set(params: list[Parameter]) -> SetParametersResult:
        try:
            proposed = {p.name: checked(p.name, p.value) for p in params}

            def get(name: str) -> Any:
                return proposed[name] if name in proposed else current(name)

            build(get)
        except (ParameterError, ValueError) as e:
            return SetParametersResult(successful=False, reason=named(e))
        return SetParametersResult(successful=True)

    def on_applied(_params: list[Parameter]) -> None:
        if apply is not None:
            apply(build(current))

    node.add_pre_set_parameters_callback(as_declared)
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
        self.warned: dict[str, int] = {}       #: warnings (throttled or not) per key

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
        self.warned[key] = self.warned.get(key, 0) + 1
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
        create = node.create_sensor_subscription if isinstance(node, LeanNode) else \
            (lambda t, topic, cb: node.create_subscription(t, topic, cb, QOS_DEFAULT))
        self.subscriptions = [create(Range, facet_topic(name), self._callback(i, facet_topic(name)))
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

#: [s] once asked to stop, a node has this long to shut down cleanly; then SIGALRM (whose
#: default action ends the process) ends it, so that a shutdown stuck in the middleware
#: (seen under load, after its parent died) cannot leave it running.  A recorder cut this way
#: leaves a bag that ``hovercraft bag repair`` closes.
STOP_GRACE = 20


def arm_stop_deadline(seconds: int = STOP_GRACE) -> None:
    """Make sure the process ends within ``seconds`` [s] of the first stop request (later
    requests do not move the deadline)."""
    if signal.getitimer(signal.ITIMER_REAL)[0] == 0.0:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.alarm(seconds)


#: The signals that stop a node's process (SIGHUP: its terminal closed).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StopRequest:
    """The one signal policy of every process that spins a node, ``hovercraft graph``'s
    included: SIGINT, SIGTERM and SIGHUP ask the process's loop to stop (the loop looks
    between two callbacks: a handler never raises into rclpy's C++ code, where an
    exception would surface as an unrelated error, nor into the middle of a write), and the
    first one arms the stop deadline (``grace`` [s], :func:`arm_stop_deadline`; None: the
    process escalates by itself, as the graph of separate processes does).  Later signals
    change nothing.  ``signum`` is the first signal's number."""

    def __init__(self, grace: int | None = STOP_GRACE) -> None:
        self.grace = grace
        self.signum: int | None = None

    def __call__(self, signum: int, _frame: Any) -> None:
        if self.signum is None:
            self.signum = signum
            if self.grace is not None:
                arm_stop_deadline(self.grace)

    def is_set(self) -> bool:
        """Whether a stop signal has arrived."""
        return self.signum is not None

    def install(self) -> dict[int, Any]:
        """Handle the stop signals with this request; returns the former handlers."""
        return {sig: signal.signal(sig, self) for sig in STOP_SIGNALS}


def _check_params_files(args: Sequence[str]) -> None:
    """A section of a ``--params-file`` for a node this package does not have (a misspelt
    name) is refused, as ``hovercraft run`` and ``hovercraft graph`` refuse it."""
    from hovercraft_autopilot.param_files import (
        check_node_names,
        params_files,
        read_sections,
    )

    for path in params_files(list(args)):
        check_node_names(read_sections(path), path)


def close_node(node: Node, context: Any = None) -> None:
    """End a node: its ``close()`` (if any: a last message, the bag), then destroy it (also
    when ``close()`` raised).  A ``close()`` that publishes runs only while the context is
    still valid; one that does not (a node whose ``publishes_on_close`` is false: the
    recorder closing its bag) runs after an external shutdown too."""
    try:
        close = getattr(node, "close", None)
        if close is not None and (rclpy.ok(context=context) or
                                  not getattr(node, "publishes_on_close", True)):
            close()
    finally:
        node.destroy_node()


#: The body of a node's process: ``body(node, executor, stopped)`` runs until ``stopped()``.
Body = Callable[[Any, Any, Callable[[], bool]], None]


def spin_until(executor: Any, stop: Callable[[], bool], seconds: float | None = None) -> None:
    """Run callbacks until ``stop()`` or, if given, for ``seconds`` of wall time; ``stop`` is
    checked between callbacks and at least every 0.05 s."""
    import time

    end = None if seconds is None else time.monotonic() + seconds
    while not stop():
        timeout = 0.05 if end is None else min(0.05, end - time.monotonic())
        if timeout <= 0:
            return
        executor.spin_once(timeout_sec=timeout)


def _spin(_node: Node, executor: Any, stopped: Callable[[], bool]) -> None:
    spin_until(executor, lambda: stopped() or not rclpy.ok())


def error_line(name: str, error: BaseException) -> str:
    """The one error print of a node's process: ``<name>: error: <message>``."""
    return f"{name}: error: {error}"


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None, *,
             name: str, events: bool = False, body: Body | None = None,
             after: Callable[[Any], int] | None = None) -> int:
    """The lifecycle of every process that spins a node (the five nodes, the recorder, the
    player, the live view):

    * start: rclpy without its own signal handlers (they would shut the context down before
      ``close()`` could publish), the ``--params-file`` sections checked, the node made by
      ``factory``, added to one executor (rclpy's single-threaded one, or with ``events``
      its C++ events executor);
    * run: ``body(node, executor, stopped)`` (default: spin until stopped);
    * signals: :class:`StopRequest` (SIGINT, SIGTERM and SIGHUP ask the body to stop,
      between two callbacks, and arm the stop deadline); an external shutdown stops it too;
    * end: the node's ``close()`` (if any: a last zero command, the bag) while the context
      is still valid, then it is destroyed and rclpy shut down; ``after(node)`` (a summary
      line) returns an exit code of its own;
    * errors: a refused configuration or a failure of the node (a HovercraftError, a
      ParameterException) is one line on stderr, ``<name>: error: <message>``, exit code 1.

    Returns the process's exit code: 0, or 1."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stopping = StopRequest()
    stopping.install()
    if events:
        from rclpy.experimental import EventsExecutor

        executor: Any = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    node: Node | None = None
    code = 0
    try:
        _check_params_files(sys.argv if args is None else args)
        node = factory()
        executor.add_node(node)
        (body or _spin)(node, executor, stopping.is_set)
    except ExternalShutdownException:
        pass
    except (HovercraftError, ParameterException) as e:
        print(error_line(name, e), file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            executor.remove_node(node)
            try:
                close_node(node)
            except HovercraftError as e:
                print(error_line(name, e), file=sys.stderr)
                code = 1
            if after is not None:
                code = max(code, after(node))
        executor.shutdown()
        rclpy.try_shutdown()
    return code
