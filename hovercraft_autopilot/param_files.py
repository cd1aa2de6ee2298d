"""Parameter files: one validator for ``hovercraft run``, ``hovercraft graph`` and the nodes.

A file has the standard ROS 2 form, one section per node name (``simulator``,
``/**/simulator``, ``/hovercraft/simulator``) or ``/**`` for every node::

    /**/intersaccadic:
      ros__parameters:
        omega_set_fwd: 2.2689      # rad/s

Scalars are typed as ROS 2 reads them (rcl_yaml_param_parser), not as YAML 1.1 would:
``1e300`` is a number (PyYAML alone reads it as a string), ``"1.0"`` (quoted) a string.

Each section is checked against what its node declares (its parameter schema, plain data
built from the cores' parameter dataclasses so that a new field is known as soon as it
exists: :data:`hovercraft_sim.sim.schemas.SCHEMAS`, which the caller passes in, so that this
module imports neither a node nor the simulator) with
:func:`~hovercraft_autopilot.params.coerce`, the check the nodes run on their own
parameters: an integer where a double is declared is taken as the double;
a bad value gets one message, ``<file>: <node>.<name>: <problem>``, the node's own message
behind the file's name; a section for a node this package does not have, and a parameter
its node does not declare, are refused.  A ``/**`` parameter must be one of every node.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from hovercraft_autopilot.conventions import NODE_NAMES
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.params import Declared, ParamSpec, coerce

#: node name -> its declarations given its configured values (a schema table)
Schemas = Mapping[str, Callable[[Mapping[str, Any] | None], Sequence[Declared]]]
#: what rclpy declares in every node
ROS_DECLARED = (
    Declared("use_sim_time", False, ParamSpec("follow simulated time on /clock")),
    Declared("start_type_description_service", True,
             ParamSpec("offer the type description service")),
)
QOS_OVERRIDES = "qos_overrides."
WILDCARD = "**"


class _RosLoader(yaml.SafeLoader):
    """YAML with ROS 2's scalar types: a plain scalar that C's strtod reads whole is a
    double (``1e300``, ``-2E-3``, ``-inf``, ``nan``), as rcl_yaml_param_parser has it."""


_RosLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+"
               r"|[-+]?(?:[iI][nN][fF](?:[iI][nN][iI][tT][yY])?|[nN][aA][nN]))$"),
    list("-+0123456789.iInN"))


def node_name(key: str) -> str:
    """The node a section key names: ``/**/simulator`` -> ``simulator``; ``/**`` -> ``**``."""
    return str(key).strip("/").split("/")[-1]


def read_sections(path: str | Path) -> dict[str, dict[str, Any]]:
    """{node name or ``**``: {dotted name: value}} as written in the file (not checked)."""
    p = Path(path)
    try:
        doc = yaml.load(p.read_text(), Loader=_RosLoader)
    except OSError as e:
        raise ParameterError(f"{p}: cannot read parameter file ({e.strerror})") from e
    except yaml.YAMLError as e:
        raise ParameterError(f"{p}: not valid YAML ({str(e).splitlines()[0]})") from e
    if not isinstance(doc, dict):
        raise ParameterError(f"{p}: expected a mapping of node names, got {type(doc).__name__}")
    sections: dict[str, dict[str, Any]] = {}
    for key, body in doc.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ParameterError(f"{p}: {key}: expected a 'ros__parameters' mapping")
        params = body["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ParameterError(f"{p}: {key}.ros__parameters: expected a mapping")
        name = node_name(key)
        sections.setdefault(WILDCARD if name in ("**", "*") else name, {}).update(
            _flatten(params))
    return sections


def read_value(text: str) -> Any:
    """One value written as in a parameter file (``0.5``, ``1e300``, ``true``, ``[a, b]``),
    typed as ROS 2 types it; ParameterError if it is not valid YAML."""
    try:
        return yaml.load(text, Loader=_RosLoader)
    except yaml.YAMLError as e:
        raise ParameterError(f"not a valid value ({str(e).splitlines()[0]})") from e


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def node_declarations(schemas: Schemas, node: str, values: Mapping[str, Any] | None = None
                      ) -> dict[str, Declared]:
    """{name: Declared} of every parameter ``node`` declares given ``values`` (the
    arbiter's depend on its ``input_names`` and ``lock_names``), rclpy's own included."""
    return {d.name: d for d in (*schemas[node](values), *ROS_DECLARED)}


def check_node_names(sections: Mapping[str, Any], source: str,
                     names: Sequence[str] = NODE_NAMES) -> None:
    """ParameterError for a section whose node this package does not have."""
    for name in sections:
        if name != WILDCARD and name not in names:
            raise ParameterError(f"{source}: unknown node {name!r} (the nodes are "
                                 f"{', '.join(names)})")


def check_sections(sections: Mapping[str, Mapping[str, Any]], source: str, schemas: Schemas,
                   origins: Mapping[tuple[str, str], str] | None = None
                   ) -> dict[str, dict[str, Any]]:
    """Every value checked against ``schemas`` and in its declared type: {node: {name:
    value}} for each node the file configures (every node when it has a ``/**`` section).
    ParameterError naming ``source``, the node, the parameter and the value; where the
    sections were merged from several files, ``origins`` ((section key, name) -> the file
    that brought the value) names the file of the bad value instead."""
    check_node_names(sections, source, list(schemas))

    def origin(key: str, name: str) -> str:
        return origins.get((key, name), source) if origins else source

    common = dict(sections.get(WILDCARD, {}))
    nodes = list(schemas) if common else [n for n in sections if n != WILDCARD]
    out: dict[str, dict[str, Any]] = {}
    for node in nodes:
        values = {**common, **sections.get(node, {})}
        table = node_declarations(schemas, node, values)
        checked: dict[str, Any] = {}
        for name, value in values.items():
            if name.startswith(QOS_OVERRIDES):
                checked[name] = value
                continue
            d = table.get(name)
            shared = name in common and name not in sections.get(node, {})
            file = origin(WILDCARD if shared else node, name)
            if d is None:
                where = "/**" if shared else node
                raise ParameterError(f"{file}: {where}: unknown parameter {name!r} "
                                     f"(not one of {node}'s)")
            try:
                checked[name] = coerce(node, d, value)
            except ParameterError as e:
                raise ParameterError(f"{file}: {e}") from e
        out[node] = checked
    return out


def check_file(path: str | Path, schemas: Schemas) -> dict[str, dict[str, Any]]:
    """:func:`read_sections` then :func:`check_sections`."""
    return check_sections(read_sections(path), str(path), schemas)


def params_files(args: Sequence[str]) -> list[str]:
    """The files given with ``--params-file`` among ROS command-line arguments."""
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]
