"""Parameter files: one YAML, read by the ROS nodes (``--params-file``) and the batch runner.

The file has the standard ROS 2 form, one section per node name (or ``/**`` for all)::

    intersaccadic:
      ros__parameters:
        omega_set_fwd: 2.2689      # rad/s
    simulator:
      ros__parameters:
        hovercraft.zeta: 0.1224    # kg/s

The batch runner maps each node's section onto the dataclass that node wraps
(simulator -> SimParams, intersaccadic -> IntersaccadicParams, saccade_generator ->
SaccadeParams, heading_lock -> HeadingLockParams), with the dotted names of
:func:`hovercraft_autopilot.params.flatten`.  Keys the batch runner does not model (e.g. a
node's topic or mode settings) are accepted when they are ROS-only (listed in
``ROS_ONLY``); anything else unknown is an error naming the file, node and key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.heading_lock import HeadingLockParams
from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_autopilot.params import build
from hovercraft_autopilot.saccade import SaccadeParams
from hovercraft_sim.simulator import SimParams

NODE_CLASSES: dict[str, type] = {
    "simulator": SimParams,
    "intersaccadic": IntersaccadicParams,
    "saccade_generator": SaccadeParams,
    "heading_lock": HeadingLockParams,
}

#: parameters that only the ROS nodes have (run mode, world, topics, timeouts, ...)
ROS_ONLY = {
    "use_sim_time", "mode", "real_time_factor", "world", "start_x", "start_y", "start_psi",
    "start_setpoint", "seed", "duration", "lockstep_timeout", "command_timeout",
    "initial_setpoint", "control_period", "inputs", "locks", "namespace",
    "start_timeout", "start_delay", "wait_for_graph", "wait_for_intersaccadic", "paused",
    "stall_timeout", "input_names", "lock_names",
}
#: parameters a node repeats from another node's section (the batch runner reads them there)
REPEATED = {"intersaccadic": {"saccade_end_error"}}


def config_file(name: str) -> Path:
    """A shipped parameter file (``config/<name>``): the installed share directory's copy if
    there is one, else the source tree's.  ParameterError if neither exists."""
    import sys

    for directory in (Path(sys.prefix) / "share" / "saccadic_hovercraft" / "config",
                      Path(__file__).resolve().parents[1] / "config"):
        if (directory / name).is_file():
            return directory / name
    raise ParameterError(f"config/{name}: no such shipped parameter file")


def read_node_sections(path: str | Path) -> dict[str, dict[str, Any]]:
    """{node name: {param: value}} from a ROS 2 parameter file (``/**`` merged first)."""
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except OSError as e:
        raise ParameterError(f"{p}: cannot read parameter file ({e.strerror})") from e
    except yaml.YAMLError as e:
        raise ParameterError(f"{p}: not valid YAML ({str(e).splitlines()[0]})") from e
    if not isinstance(doc, dict):
        raise ParameterError(f"{p}: expected a mapping of node names, got {type(doc).__name__}")
    sections: dict[str, dict[str, Any]] = {}
    common: dict[str, Any] = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ParameterError(f"{p}: {node}: expected a 'ros__parameters' mapping")
        params = body["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ParameterError(f"{p}: {node}.ros__parameters: expected a mapping")
        flat = _flatten_yaml(params)
        name = str(node).strip("/").split("/")[-1]
        if name in ("**", "*"):
            common.update(flat)
        else:
            sections.setdefault(name, {}).update(flat)
    return {n: {**common, **v} for n, v in sections.items()} | ({"**": common} if common else {})


def _flatten_yaml(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten_yaml(v, key + "."))
        else:
            out[key] = v
    return out


def load_params(path: str | Path | None) -> tuple[SimParams, AutopilotParams]:
    """Simulation and autopilot parameters from a parameter file (defaults if None)."""
    if path is None:
        return SimParams(), AutopilotParams()
    sections = read_node_sections(path)
    built: dict[str, Any] = {}
    for node, cls in NODE_CLASSES.items():
        values = {k: v for k, v in sections.get(node, {}).items()
                  if k not in ROS_ONLY and k not in REPEATED.get(node, ())}
        if node != "simulator":
            # Thruster constants are the simulator's; the autopilot nodes may repeat them.
            values = {k: v for k, v in values.items() if not k.startswith("thrusters.")}
        built[node] = build(cls, values, f"{path}: {node}")
    sim = built["simulator"]
    ap = AutopilotParams(intersaccadic=built["intersaccadic"], saccade=built["saccade_generator"],
                         heading_lock=built["heading_lock"], thrusters=sim.hovercraft.thrusters)
    return sim, ap
