"""``hovercraft graph``: bring up the whole ROS 2 node graph, fly one flight, summarise it.

``ros2 launch`` is not on PyPI, so this is the bring-up: every node runs as its own OS
process (``python -m <module> --ros-args ...``), in the namespace ``/hovercraft``, on the
ROS domain ``--domain-id``, else the user's exported ``ROS_DOMAIN_ID`` (with the user's
discovery settings, so that their ``ros2`` tools see the graph), else (or with
``--isolate``) a domain of its own: a free one near the process id, reserved with a lock
file, with discovery kept on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); Fast DDS
over UDP only, unless discovery is kept on the host (LOCALHOST, as isolated), where
rmw_fastrtps adds shared memory. The first line printed names the domain; a
second graph on this host in a domain given or exported where one runs is refused. The
recorder (unless ``--no-record``) and the autopilot nodes start first; once the graph shows
all their endpoints the simulator starts, paused, and a small monitor node in this process
un-pauses it once every node that runs kernels has said on ``ready``
that it has compiled or loaded them (:mod:`hovercraft_autopilot.nodes.readiness`), every
fault relay of ``--faults`` that its inputs have matched it, and the monitor receives the
ground truth itself: the clock starts with every node able to answer at once. The monitor
follows ``ground_truth/odom``, ``heading_setpoint`` and ``sim/outcome`` (at a lower CPU
priority: it is off the control loop's critical path); at the flight's end (exit, collision,
leaving the world, ``--duration``) every node gets SIGINT (then SIGTERM, SIGKILL), the
simulator first, then the others at once, the thrust arbiter and the recorder last, and the
summary of ``hovercraft run`` is printed, computed from what the monitor received, with the
real-time factor it measured (on stderr), then the run's watchdog trips and missed control
deadlines from ``/diagnostics``. ``--live`` adds the Foxglove live view
(:mod:`hovercraft_sim.nodes.live_node`); its address is printed once the server listens,
with the port it bound (``--live-port 0``: a free one). With ``--out DIR`` the node logs,
``trajectory.csv`` (the ground truth of every tick, exact decimal floats), ``summary.json``
and ``pids.json`` are kept there, and the bag goes there instead of ``bags/``.

``--composed``: the same nodes, in the same order, as components of this process on the
monitor's one executor (rclpy's events executor) instead of one process each
(:mod:`hovercraft_sim.commands.graph.composed`, the ROS composition pattern): the same topics,
parameters and lockstep trajectory, several times faster in lockstep (docs/benchmarks.md);
a node's failure is the run's (exit 1), its logs go to this process's stderr, and
``pids.json`` names this process for every node.

``--faults FILE``: lost, late, duplicated and reordered messages on the topics the file
names (a fault relay between each topic's publisher and its remapped subscribers), and
autopilot nodes killed and restarted at given times (:mod:`.faults`, docs/faults.md).

Parameters: ``--params FILE`` is a parameter file as ``hovercraft run`` reads it (one
section per node name, or ``/**``; :mod:`hovercraft_sim.data.config`; repeatable, the files
merged in order, a later file's value over an earlier one's).  Its values, the run's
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
import json
import os
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hovercraft_sim.commands.graph.composed import (
    Components,
    realtime_scheduling,
    ros_args,
    start_components,
    start_simulator,
)
from hovercraft_sim.commands.graph.monitor import (  # noqa: F401
    START_WAIT,
    TICK_DEPTH,
    FlightMonitor,
    saccades_from_setpoints,
)
from hovercraft_sim.commands.graph.plan import (  # noqa: F401  (the package's public names)
    RunPlan,
    add_arguments,
    nest,
    node_parameters,
    plan_run,
    write_params_file,
)
from hovercraft_sim.commands.graph.processes import (  # noqa: F401
    AUTOPILOT_NODES,
    EXIT_BAD_INPUT,
    EXIT_FLIGHT_FAILED,
    EXIT_OK,
    LIVE_NODE,
    PROFILE_VARIABLES,
    RECORDER_NODE,
    RT_PRIORITY,
    SIMULATOR_NODE,
    STOP_REQUEST,
    Child,
    Stopped,
    _child_setup,
    check_alive,
    check_stop,
    graph_domain,
    kill_group,
    policy_of,
    reserve_domain,
    ros_environment,
    start_node,
    stop_node,
    stop_nodes,
)
from hovercraft_sim.commands.graph.spawner import Spawner
from hovercraft_sim.errors import GraphError, HovercraftError
from hovercraft_sim.sim.flight import FlightResult

#: The nodes that compile kernels: the clock starts once each has said it is ready.
READY_NODES = tuple(name for name, _ in (*AUTOPILOT_NODES, SIMULATOR_NODE))

# --- the run -------------------------------------------------------------------------------

def run_graph(args: argparse.Namespace) -> int:
    """``hovercraft graph``: fly one flight through the multi-process node graph."""
    try:
        plan = plan_run(args)
    except HovercraftError as e:
        print(f"hovercraft graph: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from hovercraft_autopilot.nodes.signals import STOP_GRACE, StopRequest

    # composed, this process is the nodes' process: their stop deadline is its own; the
    # separate processes are escalated to SIGKILL by this one, which needs no deadline
    request = StopRequest(STOP_GRACE if plan.composed else None)
    STOP_REQUEST[:] = [request]
    previous = request.install()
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


def _run(plan: RunPlan) -> int:
    with contextlib.ExitStack() as stack:
        if plan.out is not None:
            plan.out.mkdir(parents=True, exist_ok=True)
            work = plan.out
        else:
            work = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="hovercraft-")))
        log_dir = work / "logs"
        log_dir.mkdir(exist_ok=True)
        domain, how = stack.enter_context(graph_domain(plan.domain_id, plan.isolate))
        print(f"ROS domain: {domain} ({how})", flush=True)
        params_file = work / "graph_params.yaml"
        write_params_file(node_parameters(plan), params_file)
        env = ros_environment(domain, log_dir, isolated=how.startswith("isolated"))
        keys = ["ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION", "AMENT_PREFIX_PATH",
                "FASTDDS_BUILTIN_TRANSPORTS", *PROFILE_VARIABLES] + \
            (["ROS_LOG_DIR"] if plan.composed else [])
        for key in keys:
            if key in env:
                os.environ[key] = env[key]
        if plan.composed:
            # before the middleware starts its threads, which inherit the policy
            policy = stack.enter_context(realtime_scheduling(plan.rt_priority))
            monitor = FlightMonitor(domain, deadlines=plan.mode == "realtime",
                                    ros_args=ros_args(params_file), events=True)
            stack.callback(monitor.close)
            graph = _start_composed(plan, monitor, stack, policy, work)
        else:
            monitor = FlightMonitor(domain, deadlines=plan.mode == "realtime")
            stack.callback(monitor.close)
            graph = _start_processes(plan, monitor, stack, params_file, env, log_dir, work)
        outcome = _wait_outcome(monitor, graph.check, plan.wall_timeout)
        monitor.spin_until_quiet(0.3)   # the backlog, and the final ground truth
        result = monitor.result(plan, outcome)
        # the arbiter's counts come once a second: wait for those after the flight
        monitor.diagnostics.wait_for_update(monitor.spin, ("simulator: control deadlines",
                                                           "thrust_arbiter: watchdog"), 2.0)
        print(result.summary())
        lost = monitor.poses.lost()
        if lost:
            print(f"hovercraft graph: warning: the monitor lost {lost} ticks of ground truth "
                  f"(it fell more than {TICK_DEPTH} ticks behind the flight): the summary and "
                  "trajectory.csv miss them", file=sys.stderr)
        print(monitor.diagnostics.summary(monitor.stalls_in_flight))
        _report_speed(monitor, plan.mode)
        if plan.mode == "realtime":
            print(_deadline_line(monitor, graph.policies()))
        if plan.out is not None:
            _write_outputs(plan.out, result, monitor.poses.poses())
        outcome = result.outcome
        if plan.bag is not None:
            graph.stop()                    # the recorder, last, closes the bag
            print(f"bag: {plan.bag}")
            if plan.plot:
                from hovercraft_sim.data.plots import plot_bag

                print(f"plot: {plot_bag(plan.bag, plan.bag / 'flight.png')}")
    check_stop()                        # a signal while the nodes were being stopped
    return EXIT_OK if outcome == "exited" else EXIT_FLIGHT_FAILED


@dataclass
class _Graph:
    """The running nodes, however they run."""

    check: Callable[[], None]       #: raises GraphError when a node died or failed
    stop: Callable[[], None]        #: stops every node, the simulator first, the recorder last
    #: the scheduling policy of each control-loop process, read when called (a node
    #: process enters SCHED_FIFO once its node has started)
    policies: Callable[[], dict[str, str]]


def _start_processes(plan: RunPlan, monitor: FlightMonitor, stack: contextlib.ExitStack,
                     params_file: Path, env: dict[str, str], log_dir: Path,
                     work: Path) -> _Graph:
    """Every node as its own process, the simulator last and released once connected."""
    spawner = None
    if plan.node_start == "fork":
        spawner = Spawner(env, log_dir, _child_setup(0))
        stack.callback(spawner.close)           # after the nodes (the callbacks run last first)
    children: list[Child] = []
    stack.callback(_stop_all, children)
    first = ((RECORDER_NODE,) if plan.bag is not None else ()) + \
        ((LIVE_NODE,) if plan.live_port is not None else ())
    faults = plan.faults
    remaps = faults.remaps if faults is not None else (lambda _name: [])
    for name, module in (*first, *AUTOPILOT_NODES):
        group = children[0].group if children else 0
        # The recorder just below the control loop: above every normally scheduled
        # process, so that it acknowledges what it receives before the publishers'
        # keep-last histories drop it.
        priority = max(plan.rt_priority - 1, 1) if name == RECORDER_NODE[0] \
            and plan.rt_priority else plan.rt_priority
        children.append(start_node(name, module, params_file, env, log_dir, group,
                                   priority, remaps(name), spawner=spawner))
    clock = None
    standbys: list = []   # faults.Standby
    if faults is not None:
        from hovercraft_sim.commands.graph.faults import (
            follow_clock,
            start_relays,
            start_standbys,
            stop_standbys,
        )

        children += start_relays(faults, work, env, log_dir, children[0].group,
                                 plan.rt_priority, spawner)
        standbys = start_standbys(faults, params_file, env, log_dir, children[0].group,
                                  plan.rt_priority)
        stack.callback(stop_standbys, standbys)     # before the nodes: they are idle
        monitor.endpoints = faults.endpoints()
        clock = follow_clock(monitor)
        monitor.matched.append(clock.subscription)  # matched before the clock starts
    _wait_connected(monitor, lambda: check_alive(children, "while starting"),
                    plan.bag is not None, deadline=time.monotonic() + START_WAIT)
    children.append(start_node(*SIMULATOR_NODE, params_file, env, log_dir,
                               children[0].group, plan.rt_priority, remaps(SIMULATOR_NODE[0]),
                               spawner=spawner))
    _write_pids(work, {c.name: c.process.pid for c in children})
    # the relays too: each says it is ready once its own subscriptions have matched their
    # publisher (the simulator's, started just now), so none misses the first ticks
    relays = tuple(r.node_name for r in faults.relays) if faults is not None else ()
    if standbys:            # no start-up of theirs in the flight
        from hovercraft_sim.commands.graph.faults import wait_standbys

        wait_standbys(standbys, monitor.spin, deadline=time.monotonic() + START_WAIT)
    monitor.release(lambda: check_alive(children, "while starting"),
                    deadline=time.monotonic() + START_WAIT, ready=READY_NODES + relays)
    scheduler = None
    if faults is not None:
        from hovercraft_sim.commands.graph.faults import scheduler_for

        scheduler = scheduler_for(faults, plan, monitor, children, params_file, env, log_dir,
                                  work, clock, standbys)
    # The monitor is off the control loop's critical path: let the nodes go first.
    niceness = os.getpriority(os.PRIO_PROCESS, 0)
    os.setpriority(os.PRIO_PROCESS, 0, min(19, niceness + 10))
    stack.callback(_restore_priority, niceness)
    simulator = children[-1]

    def check() -> None:
        if scheduler is not None:
            scheduler.poll()
        code = simulator.process.poll()
        if code is not None and monitor.outcome is None:
            monitor.spin(0.2)
            if monitor.outcome is None:
                raise GraphError(f"the simulator exited with code {code} before the flight "
                                 f"ended:\n{simulator.tail()}")
    return _Graph(check, lambda: _stop_all(children),
                  lambda: {c.name: policy_of(c.process.pid) for c in children
                           if c.name != RECORDER_NODE[0]})


def _start_composed(plan: RunPlan, monitor: FlightMonitor, stack: contextlib.ExitStack,
                    policy: str, work: Path) -> _Graph:
    """Every node in this process on the monitor's executor (:mod:`.composed`)."""
    components = Components(monitor.context, monitor.executor)
    stack.callback(components.stop)
    start_components(plan, components)
    _wait_connected(monitor, components.check, plan.bag is not None,
                    deadline=time.monotonic() + START_WAIT)
    start_simulator(components)
    _write_pids(work, {node.get_name(): os.getpid() for node in components.nodes})
    monitor.release(components.check, deadline=time.monotonic() + START_WAIT,
                    ready=READY_NODES)
    return _Graph(components.check, components.stop, lambda: {"composed process": policy})


