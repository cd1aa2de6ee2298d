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
import json
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

from hovercraft_sim.errors import GraphError, HovercraftError
from hovercraft_sim.flight import FlightResult
from hovercraft_sim.graph.monitor import FlightMonitor, saccades_from_setpoints  # noqa: F401
from hovercraft_sim.graph.plan import (  # noqa: F401  (the package's public names)
    RunPlan,
    add_arguments,
    nest,
    node_parameters,
    plan_run,
    write_params_file,
)
from hovercraft_sim.graph.processes import (  # noqa: F401
    AUTOPILOT_NODES,
    EXIT_BAD_INPUT,
    EXIT_FLIGHT_FAILED,
    EXIT_OK,
    LIVE_NODE,
    RECORDER_NODE,
    RT_PRIORITY,
    SIMULATOR_NODE,
    STOP_REQUESTED,
    STOP_SIGNALS,
    Child,
    Stopped,
    check_alive,
    check_stop,
    kill_group,
    on_stop_signal,
    reserve_domain,
    ros_environment,
    start_node,
    stop_node,
)
from hovercraft_sim.simulator import DEADLINE_PATTERN

# --- the run -------------------------------------------------------------------------------

def run_graph(args: argparse.Namespace) -> int:
    """``hovercraft graph``: fly one flight through the multi-process node graph."""
    try:
        plan = plan_run(args)
    except HovercraftError as e:
        print(f"hovercraft graph: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    STOP_REQUESTED.clear()
    previous = {sig: signal.signal(sig, on_stop_signal) for sig in STOP_SIGNALS}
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
        print(monitor.diagnostics.summary(monitor.stalls_in_flight))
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
    kill_group(children)
    children.clear()                # stopped once: the exit path does not stop them again


def _wait_connected(monitor: FlightMonitor, children: list[Child], recording: bool,
                    deadline: float) -> None:
    while not monitor.connected(recording):
        check_alive(children, "while starting")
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


def register(subparsers) -> None:
    """Add ``graph`` to the ``hovercraft`` command."""
    g = subparsers.add_parser("graph", help="fly the full ROS 2 node graph, one process per node")
    add_arguments(g)
    g.set_defaults(func=run_graph)


def main(argv: list[str] | None = None) -> int:
    """``python -m hovercraft_sim.graph``: the same as ``hovercraft graph``."""
    from hovercraft_sim.args import Parser

    parser = Parser(prog="hovercraft graph", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run_graph(parser.parse_args(argv))

