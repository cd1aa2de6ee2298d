"""``hovercraft graph --faults FILE``: message faults and node deaths injected into the graph.

The file (YAML; docs/faults.md)::

    seed: 7                     # the faults' seed (default 0): the same seed, the same faults
    topics:                     # per topic (or ``eye``: the eight facets together)
      eye:
        drop_rate: 0.2          # shares of the messages, one fate each (sum <= 1)
        duplicate_rate: 0.1
        delay_rate: 0.1
        delay: 0.03             # [s] of wall time
        reorder_rate: 0.1
        start: 1.0              # [s] of flight: faults from then on (default 0)
        end: 0.0                # [s] of flight: and before then (0: to the end)
      heading_lock/cmd: {drop_rate: 0.05}
    nodes:                      # per autopilot node
      heading_lock:
        kill_at: 2.0            # [s] SIGKILL then
        restart_at: 3.0         # [s] started again then (optional)
        restart: warm           # warm (default: a standby process makes its node) or cold
        clock: simulated        # simulated (s of flight, default) or wall (s after the start)

Each ``topics`` entry becomes a fault relay (:mod:`hovercraft_sim.nodes.fault_relay_node`,
node ``fault_relay_<topic>``, its parameters in a file of its own), and every subscriber of
the topic in the graph (:data:`SUBSCRIBERS`; the recorder, the live view and the monitor
excepted: they keep the topic as published) is remapped to ``faults/<topic>``.  Each
``nodes`` entry is carried out by :class:`FaultScheduler` while the flight runs.  Every
field is checked here, before any node starts (:func:`read_faults`): a bad topic, node,
rate or time is one line naming the file, the field and the value (exit 2).
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hovercraft_autopilot import conventions as topics
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.params import coerce, declared
from hovercraft_sim.errors import GraphError, UsageError
from hovercraft_sim.sim.faults import FaultParams, faulted

#: The node module of the relays.
RELAY_MODULE = "hovercraft_sim.nodes.fault_relay_node"
#: The eight facet topics, relayed together under this name (one fate per eye refresh).
EYE = "eye"
EYE_TOPICS = tuple(topics.facet_topic(n) for n in FACET_NAMES)
#: Every topic a relay may sit on: the control loop's, each with the graph's nodes that
#: subscribe to it (and are remapped to the relay's output).
SUBSCRIBERS: dict[str, tuple[str, ...]] = {
    **{t: ("intersaccadic", "saccade_generator") for t in EYE_TOPICS},
    topics.IMU: ("heading_lock",),
    topics.BATTERY: ("thrust_arbiter",),
    topics.COMPASS: ("heading_lock", "intersaccadic", "saccade_generator"),
    topics.FUSED_HEADING: ("intersaccadic", "saccade_generator"),
    topics.HEADING_SETPOINT: ("heading_lock", "intersaccadic"),
    topics.SACCADE_ACTIVE: ("thrust_arbiter",),
    topics.INTERSACCADIC_CMD: ("thrust_arbiter", "simulator"),
    topics.HEADING_LOCK_CMD: ("thrust_arbiter",),
    topics.CMD_WRENCH: ("simulator",),
    topics.LIFT_FAN: ("simulator",),
}
#: The nodes a file may kill and restart.
KILLABLE = ("thrust_arbiter", "heading_lock", "intersaccadic", "saccade_generator")
CLOCKS = ("simulated", "wall")
#: How a node is restarted: ``warm``, by a standby process started with the graph, which
#: has joined the DDS graph and loaded its first kernel and makes its node when told (about
#: 40 ms of CPU); ``cold``, as ``python -m`` at the restart's time (about 1.5 s of CPU,
#: and the running graph's discovery of a new participant: docs/faults.md, "A restart's
#: start-up").
RESTARTS = ("warm", "cold")
_TOP_KEYS = ("seed", "topics", "nodes")
_NODE_KEYS = ("kill_at", "restart_at", "restart", "clock")
#: [s] the longest time a kill or restart may be set at
_MAX_TIME = 1e6
#: [s] of flight: how far the scheduler's seconds of flight may run ahead of the newest
#: ``/clock`` received (two control periods).  Unbounded, they ran ahead of a simulator held
#: off the cores (2 s of wall time for 1 s of flight, in a loaded suite): a kill due at 3.5 s
#: of flight was carried out at about 1.9 s, and recorded at 3.5 s.
MAX_AHEAD = 0.02


@dataclass(frozen=True)
class Relay:
    """One fault relay: its name in the file (a topic, or ``eye``), its topics, its faults."""

    key: str
    topics: tuple[str, ...]
    faults: FaultParams

    @property
    def node_name(self) -> str:
        """``fault_relay_eye``, ``fault_relay_heading_lock_cmd``."""
        return "fault_relay_" + self.key.replace("/", "_")

    def parameters(self) -> dict[str, Any]:
        """The relay node's parameters."""
        f = self.faults
        return {"topics": list(self.topics), "stream": self.key,
                **{name: getattr(f, name) for name in FaultParams.__dataclass_fields__},
                "use_sim_time": True, "start_type_description_service": False}


