"""``hovercraft graph``: bring up the whole ROS 2 node graph, fly one flight, summarise it.

``ros2 launch`` is not on PyPI, so this is the bring-up: every node runs as its own OS
process (``python -m <module> --ros-args ...``), in the namespace ``/hovercraft``, on a
ROS domain of its own (ROS_DOMAIN_ID: a free one near the process id, unless
``--domain-id``), with discovery kept on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
and Fast DDS over UDP (no shared memory).  The recorder (unless ``--no-record``) and the
autopilot nodes start first; once the graph shows all their endpoints the simulator starts,
paused, and a small monitor node in this process un-pauses it once it receives the ground
truth itself.  The monitor follows ``ground_truth/odom``, ``heading_setpoint`` and
``sim/outcome`` (at a lower CPU priority: it is off the control loop's critical path); at
the flight's end (exit, collision, leaving the world, ``--duration``) every node gets SIGINT
(then SIGTERM, SIGKILL), the simulator first and the recorder last, and the summary of
``hovercraft run`` is printed, computed from what the monitor received, with the real-time
factor it measured (on stderr), then the run's watchdog trips and missed control deadlines
from ``/diagnostics``.  ``--live`` adds the Foxglove live view (:mod:`hovercraft_sim.live`).
With ``--out DIR`` the node logs, ``trajectory.csv`` (the
ground truth of every tick, exact decimal floats), ``summary.json`` and ``pids.json`` are
kept there, and the bag goes there instead of ``bags/``.

Parameters: ``--params FILE`` is a parameter file as ``hovercraft run`` reads it (one
section per node name, or ``/**``; :mod:`hovercraft_sim.config`).  Its values, the run's
flags and the couplings the batch runner makes (the thruster constants and the control
period are the simulator's; the intersaccadic node's inhibition threshold is the saccade
generator's ``saccade_end_error``; the saccade lock's priority follows the intersaccadic
``inhibit`` mode) are written into one generated file in the standard form, under
``/**/<node>`` keys, which every node loads with ``--params-file``.

Exit status: 0 when the craft exited the corridor, 1 when it collided, left the world,
timed out or a node died, 2 on bad arguments (one line naming the flag and the value),
128 + N when stopped by signal N (SIGINT, SIGTERM, SIGHUP).

Owning the nodes: every node runs in one process group of its own (not the terminal's, so a
Ctrl-C or a closed terminal reaches this process, which then stops the nodes in order and
closes the bag), and on Linux with a parent-death signal (SIGTERM), so that the nodes stop
and the recorder closes the bag even when this process is killed with SIGKILL.  SIGINT,
SIGTERM and SIGHUP stop the flight: the nodes are stopped as at a flight's end (the
recorder last, which closes the bag) and the process exits with 128 + the signal number.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import fcntl
import itertools
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml

from hovercraft_autopilot import conventions as topics
from hovercraft_autopilot.arbiter import saccade_lock_priority
from hovercraft_autopilot.conventions import AUTOPILOT_ENDPOINTS, GRAPH_TOPICS, NAMESPACE, full_name
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_autopilot.saccade import SaccadeEvent, SaccadeParams
from hovercraft_sim.errors import GraphError, HovercraftError, UsageError
from hovercraft_sim.flight import FlightResult
from hovercraft_sim.simulator import DEADLINE_PATTERN

#: (node name, module), in start order; the simulator starts last and stops first.
AUTOPILOT_NODES = (
    ("thrust_arbiter", "hovercraft_autopilot.nodes.thrust_arbiter_node"),
    ("heading_lock", "hovercraft_autopilot.nodes.heading_lock_node"),
    ("intersaccadic", "hovercraft_autopilot.nodes.intersaccadic_node"),
    ("saccade_generator", "hovercraft_autopilot.nodes.saccade_generator_node"),
)
SIMULATOR_NODE = ("simulator", "hovercraft_sim.nodes.simulator_node")
RECORDER_NODE = ("recorder", "hovercraft_sim.nodes.recorder_node")
LIVE_NODE = ("live_view", "hovercraft_sim.live")
EXIT_OK, EXIT_FLIGHT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
#: Realtime mode: SCHED_FIFO priority of the control loop's nodes (see docs/benchmarks.md).
RT_PRIORITY = 10
_DOMAINS = range(1, 101)


class Stopped(BaseException):
    """SIGINT, SIGTERM or SIGHUP arrived: stop the nodes, close the bag, exit 128 + signum.

    A BaseException, like KeyboardInterrupt, so that no ``except Exception`` swallows it."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum

    @property
    def name(self) -> str:
        """The signal's name (``SIGTERM``)."""
        return signal.Signals(self.signum).name


