"""The plan of a ``hovercraft graph`` run: its flags checked (:func:`plan_run`) and the
one parameter file every node loads (:func:`node_parameters`, :func:`write_params_file`)."""


from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hovercraft_autopilot.arbiter import paper_arbiter, saccade_lock_priority
from hovercraft_autopilot.conventions import FUSED_HEADING_READERS
from hovercraft_autopilot.heading_lock import HeadingLockParams
from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_autopilot.saccade import SaccadeParams
from hovercraft_autopilot.timing import eye_period
from hovercraft_sim.commands.args import add_params_argument, add_set_argument
from hovercraft_sim.commands.graph.processes import (
    AUTOPILOT_NODES,
    LIVE_NODE,
    MAX_DOMAIN_ID,
    RECORDER_NODE,
    RT_PRIORITY,
    SIMULATOR_NODE,
    user_domain,
)
from hovercraft_sim.errors import HovercraftError, UsageError

#: the managed (lifecycle) nodes of the graph, which take ``autostart``
MANAGED_NODES = ("thrust_arbiter", SIMULATOR_NODE[0])
#: [s] of wall time without a tick's command after which a lockstep flight fails
LOCKSTEP_GUARD = 30.0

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
    domain_id: int | None                   #: --domain-id, None: ROS_DOMAIN_ID or isolated
    out: Path | None
    wall_timeout: float
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    bag: Path | None = None                 #: where the recorder writes, None: no recording
    plot: bool = False
    live_port: int | None = None            #: the live view's port, None: no live view
    rt_priority: int = 0                    #: SCHED_FIFO priority of the loop's nodes, 0: off
    isolate: bool = False                   #: a free domain of its own even if one is exported
    composed: bool = False                  #: the nodes in this process, on one executor
    faults: Any = None                      #: --faults: a faults.FaultPlan, None: none
    node_start: str = "exec"                #: HOVERCRAFT_NODE_START: exec or fork


def _usage(flag: str, message: str) -> HovercraftError:
    return UsageError(f"{flag}: {message}")


def plan_run(args: argparse.Namespace) -> RunPlan:
    """Check the arguments (UsageError/WorldError/ParameterError name the flag or file)."""
    from hovercraft_autopilot.nodes.process import executor_kind
    from hovercraft_sim.commands.args import (
        check_duration,
        check_out_dir,
        check_seed,
        make_start,
        params_files,
        parse_overrides,
        parse_start,
    )
    from hovercraft_sim.commands.graph.spawner import node_start
    from hovercraft_sim.data.config import read_params
    from hovercraft_sim.world.loading import load_world

    start_by = node_start()         # the environment's choices, before any node starts
    executor_kind()
    check_duration(args.duration)
    check_seed(args.seed)
    if args.out:
        check_out_dir(Path(args.out))
    if not (math.isfinite(args.rtf) and 0.01 <= args.rtf <= 100.0):
        raise _usage("--rtf", f"{args.rtf!r} is not in [0.01, 100]")
    if not 0 <= args.rt_priority <= 99:
        raise _usage("--rt-priority", f"{args.rt_priority!r} is not in 0..99")
    if args.domain_id is not None and not 0 <= args.domain_id <= MAX_DOMAIN_ID:
        raise _usage("--domain-id", f"{args.domain_id!r} is not in 0..{MAX_DOMAIN_ID}")
    isolate = bool(getattr(args, "isolate", False))
    if isolate and args.domain_id is not None:
        raise _usage("--isolate", "give either --isolate or --domain-id, not both")
    if args.domain_id is None and not isolate:
        user_domain()                       # a bad ROS_DOMAIN_ID is bad input: exit 2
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
    overrides = parse_overrides(getattr(args, "set", []))
    if args.params or overrides:
        try:    # the nodes' own validator, then the dataclasses: before any node starts
            sections = read_params(params_files(args.params), overrides)[0]
        except HovercraftError as e:
            if str(e).startswith("--set"):
                raise UsageError(str(e)) from e
            raise _usage("--params", str(e)) from e
    for name in MANAGED_NODES:
        if sections.get(name, {}).get("autostart") is False:
            raise _usage("--params", f"{name}.autostart: false would leave the node "
                         "unconfigured, and the flight waiting for it: hovercraft graph brings "
                         "its managed nodes up itself (for a lifecycle manager, use the "
                         "launch file's autostart:=false or ros2 run)")
    wall = args.wall_timeout if args.wall_timeout is not None else \
        60.0 + 10.0 * args.duration / (args.rtf if args.mode == "realtime" else 1.0)
    if not (math.isfinite(wall) and wall > 0):
        raise _usage("--wall-timeout", f"{args.wall_timeout!r} must be positive")
    bag = None
    if not args.no_record:
        from hovercraft_sim.data.recording import default_bag_dir

        root = Path(args.out) if args.out else Path("bags")
        check_out_dir(root, "--out" if args.out else "--out (default bags/)")
        bag = default_bag_dir(world.name, root).resolve()
    elif args.plot:
        raise _usage("--plot", "needs the recording (drop --no-record)")
    live_port = None
    if getattr(args, "live", False):
        from hovercraft_sim.data.foxglove_layout import INSTALL_HINT, foxglove_available

        if not foxglove_available():
            raise _usage("--live", INSTALL_HINT)
        if not 0 <= args.live_port <= 65535:
            raise _usage("--live-port", f"{args.live_port!r} is not in 0..65535")
        live_port = args.live_port
    plan = RunPlan(world, str(args.world), start, args.seed, args.duration, args.mode,
                   args.rtf, args.domain_id, Path(args.out) if args.out else None, wall,
                   sections, bag, bool(args.plot), live_port,
                   args.rt_priority if args.mode == "realtime" else 0, isolate,
                   bool(getattr(args, "composed", False)), node_start=start_by)
    if getattr(args, "faults", None):
        plan.faults = _plan_faults(args.faults, plan)
    return plan


