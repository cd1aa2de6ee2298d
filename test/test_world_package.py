"""The world package's layout: its modules import downwards only, the hull has one size, the
world generator is part of the installed package and gives every shipped world its time
limit.  No ROS needed."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from hovercraft_sim.errors import WorldError
from hovercraft_sim.world import HULL_LENGTH, HULL_WIDTH, generator, loading
from hovercraft_sim.world.generator import default_duration

REPO = Path(__file__).resolve().parents[1]
PACKAGE_DIR = REPO / "hovercraft_sim" / "world"

# Each module may import only the modules before it (and hovercraft_sim.errors, and the
# kernel decorator hovercraft_autopilot.compiled).
LAYERS = ["kernels", "base", "check", "vector", "grid", "raster", "loading", "generator",
          "families"]


def _imports(path: Path) -> set[str]:
    """Every module named by an import statement anywhere in the file (functions too)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module is not None:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_every_world_module_is_in_the_layer_order() -> None:
    modules = sorted(p.stem for p in PACKAGE_DIR.glob("*.py") if p.stem != "__init__")
    assert modules == sorted(LAYERS)


@pytest.mark.parametrize("module", LAYERS)
def test_world_modules_import_only_lower_layers(module: str) -> None:
    """No cycle inside the package, nothing from the rest of the simulator but its errors,
    no ROS."""
    allowed = {f"hovercraft_sim.world.{m}" for m in LAYERS[:LAYERS.index(module)]}
    allowed |= {"hovercraft_sim.errors", "hovercraft_sim.errors.WorldError",
                "hovercraft_autopilot.compiled", "hovercraft_autopilot.compiled.kernel"}
    ours = {n for n in _imports(PACKAGE_DIR / f"{module}.py")
            if n.startswith(("hovercraft_sim", "hovercraft_autopilot"))}
    # "from hovercraft_sim.world.base import X" names the module and the module.X pairs
    bad = {n for n in ours if n not in allowed and n.rsplit(".", 1)[0] not in allowed}
    assert not bad, f"hovercraft_sim.world.{module} imports {sorted(bad)}"
    assert not any(n.split(".")[0] == "rclpy" for n in _imports(PACKAGE_DIR / f"{module}.py"))


def test_the_hull_has_the_papers_size_everywhere() -> None:
    """Fig. 1a: 0.36 m x 0.21 m; the dynamics' collision box and the enclosure check's
    half-width are that hull."""
    from hovercraft_sim.sim.dynamics import HovercraftParams
    from hovercraft_sim.world.check import HALF_WIDTH

    assert (HULL_LENGTH, HULL_WIDTH) == (0.36, 0.21)
    assert (HovercraftParams().length, HovercraftParams().width) == (0.36, 0.21)
    assert HALF_WIDTH == 0.105


def test_the_generator_is_the_packaged_module() -> None:
    """Geometry variants and durations use the installed module, not a file of the source
    tree found at run time."""
    from hovercraft_sim.runs.robustness import make_worlds_module

    assert make_worlds_module() is generator
    assert Path(generator.__file__).resolve().parent == PACKAGE_DIR


def test_default_durations_follow_the_centre_line() -> None:
    """u_turn: 4.5 m north, 1 m west, 4.5 m south = 10 m at 0.15 m/s = 66.7 s -> 70 s;
    bend45: 2.85 m + 3.5 m = 6.35 m -> 42 s, raised to the 60 s floor; a world the
    generator does not build: 120 s."""
    assert default_duration("u_turn") == 70.0
    assert default_duration("bend45") == 60.0
    assert default_duration("straight") == 120.0


def test_a_shipped_world_without_generator_entry_has_no_silent_duration(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "hand_made.yaml").write_text(
        (REPO / "worlds" / "u_turn.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    monkeypatch.setattr(loading, "worlds_dir", lambda: tmp_path)
    with pytest.raises(WorldError, match=r"^hand_made: shipped world without an entry in "
                       r"hovercraft_sim\.world\.generator\.DEFAULTS") as info:
        default_duration("hand_made")
    assert "\n" not in str(info.value)
    assert default_duration("u_turn") == 70.0  # in DEFAULTS: derived, shipped or not


def test_the_worlds_script_rewrites_the_shipped_files_byte_for_byte(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(REPO / "worlds" / "make_worlds.py"), "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=300,
                          check=False)
    assert done.returncode == 0, done.stderr
    written = sorted(p.name for p in tmp_path.glob("*.yaml"))
    assert written == sorted(p.name for p in (REPO / "worlds").glob("*.yaml"))
    for name in written:
        assert (tmp_path / name).read_bytes() == (REPO / "worlds" / name).read_bytes(), name


def test_the_generator_module_needs_an_output_directory() -> None:
    done = subprocess.run([sys.executable, "-m", "hovercraft_sim.world.generator"],
                          capture_output=True, text=True, timeout=300, check=False, cwd=REPO)
    assert done.returncode == 2
    assert "--out" in done.stderr and "Traceback" not in done.stderr
