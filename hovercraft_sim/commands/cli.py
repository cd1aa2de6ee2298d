"""The ``hovercraft`` command: fly, reproduce, inspect.

Subcommands (``hovercraft SUBCOMMAND --help`` for each one's flags)::

    hovercraft demo          the main job: the node graph flies Fig. 4d's start, recorded
    hovercraft run --world s_turn --start 0.5,0.35,45 [--duration S] [--seed N] [--out DIR]
    hovercraft run --world s_turn --start-set fig6a [--jobs N]
    hovercraft graph --world s_turn --start 0.5,0.35,45 [--mode lockstep|realtime]
    hovercraft worlds        the shipped worlds and their start sets
    hovercraft bag info|plot|export|repair|play|replay-autopilot BAG
    hovercraft reproduce [--out DIR] [--quick]          section 4, figure by figure
    hovercraft robustness --world NAME [--n N]          a success map of start poses
    hovercraft calibrate [--trials N]                   search the unknown parameters
    hovercraft generalise [--params FILE ...]           exit rates on the test corridors
    hovercraft tolerance --disturbance NAME [--params FILE ...]   exit rate against magnitude
    hovercraft worlds generate --family NAME --count N --seed S --out DIR

Degrees appear only here, at the user's edge (start headings); everything inside is SI.
Exit status: 0 when every flight left its corridor through the exit, 1 when one collided,
left the world or timed out, 2 on bad input (with a one-line message naming the flag, file
or field and the bad value).

Every subcommand is registered the same way: each module of :data:`COMMAND_MODULES` has
``register(subparsers)``, which adds its parser and the function that runs it; a command
imports what it needs when it runs, so that registering them all imports no ROS.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path

from hovercraft_autopilot.errors import HovercraftError
from hovercraft_sim.commands.args import (  # noqa: F401  (MAX_*: the limits users read here)
    MAX_DURATION,
    MAX_SEED,
    Parser,
    add_params_argument,
    add_set_argument,
    check_duration,
    check_out_dir,
    check_seed,
    make_start,
    params_files,
    parse_overrides,
    parse_start,
    warn_deprecated,
)
from hovercraft_sim.errors import UsageError
from hovercraft_sim.runs.batch import FlightJob, Flown, WorldSpec, fly_many

EXIT_OK, EXIT_FLIGHT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


@dataclass(frozen=True, kw_only=True)
class RunJob(FlightJob):
    """One flight of ``hovercraft run``: a batch job with the bag directory it is recorded
    to (None: not recorded)."""

    bag_dir: str | None = None


def run_summary(flown: Flown) -> dict:
    """What ``hovercraft run`` keeps of a flown :class:`RunJob` (the batch engine's reducer,
    in the worker): its JSON summary, its text summary and the bag it wrote."""
    result, job = flown.result, flown.job
    out = result.as_dict()
    out["summary"] = result.summary()
    if job.bag_dir is not None:
        from hovercraft_sim.data.recording import write_flight_bag
        from hovercraft_sim.runs.batch import load_job_params

        ap = load_job_params(job.params_file, job.set_params)[1]
        out["bag"] = str(write_flight_bag(result, flown.world, job.bag_dir, flown.sim_params,
                                          autopilot_params=ap))
    return out


def cmd_run(args: argparse.Namespace) -> int:
    """``hovercraft run``."""
    from hovercraft_sim.data.config import load_params
    from hovercraft_sim.world.loading import load_world

    check_duration(args.duration)
    check_seed(args.seed)
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs: {args.jobs!r} must be at least 1")
    if args.plot and args.no_record:
        raise UsageError("--plot: needs the recording (drop --no-record)")
    world = load_world(args.world)
    overrides = parse_overrides(args.set)
    params = params_files(args.params)
    load_params(params, overrides)            # validate before any flight
    out_root = Path(args.out) if args.out else Path("bags")
    if not args.no_record:
        check_out_dir(out_root)
    flag = "--start-set"
    if args.scenario is not None:
        warn_deprecated("--scenario", "--start-set")
        flag, args.start_set = "--scenario", args.scenario
    if args.start_set is not None:
        if args.start_set not in world.start_sets:
            raise UsageError(f"{flag}: world {world.name} has no start set "
                             f"{args.start_set!r}; it has {sorted(world.start_sets)}")
        poses = world.start_sets[args.start_set].poses
        starts = [(p.x, p.y, p.psi, p.psi_set) for p in poses]
    else:
        if args.start is None:
            raise UsageError("--start or --start-set is required")
        x, y, psi, psi_set = parse_start(args.start)
        p = make_start(world, x, y, psi, psi_set)
        starts = [(p.x, p.y, p.psi, p.psi_set)]
    stem = None
    if not args.no_record:     # a bag needs the message packages; a flight does not
        from hovercraft_sim.data.recording import default_bag_dir

        stem = default_bag_dir(world.name, out_root)
    jobs = []
    for i, start in enumerate(starts):
        bag = None
        if stem is not None:
            bag = str(stem) if len(starts) == 1 else str(stem / f"{world.name}_{i:02d}")
        jobs.append(RunJob(WorldSpec(source=str(args.world)), start, args.seed, args.duration,
                           params, overrides, keep_log=bag is not None, bag_dir=bag))
    # flight by flight (the reference runner), each flight on its own worker
    results = fly_many(jobs, run_summary, workers=args.jobs, engine="scalar",
                       progress=len(jobs) > 1 and not args.quiet)
    failed = 0
    for res in results:
        failed += res["outcome"] != "exited"
        if not args.json:
            print(res["summary"])
            if "bag" in res:
                print(f"bag: {res['bag']}")
            if len(results) > 1:
                print()
    if args.json:
        print(json.dumps(results, indent=2))
    if len(results) > 1 and not args.json:
        print(f"{len(results) - failed} of {len(results)} flights exited the corridor")
    if args.plot and results and "bag" in results[0]:
        from hovercraft_sim.data.plots import plot_bag

        target = Path(results[0]["bag"]) / "flight.png"
        plot_bag(results[0]["bag"], target)
        print(f"plot: {target}")
    return EXIT_OK if failed == 0 else EXIT_FLIGHT_FAILED


DEMO_WORLD = "lmaze_1.0"
DEMO_START = "4.8,0.35,75"     # Fig. 4d: the 1 m maze with four square L-junctions


def cmd_demo(args: argparse.Namespace) -> int:
    """``hovercraft demo``: the main job.  The full node graph flies Fig. 4d's start through
    the 1 m maze of four square L-junctions in lockstep, recorded to bags/, then the bag is
    plotted and summarised."""
    try:
        from hovercraft_sim.commands import graph
    except ImportError as e:  # pragma: no cover - rclpy is a dependency
        raise UsageError(f"demo: the ROS 2 graph cannot start ({e})") from e
    parser = Parser(prog="hovercraft graph")
    graph.add_arguments(parser)
    gargs = parser.parse_args(["--world", DEMO_WORLD, "--start", DEMO_START,
                               "--mode", "lockstep", "--plot"])
    return int(graph.run_graph(gargs))


def cmd_worlds(args: argparse.Namespace) -> int:
    """``hovercraft worlds``: the shipped worlds and their start sets; ``hovercraft worlds
    generate``: corridors of a family written as world files."""
    if getattr(args, "worlds_command", None) == "generate":
        return cmd_worlds_generate(args)
    from hovercraft_sim.world.loading import load_world, shipped_worlds

    for name in shipped_worlds():
        w = load_world(name)
        sets = ", ".join(f"{k} ({len(v.poses)})" for k, v in w.start_sets.items())
        print(f"{name:10s} {w.description.splitlines()[0][:70]}  start sets: {sets}")
    return EXIT_OK


def cmd_worlds_generate(args: argparse.Namespace) -> int:
    """``hovercraft worlds generate``: corridors ``--seed`` ... ``--seed + --count - 1`` of
    ``--family`` as world files ``<family>_<seed>.yaml`` in ``--out`` (and, with
    ``--previews``, one PNG of them all)."""
    from hovercraft_sim.commands.args import positive_int
    from hovercraft_sim.world.families import FAMILIES, corridor, corridor_yaml

    if args.family not in FAMILIES:
        raise UsageError(f"--family: {args.family!r} is not a family (families: "
                         f"{', '.join(FAMILIES)})")
    positive_int("--count", args.count)
    if args.seed < 0 or args.seed + args.count > 2**32:
        raise UsageError(f"--seed: {args.seed!r} is not a corridor seed in 0..{2**32 - 1} "
                         f"(with --count {args.count})")
    out = Path(args.out)
    check_out_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for seed in range(args.seed, args.seed + args.count):
        path = out / f"{args.family}_{seed}.yaml"
        path.write_text(corridor_yaml(corridor(args.family, seed)), encoding="utf-8")
        paths.append(path)
        print(f"wrote {path}")
    if args.previews:
        from hovercraft_sim.world.generator import draw_sheet
        from hovercraft_sim.world.loading import load_world

        png = out / f"{args.family}_{args.seed}-{args.seed + args.count - 1}.png"
        draw_sheet([load_world(p) for p in paths], png, f"{args.family} corridors")
        print(f"drew {png}")
    return EXIT_OK


#: The modules of the subcommands, each with ``register(subparsers)``.
COMMAND_MODULES = ("hovercraft_sim.commands.cli", "hovercraft_sim.commands.graph",
                   "hovercraft_sim.commands.bag_cli",
                   "hovercraft_sim.commands.reproduce", "hovercraft_sim.commands.robustness",
                   "hovercraft_sim.commands.calibration", "hovercraft_sim.commands.generalise",
                   "hovercraft_sim.commands.tolerance")


def register(sub) -> None:
    """Add ``run``, ``demo`` and ``worlds`` to the ``hovercraft`` command."""
    run = sub.add_parser("run", help="fly the closed loop in-process (batch runner)")
    run.add_argument("--world", default="s_turn", help="shipped world name or world file")
    group = run.add_mutually_exclusive_group()
    group.add_argument("--start", help="x,y,psi_deg[,setpoint_deg] (m, m, deg, deg)")
    group.add_argument("--start-set", help="fly the world's whole start set NAME")
    group.add_argument("--scenario", help="deprecated: --start-set")
    run.add_argument("--duration", type=float, default=90.0, help="longest flight [s]")
    run.add_argument("--seed", type=int, default=0, help="noise seed")
    add_params_argument(run)
    add_set_argument(run)
    run.add_argument("--out", help="directory for the bags (default: bags/)")
    run.add_argument("--no-record", action="store_true", help="do not write bags")
    run.add_argument("--jobs", type=int, default=None, help="parallel flights (default: cores)")
    run.add_argument("--json", action="store_true", help="print the summaries as JSON")
    run.add_argument("--plot", action="store_true", help="draw the (first) flight to PNG")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    demo = sub.add_parser("demo", help="the main job: the node graph flies Fig. 4d, recorded")
    demo.set_defaults(func=cmd_demo)

    worlds = sub.add_parser("worlds", help="list the shipped worlds; 'generate': family "
                                           "corridors as world files")
    worlds.set_defaults(func=cmd_worlds)
    worlds_sub = worlds.add_subparsers(dest="worlds_command")
    gen = worlds_sub.add_parser(
        "generate", help="write corridors of a family (hovercraft_sim.world.families) as "
                         "world files")
    gen.add_argument("--family", required=True,
                     help="polyline, maze, baffles, tapered or blind")
    gen.add_argument("--count", type=int, default=1, help="corridors to write (default 1)")
    gen.add_argument("--seed", type=int, default=0,
                     help="the first corridor's seed; the others follow (default 0)")
    gen.add_argument("--out", required=True, help="directory for the world files")
    gen.add_argument("--previews", action="store_true",
                     help="also draw all of them to one PNG")
    gen.set_defaults(func=cmd_worlds)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``hovercraft``: every module of :data:`COMMAND_MODULES`
    registers its subcommands."""
    parser = Parser(prog="hovercraft", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMAND_MODULES:
        importlib.import_module(module).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hovercraft`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except HovercraftError as e:
        print(f"hovercraft {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