#: The signals that stop a run (SIGINT: Ctrl-C; SIGHUP: the terminal closed).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``hovercraft graph``."""
    parser.add_argument("--world", default="s_turn", help="shipped world name or world file")
    parser.add_argument("--start", help="x,y,psi_deg[,setpoint_deg] (m, m, deg, deg)")
    parser.add_argument("--start-set", help="take the start pose from the world's start set")
    parser.add_argument("--index", type=int, default=0, help="pose index in --start-set")
    parser.add_argument("--seed", type=int, default=0, help="noise seed")
    parser.add_argument("--duration", type=float, default=90.0, help="longest flight [s]")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                        help="lockstep: deterministic, as fast as the graph goes; realtime: "
                        "paced by the wall clock")
    parser.add_argument("--rtf", type=float, default=1.0,
                        help="realtime mode: real-time factor (simulated s per wall s)")
    parser.add_argument("--rt-priority", type=int, default=RT_PRIORITY,
                        help="realtime mode: run the simulator and the autopilot nodes under "
                        "SCHED_FIFO at this priority (1-99; 0: normal scheduling), the "
                        "recorder one below; refused without the privilege, then they run "
                        "at normal priority")
    parser.add_argument("--params", help="parameter file (config/*.yaml format)")
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS_DOMAIN_ID (default: a free one for this run)")
    parser.add_argument("--no-record", action="store_true", help="do not record a bag")
    parser.add_argument("--out", help="directory for the bag (default: bags/), the node logs, "
                        "trajectory.csv and summary.json (default: only the bag is kept)")
    parser.add_argument("--plot", action="store_true",
                        help="draw the recorded flight to <bag>/flight.png")
    parser.add_argument("--live", action="store_true",
                        help="stream the flight to Foxglove (WebSocket server on --live-port; "
                        "needs foxglove-sdk: pip install 'saccadic_hovercraft[live]')")
    parser.add_argument("--live-port", type=int, default=8765,
                        help="TCP port of the live view (default 8765)")
    parser.add_argument("--wall-timeout", type=float, default=None,
                        help="give up after this many wall seconds (default: from --duration)")


# --- arguments -----------------------------------------------------------------------------

@dataclass
class RunPlan:
    """What one run does, resolved from the arguments."""

    world: Any
    world_arg: str
    start: Any                              #: StartPose
    seed: int
    duration: float
    mode: str
    rtf: float
    domain_id: int | None
    out: Path | None
    wall_timeout: float
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    bag: Path | None = None                 #: where the recorder writes, None: no recording
    plot: bool = False
    live_port: int | None = None            #: the live view's port, None: no live view
    rt_priority: int = 0                    #: SCHED_FIFO priority of the loop's nodes, 0: off


def _usage(flag: str, message: str) -> HovercraftError:
    return UsageError(f"{flag}: {message}")


def plan_run(args: argparse.Namespace) -> RunPlan:
    """Check the arguments (UsageError/WorldError/ParameterError name the flag or file)."""
    from hovercraft_sim.args import (
        check_duration,
        check_out_dir,
        check_seed,
        make_start,
        parse_start,
    )
    from hovercraft_sim.config import load_params, read_node_sections
    from hovercraft_sim.world.loading import load_world

    check_duration(args.duration)
    check_seed(args.seed)
    if args.out:
        check_out_dir(Path(args.out))
    if not (math.isfinite(args.rtf) and 0.01 <= args.rtf <= 100.0):
        raise _usage("--rtf", f"{args.rtf!r} is not in [0.01, 100]")
    if not 0 <= args.rt_priority <= 99:
        raise _usage("--rt-priority", f"{args.rt_priority!r} is not in 0..99")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise _usage("--domain-id", f"{args.domain_id!r} is not in 0..232")
    world = load_world(args.world)
    if args.start is not None and args.start_set is not None:
        raise _usage("--start", "give either --start or --start-set, not both")
    if args.start_set is not None:
        if args.start_set not in world.start_sets:
            raise _usage("--start-set", f"world {world.name} has no start set "
                         f"{args.start_set!r}; it has {sorted(world.start_sets)}")
        poses = world.start_sets[args.start_set].poses
        if not 0 <= args.index < len(poses):
            raise _usage("--index", f"{args.index!r} is not in 0..{len(poses) - 1}")
        start = poses[args.index]
    else:
        if args.start is None:
            raise _usage("--start", "--start or --start-set is required")
        start = make_start(world, *parse_start(args.start))
    sections: dict[str, dict[str, Any]] = {}
    if args.params:
        try:    # the nodes' own validator, then the dataclasses: before any node starts
            sections = read_node_sections(args.params)
            load_params(args.params)
        except HovercraftError as e:
            raise _usage("--params", str(e)) from e
    wall = args.wall_timeout if args.wall_timeout is not None else \
        60.0 + 10.0 * args.duration / (args.rtf if args.mode == "realtime" else 1.0)
    if not (math.isfinite(wall) and wall > 0):
        raise _usage("--wall-timeout", f"{args.wall_timeout!r} must be positive")
    bag = None
    if not args.no_record:
        from hovercraft_sim.recording import default_bag_dir

        root = Path(args.out) if args.out else Path("bags")
        check_out_dir(root, "--out" if args.out else "--out (default bags/)")
        bag = default_bag_dir(world.name, root).resolve()
    elif args.plot:
        raise _usage("--plot", "needs the recording (drop --no-record)")
    live_port = None
    if getattr(args, "live", False):
        from hovercraft_sim.foxglove_layout import INSTALL_HINT, foxglove_available

        if not foxglove_available():
            raise _usage("--live", INSTALL_HINT)
        if not 0 <= args.live_port <= 65535:
            raise _usage("--live-port", f"{args.live_port!r} is not in 0..65535")
        live_port = args.live_port
    return RunPlan(world, str(args.world), start, args.seed, args.duration, args.mode,
                   args.rtf, args.domain_id, Path(args.out) if args.out else None, wall,
                   sections, bag, bool(args.plot), live_port,
                   args.rt_priority if args.mode == "realtime" else 0)


