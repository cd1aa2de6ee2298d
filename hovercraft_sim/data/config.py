"""Parameter files: one YAML, read by the ROS nodes (``--params-file``) and the batch runner.

The file has the standard ROS 2 form, one section per node name (or ``/**`` for all)::

    intersaccadic:
      ros__parameters:
        omega_set_fwd: 2.2689      # rad/s
    simulator:
      ros__parameters:
        hovercraft.zeta: 0.4518    # kg/s
        disturbances.wind_force: 0.0   # N: a craft that is not ideal (off by default)

It is checked by the validator the nodes use (:mod:`hovercraft_autopilot.param_files`:
every parameter against what its node declares, its schema in :mod:`hovercraft_sim.sim.schemas`,
unknown nodes and parameters refused, the same message for the same bad value).  Nothing
here imports rclpy or a message package: a parameter file loads where ROS is not installed
(the batch runner, the fleet, a Dask worker).  The batch runner then maps each node's section onto
the dataclass that node wraps (simulator -> SimParams, intersaccadic -> IntersaccadicParams,
saccade_generator -> SaccadeParams, heading_lock -> HeadingLockParams), field by field with
the dotted names of :func:`hovercraft_autopilot.params.flatten` (the simulator's
``disturbances.<name>``: :class:`~hovercraft_sim.sim.disturbances.DisturbanceParams`);
what a node has beyond its dataclass (run mode, topics, timeouts, the thruster constants
the autopilot nodes repeat from the simulator's) does not change a batch flight.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hovercraft_autopilot import param_files
from hovercraft_autopilot.arbiter import BatteryParams
from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.conventions import FUSED_HEADING_READERS
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.eye_check import EyeCheckParams
from hovercraft_autopilot.heading_lock import HeadingLockParams
from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_autopilot.params import Declared, build, flatten
from hovercraft_autopilot.saccade import SaccadeParams
from hovercraft_sim.sim.schemas import SCHEMAS
from hovercraft_sim.sim.simulator import SimParams

NODE_CLASSES: dict[str, type] = {
    "simulator": SimParams,
    "intersaccadic": IntersaccadicParams,
    "saccade_generator": SaccadeParams,
    "heading_lock": HeadingLockParams,
}
#: groups a node declares beyond its dataclass that the batch autopilot takes: (node,
#: dotted prefix) -> the group's dataclass (AutopilotParams' field of that name)
NODE_GROUPS: dict[tuple[str, str], type] = {("intersaccadic", "eye_check."): EyeCheckParams,
                                            ("thrust_arbiter", "battery."): BatteryParams}


def config_file(name: str) -> Path:
    """A shipped parameter file (``config/<name>``): the installed share directory's copy if
    there is one, else the source tree's.  ParameterError if neither exists."""
    import sys

    for directory in (Path(sys.prefix) / "share" / "saccadic_hovercraft" / "config",
                      Path(__file__).resolve().parents[2] / "config"):
        if (directory / name).is_file():
            return directory / name
    raise ParameterError(f"config/{name}: no such shipped parameter file")


def node_declarations(node: str, values: dict[str, Any] | None = None) -> dict[str, Declared]:
    """{name: Declared} of every parameter ``node`` declares (its schema) given ``values``."""
    return param_files.node_declarations(SCHEMAS, node, values)


def read_node_sections(path: str | Path) -> dict[str, dict[str, Any]]:
    """{node name: {param: value}} from a ROS 2 parameter file (``/**`` merged into every
    node's), every value checked and in its declared type (ParameterError otherwise)."""
    return param_files.check_file(path, SCHEMAS)


#: parameter overrides: (``node.name``, value) pairs, ``simulator.hovercraft.zeta`` -> 0.5
Overrides = tuple[tuple[str, Any], ...]


def parse_override(text: str, flag: str = "--set") -> tuple[str, Any]:
    """``NODE.NAME=VALUE`` (``simulator.hovercraft.zeta=0.5``) -> (``node.name``, value),
    the value typed as a parameter file types it (a list as a tuple).  The name and the
    value are checked with the file's when the parameters are read (:func:`read_params`);
    UsageError naming ``flag`` for what is not of that form."""
    from hovercraft_sim.errors import UsageError

    name, eq, value = text.partition("=")
    node, dot, param = name.strip().partition(".")
    if not (eq and dot and node and param):
        raise UsageError(f"{flag}: {text!r} is not NODE.NAME=VALUE "
                         "(e.g. simulator.hovercraft.zeta=0.5)")
    try:
        parsed = param_files.read_value(value)
    except ParameterError as e:
        raise UsageError(f"{flag}: {text!r}: {e}") from e
    return f"{node}.{param}", tuple(parsed) if isinstance(parsed, list) else parsed


def _with_overrides(sections: dict[str, dict[str, Any]], overrides: Overrides
                    ) -> dict[str, dict[str, Any]]:
    out = {node: dict(values) for node, values in sections.items()}
    for dotted, value in overrides:
        node, name = dotted.split(".", 1)
        out.setdefault(node, {})[name] = list(value) if isinstance(value, tuple) else value
    return out


