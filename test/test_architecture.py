"""The package's layers, read off its import graph (docs/architecture.md): the folders of
hovercraft_sim/ are the layers, and each imports only the layers below it; no cycle; the
autopilot never imports the simulator; the cores never import ROS; no tool imports a node
module.  Every import counts: a lazy one inside a function, a relative one, and a module
named in a string that ``importlib.import_module`` loads."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hovercraft_autopilot", "hovercraft_sim")

#: The layers of hovercraft_sim/, lowest first: a package may import only packages of a
#: lower level (never one of its own level but itself, never one above).
LEVELS = {
    "hovercraft_sim": 0,                 # the package's __init__
    "hovercraft_sim.errors": 0,          # the root of every error a user can cause
    "hovercraft_sim.world": 1,           # geometry, the worlds
    "hovercraft_sim.bag": 1,             # the bag format
    "hovercraft_sim.sim": 2,             # simulation cores, the fleet engine
    "hovercraft_sim.data": 3,            # recording, replay, TF, plots, the parameter files
    "hovercraft_sim.runs": 4,            # the batch engine, robustness, calibration, reproduce
    "hovercraft_sim.nodes": 4,           # the ROS nodes
    "hovercraft_sim.commands": 5,        # the user's edge
}
#: Modules that may sit directly in hovercraft_sim/ (beside the layer packages): the
#: package's own files and the errors, which every layer imports.
LOOSE = {"__init__", "__main__", "errors"}

#: The algorithm cores: plain Python, no ROS (they run in the batch runner and on the craft).
CORES = ("hovercraft_autopilot.autopilot", "hovercraft_autopilot.arbiter",
         "hovercraft_autopilot.conventions", "hovercraft_autopilot.filters",
         "hovercraft_autopilot.heading_lock", "hovercraft_autopilot.intersaccadic",
         "hovercraft_autopilot.saccade", "hovercraft_autopilot.thrusters",
         "hovercraft_sim.sim", "hovercraft_sim.runs.batch", "hovercraft_sim.world")
ROS_MODULES = {"rclpy", "rosidl_runtime_py", "builtin_interfaces", "std_msgs", "geometry_msgs",
               "sensor_msgs", "nav_msgs", "rcl_interfaces", "rosgraph_msgs", "diagnostic_msgs"}
#: Modules that load node classes by name, as a component container does (`hovercraft
#: graph --composed`); they run nodes, they are not tools that reach into one.
COMPONENT_CONTAINERS = {"hovercraft_sim.commands.graph.composed"}


def modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _absolute(node: ast.ImportFrom, name: str, is_package: bool) -> str:
    """The absolute module of a relative ``from`` import in module ``name``."""
    base = name.split(".")
    base = base[:len(base) - node.level + (1 if is_package else 0)]
    return ".".join([*base, node.module] if node.module else base)


def imported(path: Path, top_level_only: bool = False, known: set[str] | None = None,
             root: Path = ROOT) -> set[str]:
    """Every module ``path`` imports (anywhere in it, or at its top level only): import
    statements (relative ones resolved), ``importlib.import_module("x")`` and
    ``__import__("x")`` with a literal name, and, where a module calls ``import_module`` on
    a name it computes, every string in it that names one of the ``known`` modules (a
    table of modules to load, such as the command modules of the cli)."""
    tree = ast.parse(path.read_text())
    name = module_name(path, root)
    is_package = path.name == "__init__.py"
    out: set[str] = set()
    dynamic = False
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    for node in nodes:
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            module = node.module if node.level == 0 else _absolute(node, name, is_package)
            if module:
                out |= {module} | {f"{module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Call) and not top_level_only:
            func = ast.unparse(node.func)
            if func.split(".")[-1] in ("import_module", "__import__") and node.args:
                arg = node.args[0]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    out.add(arg.value)
                else:
                    dynamic = True
    if dynamic and known:
        out |= {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
                and isinstance(n.value, str) and n.value in known}
    return out


def import_graph(top_level_only: bool = False, root: Path = ROOT,
                 packages: tuple[str, ...] = PACKAGES) -> dict[str, set[str]]:
    paths = {module_name(p, root): p for pkg in packages for p in (root / pkg).rglob("*.py")}
    known = set(paths)
    return {name: {m for m in imported(p, top_level_only, known, root)
                   if m in paths and m != name}
            for name, p in paths.items()}


def layer_of(module: str) -> str | None:
    """The layer package ``module`` belongs to, or None outside every layer."""
    parts = module.split(".")
    for n in (2, 1):
        if ".".join(parts[:n]) in LEVELS:
            return ".".join(parts[:n])
    return None


def upward(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """Every import of hovercraft_sim that goes to its own level in another package, or up."""
    out = set()
    for name, deps in graph.items():
        if not name.startswith("hovercraft_sim"):
            continue
        here = layer_of(name)
        for dep in deps:
            there = layer_of(dep)
            if dep.startswith("hovercraft_sim") and there != here and (
                    here is None or there is None or LEVELS[there] >= LEVELS[here]):
                out.add((name, dep))
    return out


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


def test_the_import_finder_sees_lazy_relative_and_importlib_imports(tmp_path: Path) -> None:
    pkg = tmp_path / "hovercraft_sim"
    for sub in ("sim", "data", "commands"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "sim" / "core.py").write_text(
        "def f():\n    from hovercraft_sim.data import plots\n")            # lazy, upward
    (pkg / "data" / "plots.py").write_text(
        "from ..sim import core\n"                                           # relative
        "import importlib\n"
        "def g():\n    return importlib.import_module('hovercraft_sim.commands.cli')\n")
    (pkg / "commands" / "cli.py").write_text(
        "import importlib\nMODULES = ('hovercraft_sim.data.plots',)\n"
        "def h():\n    return [importlib.import_module(m) for m in MODULES]\n")
    graph = import_graph(root=tmp_path, packages=("hovercraft_sim",))
    assert graph["hovercraft_sim.sim.core"] >= {"hovercraft_sim.data.plots"}
    assert graph["hovercraft_sim.data.plots"] >= {"hovercraft_sim.sim.core",
                                                  "hovercraft_sim.commands.cli"}
    assert graph["hovercraft_sim.commands.cli"] == {"hovercraft_sim.data.plots"}
    assert upward(graph) == {("hovercraft_sim.sim.core", "hovercraft_sim.data"),
                             ("hovercraft_sim.sim.core", "hovercraft_sim.data.plots"),
                             ("hovercraft_sim.data.plots", "hovercraft_sim.commands.cli")}
    assert import_graph(top_level_only=True, root=tmp_path, packages=("hovercraft_sim",))[
        "hovercraft_sim.sim.core"] == set()


def test_every_module_of_the_simulator_is_in_a_layer_folder() -> None:
    loose = sorted(p.name for p in (ROOT / "hovercraft_sim").glob("*.py")
                   if p.stem not in LOOSE)
    assert loose == []
    outside = sorted(m for m in map(module_name, modules())
                     if m.startswith("hovercraft_sim") and layer_of(m) is None)
    assert outside == []


def test_every_layer_imports_only_the_layers_below_it() -> None:
    assert sorted(upward(import_graph())) == []


@pytest.mark.parametrize("layer", sorted(LEVELS))
def test_each_layer_folder_exists(layer: str) -> None:
    path = ROOT / layer.replace(".", "/")
    assert path.with_suffix(".py").exists() or (path / "__init__.py").exists(), layer


def test_no_import_cycle_at_module_level() -> None:
    assert cycles(import_graph(top_level_only=True)) == set()


def test_no_import_cycle_through_function_level_imports() -> None:
    assert cycles(import_graph()) == set()


def test_the_cores_import_neither_rclpy_nor_the_simulator() -> None:
    graph = import_graph()
    for path in modules():
        name = module_name(path)
        if not name.startswith("hovercraft_autopilot"):
            continue
        names = imported(path) | graph[name]
        assert not any(m.startswith("hovercraft_sim") for m in names), name
        if ".nodes" not in name:
            assert not any(m.split(".")[0] == "rclpy" for m in names), name


def test_the_conventions_import_only_the_facet_names() -> None:
    path = ROOT / "hovercraft_autopilot" / "conventions.py"
    assert {m for m in imported(path) if m.startswith("hovercraft")} == {
        "hovercraft_autopilot.facets", "hovercraft_autopilot.facets.FACET_NAMES"}


#: Node-package modules a module outside nodes/ may import: the rclpy adapters every
#: rclpy node of the package shares (hovercraft graph's monitor).  The parameter-file
#: validator is not one of them: it is plain Python beside the schemas it checks against.
SHARED_NODE_HELPERS = {f"hovercraft_autopilot.nodes.{m}" for m in (
    "common", "qos", "lean_node", "clock", "parameters", "inputs", "signals", "process",
    "readiness", "managed", "diagnostics")}


def test_no_tool_imports_a_node_module() -> None:
    found = {(name, dep) for name, deps in import_graph().items()
             if ".nodes" not in name and name not in COMPONENT_CONTAINERS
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
        and module_name(p) != "hovercraft_sim.runs.batch")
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