@dataclass(frozen=True)
class NodeFault:
    """A node killed (SIGKILL) at ``kill_at`` and, if given, started again at ``restart_at``
    [s] on ``clock`` (simulated: seconds of flight; wall: seconds after the start), by
    ``restart`` (:data:`RESTARTS`)."""

    node: str
    kill_at: float
    restart_at: float | None = None
    clock: str = "simulated"
    restart: str = "warm"       #: :data:`RESTARTS`


@dataclass(frozen=True)
class FaultPlan:
    """What ``--faults FILE`` injects."""

    path: Path
    seed: int = 0
    relays: tuple[Relay, ...] = ()
    nodes: tuple[NodeFault, ...] = ()
    relayed: dict[str, str] = field(default_factory=dict)   #: topic -> its relay's key
    clock_origin: float = 0.0                               #: [s] simulated time of tick 0

    def remaps(self, node: str) -> list[str]:
        """The ``-r topic:=faults/topic`` arguments of ``node``: every relayed topic it
        subscribes to."""
        out: list[str] = []
        for topic in self.relayed:
            if node in SUBSCRIBERS[topic]:
                out += ["-r", f"{topic}:={faulted(topic)}"]
        return out

    def endpoints(self) -> dict[str, tuple[int, int]]:
        """The endpoints the graph shows once the autopilot nodes and the relays are up
        (:data:`~hovercraft_autopilot.conventions.AUTOPILOT_ENDPOINTS` with each relayed
        topic's autopilot subscribers moved to the relay's output, which the relay
        subscribes to the topic for): relative topic -> (publishers, subscribers)."""
        out = dict(topics.AUTOPILOT_ENDPOINTS)
        for topic in self.relayed:
            pubs, _subs = out.get(topic, (0, 0))
            out[topic] = (pubs, 1)
            out[faulted(topic)] = (1, sum(1 for n in SUBSCRIBERS[topic] if n in KILLABLE))
        return out


def _fail(path: Path, where: str, message: str) -> UsageError:
    return UsageError(f"--faults {path}: {where}: {message}")


def read_faults(path: Path, duration: float = 0.0, clock_origin: float = 0.0) -> FaultPlan:
    """The file ``path`` checked (UsageError: one line naming the file, the field and the
    value).  ``duration`` [s] (0: none): a simulated kill or restart after it is refused;
    ``clock_origin`` [s]: the simulated time of tick 0, added to ``start`` and ``end``
    (seconds of flight in the file, stamps on the relay)."""
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as e:
        raise UsageError(f"--faults {path}: cannot read the file ({e.strerror})") from e
    except yaml.YAMLError as e:
        raise UsageError(f"--faults {path}: not valid YAML ({str(e).splitlines()[0]})") from e
    if not isinstance(doc, dict):
        raise UsageError(f"--faults {path}: expected a mapping with {', '.join(_TOP_KEYS)}, "
                         f"got {doc!r}")
    for key in doc:
        if key not in _TOP_KEYS:
            raise _fail(path, str(key), f"unknown field (the fields are {', '.join(_TOP_KEYS)})")
    seed_spec = next(d for d in declared(FaultParams) if d.name == "seed")
    try:
        seed = coerce("seed", seed_spec, doc.get("seed", 0))
    except ParameterError as e:
        raise UsageError(f"--faults {path}: {str(e).replace('seed.seed', 'seed', 1)}") from e
    relays, relayed = _relays(path, _mapping(path, "topics", doc.get("topics")), seed,
                              clock_origin)
    nodes = _nodes(path, _mapping(path, "nodes", doc.get("nodes")), duration)
    if not relays and not nodes:
        raise UsageError(f"--faults {path}: no fault: give topics or nodes")
    return FaultPlan(path, seed, relays, nodes, relayed, clock_origin)


