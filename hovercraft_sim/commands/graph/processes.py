"""The node processes of a ``hovercraft graph`` run: the ROS domain, the environment, and
each node started as its own OS process in one process group with a parent-death signal
(:func:`start_node`), stopped in order (:func:`stop_node`)."""


from __future__ import annotations

import contextlib
import ctypes
import fcntl
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from hovercraft_autopilot.conventions import NAMESPACE
from hovercraft_autopilot.environment import RT_PRIORITY_VARIABLE, enter_realtime
from hovercraft_sim.errors import GraphError, HovercraftError

#: (node name, module), in start order; the simulator starts last and stops first.
AUTOPILOT_NODES = (
    ("thrust_arbiter", "hovercraft_autopilot.nodes.thrust_arbiter_node"),
    ("heading_lock", "hovercraft_autopilot.nodes.heading_lock_node"),
    ("intersaccadic", "hovercraft_autopilot.nodes.intersaccadic_node"),
    ("saccade_generator", "hovercraft_autopilot.nodes.saccade_generator_node"),
)
SIMULATOR_NODE = ("simulator", "hovercraft_sim.nodes.simulator_node")
RECORDER_NODE = ("recorder", "hovercraft_sim.nodes.recorder_node")
LIVE_NODE = ("live_view", "hovercraft_sim.nodes.live_node")
EXIT_OK, EXIT_FLIGHT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
#: Realtime mode: SCHED_FIFO priority of the control loop's nodes (see docs/benchmarks.md).
RT_PRIORITY = 10
_DOMAINS = range(1, 101)



# --- processes -----------------------------------------------------------------------------

def _try_lock(name: str) -> int | None:
    """An exclusive lock on the file ``name`` of the temp directory, taken without waiting:
    its file descriptor, None when another process holds it."""
    fd = os.open(Path(tempfile.gettempdir()) / name, os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def _release(fd: int) -> None:
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)


@contextlib.contextmanager
def reserve_domain(requested: int | None, avoid: int | None = None) -> Iterator[int]:
    """A ROS domain id for this run: ``requested``, or the first one near the process id
    that no other run on this host holds (a lock file in the temp directory) and that is
    not ``avoid`` (the user's exported domain, which an isolated run must not share).  The
    lock files keep hovercraft runs apart only: another ROS system on the host may use the
    same domain, which is why a graph prefers the user's own ``ROS_DOMAIN_ID``."""
    if requested is not None:
        yield requested
        return
    first = os.getpid() % len(_DOMAINS)
    for i in range(len(_DOMAINS)):
        domain = _DOMAINS[(first + i) % len(_DOMAINS)]
        if domain == avoid:
            continue
        fd = _try_lock(f"hovercraft-ros-domain-{domain}.lock")
        if fd is None:
            continue
        try:
            yield domain
        finally:
            _release(fd)
        return
    raise GraphError(f"no free ROS domain id in {_DOMAINS.start}..{_DOMAINS.stop - 1}")


#: The largest ROS_DOMAIN_ID (REP 2000 / the ROS 2 domain id documentation: 0..232 on Linux).
MAX_DOMAIN_ID = 232


def user_domain(environ: dict[str, str] | None = None) -> int | None:
    """The user's exported ``ROS_DOMAIN_ID``, None when unset or empty (UsageError naming
    the variable and its value when it is not an integer in 0..232)."""
    from hovercraft_sim.errors import UsageError

    value = (os.environ if environ is None else environ).get("ROS_DOMAIN_ID", "").strip()
    if not value:
        return None
    try:
        domain = int(value)
    except ValueError:
        domain = -1
    if not 0 <= domain <= MAX_DOMAIN_ID:
        raise UsageError(f"ROS_DOMAIN_ID: {value!r} is not an integer in 0..{MAX_DOMAIN_ID}")
    return domain


