"""The ``hovercraft reproduce`` command: its flags and the function that runs it,
over :mod:`hovercraft_sim.runs.reproduce` (the run itself, which knows no flags)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hovercraft_sim.commands.args import (
    add_set_argument,
    check_out_dir,
    parse_overrides,
    positive_int,
)
from hovercraft_sim.runs.batch import check_cluster, load_job_params
from hovercraft_sim.runs.reproduce import reproduce
from hovercraft_sim.runs.reproduce.experiments import QUICK_MAP_N


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``hovercraft reproduce``."""
    import sys

    out = Path(args.out)
    check_out_dir(out)
    if args.jobs is not None:
        positive_int("--jobs", args.jobs)
    if args.map_n is not None:
        positive_int("--map-n", args.map_n)
    set_params = parse_overrides(args.set)
    if args.params is not None or set_params:
        load_job_params(args.params, set_params)      # validate before flying

    check_cluster(args.cluster)
    progress = not args.quiet

    def say(msg: str) -> None:
        if progress:
            print(msg, file=sys.stderr)

    report = reproduce(out, quick=args.quick, params_file=args.params, jobs=args.jobs,
                       progress=progress, maps=not args.no_maps,
                       sensitivity=not args.no_sensitivity, map_n=args.map_n, log=say,
                       cluster=args.cluster, set_params=set_params)
    s = report["summary"]
    print(f"{s['within']} of {s['judged']} numbers of section 4 within tolerance "
          f"({report['n_flights']} flights, {report['elapsed_s']:.0f} s)")
    if s["outside"]:
        print("outside: " + ", ".join(s["outside"]))
    print(f"report: {out / 'results.md'}")
    return 0 if not s["outside"] else 1


def register(subparsers) -> None:
    """Add ``reproduce`` to the ``hovercraft`` command."""
    from hovercraft_sim.commands.robustness import add_cluster_argument

    p = subparsers.add_parser("reproduce", help="fly section 4 of the paper; figures, table, "
                              "sensitivity and robustness maps")
    p.add_argument("--out", default="reproduction", help="output directory (default "
                   "reproduction/)")
    p.add_argument("--quick", action="store_true", help="reduced start sets and maps (tests)")
    p.add_argument("--params", help="parameter file (config/*.yaml format)")
    add_set_argument(p)
    p.add_argument("--jobs", type=int, default=None, help="parallel flights (default: cores)")
    p.add_argument("--map-n", type=int, default=None,
                   help="least flights per robustness map "
                        f"(default 500; --quick: {QUICK_MAP_N})")
    p.add_argument("--no-maps", action="store_true", help="skip the robustness maps")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity runs")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    add_cluster_argument(p)
    p.set_defaults(func=cmd_reproduce)