def _mapping(path: Path, where: str, value: Any) -> Mapping[Any, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise _fail(path, where, f"expected a mapping, got {value!r}")
    return value


def _relays(path: Path, doc: Mapping[Any, Any], seed: int,
            origin: float) -> tuple[tuple[Relay, ...], dict[str, str]]:
    specs = {d.name: d for d in declared(FaultParams) if d.name != "seed"}
    relays: list[Relay] = []
    relayed: dict[str, str] = {}
    for key, body in doc.items():
        where = f"topics.{key}"
        if key != EYE and key not in SUBSCRIBERS:
            raise _fail(path, where, f"{key!r} is not a topic a relay can sit on (eye, "
                        f"{', '.join(t for t in SUBSCRIBERS if t not in EYE_TOPICS)}, or one "
                        "facet eye/<name>)")
        names = EYE_TOPICS if key == EYE else (key,)
        for topic in names:
            if topic in relayed:
                raise _fail(path, where, f"{topic} is relayed by topics.{relayed[topic]} "
                            "already")
            relayed[topic] = key
        body = _mapping(path, where, body)
        values: dict[str, Any] = {}
        for name, value in body.items():
            d = specs.get(name)
            if d is None:
                raise _fail(path, f"{where}.{name}", f"unknown field (the fields are "
                            f"{', '.join(specs)})")
            try:
                values[name] = coerce(where, d, value)
            except ParameterError as e:
                raise UsageError(f"--faults {path}: {e}") from e
        if not any(values.get(f"{k}_rate", 0.0) for k in ("drop", "duplicate", "delay",
                                                         "reorder")):
            raise _fail(path, where, "no rate above 0: give drop_rate, duplicate_rate, "
                        "delay_rate or reorder_rate")
        for name in ("start", "end"):
            if values.get(name):
                values[name] += origin
        try:
            faults = FaultParams(**values, seed=seed)
        except ParameterError as e:
            text = str(e).replace("FaultParams.", f"{where}.", 1)
            if origin:
                text += f" (start and end as stamps: {origin!r} s added)"
            raise UsageError(f"--faults {path}: {text}") from e
        relays.append(Relay(str(key), names, faults))
    return tuple(relays), relayed


def _time(path: Path, where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not 0.0 <= value <= _MAX_TIME:
        raise _fail(path, where, f"{value!r} is not a time in 0..{_MAX_TIME:g} s")
    return float(value)


def _nodes(path: Path, doc: Mapping[Any, Any], duration: float) -> tuple[NodeFault, ...]:
    out = []
    for name, body in doc.items():
        where = f"nodes.{name}"
        if name not in KILLABLE:
            raise _fail(path, where, f"{name!r} is not a node that can be killed (the nodes "
                        f"are {', '.join(KILLABLE)})")
        body = _mapping(path, where, body)
        for key in body:
            if key not in _NODE_KEYS:
                raise _fail(path, f"{where}.{key}", f"unknown field (the fields are "
                            f"{', '.join(_NODE_KEYS)})")
        if "kill_at" not in body:
            raise _fail(path, f"{where}.kill_at", "missing (when to kill the node [s])")
        clock = body.get("clock", "simulated")
        if clock not in CLOCKS:
            raise _fail(path, f"{where}.clock", f"{clock!r} is not one of {', '.join(CLOCKS)}")
        restart = body.get("restart", RESTARTS[0])
        if restart not in RESTARTS:
            raise _fail(path, f"{where}.restart", f"{restart!r} is not one of "
                        f"{', '.join(RESTARTS)}")
        kill_at = _time(path, f"{where}.kill_at", body["kill_at"])
        restart_at = None
        if body.get("restart_at") is not None:
            restart_at = _time(path, f"{where}.restart_at", body["restart_at"])
            if restart_at <= kill_at:
                raise _fail(path, f"{where}.restart_at", f"{restart_at!r} s is not after "
                            f"kill_at {kill_at!r} s")
        if clock == "simulated" and duration > 0:
            for key, at in (("kill_at", kill_at), ("restart_at", restart_at)):
                if at is not None and at >= duration:
                    raise _fail(path, f"{where}.{key}", f"{at!r} s is not within the "
                                f"flight's --duration {duration:g} s")
        out.append(NodeFault(str(name), kill_at, restart_at, clock, restart))
    return tuple(out)


def write_relay_params(relay: Relay, path: Path) -> None:
    """The relay's parameter file: one ``/**`` section (its process holds only it; its
    parameters' names have no groups)."""
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": relay.parameters()}},
                                   sort_keys=True))


