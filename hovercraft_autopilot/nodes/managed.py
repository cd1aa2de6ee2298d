"""Managed nodes (ROS 2 lifecycle nodes, ``rclpy.lifecycle``): the nodes that command the
craft's thrust, or apply it, do so only once configured and activated on purpose.

:class:`ManagedNode` is a :class:`~hovercraft_autopilot.nodes.lean_node.LeanNode` with the
standard lifecycle state machine and its standard services (``~/change_state``,
``~/get_state``, ``~/get_available_states``, ``~/get_available_transitions``,
``~/get_transition_graph``), so that ``ros2 lifecycle set /hovercraft/thrust_arbiter
activate``, nav2's lifecycle manager or any client of ``lifecycle_msgs`` drives it.  Its
``autostart`` parameter (default true) has it configure and activate itself at the end of
its construction, as ``hovercraft graph``, the launch file (``autostart:=false`` to leave
them unconfigured) and ``ros2 run`` expect; with ``autostart: false`` it waits, unconfigured,
for its manager.  The transitions (msg_conventions.md, "Bring-up"):

* configure: the node's kernels are compiled or loaded (``warm``; the arbiter does it in
  its constructor, before it makes any endpoint) and it announces it is ready
  (:func:`~hovercraft_autopilot.nodes.readiness.announce_ready`);
* activate: its publishers are enabled and it starts from a clean state (``activate``);
* deactivate: it publishes what stops the craft (the arbiter: a zero wrench), then its
  publishers are disabled and it ignores its inputs (``deactivate``);
* cleanup, shutdown: back to unconfigured, or finalized (shutdown from active deactivates
  first).
"""

from __future__ import annotations

from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.lifecycle.publisher import LifecyclePublisher

from hovercraft_autopilot.nodes.lean_node import LeanNode
from hovercraft_autopilot.nodes.parameters import declare_all
from hovercraft_autopilot.nodes.readiness import announce_ready
from hovercraft_autopilot.params import coerce
from hovercraft_autopilot.schemas import AUTOSTART

SUCCESS = TransitionCallbackReturn.SUCCESS
#: thrust_arbiter/active once the arbiter is deactivated (it publishes nothing more)
INACTIVE = "idle (inactive)"


class ManagedNode(LeanNode, LifecycleNode):
    """A LeanNode with the lifecycle state machine; subclasses give ``warm``,
    ``activate`` and ``deactivate`` and call :meth:`start` at the end of their
    constructor."""

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        # declared first, from the node's schema (a subclass declares the rest of it), and
        # checked at once: a managed node that cannot tell whether to start must not
        declare_all(self, [AUTOSTART])
        self.autostart: bool = coerce(node_name, AUTOSTART,
                                      self.get_parameter(AUTOSTART.name).value)
        #: True between activate and deactivate: the node's inputs count and it publishes
        self.is_active = False
        self.ready_pub: Any = None

    def create_lifecycle_publisher(self, *args: Any, **kwargs: Any) -> Any:
        """A publisher that publishes only while the node is active, made as the node's
        other publishers are (rclpy's own bypasses LeanNode's)."""
        pub = self.create_publisher(*args, publisher_class=LifecyclePublisher, **kwargs)
        self.add_managed_entity(pub)
        return pub

    def start(self) -> None:
        """With ``autostart``: configure, then activate."""
        if self.autostart:
            self.trigger_configure()
            self.trigger_activate()

    # --- what a subclass does at each transition -------------------------------------------

    def warm(self) -> None:
        """configure: compile or load the node's kernels."""

    def activate(self) -> None:
        """activate: start from a clean state (the publishers are enabled after this)."""

    def deactivate(self) -> None:
        """deactivate: publish what stops the craft (the publishers are still enabled)."""

    # --- the lifecycle callbacks -------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.warm()
        if self.ready_pub is None:
            self.ready_pub = announce_ready(self)
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.activate()
        result = super().on_activate(state)     # enables the lifecycle publishers
        self.is_active = True
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.deactivate()
        self.is_active = False
        return super().on_deactivate(state)     # disables them

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.is_active:
            self.deactivate()
            self.is_active = False
        return super().on_shutdown(state)
