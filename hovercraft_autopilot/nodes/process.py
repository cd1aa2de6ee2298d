"""The one lifecycle of every process that spins a node: :func:`run_node` (start, spin,
signals, end, the error line) and :func:`close_node`."""

from __future__ import annotations

import faulthandler
import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import get_default_context

from hovercraft_autopilot.environment import (
    GO,
    STANDING_BY,
    enter_realtime,
    env_choice,
    env_rt_priority,
    env_standby_fd,
)
from hovercraft_autopilot.errors import HovercraftError, ParameterError
from hovercraft_autopilot.nodes.signals import StopRequest

#: The environment variable that chooses the executor a node's process spins on:
#: ``events`` (the default: rclpy's events executor, C++, which the recorder and the
#: composed graph use too) or ``single`` (rclpy's SingleThreadedExecutor, which rebuilds
#: its wait set in Python at every callback: the separate processes' lockstep flight then
#: takes about twice as long, docs/benchmarks.md, "The nodes' executor").
EXECUTOR_ENV = "HOVERCRAFT_EXECUTOR"
#: the values of :data:`EXECUTOR_ENV`
EXECUTORS = ("events", "single")


def executor_kind() -> str:
    """``events`` or ``single``, from :data:`EXECUTOR_ENV` (unset or empty: ``events``); an
    unknown value raises :class:`~hovercraft_autopilot.errors.ParameterError` naming it."""
    return env_choice(EXECUTOR_ENV, EXECUTORS)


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


def freeze_startup_heap(collect: bool = True) -> None:
    """Move every object alive (the imports: rclpy, numpy, numba and the kernels'
    dispatchers; the node) out of the garbage collector's reach (:func:`gc.freeze`), after
    one collection when ``collect``.  A full collection of a node's process traverses all
    of them: 10 to 80 ms under load (measured in a restarted heading lock with gc.callbacks:
    one of 25-60 ms 0.4-0.9 s after its start, while it answered its first ticks, another
    of 31-78 ms seconds later), during which its callbacks wait and its inputs queue, so
    that it then answers a burst of stale ticks; after the freeze a collection sees only
    what was made since (docs/faults.md, "What the craft does": the heading lock
    restarted).  :func:`run_node` collects before the node is made (no endpoint yet,
    nothing to queue) and freezes again once it is (a freeze alone moves lists: no
    pause)."""
    import gc

    if collect:
        gc.collect()
    gc.freeze()


#: The prefix of a standby's placeholder node (hidden from ``ros2 node list`` by the
#: leading underscore): ``_standby_heading_lock``.
STANDBY_PREFIX = "_standby_"


def stand_by(fd: int, name: str, stopped: Callable[[], bool],
             priority: int = 0) -> Node | None:
    """A standby's wait (:data:`~hovercraft_autopilot.environment.STANDBY_VARIABLE`): join
    the DDS graph with a placeholder node (no topic, no service, no log topic: what a new
    participant costs, the discovery of it by every other one, 0-2.7 s on a running graph,
    is paid now), load the first kernel, with ``priority`` > 0 put every thread under
    SCHED_FIFO (its start-up done, it is a participant of the running graph as the graph's
    nodes are: its middleware's threads answer the others at once, whatever else the cores
    run), say :data:`STANDING_BY` on the socket ``fd``, and wait for :data:`GO`.  Returns
    the placeholder (the caller makes its node, then destroys it), or None when
    ``stopped()`` (a stop signal) or the socket ended first."""
    import select
    import socket

    from hovercraft_autopilot.conventions import NAMESPACE
    from hovercraft_autopilot.heading_lock import load_first_kernel

    sock = socket.socket(fileno=fd)
    placeholder = Node(STANDBY_PREFIX + name, namespace=NAMESPACE, use_global_arguments=False,
                       enable_rosout=False, start_parameter_services=False,
                       parameter_overrides=[Parameter("start_type_description_service",
                                                      value=False)])
    load_first_kernel()
    log = placeholder.get_logger()
    policy = f", {enter_realtime(priority)}" if priority else ""
    try:
        sock.sendall(STANDING_BY)
        log.info(f"standing by to make {name}: joined the graph, first kernel loaded{policy}")
        while not stopped():
            readable, _, _ = select.select([sock], [], [], 0.05)
            if readable:
                if sock.recv(1) == GO:
                    log.info(f"released: making {name}")
                    return placeholder
                break                           # the socket ended: nobody will say go
    except OSError:
        pass
    finally:
        sock.close()
    placeholder.destroy_node()
    return None


