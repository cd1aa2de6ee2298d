"""The ``hovercraft generalise`` command: its flags and the function that runs it, over
:mod:`hovercraft_sim.runs.generalise` (the run itself, which knows no flags)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hovercraft_sim.commands.args import check_out_dir, positive_int
from hovercraft_sim.errors import UsageError

DEFAULT_PARAMS = "hovercraft.yaml"
"""The shipped parameter file flown when no ``--params`` is given (the defaults)."""


def params_labels(files: list[str], craft: list[str] | None = None
                  ) -> list[tuple[str, str | tuple[str, ...]]]:
    """(label, parameters) of each parameter file to compare: its stem, made unique, and
    the file; with ``craft`` files, each compared file with them layered over it in order
    (the parameters a tuple of files, the label ``<stem>+<craft stem>...``)."""
    out: list[tuple[str, str | tuple[str, ...]]] = []
    seen: dict[str, int] = {}
    suffix = "".join(f"+{Path(c).stem or c}" for c in craft or ())
    for f in files:
        stem = Path(f).stem or f
        seen[stem] = seen.get(stem, 0) + 1
        label = (stem if seen[stem] == 1 else f"{stem}_{seen[stem]}") + suffix
        out.append((label, (f, *craft) if craft else f))
    return out


def compared_params(args: argparse.Namespace) -> list[tuple[str, str | tuple[str, ...]]]:
    """The parameter sets ``--params`` (each file one set; default: the shipped
    config/hovercraft.yaml) and ``--craft`` (layered over each) name, each checked
    (:func:`hovercraft_sim.data.config.read_params`); UsageError naming the flag and the
    file of a bad value."""
    from hovercraft_sim.errors import HovercraftError
    from hovercraft_sim.runs.batch import load_job_params

    if args.params:
        files = list(args.params)
    else:
        from hovercraft_sim.data.config import config_file

        files = [str(config_file(DEFAULT_PARAMS))]
    craft = list(args.craft or [])
    for c in craft:
        try:
            load_job_params(c)
        except HovercraftError as e:
            raise UsageError(f"--craft: {e}") from e
    labelled = params_labels(files, craft)
    for _, params in labelled:
        try:
            load_job_params(params)          # validate before flying
        except HovercraftError as e:
            raise UsageError(f"--params: {e}") from e
    return labelled


def add_compared_params_arguments(p: argparse.ArgumentParser) -> None:
    """``--params FILE ...`` (the parameter sets to compare, one per file; repeatable) and
    ``--craft FILE`` (layered over each; repeatable)."""
    p.add_argument("--params", nargs="+", action="extend", default=None, metavar="FILE",
                   help="parameter files to compare, one set each (default: the shipped "
                        "config/hovercraft.yaml); repeatable: --params A --params B "
                        "compares A and B")
    p.add_argument("--craft", action="append", default=None, metavar="FILE",
                   help="a parameter file layered over each compared file (a later file's "
                        "value over an earlier one's), e.g. config/realistic_craft.yaml; "
                        "repeatable, layered in order")


def cmd_generalise(args: argparse.Namespace) -> int:
    """``hovercraft generalise``: fly the test corridors and write the report."""
    from hovercraft_sim.runs.batch import check_cluster
    from hovercraft_sim.runs.generalise import generalise
    from hovercraft_sim.world.families import SPLITS, family_names

    families = family_names(args.families)
    positive_int("--count", args.count)
    if args.count > len(SPLITS["test"]):
        raise UsageError(f"--count: {args.count} exceeds the {len(SPLITS['test']):,} "
                         "corridors of the test range")
    if args.jobs is not None:
        positive_int("--jobs", args.jobs)
    check_cluster(args.cluster)
    params = compared_params(args)
    out = Path(args.out)
    check_out_dir(out)
    report = generalise(families, params, count=args.count, jobs=args.jobs,
                        cluster=args.cluster, out=out, progress=not args.quiet)
    print(report["markdown"], end="")
    print(f"report: {out / 'generalise.md'}, {out / 'generalise.json'}, "
          f"{out / 'generalise_<family>.png'}")
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``generalise`` to the ``hovercraft`` command."""
    from hovercraft_sim.commands.robustness import add_cluster_argument

    p = subparsers.add_parser(
        "generalise", help="exit rates with 95 %% intervals on the families' test corridors")
    p.add_argument("--families", default="polyline,maze,baffles,tapered,blind",
                   help="comma-separated families (default: all five)")
    add_compared_params_arguments(p)
    p.add_argument("--count", type=int, default=334,
                   help="test corridors per family, 3 starts each (default 334: 1,002 "
                        "flights)")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: cores; with --cluster local: its workers)")
    add_cluster_argument(p)
    p.add_argument("--out", default="generalise", help="output directory (default generalise/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_generalise)
    return p
