"""Every runtime import of the installed package is declared.

The import closure of every console script and node module is walked statically (every
``import`` in a module, lazy ones inside functions included, and every first-party module
named in a string, as ``importlib.import_module`` takes it); each third-party top-level
module it reaches must come from a distribution that setup.py requires (install_requires or
an extra; a ROS package through the ``ros-jazzy-*`` wheels that setup.py names), a ROS
package must be an ``<exec_depend>`` of package.xml, a Python library one under its rosdep
key where rosdep has one, and the README's pip line for a full ROS 2 install must list
exactly the runtime libraries that have none."""

from __future__ import annotations

import ast
import functools
import importlib.metadata as metadata
import re
import runpy
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from unittest import mock

import pytest

ROOT = Path(__file__).resolve().parent.parent
FIRST_PARTY = ("hovercraft_sim", "hovercraft_autopilot")
#: ROS packages that are not among the PyPI wheels and are imported only where they can be
#: (a full ROS 2 install: tf2_msgs for /tf): package.xml declares them, setup.py cannot.
ROS_ONLY = {"tf2_msgs"}

#: Python libraries imported at run time -> their rosdep key (rosdistro's rosdep/python.yaml),
#: None where rosdep has no key: those are pip-installed on a full ROS 2 install (README).
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "PIL": "python3-pil",
    "tqdm": "python3-tqdm",
    "mcap": None,
    "zstandard": None,
    "lz4": None,
    "foxglove": None,
    # rosdep's python3-numba resolves on Debian and Ubuntu bionic/focal only, not on Jazzy's
    # Ubuntu noble: declaring it would make `rosdep install` fail there, so it comes from pip
    "numba": None,
}
#: Imported only by optional commands, declared as setup.py extras (not on a ROS install).
EXTRA_ONLY = {"dask", "optuna"}
#: Import name -> distribution where nothing installed says so (packages_distributions).
KNOWN_DISTRIBUTIONS = {"PIL": "pillow", "yaml": "pyyaml", "foxglove": "foxglove-sdk"}


