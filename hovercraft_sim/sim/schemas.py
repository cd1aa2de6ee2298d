"""What each node of the package declares, as plain data, and the table of every node.

The simulator's, recorder's, player's and live view's parameter schemas are here; the
autopilot nodes' are in :mod:`hovercraft_autopilot.schemas`.  :data:`SCHEMAS` maps every
node name to the function giving its declarations
(:class:`~hovercraft_autopilot.params.Declared`: name, default, type, unit, range,
description), given the values it is configured with.  The nodes declare their ROS
parameters from these, and the parameter-file validator, the batch runner, the fleet and
the experiments check parameter files against them: plain Python, no rclpy and no message
package, so a parameter file loads where ROS is not installed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from hovercraft_autopilot.params import Declared, ParamSpec, declared
from hovercraft_autopilot.schemas import AUTOPILOT_SCHEMAS, AUTOSTART
from hovercraft_sim.sim.faults import FaultParams
from hovercraft_sim.sim.simulator import SimParams

# --- simulator -----------------------------------------------------------------------------

#: Run parameters: (name, default, spec, can change at run time).
SIMULATOR_RUN: tuple[tuple[str, Any, ParamSpec, bool], ...] = (
    ("world", "s_turn", ParamSpec("world: a shipped world's name or a world YAML path"), False),
    ("start_x", 0.5, ParamSpec("start position, x (east)", "m", -1e6, 1e6), False),
    ("start_y", 0.35, ParamSpec("start position, y (north)", "m", -1e6, 1e6), False),
    ("start_psi", math.pi / 4.0, ParamSpec("start heading (REP 103)", "rad", -math.pi, math.pi),
     False),
    ("start_setpoint", math.pi / 2.0, ParamSpec("initial heading set-point (the corridor axis); "
                                               "the saccade_generator's initial_setpoint",
                                               "rad", -math.pi, math.pi), False),
    ("seed", 0, ParamSpec("seed of the eye's and the sensors' noise", "", 0, 2**31 - 1), False),
    ("mode", "realtime", ParamSpec("realtime (paced by the wall clock) or lockstep (waits for "
                                   "each tick's command)"), False),
    ("real_time_factor", 1.0, ParamSpec("realtime mode: simulated seconds per wall second", "",
                                        0.01, 100.0), True),
    ("command_timeout", 0.1, ParamSpec("realtime mode: zero thrust when the newest command is "
                                       "older (simulated time)", "s", 0.0, 3600.0), True),
    ("lockstep_timeout", 1.0, ParamSpec("lockstep mode: wall time to wait for a tick's command "
                                        "before the flight fails (a node died or hangs; "
                                        "hovercraft graph sets 30 s)", "s", 0.001, 3600.0),
     True),
    ("wait_for_graph", False, ParamSpec("realtime mode: wait, as lockstep mode does, until "
                                        "the graph is connected before tick 0, and for tick "
                                        "0's command before the pacing starts"), False),
    ("wait_for_intersaccadic", True, ParamSpec(
        "lockstep mode: after an eye refresh, also wait for the intersaccadic/cmd stamped like "
        "it, so that the arbiter holds it at the next tick whatever the machine's load"), False),
    ("start_timeout", 20.0, ParamSpec("wall time to wait for every sensor topic and the ground "
                                      "truth to have a subscriber and the commands a publisher "
                                      "before tick 0 (lockstep mode, wait_for_graph)", "s", 0.0,
                                      3600.0), False),
    ("start_delay", 0.3, ParamSpec("wall time between the graph being connected and tick 0",
                                   "s", 0.0, 60.0), False),
    ("await_subscribers", "", ParamSpec(
        "before tick 0 (lockstep mode, wait_for_graph): comma-separated names of nodes whose "
        "subscription on every sensor topic and the ground truth the simulator must see and "
        "its publisher must have matched, with every other compatible subscription it sees "
        "(hovercraft graph names its recorder, so that the bag holds tick 0); empty: one "
        "matched subscriber a topic"), False),
    ("duration", 0.0, ParamSpec("flight duration, then timed_out (0: no limit)", "s", 0.0, 1e6),
     True),
    ("paused", False, ParamSpec("hold the simulation (no tick 0, no step) while true"), True),
)


def simulator(_values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The simulator's parameters: the run's settings and SimParams' fields (nested as
    ``hovercraft.zeta``..., the disturbances of a craft that is not ideal as
    ``disturbances.wind_force``..., each with its description, unit and range; a text
    disturbance's choices are checked when SimParams is built), new fields included, and
    its bring-up's ``autostart`` (a managed node)."""
    return [AUTOSTART, *(Declared(name, default, spec, read_only=not live)
              for name, default, spec, live in SIMULATOR_RUN),
            *declared(SimParams, read_only=True)]


# --- recorder ------------------------------------------------------------------------------

