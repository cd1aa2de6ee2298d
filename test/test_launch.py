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
    nodes = [e for e in description.entities if isinstance(e, Node)]
    assert {n.node_package for n in nodes} == {"saccadic_hovercraft"}
    assert {n.node_executable for n in nodes} == {
        "simulator", "saccade_generator", "intersaccadic", "heading_lock", "thrust_arbiter",
        "live_view"}