#: The nodes :func:`_stop_all` stops after the rest, in this order: the thrust arbiter once
#: its inputs have stopped (its last command is its own shutdown zero, acknowledged by the
#: recorder), the recorder last (it closes the bag with what the others published as they
#: stopped).
STOPPED_LAST = (AUTOPILOT_NODES[0][0], RECORDER_NODE[0])


def _stop_all(children: list[Child]) -> None:
    """Stop the simulator first (the flight is over), then every other node at once (the
    fault relays, the live view, the autopilot's inputs), then :data:`STOPPED_LAST`; then
    SIGKILL anything left in the nodes' process group.  A wave takes the time of its
    slowest node, a few tenths of a second, not the sum of its nodes' times."""
    first = [c for c in children if c.name == SIMULATOR_NODE[0]]
    last = [[c for c in children if c.name == name] for name in STOPPED_LAST]
    rest = [c for c in children if c not in first and all(c not in wave for wave in last)]
    for wave in (first, rest, *last):
        stop_nodes(wave)
    kill_group(children)
    children.clear()                # stopped once: the exit path does not stop them again


def _wait_connected(monitor: FlightMonitor, check: Callable[[], None], recording: bool,
                    deadline: float) -> None:
    while not monitor.connected(recording):
        check()
        if time.monotonic() > deadline:
            raise GraphError(f"the autopilot nodes did not connect within {START_WAIT:g} s")
        monitor.spin(0.05)