# --- node deaths ---------------------------------------------------------------------------

class FaultScheduler:
    """Kills and restarts the nodes of a :class:`FaultPlan` when their time comes.

    ``children``: the graph's node processes (:class:`~.processes.Child`, by name; a
    restarted node takes its predecessor's place); ``flight_time()``: seconds of flight
    the monitor has seen (None before tick 0); ``restart(name, n)``: starts node ``name``
    again for the ``n``-th time and returns its Child.  A kill carried out late delays its
    restart (on the same clock) as much: the node stays dead for ``restart_at - kill_at``
    at least.  Each event is printed on stderr
    and kept in :attr:`events` (and ``events_path``, JSON, with the processes' ids in
    ``pids_path``)."""

    def __init__(self, plan: FaultPlan, children: list[Any],
                 flight_time: Callable[[], float | None], restart: Callable[[str, int], Any],
                 events_path: Path | None = None, pids_path: Path | None = None) -> None:
        self._children = children
        self._flight_time = flight_time
        self._restart = restart
        self._started = time.monotonic()
        self._events_path = events_path
        self._pids_path = pids_path
        #: (node, action, at [s], clock), in file order; done ones removed
        self._due: list[tuple[str, str, float, str]] = []
        for f in plan.nodes:
            self._due.append((f.node, "kill", f.kill_at, f.clock))
            if f.restart_at is not None:
                self._due.append((f.node, "restart", f.restart_at, f.clock))
        self._restarts: dict[str, int] = {}
        #: node -> the time [s, on its restart's clock] before which it is not restarted
        self._dead_until: dict[str, float] = {}
        self.events: list[dict[str, Any]] = []

    def poll(self) -> None:
        """Carry out every kill and restart whose time has come."""
        if not self._due:
            return
        flight = self._flight_time()
        wall = time.monotonic() - self._started
        for item in list(self._due):
            node, action, at, clock = item
            now = wall if clock == "wall" else flight
            if now is None or now < at:
                continue
            if action == "restart" and any(d[0] == node and d[1] == "kill" for d in self._due):
                continue                                # its kill first
            if action == "restart" and now < self._dead_until.get(node, 0.0):
                continue                                # dead as long as the file says
            self._due.remove(item)
            index = next(i for i, c in enumerate(self._children) if c.name == node)
            child = self._children[index]
            if action == "kill":
                # a kill carried out late (this process held off the cores) delays its
                # restart as much: the node is dead for restart_at - kill_at at least
                restart = next((d for d in self._due if d[0] == node and d[1] == "restart"),
                               None)
                if restart is not None and restart[3] == clock and now is not None:
                    self._dead_until[node] = now + (restart[2] - at)
                pid = child.process.pid
                if child.process.poll() is None:
                    os.kill(pid, signal.SIGKILL)
                child.process.wait()
                child.log.close()
            else:
                n = self._restarts[node] = self._restarts.get(node, 0) + 1
                child = self._children[index] = self._restart(node, n)
                pid = child.process.pid
            self._record(node, action, at, clock, flight, wall, pid)

    def _record(self, node: str, action: str, at: float, clock: str, flight: float | None,
                wall: float, pid: int) -> None:
        verb = "killed (SIGKILL)" if action == "kill" else f"restarted (pid {pid})"
        shown = f"{flight:.2f} s of flight" if flight is not None else "before tick 0"
        print(f"faults: {node} {verb} at {shown} ({wall:.2f} s of wall time; due at "
              f"{at:g} s, {clock})", file=sys.stderr, flush=True)
        self.events.append({"node": node, "action": action, "due": at, "clock": clock,
                            "flight_time": flight, "wall_time": wall, "pid": pid})
        if self._events_path is not None:
            self._events_path.write_text(json.dumps(self.events, indent=2))
        if self._pids_path is not None:
            self._pids_path.write_text(json.dumps({c.name: c.process.pid
                                                   for c in self._children}))


# --- warm restarts -------------------------------------------------------------------------

