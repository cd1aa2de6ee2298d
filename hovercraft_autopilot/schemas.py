"""What each autopilot node declares, as plain data: the parameter schemas of the graph.

One function per node (``saccade_generator``, ``intersaccadic``, ``heading_lock``,
``thrust_arbiter``) gives its declarations, :class:`~hovercraft_autopilot.params.Declared`
(name, default, type, unit, range, description), built from the cores' parameter
dataclasses so that a new field is declared as soon as it exists.  Three readers share
them, in the spirit of generate_parameter_library:

* the nodes declare their ROS parameters from them (with a ParameterDescriptor each,
  :func:`hovercraft_autopilot.nodes.common.declare_all`);
* the parameter-file validator (:mod:`hovercraft_autopilot.param_files`) checks a
  file's sections against them;
* the batch runner, the fleet and the experiments load parameter files through that
  validator (:mod:`hovercraft_sim.data.config`).

Plain Python: no rclpy, no message package, so a parameter file loads where ROS is not
installed.  The simulator's, recorder's, player's and live view's schemas are in
:mod:`hovercraft_sim.sim.schemas`, with the table of every node.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from hovercraft_autopilot.arbiter import (
    AXES,
    BatteryParams,
    paper_arbiter,
    saccade_lock_priority,
)
from hovercraft_autopilot.conventions import FUSED_HEADING as FUSED_HEADING_TOPIC
from hovercraft_autopilot.conventions import HEADING_LOCK_CMD, INTERSACCADIC_CMD, SACCADE_ACTIVE
from hovercraft_autopilot.eye_check import EyeCheckParams
from hovercraft_autopilot.heading_lock import HeadingLockParams
from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_autopilot.params import Declared, ParamSpec, declared, spec_of
from hovercraft_autopilot.saccade import SaccadeParams
from hovercraft_autopilot.thrusters import ThrusterParams
from hovercraft_autopilot.timing import EYE_RATE

# --- saccade_generator ---------------------------------------------------------------------

INITIAL_SETPOINT = ParamSpec("heading set-point before the first saccade (the corridor axis; "
                             "REP 103, counter-clockwise from east)", "rad", -math.pi, math.pi)


#: the switch of the nodes that read the heading (conventions.FUSED_HEADING_READERS)
FUSED_HEADING = Declared(
    "fused_heading", False,
    ParamSpec(f"read the heading lock's fused heading ({FUSED_HEADING_TOPIC}) in place of the "
              "compass: heading_lock.fused_heading's value (hovercraft graph and the launch "
              "file set it from it; a file that gives another is refused)"),
    read_only=True)


def saccade_generator(_values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The saccade generator's parameters: SaccadeParams' fields, its start set-point and
    which heading it reads."""
    return [*declared(SaccadeParams),
            Declared("initial_setpoint", math.pi / 2.0, INITIAL_SETPOINT, read_only=True),
            FUSED_HEADING]


# --- intersaccadic -------------------------------------------------------------------------

_END_ERROR = SaccadeParams.__dataclass_fields__["saccade_end_error"]
EYE_RATE_SPEC = ParamSpec("refresh rate of the eye whose optic flow the node receives: the "
                          "regulators' first step is one period of it (the simulator's "
                          "eye.refresh_rate)", "Hz", 0.1, 1000.0)


