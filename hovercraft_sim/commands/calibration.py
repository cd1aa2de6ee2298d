"""The ``hovercraft calibrate`` command: its flags and the function that runs it,
over :mod:`hovercraft_sim.runs.calibration` (the run itself, which knows no flags)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hovercraft_sim.errors import CalibrationError, WorldError
from hovercraft_sim.runs.calibration import calibrate, unknowns_named


def cmd_calibrate(args: argparse.Namespace) -> int:
    """``hovercraft calibrate``."""
    from hovercraft_sim.commands.args import check_out_dir
    from hovercraft_sim.world import load_world

    out = Path(args.out)
    check_out_dir(out)
    try:
        seeds = tuple(int(s) for s in args.seeds.split(",") if s.strip()) if args.seeds else ()
    except ValueError as e:
        raise CalibrationError(f"--seeds: {args.seeds!r} is not a comma-separated list of "
                               "integers") from e
    if any(s < 0 for s in seeds):
        raise CalibrationError(f"--seeds: seeds must be >= 0, got {args.seeds!r}")
    if args.jobs is not None and args.jobs < 1:
        raise CalibrationError(f"--jobs: must be at least 1, got {args.jobs}")
    maps = tuple(w for w in (args.front_maps or "").split(",") if w.strip())
    for w in maps:
        try:
            load_world(w)
        except WorldError as e:
            raise CalibrationError(f"--front-maps: {e}") from e
    if args.front_map_n < 1:
        raise CalibrationError(f"--front-map-n: must be at least 1, got {args.front_map_n}")
    families: tuple[str, ...] = ()
    if args.families:
        from hovercraft_sim.world.families import family_names

        families = family_names(args.families)
    report = calibrate(out, trials=args.trials, seed=args.seed,
                       unknowns=unknowns_named(args.unknowns, args.range or ()),
                       base_file=args.params,
                       seeds=seeds, quick=args.quick, jobs=args.jobs,
                       progress=not args.no_progress, pareto=args.pareto,
                       front_maps=maps, front_map_n=args.front_map_n, families=families,
                       train_count=args.train_count, val_count=args.val_count,
                       val_top=args.val_top)
    best = report["best"]
    front = f" (front of {len(report['front'])}, pareto.png)" if args.pareto else ""
    print(f"best of {len(report['trials'])} trials{front}: score {best['score']:.2f}, "
          f"{best['n_failed']} failed flights, {best['n_within']}/{best['n_judged']} claims "
          f"within; wrote {out / 'calibrated.yaml'} and {out / 'calibration.md'}")
    return 0


def register(subparsers) -> None:
    """Add ``calibrate`` to the ``hovercraft`` command."""
    p = subparsers.add_parser(
        "calibrate", help="search the values the paper leaves open against its numbers (Optuna)")
    p.add_argument("--trials", type=int, default=40, help="number of trials (default 40)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampler (default 0)")
    p.add_argument("--unknowns", nargs="+", default=None, metavar="NODE.PARAM",
                   help="the unknowns to search (default: all of them)")
    p.add_argument("--range", action="append", metavar="NODE.PARAM=LO:HI",
                   help="search this unknown within [LO, HI] instead of its default range "
                        "(repeatable)")
    p.add_argument("--params", default=None, help="base parameter file (default: defaults)")
    p.add_argument("--seeds", default="1,2",
                   help="extra noise seeds of every paper start (default 1,2; '' for none)")
    p.add_argument("--quick", action="store_true",
                   help="the reproduction's quick flights only (a smoke test of the search)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    p.add_argument("--out", default="calibration", help="output directory")
    p.add_argument("--pareto", action="store_true",
                   help="two objectives (failed flights, claims' distance) instead of their "
                        "weighted sum: the front, pareto.png, best = fewest failed flights")
    p.add_argument("--front-maps", default=None, metavar="WORLD[,WORLD...]",
                   help="after the search, fly these worlds' robustness maps for the start and "
                        "every member of the front (--pareto) or the best")
    p.add_argument("--front-map-n", type=int, default=200,
                   help="least flights per map of --front-maps (default 200)")
    p.add_argument("--families", default=None, metavar="FAMILY[,FAMILY...]",
                   help="also fly corridors of these families (polyline, maze, baffles, "
                        "tapered, blind): --train-count from the training range in every "
                        "trial, --val-count from the validation range to choose the best; "
                        "never the test range")
    p.add_argument("--train-count", type=int, default=0,
                   help="training corridors of each family per trial (3 starts each)")
    p.add_argument("--val-count", type=int, default=0,
                   help="validation corridors of each family per candidate")
    p.add_argument("--val-top", type=int, default=5,
                   help="best trials flown on the validation corridors (default 5)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_calibrate)