@dataclass
class Standby:
    """The warm spare of a node to be restarted (``restart: warm``): its process, started
    with the graph as ``python -m`` with
    :data:`~hovercraft_autopilot.environment.STANDBY_VARIABLE`, joins the DDS graph with a
    hidden placeholder node, loads its first kernel and stands by until :meth:`release`
    (:func:`hovercraft_autopilot.nodes.process.stand_by`); ``sock``: the graph's end of its
    socket."""

    child: Any                  #: its Child (named as the node it will be)
    sock: socket.socket
    standing_by: bool = False   #: its byte has come
    released: bool = False

    def poll(self) -> bool:
        """Whether it stands by; GraphError if its process ended before it did."""
        from hovercraft_autopilot.environment import STANDING_BY

        if not self.standing_by and select.select([self.sock], [], [], 0)[0]:
            self.standing_by = self.sock.recv(1) == STANDING_BY
        code = self.child.process.poll()
        if not self.standing_by and code is not None:
            raise GraphError(f"the standby of {self.child.name} exited with code {code} "
                             f"before it stood by:\n{self.child.tail()}")
        return self.standing_by

    def release(self) -> Any:
        """Tell it to make its node; returns its Child."""
        from hovercraft_autopilot.environment import GO

        self.sock.sendall(GO)
        self.sock.close()
        self.released = True
        return self.child


def start_standbys(plan: FaultPlan, params_file: Path, env: dict[str, str], log_dir: Path,
                   group: int, rt_priority: int) -> list[Standby]:
    """One standby per warm restart of ``plan``, in the nodes' process group, its log the
    restarted node's (``<node>.restart1.log``).  Normally scheduled while it starts, under
    the loop's SCHED_FIFO priority from its standing by (as the graph's first nodes enter it
    once started)."""
    from hovercraft_autopilot.environment import STANDBY_VARIABLE
    from hovercraft_sim.commands.graph.processes import AUTOPILOT_NODES, start_node

    modules = dict(AUTOPILOT_NODES)
    out = []
    for f in plan.nodes:
        if f.restart_at is None or f.restart != "warm":
            continue
        ours, theirs = socket.socketpair()
        try:
            child = start_node(f.node, modules[f.node], params_file,
                               {**env, STANDBY_VARIABLE: str(theirs.fileno())}, log_dir, group,
                               rt_priority, plan.remaps(f.node), log_name=f"{f.node}.restart1",
                               pass_fds=(theirs.fileno(),))
        except BaseException:
            ours.close()
            raise
        finally:
            theirs.close()
        out.append(Standby(child, ours))
    return out


def wait_standbys(standbys: list[Standby], wait: Callable[[float], Any],
                  deadline: float) -> None:
    """Until every standby stands by (``wait(seconds)`` between looks: the monitor's spin);
    GraphError if one ended or ``deadline`` (monotonic [s]) passed."""
    while not all(s.poll() for s in standbys):
        if time.monotonic() > deadline:
            late = ", ".join(s.child.name for s in standbys if not s.standing_by)
            raise GraphError(f"the standby of {late} did not stand by in time")
        wait(0.05)


def stop_standbys(standbys: list[Standby]) -> None:
    """Stop the standbys never released: their socket closed (each then ends by itself),
    then SIGINT and on as for any node (:func:`~.processes.stop_nodes`)."""
    from hovercraft_sim.commands.graph.processes import stop_nodes

    spare = [s for s in standbys if not s.released]
    for s in spare:
        s.sock.close()
    stop_nodes([s.child for s in spare], grace=2.0)


# --- the graph's hooks ---------------------------------------------------------------------

def start_relays(plan: FaultPlan, work: Path, env: dict[str, str], log_dir: Path, group: int,
                 rt_priority: int, spawner: Any = None) -> list[Any]:
    """Start one relay process per relay of ``plan`` (its parameter file in ``work``), in
    the nodes' process group, at the control loop's priority: their Children."""
    from hovercraft_sim.commands.graph.processes import start_node

    children = []
    for relay in plan.relays:
        params = work / f"{relay.node_name}.yaml"
        write_relay_params(relay, params)
        children.append(start_node(relay.node_name, RELAY_MODULE, params, env, log_dir, group,
                                   rt_priority, ["-r", f"__node:={relay.node_name}"],
                                   spawner=spawner))
    return children