#: one parameter file, several layered (later over earlier), or None: the defaults
ParamsFiles = str | Path | Sequence[str | Path] | None


def params_paths(paths: ParamsFiles) -> tuple[str, ...]:
    """The parameter files of ``paths`` in layering order (none for None)."""
    if paths is None:
        return ()
    if isinstance(paths, (str, Path)):
        return (str(paths),)
    return tuple(str(p) for p in paths)


def params_label(paths: ParamsFiles) -> str:
    """How messages name a layered parameter set: ``a.yaml + b.yaml``."""
    return " + ".join(params_paths(paths))


def merge_sections(layers: Sequence[tuple[str, dict[str, dict[str, Any]]]]
                   ) -> tuple[dict[str, dict[str, Any]], dict[tuple[str, str], str]]:
    """Several files' sections (:func:`hovercraft_autopilot.param_files.read_sections`,
    ``(source, sections)`` in order) merged section by section, parameter by parameter: a
    later file's value replaces an earlier one's, the rest of a section is kept (the
    sections hold dotted names, so nested mappings merge key by key); a later ``/**``
    value replaces an earlier file's value of that name for every node.  Returns the
    merged sections and, per (section key, name), the source that brought the value."""
    merged: dict[str, dict[str, Any]] = {}
    origins: dict[tuple[str, str], str] = {}
    for source, sections in layers:
        for node, values in sections.items():
            if node == param_files.WILDCARD:
                for other, kept in merged.items():
                    if other != param_files.WILDCARD:
                        for name in values:
                            kept.pop(name, None)
                            origins.pop((other, name), None)
            target = merged.setdefault(node, {})
            for name, value in values.items():
                target[name] = value
                origins[(node, name)] = source
    return merged, origins


def load_params(path: ParamsFiles, overrides: Overrides = ()
                ) -> tuple[SimParams, AutopilotParams]:
    """Simulation and autopilot parameters from a parameter file, or several layered
    (defaults if None), with ``overrides`` (see :func:`read_params`)."""
    return read_params(path, overrides)[1:]


def read_params(path: ParamsFiles, overrides: Overrides = ()
                ) -> tuple[dict[str, dict[str, Any]], SimParams, AutopilotParams]:
    """The checked node sections of a parameter file (:func:`read_node_sections`), or of
    several merged in order (:func:`merge_sections`: a later file's value over an earlier
    one's), with ``overrides`` set over them (checked by the same validator: an unknown
    node or parameter, a bad value is a ParameterError naming ``--set``, and a file's
    bad value names that file), and the parameters built from them (:func:`load_params`);
    each file read once."""
    paths = params_paths(path)
    if not paths and not overrides:
        return {}, SimParams(), AutopilotParams()
    layers = [(p, param_files.read_sections(p)) for p in paths]
    if overrides:
        param_files.check_sections(_with_overrides({}, overrides), "--set", SCHEMAS)
        layers.append(("--set", _with_overrides({}, overrides)))
    for source, sections in layers:
        param_files.check_node_names(sections, source, list(SCHEMAS))
    merged, origins = merge_sections(layers)
    source = params_label(paths) if paths else "--set"
    sections = param_files.check_sections(merged, source, SCHEMAS, origins)
    return (sections, *params_from_sections(sections, source))


def params_from_sections(sections: dict[str, dict[str, Any]], source: str
                         ) -> tuple[SimParams, AutopilotParams]:
    """Each node's dataclass built from its checked section (see the module docstring);
    ParameterError naming ``source`` and the node for a bad combination."""
    built: dict[str, Any] = {}
    for node, cls in NODE_CLASSES.items():
        fields = {name for name, _, _ in flatten(cls)}
        values = {k: v for k, v in sections.get(node, {}).items() if k in fields}
        try:
            built[node] = build(cls, values, f"{source}: {node}")
        except ParameterError as e:
            if source in str(e):
                raise
            raise ParameterError(f"{source}: {node}: {e}") from e    # name the file
    for (node, prefix), cls in NODE_GROUPS.items():
        values = {k[len(prefix):]: v for k, v in sections.get(node, {}).items()
                  if k.startswith(prefix)}
        try:
            built[prefix] = build(cls, values, f"{source}: {node}")
        except ParameterError as e:
            raise ParameterError(f"{source}: {node}: {e}") from e
    fused = built["heading_lock"].fused_heading
    for node in FUSED_HEADING_READERS:       # the graph's nodes read one heading alike
        given = sections.get(node, {}).get("fused_heading", fused)
        if given != fused:
            raise ParameterError(
                f"{source}: {node}.fused_heading: {given!r} is not heading_lock.fused_heading "
                f"({fused!r}): the nodes read the heading lock's fused heading exactly when it "
                "fuses (leave it out: hovercraft graph and the launch file set it from "
                "heading_lock's)")
    sim = built["simulator"]
    ap = AutopilotParams(intersaccadic=built["intersaccadic"], saccade=built["saccade_generator"],
                         heading_lock=built["heading_lock"], thrusters=sim.hovercraft.thrusters,
                         eye_check=built["eye_check."], battery=built["battery."])
    return sim, ap