def _wait_outcome(monitor: FlightMonitor, check: Callable[[], None],
                  wall_timeout: float) -> str:
    deadline = time.monotonic() + wall_timeout
    while monitor.outcome is None:
        monitor.spin(0.05)
        check()
        if time.monotonic() > deadline:
            raise GraphError(f"no outcome within {wall_timeout:g} s of wall time")
    return monitor.outcome


def _report_speed(monitor: FlightMonitor, mode: str) -> None:
    """The real-time factor seen by the monitor, from tick 1 (tick 0 is published twice in
    lockstep, a quarter of a second apart) to the final state."""
    ticks = monitor.poses.ticks()
    if len(ticks) < 3:
        return
    sim = float(ticks["ns"][-1] - ticks["ns"][1]) * 1e-9
    wall = float(ticks["arrival"][-1] - ticks["arrival"][1])
    if wall > 0:
        print(f"graph: {sim:.2f} s simulated in {wall:.2f} s of wall time "
              f"(real-time factor {sim / wall:.2f}, {mode})", file=sys.stderr)


def _deadline_line(monitor: FlightMonitor, policies: dict[str, str]) -> str:
    """The realtime summary line: missed deadlines (the simulator's count on
    ``/diagnostics``: ticks it stepped without their own command), watchdog trips,
    scheduling."""
    trips = monitor.watchdog_trips()
    name = "simulator: control deadlines"
    missed = monitor.diagnostics.count(name, "missed") or 0
    periods = monitor.diagnostics.count(name, "ticks") or 0
    if all(p.startswith("SCHED_FIFO") for p in policies.values()):
        scheduling = next(iter(policies.values()), "")
    else:
        scheduling = ", ".join(f"{n} {p}" for n, p in policies.items())
    from hovercraft_sim.sim.simulator import deadline_text
    return (f"{deadline_text(missed, periods, detail='')}; watchdog fell to idle {trips} "
            f"times; nodes under {scheduling}")