def node_parameters(plan: RunPlan) -> dict[str, dict[str, Any]]:
    """Every node's parameters for this run: the params file's sections, the flags, and the
    couplings of the batch runner (see the module docstring).  {node: {name: value}}."""
    common = dict(plan.sections.get("**", {}))
    out: dict[str, dict[str, Any]] = {}
    for name, _module in (*AUTOPILOT_NODES, SIMULATOR_NODE, RECORDER_NODE):
        out[name] = {**common, **plan.sections.get(name, {})}
    if plan.bag is None:
        del out["recorder"]
    else:
        out["recorder"].update(output=str(plan.bag), graph_topics=True)
    sim = out["simulator"]
    s = plan.start
    sim.update(world=plan.world_arg, start_x=float(s.x), start_y=float(s.y),
               start_psi=float(s.psi), start_setpoint=float(s.psi_set), seed=int(plan.seed),
               mode=plan.mode, real_time_factor=float(plan.rtf), wait_for_graph=True,
               paused=True,
               duration=float(plan.duration))
    out["saccade_generator"]["initial_setpoint"] = float(s.psi_set)
    end_error = out["saccade_generator"].get("saccade_end_error",
                                             SaccadeParams().saccade_end_error)
    out["intersaccadic"]["saccade_end_error"] = float(end_error)
    inhibit = out["intersaccadic"].get("inhibit", IntersaccadicParams().inhibit)
    out["thrust_arbiter"]["locks.saccade.priority"] = saccade_lock_priority(inhibit)
    thrusters = {k[len("hovercraft."):]: v for k, v in sim.items()
                 if k.startswith("hovercraft.thrusters.")}
    for name in ("intersaccadic", "heading_lock", "thrust_arbiter"):
        out[name].update(thrusters)
    if "control_rate" in sim:
        for name in ("heading_lock", "thrust_arbiter"):
            out[name]["control_period"] = 1.0 / float(sim["control_rate"])
    if plan.live_port is not None:
        out[LIVE_NODE[0]] = {"port": plan.live_port}
    for params in out.values():
        params["use_sim_time"] = True
        params["start_type_description_service"] = False
    # The simulator is the clock: it paces itself by the wall clock and stamps everything
    # with simulated time by construction; following its own /clock would only cost a
    # wake-up per tick.
    sim["use_sim_time"] = False
    return out


