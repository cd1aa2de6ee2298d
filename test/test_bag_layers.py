"""The bag package's layering, read from the import statements of its modules.

``hovercraft_sim.bag`` is the storage format: each of its modules imports only the ones
below it (so there is no cycle) and nothing of ``hovercraft_sim`` above the format (errors
only: the TFMessage codec is part of the format); the tools that use bags (``bag_cli``, ``player``)
import no node module; the user-facing names of the former ``bag.py`` still import from the
package.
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


#: The package's modules from the bottom up, as its docstring lists them: each may import
#: only modules before it.
ORDER = ("well_known", "yaml_layout", "qos", "schema", "cdr", "tf_message", "integrity", "files",
         "metadata", "mcap_file", "writer", "reader", "salvage", "__init__")


def bag_imports(path: Path) -> set[str]:
    """The modules of the bag package that ``path`` imports (anywhere in it), by short name
    (``"__init__"`` for the package itself)."""
    out = set()
    for name in imports(path):
        if name == "hovercraft_sim.bag":
            out.add("__init__")
        elif name.startswith("hovercraft_sim.bag."):
            out.add(name.split(".")[2])
    return out


def test_every_bag_module_has_its_place_in_the_order() -> None:
    assert sorted(ORDER) == sorted(p.stem for p in BAG.glob("*.py"))


@pytest.mark.parametrize("module", ORDER)
def test_each_bag_module_imports_only_the_modules_below_it(module: str) -> None:
    below = set(ORDER[:ORDER.index(module)])
    assert bag_imports(BAG / f"{module}.py") - below == set()


def test_the_bag_package_imports_nothing_above_the_format() -> None:
    allowed = {"hovercraft_sim.errors"}
    for path in sorted(BAG.glob("*.py")):
        for name in imports(path):
            if name.startswith("hovercraft_sim.bag"):
                continue
            assert name in allowed, f"{module_name(path)} imports {name}"


@pytest.mark.parametrize("tool", ["commands/bag_cli", "data/player"])
def test_bag_tools_import_no_node_module(tool: str) -> None:
    used = imports(ROOT / "hovercraft_sim" / f"{tool}.py")
    nodes = sorted(m for m in used if m.startswith(("hovercraft_sim.nodes",
                                                     "hovercraft_autopilot.nodes")))
    assert nodes == []


def test_player_module_imports_without_ros() -> None:
    import subprocess
    import sys

    code = ("import sys, hovercraft_sim.data.player, hovercraft_sim.commands.bag_cli, "
            "hovercraft_sim.bag; "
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