def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirement_name(requirement: str) -> str:
    return canonical(re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", requirement.strip()).group(0))


def setup_arguments() -> dict:
    """The keyword arguments setup.py gives setuptools.setup."""
    with mock.patch("setuptools.setup") as setup, pytest.MonkeyPatch.context() as mp:
        mp.chdir(ROOT)
        runpy.run_path(str(ROOT / "setup.py"), run_name="__main__")
    return setup.call_args.kwargs


def entry_modules(kwargs: dict) -> list[str]:
    """Every console script's module and every node module."""
    scripts = kwargs["entry_points"]["console_scripts"]
    modules = {s.split("=")[1].split(":")[0].strip() for s in scripts}
    for package in ("hovercraft_sim/nodes", "hovercraft_autopilot/nodes"):
        modules |= {f"{package.replace('/', '.')}.{p.stem}"
                    for p in (ROOT / package).glob("*_node.py")}
    return sorted(modules)


def module_file(name: str) -> Path | None:
    path = ROOT.joinpath(*name.split("."))
    if (path / "__init__.py").is_file():
        return path / "__init__.py"
    return path.with_suffix(".py") if path.with_suffix(".py").is_file() else None


def imported_names(path: Path, module: str) -> set[str]:
    """Every module name ``path`` imports (anywhere in it) or names as a first-party string."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1])
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            names.add(target)
            names |= {f"{target}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                re.fullmatch(r"(hovercraft_sim|hovercraft_autopilot)(\.\w+)*", node.value):
            names.add(node.value)
    return names


def third_party_imports(roots: list[str]) -> dict[str, set[str]]:
    """{top-level module: first-party modules importing it} over the closure of ``roots``."""
    seen: set[str] = set()
    found: dict[str, set[str]] = {}
    todo = list(roots)
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        path = module_file(module)
        if path is None:          # a name inside a module (from x import name)
            continue
        parts = module.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]   # its packages run too
        for name in imported_names(path, module):
            top = name.split(".")[0]
            if top in FIRST_PARTY:
                todo.append(name)
            elif top and top not in sys.stdlib_module_names and top != "__future__":
                found.setdefault(top, set()).add(module)
    return found


@functools.cache
def installed_distributions() -> dict[str, list[str]]:
    return metadata.packages_distributions()


def distributions(module: str) -> set[str]:
    found = installed_distributions().get(module, [])
    if not found and module in KNOWN_DISTRIBUTIONS:
        found = [KNOWN_DISTRIBUTIONS[module]]
    return {canonical(d) for d in found}


def provided_by(requirements: list[str]) -> set[str]:
    """The declared distributions, and what the ``ros-jazzy-*`` wheels among them bring (a
    ROS package comes through the distribution's wheels, not as a requirement of its own)."""
    declared = {requirement_name(r) for r in requirements}
    todo = [d for d in declared if d.startswith("ros-jazzy-")]
    closure = set(declared)
    while todo:
        try:
            requires = metadata.requires(todo.pop()) or []
        except metadata.PackageNotFoundError:
            continue
        for r in requires:
            if "extra ==" in r:
                continue
            name = requirement_name(r)
            if name.startswith("ros-") and name not in closure:
                closure.add(name)
                todo.append(name)
    return closure


def exec_depends() -> set[str]:
    return {e.text.strip() for e in ET.parse(ROOT / "package.xml").getroot()
            .iter("exec_depend")}


def undeclared(imports: dict[str, set[str]], requirements: list[str]) -> list[str]:
    """One line per third-party module no declared distribution provides (the ROS-only
    packages aside: package.xml declares those)."""
    provided = provided_by(requirements)
    problems = []
    for module, users in sorted(imports.items()):
        if module in ROS_ONLY:
            continue
        dists = distributions(module)
        if not dists & provided:
            problems.append(f"{module} (from {sorted(users)[0]}; distribution "
                            f"{sorted(dists) or 'unknown'}) is not declared in setup.py")
    return problems


@pytest.fixture(scope="module")
def setup_kwargs() -> dict:
    return setup_arguments()


@pytest.fixture(scope="module")
def imports(setup_kwargs: dict) -> dict[str, set[str]]:
    return third_party_imports(entry_modules(setup_kwargs))


def all_requirements(kwargs: dict) -> list[str]:
    return [*kwargs["install_requires"], *(r for extra in kwargs["extras_require"].values()
                                           for r in extra)]


def test_the_walk_reaches_lazy_imports_and_modules_named_in_strings(imports) -> None:
    # hovercraft_sim.data.plots imports matplotlib inside functions; hovercraft_sim.runs.calibration
    # (optuna) is reached only through importlib.import_module in the command line
    assert "hovercraft_sim.data.plots" in imports["matplotlib"]
    assert "hovercraft_sim.runs.calibration" in imports["optuna"]
    assert {"rclpy", "mcap", "numpy"} <= set(imports)


def test_every_third_party_import_is_declared_in_setup_py(setup_kwargs, imports) -> None:
    assert undeclared(imports, all_requirements(setup_kwargs)) == []


def test_an_undeclared_import_is_found(setup_kwargs, imports) -> None:
    requirements = [r for r in all_requirements(setup_kwargs) if not r.startswith("lz4")]
    assert undeclared(imports, requirements) == [
        "lz4 (from hovercraft_sim.bag.integrity; distribution ['lz4']) is not declared in "
        "setup.py"]


def test_every_ros_package_imported_is_an_exec_depend(imports) -> None:
    ros = {m for m in imports if any(d.startswith("ros-") for d in distributions(m))}
    assert {"rclpy", "std_msgs", "diagnostic_msgs"} <= ros
    assert "tf2_msgs" in imports     # hovercraft_sim.data.tf, where a full install has it
    ros |= ROS_ONLY & set(imports)
    assert sorted(ros - exec_depends()) == []


def test_every_library_imported_has_its_rosdep_key_or_is_pip_only(setup_kwargs,
                                                                  imports) -> None:
    libraries = {m for m in imports if not any(d.startswith("ros-") for d in distributions(m))
                 and m not in ROS_ONLY}
    assert sorted(libraries - set(ROSDEP_KEYS) - EXTRA_ONLY) == [], \
        "a new library: give it its rosdep key (or None) in ROSDEP_KEYS"
    keys = {k for k in ROSDEP_KEYS.values() if k}
    assert sorted(keys - exec_depends()) == []
    runtime = {requirement_name(r) for r in setup_kwargs["install_requires"]}
    for module in EXTRA_ONLY:
        assert not distributions(module) & runtime, f"{module} is an extra's, not a runtime's"


def test_the_readme_pip_line_lists_the_libraries_rosdep_does_not_have(setup_kwargs) -> None:
    lines = [line for line in (ROOT / "README.md").read_text().splitlines()
             if line.lstrip().startswith("python3 -m pip install") and "--no-deps" not in line]
    assert len(lines) == 1, lines
    listed = {requirement_name(w.strip("'\"")) for w in lines[0].split()
              if re.match(r"['\"]?[A-Za-z]", w) and w not in ("python3", "-m", "pip", "install")
              and not w.startswith("-")}
    pip_only = {next(iter(distributions(m))) for m, key in ROSDEP_KEYS.items() if key is None}
    assert listed == pip_only
    # and with the versions setup.py requires
    declared = {requirement_name(r): r for r in all_requirements(setup_kwargs)}
    for word in lines[0].split():
        name = word.strip("'\"")
        if re.match(r"[A-Za-z]", name) and requirement_name(name) in pip_only:
            assert name == declared[requirement_name(name)], (name, declared)


def test_the_launch_files_ros_imports_are_exec_depends() -> None:
    """ros2 launch runs the installed launch file: launch and launch_ros are not on PyPI, so
    they are declared in package.xml only."""
    found: set[str] = set()
    for path in (ROOT / "launch").glob("*.launch.py"):
        found |= {name.split(".")[0] for name in imported_names(path, "launch_file")}
    third_party = {m for m in found if m not in sys.stdlib_module_names
                   and m not in FIRST_PARTY and m != "__future__"}
    assert {"launch", "launch_ros"} <= third_party
    assert sorted(third_party - exec_depends()) == []
