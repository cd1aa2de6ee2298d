"""The launch file ``launch/hovercraft.launch.py``.

``launch`` / ``launch_ros`` are not on PyPI: where they are importable (a full ROS 2
install) the launch description is built and its nodes checked; everywhere, the file is
read (not imported) and every executable and file it names must exist and be installed.
"""

from __future__ import annotations

import ast
import contextlib
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "launch" / "hovercraft.launch.py"


def constants() -> dict[str, object]:
    """The module-level constants of the launch file, read from its syntax tree."""
    tree = ast.parse(LAUNCH.read_text())
    out: dict[str, object] = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and \
                isinstance(node.targets[0], ast.Name):
            with contextlib.suppress(ValueError):       # not a literal: not a constant
                out[node.targets[0].id] = ast.literal_eval(node.value)
    return out


def console_scripts() -> set[str]:
    text = (ROOT / "setup.py").read_text()
    return set(re.findall(r'^\s*\("(\w+)", "[\w.]+:main"\),', text, flags=re.M))


def test_every_executable_and_file_the_launch_file_names_exists() -> None:
    c = constants()
    assert c["PACKAGE"] == re.search(r"<name>(\w+)</name>",
                                     (ROOT / "package.xml").read_text()).group(1)
    executables = {*c["AUTOPILOT"], c["SIMULATOR"], c["LIVE_VIEW"]}
    assert set(c["AUTOPILOT"]) == {"saccade_generator", "intersaccadic", "heading_lock",
                                   "thrust_arbiter"}
    assert executables <= console_scripts(), executables - console_scripts()
    assert (ROOT / c["PARAMS_FILE"]).is_file()
    setup = (ROOT / "setup.py").read_text()
    assert 'glob("config/*.yaml")' in setup and 'glob("launch/*.launch.py")' in setup
    # every node the launch file starts has a section in the parameter file
    import yaml

    sections = yaml.safe_load((ROOT / c["PARAMS_FILE"]).read_text())
    for exe in (*c["AUTOPILOT"], c["SIMULATOR"]):
        assert f"/**/{exe}" in sections, exe


def launch_arguments() -> dict[str, str]:
    """{name: default} of every DeclareLaunchArgument in the launch file's syntax tree."""
    out = {}
    for node in ast.walk(ast.parse(LAUNCH.read_text())):
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "DeclareLaunchArgument":
            defaults = [k.value for k in node.keywords if k.arg == "default_value"]
            default = defaults[0] if defaults else None
            out[ast.literal_eval(node.args[0])] = ast.unparse(default) if default else ""
    return out


def test_the_launch_file_takes_the_flight_and_the_bring_up_as_arguments() -> None:
    args = launch_arguments()
    assert set(args) == {"world", "start", "params_file", "namespace", "live", "autostart"}
    assert args["world"] == "'s_turn'" and args["namespace"] == "'hovercraft'"
    assert args["autostart"] == "'true'", "the managed nodes come up as before by default"


def test_a_launched_start_is_hovercraft_graphs_start() -> None:
    """world:= and start:= give the nodes what hovercraft graph's flags give them."""
    import argparse

    from hovercraft_sim.commands.graph.plan import (
        add_arguments,
        launch_parameters,
        node_parameters,
        plan_run,
    )

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    for start in ("4.6,0.35,75", "4.6,0.35,75,80"):
        graph = node_parameters(plan_run(parser.parse_args(
            ["--world", "bend45", "--start", start, "--no-record"])))
        launched = launch_parameters("bend45", start)
        for node, values in launched.items():
            assert values == {k: graph[node][k] for k in values}, node
        assert set(launched["simulator"]) == {"world", "start_x", "start_y", "start_psi",
                                              "start_setpoint"}
    assert launch_parameters("s_turn", "") == {"simulator": {"world": "s_turn"},
                                               "saccade_generator": {}}


@pytest.mark.parametrize(("world", "start", "named"), [
    ("bend45", "4.6,0.35", "start: expected x,y,psi_deg"),
    ("bend45", "100,100,0", "start: (100, 100) m is outside world bend45"),
    ("no_such_world", "1,1,0", "no_such_world"),
])
def test_a_bad_launched_start_is_refused_naming_it(world: str, start: str, named: str) -> None:
    from hovercraft_sim.commands.graph.plan import launch_parameters
    from hovercraft_sim.errors import HovercraftError

    with pytest.raises(HovercraftError, match=re.escape(named)):
        launch_parameters(world, start)


@pytest.mark.skipif(importlib.util.find_spec("launch_ros") is None,
                    reason="launch_ros is not installed (not on PyPI; a full ROS 2 install)")
def test_the_launch_description_starts_the_five_nodes(monkeypatch) -> None:
    import ament_index_python.packages as index
    from launch_ros.actions import Node

    monkeypatch.setattr(index, "get_package_share_directory", lambda _pkg: str(ROOT))
    spec = importlib.util.spec_from_file_location("hovercraft_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    from launch import LaunchContext
    from launch.actions import OpaqueFunction

    context = LaunchContext()
    context.launch_configurations.update(world="bend45", start="4.6,0.35,75",
                                         namespace="hovercraft", params_file="p.yaml",
                                         live="true", autostart="true")
    nodes = [e for e in description.entities if isinstance(e, Node)]
    for opaque in (e for e in description.entities if isinstance(e, OpaqueFunction)):
        nodes += [e for e in opaque.execute(context) if isinstance(e, Node)]
    assert {n.node_package for n in nodes} == {"saccadic_hovercraft"}
    assert {n.node_executable for n in nodes} == {
        "simulator", "saccade_generator", "intersaccadic", "heading_lock", "thrust_arbiter",
        "live_view"}