@contextlib.contextmanager
def one_graph_in(domain: int) -> Iterator[None]:
    """Held while a graph runs in ``domain`` (a lock file in the temp directory): a second
    hovercraft graph on this host in the same domain is refused, since the two graphs'
    ``/hovercraft`` topics would mix (GraphError naming the domain)."""
    fd = _try_lock(f"hovercraft-graph-in-domain-{domain}.lock")
    if fd is None:
        raise GraphError(f"ROS domain {domain}: another hovercraft graph on this host runs "
                         "in it (the two graphs' /hovercraft topics would mix); give "
                         "--isolate or another --domain-id")
    try:
        yield
    finally:
        _release(fd)


@contextlib.contextmanager
def graph_domain(requested: int | None, isolate: bool,
                 environ: dict[str, str] | None = None) -> Iterator[tuple[int, str]]:
    """The ROS domain of a graph run and where it comes from: ``--domain-id``, else the
    user's ``ROS_DOMAIN_ID`` (unless ``isolate``), else a free one reserved for the run
    (:func:`reserve_domain`).  Yields (domain id, how it was chosen); a domain given or
    exported is refused while another hovercraft graph on this host runs in it
    (:func:`one_graph_in`)."""
    if requested is not None:
        with one_graph_in(requested):
            yield requested, "--domain-id"
        return
    exported = None if isolate else user_domain(environ)
    if exported is not None:
        with one_graph_in(exported):
            yield exported, "ROS_DOMAIN_ID"
        return
    how = "isolated: --isolate" if isolate else "isolated: ROS_DOMAIN_ID is not set"
    avoid = None
    if isolate:     # isolated from the user's own ROS system too: never its domain
        with contextlib.suppress(HovercraftError):
            avoid = user_domain(environ)
    with reserve_domain(None, avoid) as domain:
        yield domain, how


#: Fast DDS's default participant profile for a graph's processes: 20 initial announcements
#: 0.1 s apart (the middleware's default: 5).  With the default, a participant that starts
#: beside four or five others (a graph's nodes) was often seen by the rest only at its first
#: periodic announcement, 3 s later: measured with six rclpy processes started 0.3 s apart
#: and one watching, the last seen 1.7-2.0 s after the last start in 2 of 2 runs with the
#: default, 0.4-0.5 s with 20 (docs/benchmarks.md, "A node's start").  Its writers send a
#: heartbeat every 0.1 s while a sample is unacknowledged (the middleware's default: 3 s).
#: A reliable reader acknowledges, and asks again for what it lost, only when a heartbeat
#: comes, and delivers nothing newer meanwhile: a lost sample held a stream up to 3 s.  In
#: two fresh-clone suites with 3 s, test_faults' kill flight had the heading lock silent
#: 1.5-2.0 s after restarts and the intersaccadic node's first command 2.5 s after its
#: restart (the docs' 0.8-1.3 s), and the restart tests failed; one with 0.1 s passed.  It
#: also ends the thrust arbiter's wait for its shutdown zero's acknowledgement in about
#: 0.3 s instead of its 1 s bound (4 of 4 graphs stopped in waves).
#: Its participants use UDP only (a transport of their own, the built-in ones off): with
#: the profile loaded, Fast DDS 2.14 ignores ``FASTDDS_BUILTIN_TRANSPORTS`` and added its
#: shared-memory transport, whose segments a process killed at the wrong moment leaves
#: half made in /dev/shm; a participant opening one then waits for ever (seen: a simulator
#: spinning in boost's ``spin_wait`` inside ``SharedMemGlobal::open_port_internal``).  With
#: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (an isolated graph, the test suite) shared
#: memory stays: rmw_fastrtps then sets the transports itself.
DISCOVERY_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hovercraft_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hovercraft_graph" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>hovercraft_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="hovercraft_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
"""
#: The variables that name Fast DDS's profiles file (2.x and 3.x): a user's own is kept.
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def ros_environment(domain_id: int, log_dir: Path, isolated: bool = True) -> dict[str, str]:
    """The environment of every process of the graph.  ``isolated``: discovery kept on this
    host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); otherwise the user's own discovery
    settings are kept, so that their tools see the graph as they see the rest of their
    ROS system.  Unless the user names a Fast DDS profiles file of their own,
    :data:`DISCOVERY_PROFILE`, written to ``log_dir/fastdds_profile.xml``."""
    env = dict(os.environ)
    if not any(env.get(name) for name in PROFILE_VARIABLES):
        profile = log_dir / "fastdds_profile.xml"
        profile.parent.mkdir(parents=True, exist_ok=True)
        profile.write_text(DISCOVERY_PROFILE)
        env.update(dict.fromkeys(PROFILE_VARIABLES, str(profile)))
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    env.update(ROS_DOMAIN_ID=str(domain_id),
               RMW_IMPLEMENTATION="rmw_fastrtps_cpp", AMENT_PREFIX_PATH=os.pathsep.join(prefixes),
               ROS_LOG_DIR=str(log_dir), PYTHONUNBUFFERED="1",
               FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    if isolated:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env.pop("ROS_LOCALHOST_ONLY", None)
    elif "ROS_AUTOMATIC_DISCOVERY_RANGE" not in env and env.get("ROS_LOCALHOST_ONLY") != "1":
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"     # Jazzy's default, said aloud
    return env


@dataclass
class Child:
    """One node's process."""

    name: str
    process: Any                #: subprocess.Popen, or a SpawnedProcess (.spawner)
    log: IO[bytes]
    log_path: Path
    group: int = 0          #: the process group it was started in (its pid if it leads it)

    def tail(self, lines: int = 5) -> str:
        """The last lines of its output."""
        self.log.flush()
        text = self.log_path.read_text(errors="replace").strip().splitlines()
        return "\n".join(text[-lines:])


