"""Following simulated time: a node switches to ``/clock`` once a simulator publishes it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

from hovercraft_autopilot.conventions import CLOCK
from hovercraft_autopilot.nodes.parameters import given_parameters


def follow_clock(node: Node, on_switch: Callable[[], None] | None = None,
                 period: float = 0.1) -> Callable[[], bool] | None:
    """Follow simulated time whenever a simulator publishes ``/clock``.

    When ``use_sim_time: true`` was given (a parameter file, ``-p``, a launch file), the node
    keeps it and this does nothing (returns None).  Otherwise the node starts on the wall
    clock (a real craft's drivers stamp with it) and checks the graph every ``period`` [s] of
    wall time; as soon as ``/clock`` has a publisher it sets ``use_sim_time`` to true, logs it
    and calls ``on_switch`` (a node that keeps stamps of the wall clock forgets them there).
    Returns the check itself, for a node to call before it stamps anything with its clock:
    it switches at once if a simulator has appeared since the last check, so that nothing
    is stamped with the wall clock once a /clock publisher is known; it returns whether the
    node follows simulated time."""
    if "use_sim_time" in given_parameters(node):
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
