"""``colcon build`` of the package: every executable under lib/saccadic_hovercraft/ (where
``ros2 run`` looks), the worlds and parameter files under share/saccadic_hovercraft/."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "saccadic_hovercraft"
EXECUTABLES = ("hovercraft", "simulator", "saccade_generator", "intersaccadic", "heading_lock",
               "thrust_arbiter", "live_view")


def _colcon() -> list[str]:
    pytest.importorskip("colcon_core", reason="colcon is not installed "
                        "(pip install colcon-common-extensions)")
    pytest.importorskip("catkin_pkg", reason="catkin_pkg is not installed: colcon would not "
                        "see an ament_python package")
    pytest.importorskip("ament_package", reason="ros-jazzy-ament-package is not installed")
    return [sys.executable, "-c", "import sys; from colcon_core.command import main; "
            "sys.exit(main())"]


@pytest.mark.slow
def test_colcon_build_installs_the_executables_worlds_and_configs(tmp_path: Path) -> None:
    colcon = _colcon()
    src = tmp_path / "src" / PACKAGE
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "install", "log", "bags", "out", "__pycache__",
        "*.egg-info", ".pytest_cache", ".ruff_cache"))
    proc = subprocess.run([*colcon, "build", "--base-paths", "src", "--build-base", "build",
                           "--install-base", "install"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    listed = subprocess.run([*colcon, "list", "--base-paths", "src"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=120)
    assert "(ros.ament_python)" in listed.stdout, listed.stdout
    prefix = tmp_path / "install" / PACKAGE
    for exe in EXECUTABLES:
        assert (prefix / "lib" / PACKAGE / exe).is_file(), f"lib/{PACKAGE}/{exe} missing"
    share = prefix / "share" / PACKAGE
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).exists()
    assert (share / "package.xml").is_file()
    worlds = {p.name for p in (share / "worlds").glob("*.yaml")}
    assert {f.name for f in (ROOT / "worlds").glob("*.yaml")} <= worlds
    assert {"s_turn.yaml", "bend45.yaml"} <= worlds
    configs = {p.name for p in (share / "config").glob("*.yaml")}
    assert {f.name for f in (ROOT / "config").glob("*.yaml")} == configs
    assert (share / "config" / "foxglove_layout.json").is_file()
    assert (share / "launch" / "hovercraft.launch.py").is_file()