class ClockFollower:
    """The simulator's newest ``/clock`` [ns] and when this process's middleware received it
    [s, system clock], from a keep-last 1 subscription on the monitor's node
    (:func:`follow_clock`).

    :meth:`newest` takes what the subscription holds itself, not through the monitor's
    executor: the executor hands it a message after every pose, set-point and diagnostic
    before it, and this process runs at a lowered priority, so on a loaded machine its
    callbacks run up to seconds behind the flight (a kill recorded at 1.02 s of flight,
    from the newest clock the callbacks had seen, was carried out at the flight's end,
    5.5 s: no outage in the bag).  What the middleware holds is at most one message old."""

    def __init__(self, subscription: Any) -> None:
        self.subscription = subscription    #: rclpy Subscription, or None (a unit test's)
        self._newest: tuple[int, float] | None = None

    def on_clock(self, message: Any, info: dict[str, Any]) -> None:
        """The subscription's callback (the executor's take)."""
        from hovercraft_autopilot.messages import time_ns

        received = (time_ns(message.clock), int(info["received_timestamp"]) * 1e-9)
        if self._newest is None or received[0] >= self._newest[0]:
            self._newest = received

    def newest(self) -> tuple[int, float] | None:
        """(stamp [ns], received [s, system clock]) of the newest ``/clock``, or None before
        the first one."""
        sub = self.subscription
        if sub is not None:
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    self.on_clock(*taken)
        return self._newest


def follow_clock(monitor: Any) -> ClockFollower:
    """Follow the simulator's ``/clock`` on the monitor's node (:class:`ClockFollower`).
    Made before the nodes start, and the clock starts only once the simulator's writer
    has matched its reader (the graph puts its subscription in the monitor's
    :attr:`~.monitor.FlightMonitor.matched`): made at the clock's release, its reader was
    matched seconds into the flight on a loaded machine, and the flight's time meanwhile
    came from the monitor's backlog of poses (a kill due at 3 s of flight carried out at the
    flight's end, 8 s).

    Why the reception time: the flight's time is the newest clock's stamp, not the time
    this process read it.  In realtime mode it is that stamp plus the wall time since its
    reception, times the real-time factor, but at most :data:`MAX_AHEAD` beyond it: a
    simulator held off the cores does not keep the wall clock's pace, and a kill must not
    come before its time of flight."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    follower = ClockFollower(None)
    follower.subscription = monitor.node.create_subscription(
        Clock, topics.CLOCK, follower.on_clock,
        QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                   reliability=ReliabilityPolicy.BEST_EFFORT))
    return follower


def scheduler_for(plan: FaultPlan, run: Any, monitor: Any, children: list[Any],
                  params_file: Path, env: dict[str, str], log_dir: Path,
                  work: Path, clock: ClockFollower,
                  standbys: list[Standby] | None = None) -> FaultScheduler:
    """The scheduler of ``plan``'s node faults in a running graph (``run``: its RunPlan;
    ``monitor``: its FlightMonitor; the seconds of flight come from ``clock``, the
    simulator's newest ``/clock`` (:func:`follow_clock`), and in realtime mode the wall
    time since it was taken)."""
    from hovercraft_autopilot.timing import ns_to_seconds
    from hovercraft_sim.commands.graph.processes import AUTOPILOT_NODES, start_node

    modules = dict(AUTOPILOT_NODES)
    pace = run.rtf if run.mode == "realtime" else 0.0

    def flight_time() -> float | None:
        last = monitor.poses.last_stamp()
        seen = [] if last is None else [ns_to_seconds(last)]
        newest = clock.newest()
        if newest is not None:
            ns, taken = newest
            ahead = min(pace * max(time.time() - taken, 0.0), MAX_AHEAD)
            seen.append(ns_to_seconds(ns) + ahead)
        return max(seen) - plan.clock_origin if seen else None

    # A warm restart releases the node's standby: it has joined the graph and loaded its
    # first kernel, so what is left is the node itself (about 0.1 s to its first command,
    # against 0.7-1.6 s cold: docs/faults.md, "A restart's start-up").  A cold one, or one
    # whose standby has ended, starts ``python -m`` under the loop's SCHED_FIFO priority at
    # once: started under normal scheduling beside a running loop it got only what the loop
    # left.  Not forked from the spawner: a forked process is a new participant too, and
    # forked restarts rejoined later (1.4-1.8 s) than ``python -m`` ones.
    def restart(name: str, n: int) -> Any:
        spare = next((s for s in standbys or () if s.child.name == name and not s.released),
                     None)
        log_name = f"{name}.restart{n}"
        if spare is not None:
            code = spare.child.process.poll()
            if code is None:
                return spare.release()
            print(f"faults: the standby of {name} had exited with code {code}: {name} "
                  "restarted cold", file=sys.stderr, flush=True)
            log_name += ".cold"
        return start_node(name, modules[name], params_file, env, log_dir, children[0].group,
                          run.rt_priority, plan.remaps(name), log_name=log_name,
                          fifo_at_once=True)

    return FaultScheduler(plan, children, flight_time, restart, work / "faults.json",
                          work / "pids.json")