def nest(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted parameter names as nested mappings (``a.b: 1`` -> ``a: {b: 1}``)."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        *groups, leaf = name.split(".")
        node = out
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = value
    return out


def write_params_file(params: dict[str, dict[str, Any]], path: Path) -> None:
    """The standard ROS 2 parameter file: one ``/**/<node>`` section per node."""
    doc = {f"/**/{node}": {"ros__parameters": nest(values)} for node, values in params.items()}
    path.write_text(yaml.safe_dump(doc, sort_keys=True))


# --- processes -----------------------------------------------------------------------------

@contextlib.contextmanager
def reserve_domain(requested: int | None) -> Iterator[int]:
    """A ROS domain id for this run: ``requested``, or the first one near the process id
    that no other run on this host holds (a lock file in the temp directory)."""
    if requested is not None:
        yield requested
        return
    first = os.getpid() % len(_DOMAINS)
    for i in range(len(_DOMAINS)):
        domain = _DOMAINS[(first + i) % len(_DOMAINS)]
        lock = Path(tempfile.gettempdir()) / f"hovercraft-ros-domain-{domain}.lock"
        fd = os.open(lock, os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        try:
            yield domain
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    raise GraphError(f"no free ROS domain id in {_DOMAINS.start}..{_DOMAINS.stop - 1}")


def ros_environment(domain_id: int, log_dir: Path) -> dict[str, str]:
    """The environment of every process of the graph."""
    env = dict(os.environ)
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               RMW_IMPLEMENTATION="rmw_fastrtps_cpp", AMENT_PREFIX_PATH=os.pathsep.join(prefixes),
               ROS_LOG_DIR=str(log_dir), PYTHONUNBUFFERED="1",
               FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


@dataclass
class Child:
    """One node's process."""

    name: str
    process: subprocess.Popen
    log: IO[bytes]
    log_path: Path
    group: int = 0          #: the process group it was started in (its pid if it leads it)
    policy: str = ""        #: its scheduling policy once started (``SCHED_FIFO 10``)

    def tail(self, lines: int = 5) -> str:
        """The last lines of its output."""
        self.log.flush()
        text = self.log_path.read_text(errors="replace").strip().splitlines()
        return "\n".join(text[-lines:])


_PR_SET_PDEATHSIG = 1       #: prctl(2) option (linux/prctl.h)


def _child_setup(group: int, rt_priority: int = 0) -> Callable[[], None]:
    """What a node's process does between fork and exec: join the process group ``group``
    (0: lead a new one), on Linux ask for SIGTERM when this process dies (exiting at once
    if it died already, before the request), and with ``rt_priority`` > 0 try SCHED_FIFO at
    that priority (every thread it starts inherits it; refused: normal scheduling)."""
    parent = os.getpid()
    prctl = None
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            prctl = ctypes.CDLL(None, use_errno=True).prctl

    def setup() -> None:
        try:
            os.setpgid(0, group)
        except OSError:              # the group's leader is gone: lead a group of our own
            os.setpgid(0, 0)
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
            if os.getppid() != parent:
                os.kill(os.getpid(), signal.SIGTERM)
        if rt_priority > 0 and hasattr(os, "sched_setscheduler"):
            with contextlib.suppress(OSError):
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
    return setup


def _policy(pid: int) -> str:
    """The scheduling policy of a process, e.g. ``SCHED_FIFO 10`` or ``SCHED_OTHER``."""
    try:
        policy = os.sched_getscheduler(pid)
        priority = os.sched_getparam(pid).sched_priority
    except (OSError, AttributeError):
        return "unknown scheduling"
    name = {getattr(os, n, None): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR",
                                              "SCHED_BATCH", "SCHED_IDLE")}.get(policy, "?")
    return f"{name} {priority}" if priority else name


def start_node(name: str, module: str, params_file: Path, env: dict[str, str],
               log_dir: Path, group: int = 0, rt_priority: int = 0) -> Child:
    """Start one node as ``python -m module`` in the graph's namespace, in the process group
    ``group`` (0: a new group led by this node), stopped by SIGTERM if this process dies,
    under SCHED_FIFO at ``rt_priority`` if > 0 and permitted."""
    log_path = log_dir / f"{name}.log"
    log = open(log_path, "wb")  # noqa: SIM115 - closed in stop_node
    cmd = [sys.executable, "-m", module, "--ros-args", "-r", f"__ns:={NAMESPACE}",
           "--params-file", str(params_file)]
    process = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                               stdin=subprocess.DEVNULL,
                               preexec_fn=_child_setup(group, rt_priority))
    return Child(name, process, log, log_path, group or process.pid, _policy(process.pid))


def stop_node(child: Child, grace: float = 5.0) -> int | None:
    """SIGINT, then SIGTERM, then SIGKILL; returns the exit code."""
    p = child.process
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        if p.poll() is not None:
            break
        p.send_signal(sig)
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(wait)
    child.log.close()
    return p.poll()


def _kill_group(children: list[Child]) -> None:
    """SIGKILL whatever is left of the nodes' process groups (after :func:`stop_node`)."""
    for group in {c.group for c in children}:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(group, signal.SIGKILL)


# --- monitor -------------------------------------------------------------------------------

