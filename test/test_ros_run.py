"""The nodes started one by one, as the README shows, without a parameter file.

``ros2 run saccadic_hovercraft <exe>`` runs the console script of the same name; here the
console scripts beside the interpreter stand for it.  Nothing tells the autopilot nodes to
use simulated time: they must follow the simulator's ``/clock`` on their own and fly the
craft (the simulator alone, without them, applies zero thrust and the craft stays put).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from nav_msgs.msg import Odometry
from ros_harness import ros_harness

from hovercraft_sim.commands.graph import Child, ros_environment, stop_node

pytestmark = pytest.mark.ros

EXECUTABLES = ("simulator", "saccade_generator", "intersaccadic", "heading_lock",
               "thrust_arbiter")
#: the simulator's default start (msg_conventions.md: the S-turn, realtime)
START = (0.5, 0.35)


def start_executable(name: str, env: dict[str, str], log_dir: Path) -> Child:
    """``<name>`` with no arguments, as ``ros2 run saccadic_hovercraft <name>`` starts it."""
    exe = Path(sys.executable).parent / name
    log_path = log_dir / f"{name}.log"
    log = open(log_path, "wb")  # noqa: SIM115 - closed in stop_node
    process = subprocess.Popen([str(exe)], env=env, stdout=log, stderr=subprocess.STDOUT,
                               stdin=subprocess.DEVNULL)
    return Child(name, process, log, log_path)


@pytest.mark.slow
def test_five_nodes_started_one_by_one_fly_the_craft(tmp_path: Path) -> None:
    with ros_harness() as h:
        env = ros_environment(int(h.context.get_domain_id()), tmp_path)
        poses: list[tuple[float, float]] = []
        h.probe.create_subscription(
            Odometry, "/ground_truth/odom",
            lambda m: poses.append((m.pose.pose.position.x, m.pose.pose.position.y)), 10)
        children = [start_executable(name, env, tmp_path) for name in EXECUTABLES]
        try:
            def moved() -> bool:
                for c in children:
                    assert c.process.poll() is None, f"{c.name} exited:\n{c.tail()}"
                return bool(poses) and math.dist(poses[-1], START) > 0.10
            assert h.spin_until(moved, timeout=120.0), (
                f"the craft did not leave its start pose (last pose {poses[-1:]}); "
                f"thrust_arbiter:\n{children[-1].tail()}\nsimulator:\n{children[0].tail()}")
            started = {c.name: c.log_path.read_text() for c in children}   # the start only
        finally:
            for child in reversed(children):
                stop_node(child)
        for name in EXECUTABLES[1:]:
            log = (tmp_path / f"{name}.log").read_text()
            assert "following simulated time" in log, name
        sim_log = (tmp_path / "simulator.log").read_text()
        assert "following simulated time" not in sim_log, "the simulator is the clock"
        # A clean start warns of no clock: no wall-clock stamp reaches the simulator (the
        # arbiter follows a /clock it has seen before it stamps or judges a stamp), and no
        # node sees stamps of two clocks.  (Realtime lateness, ``late_*``, is the machine's
        # load at start, not a clock.)
        assert [line for line in started["simulator"].splitlines()
                if "[WARN]" in line or "[ERROR]" in line] == []
        for name, log in started.items():
            warnings = [line for line in log.splitlines()
                        if ("[WARN]" in line or "[ERROR]" in line) and ".late_" not in line]
            assert warnings == [], name
