"""Everything but the node graph runs without ROS: parameter files, the batch runner, the
fleet, ``hovercraft run --no-record`` and a Dask worker, in processes where rclpy and every
message package cannot be imported (:mod:`no_ros`).  ``hovercraft reproduce --quick`` runs
so too: test_reproduce.py's ``quick_run`` flies it in such a process."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from no_ros import environment

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "hovercraft.yaml"

@pytest.fixture(scope="module")
def blocked_env(tmp_path_factory) -> dict[str, str]:
    """The environment of a process without ROS (the blocker and the probe on its path)."""
    return environment(tmp_path_factory.mktemp("no_ros"))


def python(env: dict[str, str], code: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_the_blocker_blocks(blocked_env) -> None:
    """The test's premise: rclpy and a message package do not import under the blocker."""
    proc = python(blocked_env, """
        for name in ("rclpy", "geometry_msgs.msg", "rcl_interfaces.msg", "rosidl_runtime_py"):
            try:
                __import__(name)
            except ModuleNotFoundError:
                continue
            raise SystemExit(f"{name} imported")
        print("blocked")
        """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "blocked"


def test_parameter_files_load_without_ros(blocked_env) -> None:
    proc = python(blocked_env, f"""
        from hovercraft_sim.data.config import load_params, read_node_sections
        from ros_free_probe import ros_modules

        sections = read_node_sections({str(CONFIG)!r})
        sim, ap = load_params({str(CONFIG)!r})
        print(sorted(sections), ros_modules())
        """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("[]")
    assert "thrust_arbiter" in proc.stdout


def test_batch_fleet_and_dask_worker_fly_without_ros(blocked_env) -> None:
    """The scalar runner, the fleet engine and a Dask worker fly a parameter file's flight
    with the same outcome, none of them importing ROS."""
    proc = python(blocked_env, f"""
        import json
        from hovercraft_sim.runs.batch import FlightJob, WorldSpec, fly_many
        from ros_free_probe import reduce, ros_modules

        job = FlightJob(WorldSpec(source="s_turn"), (0.5, 0.35, 0.785, 1.571), 0, 4.0,
                        {str(CONFIG)!r})
        out = {{"scalar": fly_many([job], reduce, workers=1, engine="scalar", progress=False),
               "fleet": fly_many([job, job], reduce, workers=1, engine="fleet",
                                 progress=False),
               "dask": fly_many([job], reduce, workers=1, cluster="local", engine="scalar",
                                progress=False),
               "parent": ros_modules()}}
        print(json.dumps(out))
        """)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["parent"] == []
    flights = out["scalar"] + out["fleet"] + out["dask"]
    assert len(flights) == 4
    assert all(f["ros"] == [] and not f["rclpy"] for f in flights), flights
    assert len({f["outcome"] for f in flights}) == 1


def test_hovercraft_run_without_ros(blocked_env) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hovercraft_sim.commands.cli", "run", "--no-record", "--world",
         "s_turn",
         "--start", "0.5,0.35,45", "--duration", "3", "--params", str(CONFIG), "--json"],
        env=blocked_env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode in (0, 1), proc.stderr
    assert json.loads(proc.stdout)[0]["outcome"] == "timed_out"