def _plan_faults(path: str, plan: RunPlan) -> Any:
    """``--faults FILE`` checked against the run (:mod:`.faults`)."""
    from hovercraft_sim.commands.graph.faults import read_faults
    from hovercraft_sim.sim.simulator import SimParams

    if plan.composed:
        raise _usage("--faults", "needs the nodes as processes (drop --composed): a composed "
                     "node can neither be killed nor sit behind a relay")
    origin = node_parameters(plan)["simulator"].get("clock_origin", SimParams().clock_origin)
    return read_faults(Path(path), plan.duration, float(origin))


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
               paused=True, await_subscribers=RECORDER_NODE[0] if plan.bag is not None else "",
               duration=float(plan.duration))
    # lockstep: the one wall-clock guard, a failure of the run (the kernels are warm
    # before the clock starts, so a tick takes milliseconds even on a loaded machine)
    sim.setdefault("lockstep_timeout", LOCKSTEP_GUARD)
    out["saccade_generator"]["initial_setpoint"] = float(s.psi_set)
    end_error = out["saccade_generator"].get("saccade_end_error",
                                             SaccadeParams().saccade_end_error)
    out["intersaccadic"]["saccade_end_error"] = float(end_error)
    out.update(fused_heading_readers(out))
    inhibit = out["intersaccadic"].get("inhibit", IntersaccadicParams().inhibit)
    out["thrust_arbiter"]["locks.saccade.priority"] = saccade_lock_priority(inhibit)
    thrusters = {k[len("hovercraft."):]: v for k, v in sim.items()
                 if k.startswith("hovercraft.thrusters.")}
    for name in ("intersaccadic", "heading_lock", "thrust_arbiter"):
        out[name].update(thrusters)
    if "control_rate" in sim:
        for name in ("heading_lock", "thrust_arbiter"):
            out[name]["control_period"] = 1.0 / float(sim["control_rate"])
    if "eye.refresh_rate" in sim:      # the regulators' first step, the command's timeout
        rate = float(sim["eye.refresh_rate"])
        out["intersaccadic"]["eye_rate"] = rate
        period = out["thrust_arbiter"].get("control_period", 0.01)
        timeout = paper_arbiter(period, eye_period(rate)).inputs["intersaccadic"].timeout
        out["thrust_arbiter"].setdefault("topics.intersaccadic.timeout", timeout)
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


def fused_heading_readers(sections: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The sections of the nodes that read the heading (``FUSED_HEADING_READERS``) with
    their ``fused_heading`` set to the heading lock's (its default if not given): they read
    its fused heading exactly when it fuses (a file that gives them another value is
    refused when it is read, :func:`hovercraft_sim.data.config.params_from_sections`)."""
    fused = bool(sections.get("heading_lock", {}).get(
        "fused_heading", HeadingLockParams().fused_heading))
    return {name: {**sections.get(name, {}), "fused_heading": fused}
            for name in FUSED_HEADING_READERS}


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
    parser.add_argument("--composed", action="store_true",
                        help="run the simulator, the autopilot nodes, the recorder and the live "
                        "view in this process on one executor (ROS composition; several "
                        "times faster in lockstep) instead of one process per node")
    add_params_argument(parser)
    add_set_argument(parser)
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS domain of the nodes (default: the exported ROS_DOMAIN_ID, "
                        "else a free one reserved for this run)")
    parser.add_argument("--isolate", action="store_true",
                        help="run on a free ROS domain of its own (discovery on this host "
                        "only) even when ROS_DOMAIN_ID is exported")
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
    parser.add_argument("--faults", metavar="FILE",
                        help="inject faults (docs/faults.md): per topic, lost, late, duplicated "
                        "and reordered messages through a relay; per autopilot node, a kill "
                        "and a restart time (YAML)")
    parser.add_argument("--wall-timeout", type=float, default=None,
                        help="give up after this many wall seconds (default: from --duration)")




def launch_parameters(world: str, start: str) -> dict[str, dict[str, Any]]:
    """The start of a flight as ``ros2 launch saccadic_hovercraft hovercraft.launch.py``
    passes it (``world:=NAME start:=x,y,psi_deg[,setpoint_deg]``; an empty ``start``: the
    simulator's defaults, the S-turn's start): the simulator's ``world`` and ``start_*``
    parameters and the saccade generator's ``initial_setpoint``, checked and coupled as
    :func:`plan_run` and :func:`node_parameters` do for ``hovercraft graph`` (the set-point
    defaults to the world's corridor axis).  {node: {name: value}}; UsageError or WorldError
    naming ``start`` or the world."""
    from hovercraft_sim.commands.args import make_start, parse_start
    from hovercraft_sim.world.loading import load_world

    out: dict[str, dict[str, Any]] = {"simulator": {"world": world}, "saccade_generator": {}}
    if not start.strip():
        return out
    s = make_start(load_world(world), *parse_start(start, "start"), flag="start")
    out["simulator"].update(start_x=float(s.x), start_y=float(s.y), start_psi=float(s.psi),
                            start_setpoint=float(s.psi_set))
    out["saccade_generator"]["initial_setpoint"] = float(s.psi_set)
    return out
