"""Declarative parameters: dataclass fields that carry a description, a unit and a range.

Every parameter dataclass of the package is built with :func:`param`, so that the same
table serves three purposes: validation at construction (:func:`validate`, which raises
:class:`~hovercraft_autopilot.errors.ParameterError` naming the field and the bad value),
ROS parameter declaration with a ParameterDescriptor in the nodes, and the parameter tables
of the documentation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

from hovercraft_autopilot.errors import ParameterError

T = TypeVar("T")


@dataclass(frozen=True)
class ParamSpec:
    """Description of one parameter: text, unit and closed range [lo, hi] (None: open)."""

    description: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None


def param(default: Any, description: str, unit: str = "", lo: float | None = None,
          hi: float | None = None) -> Any:
    """A dataclass field with a documented default and range."""
    return field(default=default, metadata={"spec": ParamSpec(description, unit, lo, hi)})


def spec_of(f: dataclasses.Field) -> ParamSpec:
    """The :class:`ParamSpec` of a dataclass field (an empty one if it has none)."""
    return f.metadata.get("spec", ParamSpec(f.name))


def check_value(owner: str, name: str, value: Any, spec: ParamSpec) -> None:
    """Raise ParameterError if ``value`` is not a finite number within ``spec``'s range."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        if spec.lo is None and spec.hi is None:
            return
        raise ParameterError(f"{owner}.{name}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{owner}.{name}: value must be finite, got {value!r}")
    if spec.lo is not None and value < spec.lo:
        raise ParameterError(f"{owner}.{name}: {value!r} is below its minimum {spec.lo!r}"
                             f"{' ' + spec.unit if spec.unit else ''}")
    if spec.hi is not None and value > spec.hi:
        raise ParameterError(f"{owner}.{name}: {value!r} is above its maximum {spec.hi!r}"
                             f"{' ' + spec.unit if spec.unit else ''}")


def validate(obj: Any) -> None:
    """Check every field of a parameter dataclass against its declared range."""
    owner = type(obj).__name__
    for f in dataclasses.fields(obj):
        check_value(owner, f.name, getattr(obj, f.name), spec_of(f))


def flatten(cls: type, prefix: str = "") -> list[tuple[str, Any, ParamSpec]]:
    """(dotted name, default, spec) of every leaf field, nested dataclasses expanded:
    ``SimParams`` gives ``control_rate``, ``hovercraft.zeta``, ``hovercraft.thrusters.k_t``...
    These are the ROS parameter names of the nodes."""
    out: list[tuple[str, Any, ParamSpec]] = []
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            nested = f.default_factory()  # type: ignore[misc]
            if dataclasses.is_dataclass(nested):
                out.extend(flatten(type(nested), name + "."))
                continue
        default = f.default if f.default is not dataclasses.MISSING else None
        out.append((name, default, spec_of(f)))
    return out


def build(cls: type[T], values: dict[str, Any], source: str = "") -> T:
    """Build ``cls`` from dotted names (as :func:`flatten` gives), refusing unknown names;
    missing ones keep their defaults."""
    known = {name for name, _, _ in flatten(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        where = f"{source}: " if source else ""
        raise ParameterError(f"{where}{cls.__name__}: unknown parameter {unknown[0]!r}")
    return _build(cls, values, "")


def _build(cls: type[T], values: dict[str, Any], prefix: str) -> T:
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        name = f"{prefix}{f.name}"
        if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            nested = f.default_factory()  # type: ignore[misc]
            if dataclasses.is_dataclass(nested):
                kwargs[f.name] = _build(type(nested), values, name + ".")
                continue
        if name in values:
            kwargs[f.name] = values[name]
    return cls(**kwargs)


# --- declared parameters: one validator for files, command lines and nodes ------------------

@dataclass(frozen=True)
class Declared:
    """One parameter as a node declares it: name (dotted), default (its type is the
    parameter's: float, int, bool, str, or a list of str), spec, and whether it can change
    at run time.  ``default`` None: no default (``kind`` gives the type)."""

    name: str
    default: Any
    spec: ParamSpec
    read_only: bool = False
    kind: type | None = None

    @property
    def type(self) -> type:
        """float, int, bool, str or list."""
        if self.kind is not None:
            return self.kind
        return type(self.default) if self.default is not None else object


def declared(cls: type, prefix: str = "", read_only: bool = False) -> list[Declared]:
    """The parameters of a parameter dataclass (its fields, nested groups as
    ``group.field``): what a node wrapping ``cls`` declares, new fields included."""
    return [Declared(name, default, spec, read_only) for name, default, spec in
            flatten(cls, prefix)]


_TYPE_NAMES = {float: "a number", int: "an integer", bool: "true or false", str: "a string",
               list: "a list of strings"}


def coerce(owner: str, d: Declared, value: Any) -> Any:
    """``value`` checked against ``d`` and in the declared type: an integer where a number
    (double) is declared becomes a float.  Raises ParameterError ``<owner>.<name>: ...``
    naming the value: the one message for a bad value, whether it comes from a parameter
    file read by ``hovercraft run``/``graph``, a node's ``--params-file`` or a run-time
    ``ros2 param set``."""
    kind = d.type
    ok = {float: isinstance(value, (int, float)) and not isinstance(value, bool),
          int: isinstance(value, int) and not isinstance(value, bool),
          bool: isinstance(value, bool),
          str: isinstance(value, str),
          list: isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value),
          }.get(kind, True)
    if not ok:
        hint = ""
        if kind is str and isinstance(value, bool):     # YAML 1.1: off, on, yes, no
            hint = (f" (YAML reads an unquoted off, on, yes or no as {str(value).lower()}: "
                    "quote the word, e.g. 'off')")
        raise ParameterError(f"{owner}.{d.name}: expected {_TYPE_NAMES[kind]}, got "
                             f"{value!r}{hint}")
    if kind is float:
        value = float(value)
    if kind in (float, int):
        check_value(owner, d.name, value, d.spec)
    if kind is list:
        value = list(value)
    return value