class FlightMonitor:
    """Follows the flight from this process: ground truth, set-points and the outcome."""

    def __init__(self, domain_id: int, deadlines: bool = False) -> None:
        """``deadlines``: also follow ``cmd_wrench`` and ``thrust_arbiter/active`` to count
        missed control deadlines and watchdog trips (realtime mode; see
        :meth:`deadline_report`)."""
        import rclpy
        from geometry_msgs.msg import Vector3Stamped, WrenchStamped
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile
        from std_msgs.msg import String

        from hovercraft_autopilot.nodes.common import QOS_DEFAULT, QOS_LATCHED

        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("graph_monitor", namespace=NAMESPACE,
                                      context=self.context)
        deep = QoSProfile(depth=100_000, reliability=QOS_DEFAULT.reliability,
                          durability=QOS_DEFAULT.durability)
        self.poses: list[tuple[int, float, float, float]] = []
        self.setpoints: list[tuple[int, float]] = []
        self.arrivals: list[float] = []      #: wall time [s] each pose arrived
        self.first_arrival: dict[int, float] = {}   #: stamp [ns] -> first arrival [s]
        self.outcome: str | None = None
        self.odom_sub = self.node.create_subscription(Odometry, topics.ODOM,
                                                      self._on_odom, deep)
        self.node.create_subscription(Vector3Stamped, topics.HEADING_SETPOINT, self._on_setpoint,
                                      deep)
        self.node.create_subscription(String, topics.OUTCOME, self._on_outcome, QOS_LATCHED)
        from hovercraft_autopilot.nodes.diagnostics import DiagnosticsCollector

        self.diagnostics = DiagnosticsCollector(self.node)
        #: stamp [ns] -> when the middleware of this process received it [ns, system clock]
        self.odom_received: dict[int, int] = {}
        self.cmd_received: dict[int, int] = {}
        self.active: list[str] = []          #: thrust_arbiter/active, every change
        if deadlines:
            self.node.create_subscription(WrenchStamped, topics.CMD_WRENCH, self._on_cmd, deep)
            self.node.create_subscription(String, topics.ARBITER_ACTIVE,
                                          lambda m: self.active.append(m.data), QOS_LATCHED)
        self._deadlines = deadlines
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_odom(self, m: Any, info: Any) -> None:
        from hovercraft_autopilot.messages import odom_yaw, time_ns

        p = m.pose.pose.position
        ns = time_ns(m.header.stamp)
        if self._deadlines:
            self.odom_received.setdefault(ns, int(info["received_timestamp"]))
        self.poses.append((ns, p.x, p.y, odom_yaw(m)))
        self.arrivals.append(time.monotonic())
        if ns not in self.first_arrival:
            self.first_arrival[ns] = self.arrivals[-1]

    def _on_cmd(self, m: Any, info: Any) -> None:
        from hovercraft_autopilot.messages import time_ns

        self.cmd_received.setdefault(time_ns(m.header.stamp), int(info["received_timestamp"]))

    def deadline_report(self) -> tuple[int, int, int]:
        """(missed, periods, watchdog trips) of a realtime flight.

        Period k missed its deadline when the ``cmd_wrench`` stamped t_k had not reached
        this process before the ground truth of tick k+1 (the simulator then stepped with an
        older command); both times are the middleware's receive times, so this process's
        own (lowered) priority does not count.  A watchdog trip is a change of
        ``thrust_arbiter/active`` to idle after it had been commanding."""
        ticks = sorted(self.odom_received)
        missed = 0
        for stamp, following in itertools.pairwise(ticks):
            at = self.cmd_received.get(stamp)
            if at is None or at > self.odom_received[following]:
                missed += 1
        trips = sum(1 for before, after in itertools.pairwise(self.active)
                    if after.startswith("idle") and not before.startswith("idle")
                    and after != "idle (shut down)")
        return missed, max(len(ticks) - 1, 0), trips

    def _on_setpoint(self, m: Any) -> None:
        from hovercraft_autopilot.messages import time_ns

        self.setpoints.append((time_ns(m.header.stamp), m.vector.z))

    def _on_outcome(self, m: Any) -> None:
        self.outcome = m.data

    def spin(self, seconds: float) -> None:
        """Handle what arrives for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while True:
            check_stop()
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def spin_until_quiet(self, quiet: float) -> None:
        """Handle what arrives until nothing has for ``quiet`` seconds of wall time (the
        simulator publishes nothing after the outcome; this drains the queue)."""
        while True:
            last = self.arrivals[-1] if self.arrivals else 0.0
            self.spin(0.05)
            if (self.arrivals[-1] if self.arrivals else 0.0) == last and \
                    time.monotonic() - last > quiet:
                return

    def connected(self, recording: bool) -> bool:
        """Whether the graph shows every autopilot endpoint (and the recorder's)."""
        for topic, (pubs, subs) in AUTOPILOT_ENDPOINTS.items():
            full = f"{NAMESPACE}/{topic}"
            if self.node.count_publishers(full) < pubs or \
                    self.node.count_subscribers(full) < subs:
                return False
        if recording:
            # The recorder by name: a count could be met by any other subscriber on the
            # domain (a user's viewer, a test's probe) before the recorder has subscribed,
            # and the bag would then miss the flight's first ticks.
            for topic, *_ in GRAPH_TOPICS:
                subs = self.node.get_subscriptions_info_by_topic(full_name(topic, NAMESPACE))
                if not any(info.node_name == RECORDER_NODE[0] for info in subs):
                    return False
        return True

    def release(self, children: list[Child], deadline: float) -> None:
        """Once this monitor receives the simulator's ground truth (its own subscription has
        matched, so it misses no tick), set the simulator's ``paused`` to false."""
        from rcl_interfaces.msg import Parameter as ParameterMsg
        from rcl_interfaces.msg import ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        client = self.node.create_client(SetParameters, f"{NAMESPACE}/simulator/set_parameters")
        while self.odom_sub.get_publisher_count() < 1 or not client.service_is_ready():
            _check_alive(children, "while starting")
            if time.monotonic() > deadline:
                raise GraphError("the simulator did not connect within 60 s")
            self.spin(0.05)
        value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=False)
        request = SetParameters.Request(parameters=[ParameterMsg(name="paused", value=value)])
        future = client.call_async(request)
        sent = time.monotonic()
        while not future.done():
            if time.monotonic() > deadline:
                raise GraphError("the simulator did not answer its set_parameters service")
            if time.monotonic() - sent > 1.0:
                # The answer is lost while the service's reply path is still being
                # discovered: ask again (un-pausing twice is un-pausing).
                future = client.call_async(request)
                sent = time.monotonic()
            self.spin(0.05)
        result = future.result().results[0]
        if not result.successful:
            raise GraphError(f"the simulator refused to start: {result.reason}")
        self.node.destroy_client(client)

    def close(self) -> None:
        """Tear down in the order that Fast DDS tolerates."""
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def result(self, plan: RunPlan, outcome: str) -> FlightResult:
        """The flight's summary, from the ground truth and set-points received."""
        poses = sorted(set(self.poses))
        if len(poses) < 1:
            raise GraphError("no ground truth received from the simulator")
        path = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in itertools.pairwise(poses))
        period_ns = poses[1][0] - poses[0][0] if len(poses) > 1 else 10_000_000
        steps = (poses[-1][0] - poses[0][0]) // period_ns
        elapsed = steps / (1e9 / period_ns)
        world = plan.world
        min_wall = min(world.wall_distance(x, y) for _, x, y, _ in poses)
        s = plan.start
        return FlightResult(
            world=world.name, start=(s.x, s.y, s.psi, s.psi_set), seed=plan.seed,
            outcome=outcome, duration=elapsed,
            mean_speed=path / elapsed if elapsed > 0 else 0.0,
            min_wall_distance=min_wall, saccades=saccades_from_setpoints(self.setpoints))


