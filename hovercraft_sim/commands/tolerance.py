"""The ``hovercraft tolerance`` command: its flags and the function that runs it, over
:mod:`hovercraft_sim.runs.tolerance` (the run itself, which knows no flags).

The disturbance is one of the simulator's named disturbances (``--disturbance NAME``, the
table :data:`hovercraft_sim.sim.disturbances.DISTURBANCES`, set as the simulator's
``disturbances.<name>``) or any numeric parameter (``--parameter NODE.NAME``, with
``--magnitudes``).  Magnitudes are in the parameter's unit, but in degrees (deg, deg/s)
where that unit is rad or rad/s: converted here, once.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hovercraft_sim.commands.args import check_out_dir, positive_int
from hovercraft_sim.errors import UsageError

DISTURBANCE_PARAMETER = "simulator.disturbances.{}"
"""The parameter a named disturbance is set as (the simulator section's)."""
DEFAULT_STEPS = 5
DEFAULT_CORRIDORS = 67
"""Test corridors per family by default: 201 flights a magnitude."""
DEFAULT_REPEATS = 3
"""Repeats of the paper's flights by default: 231 flights a magnitude."""
#: SI angle units shown in degrees at the command line
DEGREES = {"rad": "deg", "rad/s": "deg/s", "rad/s/sqrt(s)": "deg/s/sqrt(s)"}


def disturbance_table() -> Mapping[str, Any]:
    """The simulator's named disturbances; UsageError if it has none."""
    try:
        from hovercraft_sim.sim.disturbances import DISTURBANCES
    except ImportError as e:
        raise UsageError("--disturbance: this simulator has no named disturbances "
                         "(hovercraft_sim.sim.disturbances is missing); sweep a parameter "
                         "with --parameter NODE.NAME --magnitudes ...") from e
    return DISTURBANCES


def _entry_field(entry: Any, name: str, position: int) -> Any:
    """A field of a DISTURBANCES entry (an object with attributes, a mapping or a tuple
    (unit, range, description, field))."""
    if isinstance(entry, Mapping):
        return entry.get(name)
    if hasattr(entry, name):
        return getattr(entry, name)
    if isinstance(entry, tuple) and len(entry) > position:
        return entry[position]
    return None


def disturbance(name: str) -> tuple[str, str, tuple[float, float] | None]:
    """(parameter, unit, range [unit] or None) of a named disturbance; UsageError listing
    the known ones for an unknown name, and for one whose values are not magnitudes."""
    table = disturbance_table()
    if name not in table:
        raise UsageError(f"--disturbance: {name!r} is not a disturbance (known: "
                         f"{', '.join(table)})")
    entry = table[name]
    unit = str(_entry_field(entry, "unit", 0) or "")
    span = _entry_field(entry, "range", 1)
    if span is not None:
        try:
            lo, hi = (float(v) for v in span)
        except (TypeError, ValueError) as e:
            raise UsageError(f"--disturbance: {name!r} takes names, not magnitudes "
                             f"({span!r}): it has no tolerance curve") from e
        span = (lo, hi)
    return DISTURBANCE_PARAMETER.format(name), unit, span


def declared(parameter: str) -> tuple[float | None, str]:
    """(default, unit) of ``NODE.NAME`` as its node's parameter dataclass declares it (the
    default: the nominal value, the one that leaves the craft as it is); (None, "") where
    no dataclass declares it as a number (a node's own parameter)."""
    from hovercraft_autopilot.params import flatten
    from hovercraft_sim.data.config import NODE_CLASSES

    node, _, name = parameter.partition(".")
    cls = NODE_CLASSES.get(node)
    for dotted, default, spec in flatten(cls) if cls is not None else ():
        if dotted == name and isinstance(default, (int, float)) \
                and not isinstance(default, bool):
            return float(default), spec.unit or ""
    return None, ""


def check_needs(name: str, params: list[tuple[str, Any]]) -> None:
    """A disturbance that only shapes another (``needs`` in its table row: a wind's
    direction, a failure's time) changes no flight unless that one is on: UsageError
    naming it unless every parameter set turns it on (a ``--craft`` file)."""
    from hovercraft_sim.runs.batch import load_job_params
    from hovercraft_sim.sim.disturbances import DISTURBANCES, IDEAL

    needs = str(_entry_field(DISTURBANCES[name], "needs", 4) or "")
    if not needs:
        return
    field = str(_entry_field(DISTURBANCES[needs], "field", 3) or needs)
    for label, files in params:
        sim, _ = load_job_params(files)
        if getattr(sim.disturbances, field) == getattr(IDEAL, field):
            raise UsageError(f"--disturbance: {name!r} only shapes {needs!r}, which is off in "
                             f"{label}: turn it on in a --craft file (simulator section, "
                             f"disturbances.{needs})")


def parse_magnitudes(text: str, scale: float) -> tuple[float, ...]:
    """``a,b,c`` (in the unit shown) -> the magnitudes in the parameter's unit, ascending
    and distinct; UsageError naming ``--magnitudes``."""
    try:
        shown = [float(v) for v in text.split(",")]
    except ValueError as e:
        raise UsageError(f"--magnitudes: {text!r} is not a comma-separated list of "
                         "numbers") from e
    if not all(math.isfinite(v) for v in shown):
        raise UsageError(f"--magnitudes: {text!r} holds a number that is not finite")
    if len(set(shown)) != len(shown) or sorted(shown) != shown:
        raise UsageError(f"--magnitudes: {text!r} must be ascending, each once")
    return tuple(v / scale for v in shown)


def make_sweep(args: argparse.Namespace):
    """The :class:`~hovercraft_sim.runs.tolerance.Sweep` the flags name."""
    from hovercraft_sim.runs.tolerance import Sweep, evenly

    if (args.disturbance is None) == (args.parameter is None):
        raise UsageError("--disturbance: give a disturbance NAME or --parameter NODE.NAME "
                         "(one of them)")
    if args.magnitudes is not None and args.steps is not None:
        raise UsageError("--steps: give either --magnitudes or --steps, not both")
    if args.disturbance is not None:
        parameter, unit, span = disturbance(args.disturbance)
        name = args.disturbance
    else:
        node, dot, rest = args.parameter.partition(".")
        if not (dot and node and rest):
            raise UsageError(f"--parameter: {args.parameter!r} is not NODE.NAME "
                             "(e.g. simulator.hovercraft.zeta)")
        parameter, unit, span, name = args.parameter, "", None, rest
    nominal, declared_unit = declared(parameter)
    unit = unit or declared_unit
    shown_unit = DEGREES.get(unit, unit)
    scale = math.degrees(1.0) if unit in DEGREES else 1.0
    if args.magnitudes is not None:
        magnitudes = parse_magnitudes(args.magnitudes, scale)
    else:
        if span is None:
            flag = "--disturbance" if args.disturbance is not None else "--parameter"
            raise UsageError(f"{flag}: {name!r} has no range to sweep: give --magnitudes")
        steps = positive_int("--steps", args.steps if args.steps is not None
                             else DEFAULT_STEPS)
        magnitudes = evenly(*span, steps)
    return Sweep(parameter, name, unit, magnitudes, shown_unit, scale, nominal)


def check_sweep(sweep, params: list[tuple[str, Any]]) -> None:
    """Every magnitude over every parameter set through the parameter files' validator,
    before any flight; UsageError naming the flag (``--magnitudes`` for the magnitude's
    own value) and the value."""
    from hovercraft_sim.errors import HovercraftError
    from hovercraft_sim.runs.batch import load_job_params

    flag = "--disturbance" if sweep.parameter.startswith("simulator.disturbances.") \
        else "--parameter"
    for _, files in params:
        for m in sweep.magnitudes:
            try:
                load_job_params(files, ((sweep.parameter, m),))
            except HovercraftError as e:
                text = str(e)
                if not text.startswith("--set: "):
                    raise UsageError(f"--params: {text}") from e
                problem = text[len("--set: "):]
                if "unknown parameter" in problem:
                    raise UsageError(f"{flag}: {problem}") from e
                raise UsageError(f"--magnitudes: {sweep.shown(m):g}: {problem}") from e


def cmd_tolerance(args: argparse.Namespace) -> int:
    """``hovercraft tolerance``: fly the curves and write the table and the figure."""
    from hovercraft_sim.commands.generalise import compared_params
    from hovercraft_sim.runs.tolerance import family_jobs, paper_jobs, tolerance
    from hovercraft_sim.world.families import FAMILIES, SPLITS

    sweep = make_sweep(args)
    if args.count is not None:
        positive_int("--count", args.count)
    if args.jobs is not None:
        positive_int("--jobs", args.jobs)
    if args.worlds is not None and args.family is not None:
        raise UsageError("--worlds: give either --worlds paper or --family, not both")
    if args.worlds is not None and args.worlds != "paper":
        raise UsageError(f"--worlds: {args.worlds!r} is not 'paper' (the paper's corridors)")
    params = compared_params(args)
    if args.disturbance is not None:
        check_needs(args.disturbance, params)
    check_sweep(sweep, params)
    out = Path(args.out)
    check_out_dir(out)
    if args.worlds == "paper":
        repeats = args.count if args.count is not None else DEFAULT_REPEATS
        base = paper_jobs(repeats)
        where = f"the paper's corridors (their start sets, {repeats} noise seeds a pose)"
    else:
        family = args.family if args.family is not None else "polyline"
        if family not in FAMILIES:
            raise UsageError(f"--family: {family!r} is not a family (families: "
                             f"{', '.join(FAMILIES)})")
        count = args.count if args.count is not None else DEFAULT_CORRIDORS
        if count > len(SPLITS["test"]):
            raise UsageError(f"--count: {count} exceeds the {len(SPLITS['test']):,} "
                             "corridors of the test range")
        base = family_jobs(family, count)
        where = f"{count} test corridors of the {family} family"
    report = tolerance(base, where, sweep, params, jobs=args.jobs, out=out,
                       progress=not args.quiet)
    print(report["markdown"], end="")
    print(f"report: {out / 'tolerance.md'}, {out / 'tolerance.csv'}, "
          f"{out / 'tolerance.json'}, {out / 'tolerance.png'}")
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``tolerance`` to the ``hovercraft`` command."""
    from hovercraft_sim.commands.generalise import add_compared_params_arguments

    p = subparsers.add_parser(
        "tolerance", help="exit rate against a disturbance's magnitude, with 95 %% intervals")
    p.add_argument("--disturbance", default=None, metavar="NAME",
                   help="a named disturbance of the simulator (docs/model.md, 'A craft that "
                        "is not ideal'), set as simulator.disturbances.NAME")
    p.add_argument("--parameter", default=None, metavar="NODE.NAME",
                   help="sweep any numeric parameter instead (needs --magnitudes), e.g. "
                        "simulator.hovercraft.zeta")
    add_compared_params_arguments(p)
    p.add_argument("--family", default=None,
                   help="fly this family's test corridors (default polyline)")
    p.add_argument("--worlds", default=None, metavar="paper",
                   help="fly the paper's corridors (each experiment's start set) instead")
    p.add_argument("--magnitudes", default=None, metavar="A,B,C",
                   help="the magnitudes, ascending, in the parameter's unit (deg for rad); "
                        "default: the disturbance's range in --steps")
    p.add_argument("--steps", type=int, default=None,
                   help=f"magnitudes evenly across the range (default {DEFAULT_STEPS})")
    p.add_argument("--count", type=int, default=None,
                   help=f"test corridors of the family, 3 starts each (default "
                        f"{DEFAULT_CORRIDORS}); with --worlds paper: noise seeds a pose "
                        f"(default {DEFAULT_REPEATS})")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    p.add_argument("--out", default="tolerance", help="output directory (default tolerance/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_tolerance)
    return p
