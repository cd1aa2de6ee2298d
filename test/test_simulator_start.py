"""The simulator node refuses what ``hovercraft run`` refuses, with the same text: a world
that does not load, a start outside the world's bounds or with the hull in a wall; at start
(a ParameterError, a non-zero exit with one line) and in its set-parameters callback.  Every
refusal has the one format ``<node>.<name>: <problem>``."""

from __future__ import annotations

import contextlib
import io
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.parameter import Parameter
from ros_harness import ros_harness

from hovercraft_autopilot.errors import ParameterError
from hovercraft_sim.errors import HovercraftError
from hovercraft_sim.nodes.simulator_node import SimulatorNode
from hovercraft_sim.world import load_world

pytestmark = pytest.mark.ros


def run_refusal(*argv: str) -> str:
    """The one line ``hovercraft run`` refuses ``argv`` with (exit status 2)."""
    from hovercraft_sim.commands.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["run", "--no-record", *argv]) == 2
    line, = err.getvalue().strip().splitlines()
    return line


def refused_at_start(**overrides) -> str:
    with ros_harness() as h, pytest.raises(ParameterError) as e:
        SimulatorNode(context=h.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
    return str(e.value)


CASES = [
    ({"start_x": 100.0}, ["--start", "100,0.35,45"], "simulator.start_x: "),
    ({"start_x": 100.0, "start_y": -5.0}, ["--start", "100,-5,45"],
     "simulator.start_x, start_y: "),
]


@pytest.mark.parametrize(("overrides", "flags", "names"), CASES, ids=["x", "x_and_y"])
def test_a_start_outside_the_world_is_refused_as_hovercraft_run_refuses_it(
        overrides, flags, names) -> None:
    problem = run_refusal("--world", "s_turn", *flags).removeprefix(
        "hovercraft run: error: --start: ")
    assert "outside world s_turn's bounds" in problem
    assert refused_at_start(**overrides) == names + problem


def test_a_start_in_a_wall_is_refused_as_hovercraft_run_refuses_it() -> None:
    world = load_world("s_turn")
    wall = world.wall_polylines()[0][1]                 # a vertex of a wall
    x, y = float(wall[0]), float(wall[1])
    problem = run_refusal("--world", "s_turn", "--start", f"{x!r},{y!r},45").removeprefix(
        "hovercraft run: error: --start: ")
    assert problem.startswith("the hull at") and "touches a wall" in problem
    assert refused_at_start(start_x=x, start_y=y, start_psi=math.radians(45.0)) == \
        f"simulator.start_x, start_y, start_psi: {problem}"


def test_a_bad_world_is_refused_as_hovercraft_run_refuses_it(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    for world in ("no_such_world", str(bad)):
        problem = run_refusal("--world", world, "--start", "0.5,0.35,45").removeprefix(
            "hovercraft run: error: ")
        with pytest.raises(HovercraftError):
            load_world(world)
        assert refused_at_start(world=world) == f"simulator.world: {problem}"


def test_one_format_for_a_refused_value() -> None:
    assert refused_at_start(mode="fast") == \
        "simulator.mode: 'fast' is not one of realtime, lockstep"
    assert refused_at_start(real_time_factor=0.0).startswith("simulator.real_time_factor: ")


def test_the_set_parameters_callback_gives_the_same_reason() -> None:
    """The start's parameters are read-only (rclpy refuses a change before any callback);
    the node's own callback judges a proposed start as the start does."""
    with ros_harness() as h:
        node = h.add(SimulatorNode(context=h.context))
        expected = refused_at_start(start_x=100.0)
        callbacks = node._on_set_parameters_callbacks
        results = [cb([Parameter("start_x", value=100.0)]) for cb in callbacks]
        assert any(not r.successful and r.reason == expected for r in results), results
        result = node.set_parameters([Parameter("mode", value="fast")])[0]
        assert not result.successful
        result = node.set_parameters([Parameter("real_time_factor", value=500.0)])[0]
        assert not result.successful and result.reason.startswith(
            "simulator.real_time_factor: 500.0 is above")


def test_the_simulator_executable_exits_non_zero_with_the_one_line(tmp_path: Path) -> None:
    exe = Path(sys.executable).parent / "simulator"
    env = {**os.environ, "ROS_LOG_DIR": str(tmp_path)}
    expected = refused_at_start(start_x=100.0)
    proc = subprocess.run([str(exe), "--ros-args", "-p", "start_x:=100.0"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert proc.stderr.strip().splitlines() == [f"simulator: error: {expected}"], proc.stderr