def saccades_from_setpoints(setpoints: list[tuple[int, float]],
                            turn_base: float = SaccadeParams().turn_base) -> list[SaccadeEvent]:
    """The saccades seen as steps of the heading set-point (stamp [ns], set-point [rad]).

    Amplitude: the wrapped step; side: its sign; incidence: side * turn_base - amplitude;
    ``t``: the stamp of the first set-point after the step [s]."""
    from hovercraft_autopilot.timing import ns_to_seconds

    events = []
    ordered = sorted(set(setpoints))
    for (_, before), (ns, after) in itertools.pairwise(ordered):
        amplitude = wrap_angle(after - before)
        if abs(amplitude) > 1e-9:
            side = 1 if amplitude > 0 else -1
            events.append(SaccadeEvent(ns_to_seconds(ns), side, side * turn_base - amplitude,
                                       amplitude, before, after, math.nan))
    return events


# --- the run -------------------------------------------------------------------------------

def run_graph(args: argparse.Namespace) -> int:
    """``hovercraft graph``: fly one flight through the multi-process node graph."""
    try:
        plan = plan_run(args)
    except HovercraftError as e:
        print(f"hovercraft graph: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    _STOP_REQUESTED.clear()
    previous = {sig: signal.signal(sig, _on_stop_signal) for sig in STOP_SIGNALS}
    try:
        return _run(plan)
    except GraphError as e:
        print(f"hovercraft graph: error: {e}", file=sys.stderr)
        return EXIT_FLIGHT_FAILED
    except OSError as e:             # the work directory or a log could not be written
        print(f"hovercraft graph: error: {e.filename or ''}: {e.strerror or e}",
              file=sys.stderr)
        return EXIT_FLIGHT_FAILED
    except Stopped as e:
        bag = f"; bag closed: {plan.bag}" if plan.bag is not None else ""
        with contextlib.suppress(OSError):     # the terminal may be gone (SIGHUP)
            print(f"hovercraft graph: stopped by {e.name}: every node stopped{bag}",
                  file=sys.stderr)
        return 128 + e.signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


#: The stop signal received, if any (set by the handler, acted on by the monitor's spin).
_STOP_REQUESTED: list[int] = []


def _on_stop_signal(signum: int, _frame: Any) -> None:
    """Ask the run to stop, once: later signals are ignored while the nodes are being
    stopped (:func:`stop_node` escalates to SIGKILL by itself).  The handler does not raise:
    an exception raised inside rclpy's C++ code (where a handler may run) would surface as
    an unrelated RuntimeError; :meth:`FlightMonitor.spin`, which every wait of the run
    calls, raises :class:`Stopped` instead."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    _STOP_REQUESTED.append(signum)


def check_stop() -> None:
    """Raise :class:`Stopped` if a stop signal has arrived."""
    if _STOP_REQUESTED:
        raise Stopped(_STOP_REQUESTED[0])


def _run(plan: RunPlan) -> int:
    with contextlib.ExitStack() as stack:
        if plan.out is not None:
            plan.out.mkdir(parents=True, exist_ok=True)
            work = plan.out
        else:
            work = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="hovercraft-")))
        log_dir = work / "logs"
        log_dir.mkdir(exist_ok=True)
        domain = stack.enter_context(reserve_domain(plan.domain_id))
        params_file = work / "graph_params.yaml"
        write_params_file(node_parameters(plan), params_file)
        env = ros_environment(domain, log_dir)
        for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION", "AMENT_PREFIX_PATH",
                    "FASTDDS_BUILTIN_TRANSPORTS"):
            os.environ[key] = env[key]
        monitor = FlightMonitor(domain, deadlines=plan.mode == "realtime")
        stack.callback(monitor.close)
        children: list[Child] = []
        stack.callback(_stop_all, children)
        first = ((RECORDER_NODE,) if plan.bag is not None else ()) + \
            ((LIVE_NODE,) if plan.live_port is not None else ())
        if plan.live_port is not None:
            print(f"live view: ws://127.0.0.1:{plan.live_port} (Foxglove: open connection, "
                  "Foxglove WebSocket; layout config/foxglove_layout.json)", flush=True)
        for name, module in (*first, *AUTOPILOT_NODES):
            group = children[0].group if children else 0
            # The recorder just below the control loop: above every normally scheduled
            # process, so that it acknowledges what it receives before the publishers'
            # keep-last histories drop it.
            priority = max(plan.rt_priority - 1, 1) if name == RECORDER_NODE[0] \
                and plan.rt_priority else plan.rt_priority
            children.append(start_node(name, module, params_file, env, log_dir, group,
                                       priority))
        _wait_connected(monitor, children, plan.bag is not None,
                        deadline=time.monotonic() + 60.0)
        children.append(start_node(*SIMULATOR_NODE, params_file, env, log_dir,
                                   children[0].group, plan.rt_priority))
        _write_pids(work, children)
        monitor.release(children, deadline=time.monotonic() + 60.0)
        # The monitor is off the control loop's critical path: let the nodes go first.
        niceness = os.getpriority(os.PRIO_PROCESS, 0)
        os.setpriority(os.PRIO_PROCESS, 0, min(19, niceness + 10))
        stack.callback(_restore_priority, niceness)
        outcome = _wait_outcome(monitor, children, plan.wall_timeout)
        monitor.spin_until_quiet(0.3)   # the backlog, and the final ground truth
        result = monitor.result(plan, outcome)
        # the arbiter's counts come once a second: wait for those after the flight
        monitor.diagnostics.wait_for_update(monitor.spin, ("simulator: control deadlines",
                                                           "thrust_arbiter: watchdog"), 2.0)
        print(result.summary())
        print(monitor.diagnostics.summary())
        _report_speed(monitor, plan.mode)
        if plan.mode == "realtime":
            print(_deadline_line(monitor, children))
        if plan.out is not None:
            _write_outputs(plan.out, result, monitor.poses)
        outcome = result.outcome
        if plan.bag is not None:
            _stop_all(children)             # the recorder, last, closes the bag
            print(f"bag: {plan.bag}")
            if plan.plot:
                from hovercraft_sim.plots import plot_bag

                print(f"plot: {plot_bag(plan.bag, plan.bag / 'flight.png')}")
    check_stop()                        # a signal while the nodes were being stopped
    return EXIT_OK if outcome == "exited" else EXIT_FLIGHT_FAILED


def _stop_all(children: list[Child]) -> None:
    """Stop the simulator first (the flight is over), then the autopilot, last started
    first, the recorder last (it closes the bag); then SIGKILL anything left in the nodes'
    process group."""
    for child in reversed(children):
        stop_node(child)
    _kill_group(children)
    children.clear()                # stopped once: the exit path does not stop them again


def _check_alive(children: list[Child], during: str) -> None:
    for child in children:
        code = child.process.poll()
        if code is not None:
            raise GraphError(f"node {child.name} exited with code {code} {during}:\n"
                             f"{child.tail()}")


def _wait_connected(monitor: FlightMonitor, children: list[Child], recording: bool,
                    deadline: float) -> None:
    while not monitor.connected(recording):
        _check_alive(children, "while starting")
        if time.monotonic() > deadline:
            raise GraphError("the autopilot nodes did not connect within 60 s")
        monitor.spin(0.05)


def _wait_outcome(monitor: FlightMonitor, children: list[Child], wall_timeout: float) -> str:
    deadline = time.monotonic() + wall_timeout
    simulator = children[-1]
    while monitor.outcome is None:
        monitor.spin(0.05)
        code = simulator.process.poll()
        if code is not None and monitor.outcome is None:
            monitor.spin(0.2)
            if monitor.outcome is None:
                raise GraphError(f"the simulator exited with code {code} before the flight "
                                 f"ended:\n{simulator.tail()}")
        if time.monotonic() > deadline:
            raise GraphError(f"no outcome within {wall_timeout:g} s of wall time")
    return monitor.outcome


def _report_speed(monitor: FlightMonitor, mode: str) -> None:
    """The real-time factor seen by the monitor, from tick 1 (tick 0 is published twice in
    lockstep, a quarter of a second apart) to the final state."""
    stamps = sorted(monitor.first_arrival)
    if len(stamps) < 3:
        return
    sim = (stamps[-1] - stamps[1]) * 1e-9
    wall = monitor.first_arrival[stamps[-1]] - monitor.first_arrival[stamps[1]]
    if wall > 0:
        print(f"graph: {sim:.2f} s simulated in {wall:.2f} s of wall time "
              f"(real-time factor {sim / wall:.2f}, {mode})", file=sys.stderr)


def _deadline_line(monitor: FlightMonitor, children: list[Child]) -> str:
    """The realtime summary line: missed deadlines (as the simulator counted them: periods
    it stepped without their own command), watchdog trips, scheduling."""
    _seen, _periods, trips = monitor.deadline_report()
    simulator = next(c for c in children if c.name == SIMULATOR_NODE[0])
    found = DEADLINE_PATTERN.findall(simulator.log_path.read_text(errors="replace"))
    missed, periods = (int(v) for v in found[-1]) if found else (0, 0)
    share = 100.0 * missed / periods if periods else 0.0
    policies = {c.name: c.policy for c in children if c.name != RECORDER_NODE[0]}
    if all(p.startswith("SCHED_FIFO") for p in policies.values()):
        scheduling = next(iter(policies.values()), "")
    else:
        scheduling = ", ".join(f"{n} {p}" for n, p in policies.items())
    return (f"realtime: {missed} of {periods} control periods missed their deadline "
            f"({share:.2f} %); watchdog fell to idle {trips} times; nodes under {scheduling}")


def _restore_priority(niceness: int) -> None:
    """Back to the process's priority (only a privileged process may raise it again)."""
    with contextlib.suppress(PermissionError):
        os.setpriority(os.PRIO_PROCESS, 0, niceness)


def _write_pids(out: Path, children: list[Child]) -> None:
    (out / "pids.json").write_text(json.dumps({c.name: c.process.pid for c in children}))


def _write_outputs(out: Path, result: FlightResult,
                   poses: list[tuple[int, float, float, float]]) -> None:
    """summary.json and trajectory.csv (ground truth per tick, exact decimal floats)."""
    (out / "summary.json").write_text(json.dumps(result.as_dict(), indent=2))
    lines = ["stamp_ns,x,y,psi"] + [f"{ns},{x!r},{y!r},{psi!r}"
                                    for ns, x, y, psi in sorted(set(poses))]
    (out / "trajectory.csv").write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    """``python -m hovercraft_sim.graph``: the same as ``hovercraft graph``."""
    parser = argparse.ArgumentParser(prog="hovercraft graph", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run_graph(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
