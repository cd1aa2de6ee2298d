"""The bag package's layering, read from the import statements of its modules.

``hovercraft_sim.bag`` is the storage format: its modules import each other without a cycle
and nothing of ``hovercraft_sim`` above the format (errors only, and the tf decoder on first
use); the tools that use bags (``bag_cli``, ``player``) import no node module; the user-facing
names of the former ``bag.py`` still import from the package.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "hovercraft_sim" / "bag"


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> dict[str, bool]:
    """{imported hovercraft module: at module level?} of one file (function-level imports
    count as not at module level)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    top = {id(node) for node in tree.body}
    found: dict[str, bool] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        else:
            continue
        for name in names:
            if name.startswith("hovercraft"):
                found[name] = found.get(name, False) or id(node) in top
    return found


def bag_graph() -> dict[str, set[str]]:
    """Import edges between the modules of the bag package (module-level and on first use)."""
    modules = {module_name(p): p for p in sorted(BAG.glob("*.py"))}
    return {name: {m for m in imports(path) if m in modules and m != name}
            for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt):], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_find_cycle_sees_a_cycle() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_bag_modules_import_each_other_without_a_cycle() -> None:
    graph = bag_graph()
    assert len(graph) >= 10, sorted(graph)
    assert find_cycle(graph) is None


def test_the_bag_package_imports_nothing_above_the_format() -> None:
    allowed = {"hovercraft_sim.errors"}
    on_first_use = {"hovercraft_sim.tf"}     # TFMessage without tf2_msgs, in BagReader.messages
    for path in sorted(BAG.glob("*.py")):
        for name, top in imports(path).items():
            if name.startswith("hovercraft_sim.bag"):
                continue
            assert name in allowed or (name in on_first_use and not top), \
                f"{module_name(path)} imports {name}"


@pytest.mark.parametrize("tool", ["bag_cli", "player"])
def test_bag_tools_import_no_node_module(tool: str) -> None:
    used = imports(ROOT / "hovercraft_sim" / f"{tool}.py")
    nodes = sorted(m for m in used if m.startswith(("hovercraft_sim.nodes",
                                                     "hovercraft_autopilot.nodes")))
    assert nodes == []


def test_player_module_imports_without_ros() -> None:
    import subprocess
    import sys

    code = ("import sys, hovercraft_sim.player, hovercraft_sim.bag_cli, hovercraft_sim.bag; "
            "print(sorted(m for m in ('rclpy', 'rosidl_parser') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == "[]"


def test_the_former_bag_module_names_import_from_the_package() -> None:
    import hovercraft_sim.bag as bag
    from hovercraft_sim.bag.reader import BagReader
    from hovercraft_sim.bag.salvage import repair, repair_bag
    from hovercraft_sim.bag.writer import BagWriter

    assert (bag.BagReader, bag.BagWriter, bag.repair, bag.repair_bag) == \
        (BagReader, BagWriter, repair, repair_bag)
    for name in bag.__all__:
        assert getattr(bag, name) is not None, name