def intersaccadic(_values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The intersaccadic regulator's parameters: IntersaccadicParams', the thruster
    constants (``thrusters.*``), the saccade generator's end-of-saccade error, which gives
    its inhibition, the eye's refresh rate, the frozen-eye detector (``eye_check.*``) and
    which heading it reads."""
    return [*declared(IntersaccadicParams), *declared(ThrusterParams, "thrusters."),
            *declared(EyeCheckParams, "eye_check."),
            Declared("saccade_end_error", _END_ERROR.default, spec_of(_END_ERROR)),
            Declared("eye_rate", EYE_RATE, EYE_RATE_SPEC, read_only=True), FUSED_HEADING]


# --- heading_lock --------------------------------------------------------------------------

HEADING_LOCK_PERIOD = ParamSpec("control period: the heading lock's sample time", "s",
                                1e-4, 1.0)
SENSOR_TOLERANCE = ParamSpec("largest stamp difference between a compass reading and the gyro "
                             "reading paired with it", "s", 0.0, 1.0)


def heading_lock(_values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The heading lock's parameters: HeadingLockParams' (``fused_heading`` read-only: the
    saccade generator and the intersaccadic node read its topic from the start), the
    thruster constants, its sample time and the gyro pairing tolerance."""
    own = [dataclasses.replace(d, read_only=True) if d.name == "fused_heading" else d
           for d in declared(HeadingLockParams)]
    return [*own, *declared(ThrusterParams, "thrusters."),
            Declared("control_period", 0.01, HEADING_LOCK_PERIOD, read_only=True),
            Declared("sensor_tolerance", 0.005, SENSOR_TOLERANCE)]


# --- the managed nodes (thrust_arbiter, simulator) ------------------------------------------

AUTOSTART_SPEC = ParamSpec("configure and activate the node at start (false: wait, "
                           "unconfigured, for a lifecycle manager or ros2 lifecycle set)")
#: the bring-up parameter of every managed (lifecycle) node: msg_conventions.md, "Bring-up"
AUTOSTART = Declared("autostart", True, AUTOSTART_SPEC, read_only=True)


# --- thrust_arbiter ------------------------------------------------------------------------

#: Default topic of each input and lock of the paper's arbiter.
DEFAULT_TOPICS = {"heading_lock": HEADING_LOCK_CMD, "intersaccadic": INTERSACCADIC_CMD,
                  "saccade": SACCADE_ACTIVE}
ARBITER_PERIOD = ParamSpec("control period: the watchdog's period; the default heading-lock "
                           "timeout is 1.5 of it", "s", 1e-4, 1.0)
STALL_TIMEOUT = ParamSpec("wall time without any command after which one zero command is "
                          "published (time the node's process was not run is not counted)",
                          "s", 0.01, 3600.0)
INPUT_SPECS = {
    "topic": ParamSpec("topic of this input (WrenchStamped)"),
    "priority": ParamSpec("priority, higher wins", "", 0, 255),
    "timeout": ParamSpec("the input is live while its newest command is no older", "s",
                         1e-6, 3600.0),
    "axes": ParamSpec(f"axes it commands, a subset of {list(AXES)}"),
    "required": ParamSpec("nothing is commanded while this input is not live"),
    "strict": ParamSpec("use only commands stamped strictly before the arbitration time"),
}
LOCK_SPECS = {
    "topic": ParamSpec("topic of this lock (Bool)"),
    "priority": ParamSpec("while engaged, masks every input of lower priority", "", 0, 255),
    "timeout": ParamSpec("the lock expires when not refreshed for longer (0: never)", "s",
                         0.0, 3600.0),
}
GROUP_TYPES = {"topic": str, "priority": int, "timeout": float, "axes": list,
               "required": bool, "strict": bool}


def thrust_arbiter(values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The arbiter's parameters for the inputs and locks named by ``values``'
    ``input_names`` and ``lock_names`` (default: the paper's arbiter), and its bring-up's
    ``autostart`` (a managed node).  The paper's inputs
    and locks have defaults; any other needs all its ``topics.<name>.*`` or
    ``locks.<name>.*`` parameters given."""
    values = values or {}
    paper = paper_arbiter(float(values.get("control_period", 0.01)),
                          saccade_lock_priority=saccade_lock_priority())
    names = ParamSpec("names of the command inputs; each has topics.<name>.* parameters")
    lock_names = ParamSpec("names of the locks; each has locks.<name>.* parameters")
    out = [AUTOSTART,
           Declared("control_period", 0.01, ARBITER_PERIOD, read_only=True),
           Declared("stall_timeout", 2.0, STALL_TIMEOUT),
           *declared(ThrusterParams, "thrusters."),
           *declared(BatteryParams, "battery."),
           Declared("input_names", list(paper.inputs), names, read_only=True),
           Declared("lock_names", list(paper.locks), lock_names, read_only=True)]
    for name in values.get("input_names", list(paper.inputs)):
        known = paper.inputs.get(name)
        defaults = {} if known is None else {
            "topic": DEFAULT_TOPICS[name], "priority": known.priority, "timeout": known.timeout,
            "axes": list(known.axes), "required": known.required, "strict": known.strict}
        out += [Declared(f"topics.{name}.{key}", defaults.get(key), spec, read_only=True,
                         kind=GROUP_TYPES[key]) for key, spec in INPUT_SPECS.items()]
    for name in values.get("lock_names", list(paper.locks)):
        known_lock = paper.locks.get(name)
        defaults = {} if known_lock is None else {
            "topic": DEFAULT_TOPICS[name], "priority": known_lock.priority,
            "timeout": known_lock.timeout}
        out += [Declared(f"locks.{name}.{key}", defaults.get(key), spec, read_only=True,
                         kind=GROUP_TYPES[key]) for key, spec in LOCK_SPECS.items()]
    return out


#: node name -> its declarations given the values it is configured with
AUTOPILOT_SCHEMAS = {"saccade_generator": saccade_generator, "intersaccadic": intersaccadic,
                     "heading_lock": heading_lock, "thrust_arbiter": thrust_arbiter}
