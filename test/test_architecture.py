"""The package's layers, read off its import graph (docs/architecture.md): no cycle, the
autopilot never imports the simulator, the cores never import ROS, no tool imports a node
module.  Imports inside functions count too: a lazy import closes a cycle as surely as an
eager one."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hovercraft_autopilot", "hovercraft_sim")
#: The algorithm cores: plain Python, no ROS (they run in the batch runner and on the craft).
CORES = ("hovercraft_autopilot.autopilot", "hovercraft_autopilot.arbiter",
         "hovercraft_autopilot.conventions", "hovercraft_autopilot.filters",
         "hovercraft_autopilot.heading_lock", "hovercraft_autopilot.intersaccadic",
         "hovercraft_autopilot.saccade", "hovercraft_autopilot.thrusters",
         "hovercraft_sim.dynamics", "hovercraft_sim.eye", "hovercraft_sim.simulator",
         "hovercraft_sim.flight", "hovercraft_sim.classify", "hovercraft_sim.batch",
         "hovercraft_sim.world", "hovercraft_sim.fleet")
ROS_MODULES = {"rclpy", "rosidl_runtime_py", "builtin_interfaces", "std_msgs", "geometry_msgs",
               "sensor_msgs", "nav_msgs", "rcl_interfaces", "rosgraph_msgs", "diagnostic_msgs"}
#: A ROS node that does not live in a ``nodes`` package.
NODE_MODULES = {"hovercraft_sim.live"}


def modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path, top_level_only: bool = False) -> set[str]:
    """Every module ``path`` imports (anywhere in it, or at its top level only)."""
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in (tree.body if top_level_only else ast.walk(tree)):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
    return out


def import_graph(top_level_only: bool = False) -> dict[str, set[str]]:
    paths = {module_name(p): p for p in modules()}
    return {name: {m for m in imported(p, top_level_only) if m in paths and m != name}
            for name, p in paths.items()}


def cycles(graph: dict[str, set[str]]) -> set[frozenset[str]]:
    """The strongly connected components of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: set[frozenset[str]] = set()

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.add(frozenset(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_cycle() -> None:
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == {frozenset("abc")}
    assert cycles({"a": {"b"}, "b": set()}) == set()


def test_no_import_cycle_at_module_level() -> None:
    assert cycles(import_graph(top_level_only=True)) == set()


def test_no_import_cycle_through_function_level_imports() -> None:
    assert cycles(import_graph()) == set()


def test_the_cores_import_neither_rclpy_nor_the_simulator() -> None:
    for path in modules():
        name = module_name(path)
        if not name.startswith("hovercraft_autopilot"):
            continue
        names = imported(path)
        assert not any(m.startswith("hovercraft_sim") for m in names), name
        if ".nodes" not in name:
            assert not any(m.split(".")[0] == "rclpy" for m in names), name


def test_the_conventions_import_only_the_facet_names() -> None:
    path = ROOT / "hovercraft_autopilot" / "conventions.py"
    assert {m for m in imported(path) if m.startswith("hovercraft")} == {
        "hovercraft_autopilot.facets", "hovercraft_autopilot.facets.FACET_NAMES"}


#: Node-package modules a module outside nodes/ may import: the rclpy adapters every
#: rclpy node of the package shares (hovercraft graph's monitor, the live view), and the
#: parameter-file validator, which reads what every node declares.
SHARED_NODE_HELPERS = {"hovercraft_autopilot.nodes.common",
                       "hovercraft_autopilot.nodes.diagnostics",
                       "hovercraft_autopilot.nodes.param_files"}


def test_no_tool_imports_a_node_module() -> None:
    found = {(name, dep) for name, deps in import_graph().items() if ".nodes" not in name
             for dep in deps if ".nodes." in dep and dep not in SHARED_NODE_HELPERS}
    assert found == set()


@pytest.mark.parametrize("core", CORES)
def test_the_cores_do_not_import_ros(core: str) -> None:
    paths = {module_name(p): p for p in modules()}
    inside = [m for m in paths if m == core or m.startswith(core + ".")]
    assert inside, core
    ros = {m: sorted(n for n in imported(paths[m]) if n.split(".")[0] in ROS_MODULES)
           for m in inside}
    assert {m: r for m, r in ros.items() if r} == {}


def test_no_tool_imports_the_live_view() -> None:
    """The live view is a node although it lives beside the tools."""
    found = {name for name, deps in import_graph().items() if deps & NODE_MODULES}
    assert found == set()


#: Scripts that measure a pool itself: the fleet benchmark times each engine in a pool of
#: its own size, and reads the CPU time of the pool's children.
OWN_POOL = {"bench/bench_fleet.py"}


def test_only_the_batch_engine_starts_worker_processes() -> None:
    """``batch.run_tasks`` is the one place that knows about workers: every other module,
    bench script and test flies many flights through it (docs/architecture.md)."""
    pools = {"concurrent.futures.ProcessPoolExecutor", "multiprocessing",
             "multiprocessing.Pool", "concurrent.futures"}
    scripts = sorted((ROOT / "bench").glob("*.py")) + sorted((ROOT / "test").glob("*.py"))
    offenders = sorted(
        str(p.relative_to(ROOT)) for p in [*modules(), *scripts]
        if imported(p) & pools and str(p.relative_to(ROOT)) not in OWN_POOL
        and module_name(p) != "hovercraft_sim.batch")
    assert offenders == []


def test_every_known_gap_is_a_strict_xfail_on_its_assertion() -> None:
    """A measured gap is kept as ``xfail(strict=True, raises=AssertionError)``: strict, so
    meeting the claim turns it red until un-marked; ``raises``, so a crash on the way is
    not taken for the known gap."""
    loose = []
    for path in sorted((ROOT / "test").glob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and ast.unparse(node.func) == "pytest.mark.xfail":
                keys = {k.arg: ast.unparse(k.value) for k in node.keywords}
                if keys.get("strict") != "True" or keys.get("raises") != "AssertionError":
                    loose.append(f"{path.name}:{node.lineno}")
    assert loose == []