def _restore_priority(niceness: int) -> None:
    """Back to the process's priority (only a privileged process may raise it again)."""
    with contextlib.suppress(PermissionError):
        os.setpriority(os.PRIO_PROCESS, 0, niceness)


def _write_pids(out: Path, pids: dict[str, int]) -> None:
    """pids.json: each node's process id (composed: this process's, for every node)."""
    (out / "pids.json").write_text(json.dumps(pids))


def _write_outputs(out: Path, result: FlightResult,
                   poses: list[tuple[int, float, float, float]]) -> None:
    """summary.json and trajectory.csv (ground truth per tick, in stamp order, exact
    decimal floats)."""
    (out / "summary.json").write_text(json.dumps(result.as_dict(), indent=2))
    lines = ["stamp_ns,x,y,psi"] + [f"{ns},{x!r},{y!r},{psi!r}" for ns, x, y, psi in poses]
    (out / "trajectory.csv").write_text("\n".join(lines) + "\n")


def register(subparsers) -> None:
    """Add ``graph`` to the ``hovercraft`` command."""
    g = subparsers.add_parser("graph", help="fly the full ROS 2 node graph, one process per node")
    add_arguments(g)
    g.set_defaults(func=run_graph)


def main(argv: list[str] | None = None) -> int:
    """``python -m hovercraft_sim.commands.graph``: the same as ``hovercraft graph``."""
    from hovercraft_sim.commands.args import Parser

    parser = Parser(prog="hovercraft graph", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run_graph(parser.parse_args(argv))

