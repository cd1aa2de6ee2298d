"""What the docs say a default is, is the default: the parameter dataclasses' own modules
(docstrings and comments), the parameter-file examples of config.py and param_files.py,
and docs/model.md's tables, against the dataclass defaults."""

from __future__ import annotations

import ast
import fnmatch
import math
import re
from pathlib import Path

import pytest

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.params import flatten
from hovercraft_sim.sim.simulator import SimParams

ROOT = Path(__file__).resolve().parents[1]

#: every parameter by the name a parameter file gives it, with the group prefixes of
#: docs/model.md (``saccade.min_isi``, ``hovercraft.zeta``, ``thrusters.k_t``...)
DEFAULTS: dict[str, object] = {}
UNITS: dict[str, str] = {}
for _name, _default, _spec in flatten(SimParams):
    DEFAULTS[_name] = _default
    UNITS[_name] = _spec.unit
for _name, _default, _spec in flatten(AutopilotParams):
    DEFAULTS.setdefault(_name, _default)
    UNITS.setdefault(_name, _spec.unit)
    DEFAULTS[_name.split(".", 1)[1]] = _default    # a node's own name (no group)
    UNITS[_name.split(".", 1)[1]] = _spec.unit

#: the modules of the parameter dataclasses
MODULES = ["hovercraft_autopilot/intersaccadic.py", "hovercraft_autopilot/saccade.py",
           "hovercraft_autopilot/heading_lock.py", "hovercraft_autopilot/thrusters.py",
           "hovercraft_sim/sim/dynamics.py", "hovercraft_sim/sim/eye.py",
           "hovercraft_sim/sim/simulator.py"]

NUMBER = r"-?\d+(?:\.\d+)?(?:e-?\d+)?"


def same(text: str, default: object, unit: str = "") -> bool:
    """Whether ``text`` (as written in a doc, maybe in degrees) is ``default`` to the
    digits written."""
    if isinstance(default, bool):
        return text.lower() == str(default).lower()
    if isinstance(default, str):
        return text == default
    value = float(text)
    if unit in ("deg", "deg/s"):
        value = math.radians(value)
    digits = len(text.split(".")[1]) if "." in text else 0
    step = 10.0 ** -digits
    if unit in ("deg", "deg/s"):
        step = math.radians(step)
    return abs(value - float(default)) <= 0.5 * step + 1e-12


def texts(path: Path) -> list[str]:
    """The module's docstrings and comments."""
    source = path.read_text()
    out = [ast.get_docstring(node) or "" for node in ast.walk(ast.parse(source))
           if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef))]
    out += [line.split("#", 1)[1] for line in source.splitlines() if "#" in line]
    return out


def stated_defaults(text: str) -> list[tuple[str, str]]:
    """(number, unit) of each "the default X unit" / "defaults to X unit" in ``text``."""
    flat = " ".join(text.split())
    return re.findall(rf"\bdefault(?:s to| is| of| value)?:? ({NUMBER}) ?([a-zA-Z/^0-9]*)",
                      flat)


@pytest.mark.parametrize("module", MODULES)
def test_the_modules_state_their_defaults(module: str) -> None:
    """A "default 0.6 kg/s" in a docstring or comment is the default of a parameter with
    that unit (the zeta of dynamics.py's docstring was 0.6 kg/s while the field was 1.11)."""
    wrong = []
    for text in texts(ROOT / module):
        for number, unit in stated_defaults(text):
            unit = unit.rstrip(".,;:)")
            candidates = [n for n, u in UNITS.items() if u == unit] if unit else list(DEFAULTS)
            if not any(isinstance(DEFAULTS[n], (int, float)) and same(number, DEFAULTS[n])
                       for n in candidates):
                wrong.append(f"default {number} {unit}")
    assert wrong == []


@pytest.mark.parametrize("module", ["hovercraft_sim/data/config.py",
                                    "hovercraft_autopilot/param_files.py"])
def test_the_parameter_file_examples_show_the_defaults(module: str) -> None:
    doc = ast.get_docstring(ast.parse((ROOT / module).read_text()))
    examples = re.findall(rf"^\s+([a-z_.0-9]+): ({NUMBER})\s+#", doc, re.M)
    assert examples, module
    wrong = [(name, value) for name, value in examples
             if not same(value, DEFAULTS[name])]
    assert wrong == []


def test_docs_model_states_the_defaults() -> None:
    """docs/model.md's `name = value` and the "shipped" column of the adopted reading's
    table (the six calibrated values)."""
    text = (ROOT / "docs" / "model.md").read_text()
    pairs = re.findall(rf"`([a-z_]+\.[a-z_.0-9]+) = ({NUMBER}|true|false|[a-z_]+)(?: (deg))?`",
                       text)
    assert len(pairs) >= 5
    wrong = [(n, v) for n, v, unit in pairs
             if n in DEFAULTS and not same(v, DEFAULTS[n], unit)]
    assert wrong == []
    assert all(n in DEFAULTS for n, _, _ in pairs), [n for n, _, _ in pairs if n not in DEFAULTS]
    shipped = re.findall(rf"^\| `([a-z_.]+)`(?: \[[^]]*\])? \|.*\| ({NUMBER}) \|$", text, re.M)
    assert len(shipped) == 6
    assert [(n, v) for n, v in shipped if not same(v, DEFAULTS[n])] == []


def test_docs_model_has_a_row_for_every_parameter() -> None:
    """docs/model.md's "Parameters at a glance" has a row for each parameter of the simulator
    and the autopilot (the craft's ``hovercraft.thrusters.*`` share the autopilot's
    ``thrusters.*`` rows) with its default and unit, and every disturbance is named in the
    table of "A craft that is not ideal"."""
    text = (ROOT / "docs" / "model.md").read_text()
    glance = text.split("## Parameters at a glance", 1)[1].split("\n## ", 1)[0]
    rows = {name: (value, unit) for name, value, unit in re.findall(
        r"^\| `([a-z_.0-9]+)` \| ([^|]+) \| ([^|]+) \|", glance, re.M)}
    craft = text.split("## A craft that is not ideal", 1)[1].split("\n## ", 1)[0]
    named = set(re.findall(r"`([a-z_0-9*]+)`", craft))      # `*_failure_time`: a pattern
    wrong = []
    for params in (SimParams, AutopilotParams):
        for name, default, spec in flatten(params):
            if name.startswith("disturbances."):
                if not any(fnmatch.fnmatchcase(name.split(".", 1)[1], n) for n in named):
                    wrong.append(f"{name}: not in 'A craft that is not ideal'")
                continue
            key = name.removeprefix("hovercraft.") if ".thrusters." in name else name
            if key not in rows:
                wrong.append(f"{name}: no row")
                continue
            value, unit = (cell.strip() for cell in rows[key])
            shown = value.split(" (")[0].strip("`")
            if unit != (spec.unit or "-") or not same(shown, default):
                wrong.append(f"{name}: row says {value} {unit}, default {default!r} {spec.unit}")
    assert wrong == []
    assert len(rows) >= 60
