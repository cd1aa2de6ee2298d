"""``hovercraft graph --composed``: the simulator, the four autopilot nodes (and the recorder,
the live view) as components of one process, on one executor, beside the flight monitor.

This is ROS 2's composition pattern (the ``composed`` example of ros2/examples' executors):
the same node classes as the separate processes, each with its own name, namespace,
parameters and endpoints, talking over the same topics through the middleware, but in one
context (one DDS participant, whose intra-process delivery hands a message to its readers
without a socket) and spun by one executor, rclpy's events executor (C++), so that a tick
costs no process wake-ups and no Python wait-set rebuild.  Every callback runs on the one
thread in the order the middleware delivered the messages, which in one process is the order
they were published: the lockstep flight is still the batch runner's, bit for bit
(``test/test_graph.py``).

What the separate processes give and this does not: a node that dies or hangs takes the
others with it (there is no process to kill), and a node cannot be restarted or run at its
own scheduling priority (in realtime mode the whole process tries SCHED_FIFO).  The nodes'
log lines go to this process's stderr (and ``ROS_LOG_DIR``).

One thread serves every callback, first in first out, so the recorder's one-time work at
its first messages (registering each topic of its bag, writing the latched messages it
held: some 25 ms on a quiet machine) is queued with tick 0's chain; in realtime mode the
simulator's tick 0 waits for its command and the pacing starts with the answer, so it
costs no deadline (docs/benchmarks.md, "A clean realtime start").
"""

from __future__ import annotations

import contextlib
import importlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hovercraft_autopilot.conventions import NAMESPACE
from hovercraft_sim.commands.graph.processes import (
    AUTOPILOT_NODES,
    LIVE_NODE,
    RECORDER_NODE,
    SIMULATOR_NODE,
)
from hovercraft_sim.errors import GraphError, HovercraftError

#: node module -> the class of its node
NODE_CLASSES = {
    "hovercraft_autopilot.nodes.thrust_arbiter_node": "ThrustArbiterNode",
    "hovercraft_autopilot.nodes.heading_lock_node": "HeadingLockNode",
    "hovercraft_autopilot.nodes.intersaccadic_node": "IntersaccadicNode",
    "hovercraft_autopilot.nodes.saccade_generator_node": "SaccadeGeneratorNode",
    "hovercraft_sim.nodes.simulator_node": "SimulatorNode",
    "hovercraft_sim.nodes.recorder_node": "RecorderNode",
    "hovercraft_sim.nodes.live_node": "LiveViewNode",
}


def node_class(module: str) -> type:
    """The node class of a node module (:data:`NODE_CLASSES`)."""
    return getattr(importlib.import_module(module), NODE_CLASSES[module])


def ros_args(params_file: Path) -> list[str]:
    """The command-line arguments of the process's context: every node loads the run's one
    parameter file (its ``/**/<node>`` section)."""
    return ["--ros-args", "--params-file", str(params_file)]


class Components:
    """The graph's nodes in this process: made in the monitor's context, added to its
    executor, stopped in the order of the separate processes (the simulator first, the
    recorder last)."""

    def __init__(self, context: Any, executor: Any) -> None:
        self.context = context
        self.executor = executor
        self.nodes: list[Any] = []

    def add(self, name: str, module: str) -> Any:
        """Make the node of ``module`` in the graph's namespace and spin it; a node that
        refuses its configuration is a GraphError naming it."""
        try:
            node = node_class(module)(context=self.context, namespace=NAMESPACE)
        except HovercraftError as e:
            raise GraphError(f"node {name}: {e}") from e
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def check(self) -> None:
        """A recorder that failed to write (a full disk) stops the run, as its process's
        exit would."""
        for node in self.nodes:
            error = getattr(node, "error", None)
            if error is not None:
                raise GraphError(f"node {node.get_name()}: {error}")

    def stop(self) -> None:
        """Close (a last message, the bag) and destroy every node, last made first (the
        simulator first, the recorder last).  Before that the simulator is paused (it steps
        no more) and what is still queued is delivered, for the recorder's ``drain`` seconds
        at most, as the recorder's own process does on a stop signal: the executor still
        serves a node's queued messages after it is removed, so none is destroyed while
        messages for it may be pending."""
        from rclpy.parameter import Parameter

        from hovercraft_autopilot.nodes.process import close_node, spin_until

        if not self.nodes:
            return
        drain = 0.0
        for node in self.nodes:
            if node.get_name() == SIMULATOR_NODE[0]:
                node.set_parameters([Parameter("paused", Parameter.Type.BOOL, True)])
            elif node.get_name() == RECORDER_NODE[0]:
                drain = node.config.drain
        if drain > 0 and self.context.ok():
            spin_until(self.executor, lambda: False, drain)
        errors = []
        while self.nodes:
            node = self.nodes.pop()
            with contextlib.suppress(Exception):
                self.executor.remove_node(node)
            try:
                close_node(node, self.context)
            except HovercraftError as e:
                errors.append(f"node {node.get_name()}: {e}")
        if errors:
            raise GraphError("; ".join(errors))


def start_components(plan: Any, components: Components) -> Any:
    """Make the recorder (when recording), the live view (``--live``) and the autopilot
    nodes, in the separate processes' start order; returns the recorder or None."""
    recorder = None
    if plan.bag is not None:
        recorder = components.add(*RECORDER_NODE)
    if plan.live_port is not None:
        components.add(*LIVE_NODE)
    for name, module in AUTOPILOT_NODES:
        components.add(name, module)
    return recorder


def start_simulator(components: Components) -> Any:
    """Make the simulator (last, once the others are connected, as the processes do);
    then every component is made, and the start-up's heap is frozen, as each node's own
    process does (:func:`~hovercraft_autopilot.nodes.process.freeze_startup_heap`)."""
    from hovercraft_autopilot.nodes.process import freeze_startup_heap

    simulator = components.add(*SIMULATOR_NODE)
    freeze_startup_heap()       # the clock has not started: a collection costs no tick
    return simulator


@contextlib.contextmanager
def realtime_scheduling(rt_priority: int) -> Iterator[str]:
    """Realtime mode: SCHED_FIFO at ``rt_priority`` for this process, taken before the
    middleware starts its threads so that they inherit it; yields the policy in force and
    restores the former one on exit."""
    if rt_priority <= 0 or not hasattr(os, "sched_setscheduler"):
        yield "SCHED_OTHER"
        return
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
    except OSError:
        yield "SCHED_OTHER"
        return
    try:
        yield f"SCHED_FIFO {rt_priority}"
    finally:
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, *before)