def error_line(name: str, error: BaseException) -> str:
    """The one error print of a node's process: ``<name>: error: <message>``."""
    return f"{name}: error: {error}"


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None, *,
             name: str, events: bool | None = None, body: Body | None = None,
             after: Callable[[Any], int] | None = None) -> int:
    """The lifecycle of every process that spins a node (the five nodes, the recorder, the
    player, the live view):

    * start: rclpy without its own signal handlers (they would shut the context down before
      ``close()`` could publish), the ``--params-file`` sections checked, the node made by
      ``factory``, added to one executor (``events`` true: rclpy's C++ events executor;
      false: its single-threaded one; None: as :func:`executor_kind` says), the start-up's
      heap frozen (:func:`freeze_startup_heap`); then, with ``HOVERCRAFT_RT_PRIORITY`` set,
      every thread under SCHED_FIFO (:func:`~hovercraft_autopilot.environment.enter_realtime`);
      with ``HOVERCRAFT_STANDBY_FD`` set, the node is made only when the process that
      started it says so (:func:`stand_by`: a warm spare, for a restart; under SCHED_FIFO
      from its standing by);
    * run: ``body(node, executor, stopped)`` (default: spin until stopped);
    * signals: :class:`StopRequest` (SIGINT, SIGTERM and SIGHUP ask the body to stop,
      between two callbacks, and arm the stop deadline); an external shutdown stops it too;
    * end: the node's ``close()`` (if any: a last zero command, the bag) while the context
      is still valid, then it is destroyed and rclpy shut down; ``after(node)`` (a summary
      line) returns an exit code of its own;
    * errors: a refused configuration or a failure of the node (a HovercraftError, a
      ParameterException) is one line on stderr, ``<name>: error: <message>``, exit code 1.

    Returns the process's exit code: 0, or 1."""
    try:
        if events is None:
            events = executor_kind() == "events"
        priority = env_rt_priority()
        standby = env_standby_fd()
    except ParameterError as e:
        print(error_line(name, e), file=sys.stderr)
        return 1
    faulthandler.enable()       # a crash in the middleware leaves the Python stacks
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
        placeholder = None
        if standby is not None:     # under SCHED_FIFO from its standing by
            placeholder = stand_by(standby, name, stopping.is_set, priority)
            if placeholder is None:
                return code                     # stopped before it was needed
        freeze_startup_heap()
        node = factory()
        executor.add_node(node)
        if placeholder is not None:             # the node keeps the participant alive
            placeholder.destroy_node()
        freeze_startup_heap(collect=False)
        if priority:        # started: its kernels loaded, its endpoints made
            node.get_logger().info(f"scheduling: {enter_realtime(priority)}")
        (body or _spin)(node, executor, stopping.is_set)
    except ExternalShutdownException:
        pass
    except (HovercraftError, ParameterException) as e:
        print(error_line(name, e), file=sys.stderr)
        code = 1
    finally:
        # The executor first, while the node's entities exist: the events executor takes
        # its callbacks off them as it shuts down (removed after the node's destruction,
        # from entities already gone), the order rclpy's own tear-down follows.
        executor.shutdown()
        if node is not None:
            try:
                close_node(node)
            except HovercraftError as e:
                print(error_line(name, e), file=sys.stderr)
                code = 1
            if after is not None:
                code = max(code, after(node))
        context = get_default_context()     # shutting down replaces the default one
        rclpy.try_shutdown()
        # The middleware's participant ends here, in order, not in the interpreter's
        # finalization (an arbiter ended by SIGINT once died there of SIGSEGV, exit code
        # -11, nothing on stderr: faulthandler is off by then).
        context.destroy()
    return code
