"""The command line's edge: the checks every ``hovercraft`` subcommand applies to its flags.

One way for every command: argparse converts a flag to its type (``type=float``,
``type=int``); the command then checks its value with the functions here, each of which
returns the value (converted to SI where the flag is in degrees) or raises
:class:`~hovercraft_sim.errors.UsageError` with a one-line message naming the flag and the
bad value, which ``hovercraft`` prints and exits 2 on.  argparse's own errors (an unknown
flag, a value that is not a number) are one line and exit 2 too (:class:`Parser`).  The
subcommands (:mod:`hovercraft_sim.commands.cli`, :mod:`hovercraft_sim.commands.graph`,
:mod:`hovercraft_sim.commands.bag_cli`, :mod:`hovercraft_sim.runs.robustness`,
:mod:`hovercraft_sim.runs.reproduce`, :mod:`hovercraft_sim.runs.calibration`) import them from here.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from hovercraft_sim.errors import UsageError

#: exit status on bad input
EXIT_BAD_INPUT = 2


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``PROG: error: MESSAGE`` (argparse's
    message names the flag and the value), with exit status 2; its subcommands' parsers
    are of this class too."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def warn_deprecated(old: str, new: str) -> None:
    """A one-line warning on stderr that flag ``old`` is a deprecated alias of ``new``."""
    print(f"hovercraft: warning: {old} is deprecated, use {new}", file=sys.stderr)


#: Largest |heading| accepted in --start [deg]; headings are wrapped to [-180, 180].
MAX_HEADING_DEG = 360.0
MAX_SEED = 2**31 - 1
#: Longest flight [s]: one hour (360,000 control ticks; a flight log of about 1 GB).
MAX_DURATION = 3600.0


def parse_start(text: str, flag: str = "--start"):
    """'x,y,psi_deg[,psi_set_deg]' -> (x, y, psi, psi_set or None) in m and rad."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (3, 4):
        raise UsageError(f"{flag}: expected x,y,psi_deg[,setpoint_deg], got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError as e:
        raise UsageError(f"{flag}: {text!r} is not a list of numbers") from e
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{flag}: {text!r} contains a non-finite number")
    for name, value in zip(("psi_deg", "setpoint_deg"), values[2:], strict=False):
        if not -MAX_HEADING_DEG <= value <= MAX_HEADING_DEG:
            raise UsageError(f"{flag}: {name} {value:g} is not in [-{MAX_HEADING_DEG:g}, "
                             f"{MAX_HEADING_DEG:g}] deg")
    x, y, psi = values[0], values[1], _wrap(math.radians(values[2]))
    psi_set = _wrap(math.radians(values[3])) if len(values) == 4 else None
    return x, y, psi, psi_set


def _wrap(angle: float) -> float:
    """An angle [rad] in [-pi, pi] (the nodes' parameter range)."""
    return math.remainder(angle, 2.0 * math.pi)


def check_seed(seed: int, flag: str = "--seed") -> int:
    """A noise seed in 0..2**31-1 (the simulator node's parameter range)."""
    if not 0 <= seed <= MAX_SEED:
        raise UsageError(f"{flag}: {seed!r} is not in 0..{MAX_SEED}")
    return seed


def check_duration(duration: float, flag: str = "--duration") -> float:
    """A flight duration in (0, MAX_DURATION] s."""
    if not (math.isfinite(duration) and 0 < duration <= MAX_DURATION):
        raise UsageError(f"{flag}: {duration!r} must be a number of seconds in "
                         f"(0, {MAX_DURATION:g}]")
    return duration


def make_start(world, x: float, y: float, psi: float, psi_set: float | None,
               flag: str = "--start"):
    """A StartPose checked against the world: inside its bounds, hull clear of the walls."""
    from hovercraft_sim.sim.dynamics import HovercraftParams
    from hovercraft_sim.world.base import StartPose

    hp = HovercraftParams()
    problem = world.start_problem(x, y, psi, hp.length, hp.width)
    if problem is not None:
        raise UsageError(f"{flag}: {problem}")
    return StartPose(x, y, psi, world.corridor_axis if psi_set is None else psi_set)


def check_out_dir(path: Path, flag: str = "--out") -> None:
    """Fail before flying if the output directory cannot be written."""
    probe = path if path.exists() else next((p for p in path.parents if p.exists()), Path("."))
    if probe.exists() and not probe.is_dir():
        raise UsageError(f"{flag}: {path} is not a directory ({probe} is a file)")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UsageError(f"{flag}: {path} is not writable")


def positive_int(flag: str, value: int) -> int:
    """``value`` if it is a positive int, else a UsageError naming ``flag``."""
    if value < 1:
        raise UsageError(f"{flag}: {value!r} must be a positive integer")
    return value


def check_positive(flag: str, value: float) -> float:
    """A finite number > 0, else a UsageError naming ``flag``."""
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"{flag}: {value!r} is not a positive number")
    return value


def check_non_negative(flag: str, value: float) -> float:
    """A finite number >= 0, else a UsageError naming ``flag``."""
    if not (math.isfinite(value) and value >= 0):
        raise UsageError(f"{flag}: {value!r} is not a number >= 0")
    return value


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    """The ``--set NODE.NAME=VALUE`` option (repeatable): a parameter over the file's."""
    parser.add_argument("--set", action="append", default=[], metavar="NODE.NAME=VALUE",
                        help="set one parameter over the parameter file's, as a file sets it "
                             "(e.g. simulator.hovercraft.zeta=0.5); repeatable")


def parse_overrides(texts: list[str], flag: str = "--set") -> tuple:
    """The ``--set`` values as (``node.name``, value) pairs (see
    :func:`hovercraft_sim.data.config.parse_override`)."""
    from hovercraft_sim.data.config import parse_override

    return tuple(parse_override(t, flag) for t in texts)


def add_params_argument(parser: argparse.ArgumentParser) -> None:
    """The ``--params FILE`` option (repeatable): parameter files layered in order, a later
    file's value over an earlier one's (:func:`hovercraft_sim.data.config.read_params`)."""
    parser.add_argument("--params", action="append", default=None, metavar="FILE",
                        help="parameter file (config/*.yaml format); repeatable: the files "
                             "are merged in order, a later file's value over an earlier "
                             "one's (e.g. --params config/robust.yaml --params "
                             "config/realistic_craft.yaml)")


def params_files(values: list[str] | None) -> str | tuple[str, ...] | None:
    """The ``--params`` values as a job carries them: None (the defaults), one file, or
    the files to layer in order."""
    if not values:
        return None
    return values[0] if len(values) == 1 else tuple(values)
