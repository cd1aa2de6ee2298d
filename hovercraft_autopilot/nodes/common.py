"""What every node of the graph shares, one concern per module, named here in one place:

* :mod:`~hovercraft_autopilot.nodes.qos`: the QoS of msg_conventions.md (``QOS_DEFAULT``,
  ``QOS_LATCHED``) and the request-versus-offered rules;
* :mod:`~hovercraft_autopilot.nodes.lean_node`: the node base, :class:`LeanNode`;
* :mod:`~hovercraft_autopilot.nodes.clock`: following simulated time (:func:`follow_clock`);
* :mod:`~hovercraft_autopilot.nodes.parameters`: declarations from the cores' dataclasses
  and their checks (:func:`declare_all`, :func:`watch_parameters`, ...);
* :mod:`~hovercraft_autopilot.nodes.inputs`: input guards and the optic-flow assembly
  (:class:`InputGuard`, :class:`OpticFlowInput`);
* :mod:`~hovercraft_autopilot.nodes.signals`: the signal policy (:class:`StopRequest`);
* :mod:`~hovercraft_autopilot.nodes.process`: the lifecycle of a node's process
  (:func:`run_node`, :func:`close_node`).

This module only gathers their public names, for code that imports them from here.
"""

from hovercraft_autopilot.nodes.clock import follow_clock
from hovercraft_autopilot.nodes.inputs import InputGuard, OpticFlowInput
from hovercraft_autopilot.nodes.lean_node import LeanNode
from hovercraft_autopilot.nodes.parameters import (
    QOS_OVERRIDES,
    ROS_PARAMETERS,
    build_dataclass,
    declare,
    declare_all,
    declare_dataclass,
    declare_read_only,
    descriptor,
    retune,
    unknown_overrides,
    watch_parameters,
)
from hovercraft_autopilot.nodes.process import (
    Body,
    _check_params_files,
    close_node,
    error_line,
    run_node,
    spin_until,
)
from hovercraft_autopilot.nodes.qos import QOS_DEFAULT, QOS_LATCHED
from hovercraft_autopilot.nodes.signals import (
    STOP_GRACE,
    STOP_SIGNALS,
    StopRequest,
    arm_stop_deadline,
)

__all__ = [
    "QOS_DEFAULT",
    "QOS_LATCHED",
    "QOS_OVERRIDES",
    "ROS_PARAMETERS",
    "STOP_GRACE",
    "STOP_SIGNALS",
    "Body",
    "InputGuard",
    "LeanNode",
    "OpticFlowInput",
    "StopRequest",
    "_check_params_files",
    "arm_stop_deadline",
    "build_dataclass",
    "close_node",
    "declare",
    "declare_all",
    "declare_dataclass",
    "declare_read_only",
    "descriptor",
    "error_line",
    "follow_clock",
    "retune",
    "run_node",
    "spin_until",
    "unknown_overrides",
    "watch_parameters",
]