_PR_SET_PDEATHSIG = 1       #: prctl(2) option (linux/prctl.h)


def set_up_node_process(group: int, rt_priority: int, parent: int,
                        fifo_at_once: bool = False) -> None:
    """What a node's process does before it runs its node: join the process group ``group``
    (0: lead a new one), on Linux ask for SIGTERM when its parent ``parent`` dies (exiting
    at once if it died already, before the request), and with ``rt_priority`` > 0 name that
    SCHED_FIFO priority in :data:`~hovercraft_autopilot.environment.RT_PRIORITY_VARIABLE`,
    which the node's process enters once its node has started (``run_node``), not here:
    compiling kernels and discovery under SCHED_FIFO starved the machine (see
    :func:`~hovercraft_autopilot.environment.enter_realtime`).  Between fork and exec (the
    ``python -m`` start) the variable is passed in the child's environment instead.
    ``fifo_at_once``: SCHED_FIFO here, for the whole start-up (a node restarted during a
    realtime flight: docs/faults.md, "A restart's start-up"; refused: normal scheduling)."""
    try:
        os.setpgid(0, group)
    except OSError:              # the group's leader is gone: lead a group of our own
        os.setpgid(0, 0)
    if _PRCTL:
        _PRCTL[0](_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        if os.getppid() != parent:
            os.kill(os.getpid(), signal.SIGTERM)
    if rt_priority > 0 and fifo_at_once:
        enter_realtime(rt_priority)         # the one thread a forked child has
    elif rt_priority > 0:
        os.environ[RT_PRIORITY_VARIABLE] = str(rt_priority)


def _load_prctl() -> list[Any]:
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            return [ctypes.CDLL(None, use_errno=True).prctl]
    return []


_PRCTL = _load_prctl()


def _child_setup(group: int, rt_priority: int = 0) -> Callable[[], None]:
    """:func:`set_up_node_process` between fork and exec, this process the parent, SCHED_FIFO
    at once when ``rt_priority`` > 0 (the child's environment names no priority then)."""
    parent = os.getpid()
    return lambda: set_up_node_process(group, rt_priority, parent, fifo_at_once=True)


def policy_of(pid: int) -> str:
    """The scheduling policy of a process's main thread, e.g. ``SCHED_FIFO 10`` or
    ``SCHED_OTHER``."""
    try:
        policy = os.sched_getscheduler(pid)
        priority = os.sched_getparam(pid).sched_priority
    except (OSError, AttributeError):
        return "unknown scheduling"
    name = {getattr(os, n, None): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR",
                                              "SCHED_BATCH", "SCHED_IDLE")}.get(policy, "?")
    return f"{name} {priority}" if priority else name