#: Chunk size [bytes, uncompressed]: about one second of the graph's data (~170 kB/s).
CHUNK_SIZE = 160 * 1024
#: Topics every ROS node has; not recorded unless named in ``topics``.
DEFAULT_EXCLUDE = r"^/(rosout|parameter_events)$"
#: (name, default, description) of the recorder's scalar parameters
RECORDER_SCALARS: tuple[tuple[str, Any, str], ...] = (
    ("output", "", "bag directory to create (default: bags/<UTC time>_recording); must not "
     "exist or be empty"),
    ("regex", "", "also record discovered topics matching this regular expression"),
    ("exclude", DEFAULT_EXCLUDE, "do not record discovered topics matching this regular "
     "expression (unless named in topics)"),
    ("graph_topics", False, "subscribe at start to every topic of the hovercraft graph in this "
     "node's namespace, before their publishers exist"),
    ("queue_depth", 1000, "subscription queue depth [messages] (keep last)"),
    ("chunk_size", CHUNK_SIZE, "MCAP chunk size [bytes, uncompressed]"),
    ("max_chunk_duration", 1.0, "close a chunk after this much log time [s] (bounds what a "
     "SIGKILL loses)"),
    ("discovery_period", 0.2, "wall time between two looks at the graph's topics [s]"),
    ("compression", "zstd", "chunk compression: zstd, lz4 or none"),
    ("drain", 0.2, "on SIGINT/SIGTERM, keep receiving for this long [s] before closing"),
)
RECORDER_TOPICS = ("topics to record (absolute, or relative to the node's namespace); none "
                   "given: every topic")


def recorder(_values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The recorder's parameters (all read-only)."""
    return [*(Declared(name, default, ParamSpec(description), read_only=True)
              for name, default, description in RECORDER_SCALARS),
            Declared("topics", None, ParamSpec(RECORDER_TOPICS), read_only=True, kind=list)]


# --- player --------------------------------------------------------------------------------

PLAYER_SCALARS: tuple[tuple[str, Any, str], ...] = (
    ("bag", "", "bag directory or .mcap file to play"),
    ("rate", 1.0, "playback speed factor (2.0: twice as fast)"),
    ("start_offset", 0.0, "start this far into the bag [s]"),
    ("loop", False, "play again from start_offset at the end"),
    ("clock", 0.0, "publish the playback time on /clock at this rate [Hz]; 0: do not"),
    ("delay", 0.0, "wall time to wait before the first message [s]"),
    ("wait_for_subscribers", 0.0, "then wait up to this long [s] until every played topic has "
     "a subscriber"),
)
PLAYER_ARRAYS: tuple[tuple[str, str], ...] = (
    ("topics", "topics to play (full names); none given: every topic"),
    ("remap", "topic remappings, each /from:=/to"),
)


def player(_values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The player's parameters (all read-only)."""
    return [*(Declared(name, default, ParamSpec(description), read_only=True)
              for name, default, description in PLAYER_SCALARS),
            *(Declared(name, None, ParamSpec(description), read_only=True, kind=list)
              for name, description in PLAYER_ARRAYS)]


# --- live_view -----------------------------------------------------------------------------

LIVE_VIEW_SCALARS: tuple[tuple[str, Any, str], ...] = (
    ("host", "127.0.0.1", "address the WebSocket server listens on"),
    ("port", 8765, "TCP port of the WebSocket server (0: any free one)"),
    ("latched_period", 1.0, "wall time between two sends of the latched topics [s]"),
)


def live_view(_values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The live view's parameters (all read-only)."""
    return [Declared(name, default, ParamSpec(description), read_only=True)
            for name, default, description in LIVE_VIEW_SCALARS]


# --- fault_relay ---------------------------------------------------------------------------

FAULT_RELAY_TOPICS = ("topics to relay (relative to the node's namespace, each a topic of the "
                      "graph): each is republished on faults/<topic> with its own QoS")
FAULT_RELAY_STREAM = ("name of the relay's fault stream, which with the seed draws the faults "
                      "(empty: the first topic)")


def fault_relay(_values: Mapping[str, Any] | None = None) -> list[Declared]:
    """The fault relay's parameters (all read-only): its topics, its stream and the faults
    (:class:`~hovercraft_sim.sim.faults.FaultParams`)."""
    return [Declared("topics", None, ParamSpec(FAULT_RELAY_TOPICS), read_only=True, kind=list),
            Declared("stream", "", ParamSpec(FAULT_RELAY_STREAM), read_only=True),
            *declared(FaultParams, read_only=True)]


#: Every node of the package: name -> its declarations given its configured values (the
#: arbiter's depend on its ``input_names`` and ``lock_names``), in
#: :data:`~hovercraft_autopilot.conventions.NODE_NAMES` order.
SCHEMAS: dict[str, Callable[[Mapping[str, Any] | None], list[Declared]]] = {
    "simulator": simulator, **AUTOPILOT_SCHEMAS, "recorder": recorder, "player": player,
    "live_view": live_view, "fault_relay": fault_relay}
