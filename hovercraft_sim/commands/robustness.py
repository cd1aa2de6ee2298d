"""The ``hovercraft robustness`` command: its flags and the function that runs it,
over :mod:`hovercraft_sim.runs.robustness` (the run itself, which knows no flags)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from hovercraft_sim.commands.args import (
    add_params_argument,
    add_set_argument,
    check_out_dir,
    params_files,
    parse_overrides,
    positive_int,
)
from hovercraft_sim.errors import RobustnessError
from hovercraft_sim.runs.batch import WorldSpec, check_cluster, load_job_params
from hovercraft_sim.runs.robustness import fly_map, write_map
from hovercraft_sim.sim.classify import FAILURE_KINDS
from hovercraft_sim.world.generator import default_duration


def cmd_robustness(args: argparse.Namespace) -> int:
    """``hovercraft robustness``: fly one map and write its PNG and JSON."""
    from hovercraft_sim.errors import WorldError
    from hovercraft_sim.world.loading import load_world

    positive_int("--n", args.n)
    positive_int("--seeds", args.seeds)
    if args.jobs is not None:
        positive_int("--jobs", args.jobs)
    if not math.isfinite(args.heading_span) or not 0.0 <= args.heading_span < 90.0:
        raise RobustnessError(f"--heading-span: {args.heading_span!r} deg must lie in [0, 90)")
    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise RobustnessError(f"--duration: {args.duration!r} must be a positive number of "
                              "seconds")
    out = Path(args.out)
    check_out_dir(out)
    set_params = parse_overrides(args.set)
    params = params_files(args.params)
    if params is not None or set_params:
        load_job_params(params, set_params)           # validate before flying
    check_cluster(args.cluster)
    try:
        world = load_world(args.world)
    except WorldError as e:
        raise RobustnessError(f"--world: {e}") from e
    spec = WorldSpec(source=str(args.world))
    duration = args.duration if args.duration is not None else default_duration(world.name)
    m = fly_map(spec, n=args.n, n_seeds=args.seeds, heading_span=math.radians(args.heading_span),
                duration=duration, params_file=params, set_params=set_params,
                jobs=args.jobs,
                progress=not args.quiet, cluster=args.cluster)
    png, js = write_map(m, world, out)
    totals = m.totals()
    print(f"{m.world}: {totals['exited']} of {len(m.runs)} flights exit "
          f"({100 * m.success_rate:.1f} %)")
    for kind, count in totals.items():
        if kind != "exited" and count:
            print(f"  {count:5d}  {FAILURE_KINDS[kind]}")
    print(f"map: {png}\ncounts: {js}")
    return 0


def add_cluster_argument(p: argparse.ArgumentParser) -> None:
    """The ``--cluster`` option of the commands that fly sweeps."""
    p.add_argument("--cluster", default=None,
                   help="fly the chunks of flights on a Dask cluster: 'local' (a LocalCluster "
                        "of --jobs workers) or a scheduler address tcp://host:8786 "
                        "(default: this machine's processes)")


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``robustness`` to the ``hovercraft`` command."""
    p = subparsers.add_parser(
        "robustness", help="success map over start position x heading, with failure kinds")
    p.add_argument("--world", required=True, help="shipped world name or world file")
    p.add_argument("--n", type=int, default=500, help="least number of flights (default 500)")
    p.add_argument("--seeds", type=int, default=3, help="noise seeds per start pose (default 3)")
    p.add_argument("--heading-span", type=float, default=60.0,
                   help="start headings: corridor axis +- this [deg] (default 60)")
    p.add_argument("--duration", type=float, default=None,
                   help="longest flight [s] (default: the corridor's length at 0.15 m/s, "
                        "at least 60 s)")
    add_params_argument(p)
    add_set_argument(p)
    p.add_argument("--out", default="robustness", help="output directory (default robustness/)")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: cores; with --cluster local: its workers)")
    add_cluster_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_robustness)
    return p