def start_node(name: str, module: str, params_file: Path, env: dict[str, str],
               log_dir: Path, group: int = 0, rt_priority: int = 0,
               extra_args: Sequence[str] = (), log_name: str | None = None,
               spawner: Any = None, fifo_at_once: bool = False,
               pass_fds: Sequence[int] = ()) -> Child:
    """Start one node as ``python -m module`` in the graph's namespace, in the process group
    ``group`` (0: a new group led by this node), stopped by SIGTERM if this process dies,
    under SCHED_FIFO at ``rt_priority`` if > 0 and permitted once its node has started
    (``fifo_at_once``: from its start).
    ``extra_args``: more ROS arguments (remappings); ``log_name``: its log's name (default:
    ``name``).  With a ``spawner`` (:class:`~hovercraft_sim.commands.graph.spawner.Spawner`)
    started in the same ``env``, the node is forked from it instead, in its group when
    ``group`` is 0, and its parent-death signal comes when the spawner ends.  ``pass_fds``:
    descriptors the process inherits (``python -m`` only: a standby's socket)."""
    log_path = log_dir / f"{log_name or name}.log"
    log = open(log_path, "wb")  # noqa: SIM115 - closed in stop_node
    args = ["--ros-args", "-r", f"__ns:={NAMESPACE}", "--params-file", str(params_file),
            *extra_args]
    if spawner is not None and spawner.env == env and not pass_fds:
        process: Any = spawner.spawn(module, args, log_path, group or spawner.group,
                                     rt_priority)
        return Child(name, process, log, log_path, group or spawner.group)
    if rt_priority > 0 and not fifo_at_once:
        env = {**env, RT_PRIORITY_VARIABLE: str(rt_priority)}
    process = subprocess.Popen([sys.executable, "-m", module, *args], env=env, stdout=log,
                               stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                               pass_fds=tuple(pass_fds),
                               preexec_fn=_child_setup(group, rt_priority if fifo_at_once
                                                       else 0))
    return Child(name, process, log, log_path, group or process.pid)


def stop_node(child: Child, grace: float = 5.0) -> int | None:
    """SIGINT, then SIGTERM, then SIGKILL; returns the exit code."""
    stop_nodes([child], grace)
    return child.process.poll()


def stop_nodes(children: Sequence[Child], grace: float = 5.0) -> None:
    """Stop ``children`` together: SIGINT to every one at once, SIGTERM to those still
    running ``grace`` [s] later, SIGKILL to those still running 2 s after that.  Nodes
    that do not depend on each other's shutdown stop in the time of the slowest, not the
    sum of their times (each takes a few tenths of a second to leave the DDS graph)."""
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        running = [c for c in children if c.process.poll() is None]
        if not running:
            break
        for child in running:
            child.process.send_signal(sig)
        end = time.monotonic() + wait
        for child in running:
            with contextlib.suppress(subprocess.TimeoutExpired):
                child.process.wait(max(end - time.monotonic(), 0.0))
    for child in children:
        child.log.close()


def kill_group(children: list[Child]) -> None:
    """SIGKILL whatever is left of the nodes' process groups (after :func:`stop_node`)."""
    for group in {c.group for c in children}:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(group, signal.SIGKILL)


# --- stopping ------------------------------------------------------------------------------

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


#: The stop signal of this run, if any (:class:`~hovercraft_autopilot.nodes.signals.
#: StopRequest`, the nodes' own policy; :func:`hovercraft_sim.commands.graph.run_graph` installs a
#: fresh one per run): the handler only records it, :meth:`FlightMonitor.spin`, which every
#: wait of the run calls, raises :class:`Stopped` (through :func:`check_stop`).
STOP_REQUEST: list[Any] = []


def check_stop() -> None:
    """Raise :class:`Stopped` if a stop signal has arrived."""
    if STOP_REQUEST and STOP_REQUEST[0].is_set():
        raise Stopped(STOP_REQUEST[0].signum)


def check_alive(children: list[Child], during: str) -> None:
    for child in children:
        code = child.process.poll()
        if code is not None:
            raise GraphError(f"node {child.name} exited with code {code} {during}:\n"
                             f"{child.tail()}")
