"""The ROS domain of ``hovercraft graph``: ``--domain-id``, else the user's exported
ROS_DOMAIN_ID (an outside subscriber in that domain receives the graph's topics), else, or
with ``--isolate``, a free domain of its own; the first line printed names it.

Each test exports a domain it has reserved itself (the lock files of reserve_domain), so the
tests stay apart from each other and from other graphs on the host."""

from __future__ import annotations

import ast
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from nav_msgs.msg import Odometry
from ros_harness import ros_harness
from test_graph import straight_world

from hovercraft_sim.commands.graph.processes import (
    PROFILE_VARIABLES,
    graph_domain,
    one_graph_in,
    reserve_domain,
    ros_environment,
)
from hovercraft_sim.errors import GraphError, UsageError

NS = "/hovercraft"


def graph(tmp_path: Path, env: dict[str, str], *extra: str,
          duration: float = 3.0) -> subprocess.Popen:
    world = straight_world(tmp_path / "straight.yaml")
    return subprocess.Popen(
        [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", str(world), "--start",
         "4.5,0.35,90", "--mode", "lockstep", "--duration", str(duration), "--no-record",
         *extra], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def domain_line(stdout: str) -> tuple[int, str]:
    m = re.match(r"ROS domain: (\d+) \((.*)\)\n", stdout)
    assert m, stdout
    return int(m.group(1)), m.group(2)


# --- the choice ----------------------------------------------------------------------------

def test_the_flag_wins_then_the_exported_domain_then_a_reserved_one() -> None:
    # 142: outside the range reserve_domain hands out (1-100), so no graph of the suite
    # running beside this test holds it (with 42, a graph in the other worker that had
    # reserved 42 made the exported domain's check refuse it, rightly)
    with graph_domain(7, False, {"ROS_DOMAIN_ID": "142"}) as chosen:
        assert chosen == (7, "--domain-id")
    with graph_domain(None, False, {"ROS_DOMAIN_ID": " 142 "}) as chosen:
        assert chosen == (142, "ROS_DOMAIN_ID")
    with graph_domain(None, False, {"ROS_DOMAIN_ID": ""}) as (domain, how):
        assert how == "isolated: ROS_DOMAIN_ID is not set" and 1 <= domain <= 100
        with reserve_domain(None) as other:
            assert other != domain, "a reserved domain is held for the run"
    with graph_domain(None, True, {"ROS_DOMAIN_ID": "42"}) as (domain, how):
        assert how == "isolated: --isolate" and domain != 42


def test_an_isolated_run_never_takes_the_exported_domain(monkeypatch) -> None:
    """--isolate reserves the first free domain near the process id: where that is the
    user's exported one, the next free one (the isolation is from the user's own ROS
    system too)."""
    import hovercraft_sim.commands.graph.processes as processes

    monkeypatch.setattr(processes.os, "getpid", lambda: 4240)
    with reserve_domain(None) as plain:
        pass                            # what this process id reserves, nothing avoided
    with graph_domain(None, True, {"ROS_DOMAIN_ID": str(plain)}) as (domain, how):
        assert how == "isolated: --isolate" and domain != plain
    with graph_domain(None, True, {"ROS_DOMAIN_ID": "0"}) as (domain, _how):
        assert domain == plain, "another exported domain changes nothing"


@pytest.mark.parametrize("value", ["abc", "-1", "233", "4.5"])
def test_a_bad_exported_domain_is_refused_naming_it(value: str) -> None:
    with pytest.raises(UsageError, match=f"ROS_DOMAIN_ID: '{re.escape(value)}' is not"), \
            graph_domain(None, False, {"ROS_DOMAIN_ID": value}):
        pass


def test_a_second_graph_in_the_same_domain_is_refused() -> None:
    with reserve_domain(None) as users, graph_domain(None, False,
                                                     {"ROS_DOMAIN_ID": str(users)}):
        for requested, environ in ((None, {"ROS_DOMAIN_ID": str(users)}), (users, {})):
            with pytest.raises(GraphError, match=f"^ROS domain {users}: another hovercraft "
                               "graph on this host runs in it"), \
                    graph_domain(requested, False, environ):
                pass
        with graph_domain(None, True, {"ROS_DOMAIN_ID": str(users)}) as (domain, _how):
            assert domain != users, "--isolate still runs"
    with one_graph_in(users):
        pass                                # free again once the first graph has ended


def test_isolated_runs_keep_discovery_on_the_host_and_a_users_domain_keeps_theirs(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    assert ros_environment(5, tmp_path)["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    env = ros_environment(5, tmp_path, isolated=False)
    assert (env["ROS_DOMAIN_ID"], env["ROS_AUTOMATIC_DISCOVERY_RANGE"]) == ("5", "SUBNET")


#: a node process that lists its threads' names once its node is up
THREADS = ("import os, rclpy\nrclpy.init()\nnode = rclpy.create_node('probe')\n"
           "print(sorted({open(f'/proc/self/task/{t}/comm').read().strip()\n"
           "              for t in os.listdir('/proc/self/task')}))\n"
           "node.destroy_node()\nrclpy.shutdown()\n")


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="Linux threads' names")
def test_the_graphs_processes_talk_over_udp_only(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """The environment of a graph's processes on a domain given or exported (its Fast DDS
    profile) gives a participant UDP only: no shared-memory transport (whose threads Fast
    DDS names ``dds.shm.*``), which the middleware's default adds; the control, without the
    profile, has them.  (An isolated graph's ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST makes
    rmw_fastrtps choose the transports itself, shared memory included.)"""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")    # ros_harness's LOCALHOST
    with reserve_domain(None) as domain:
        env = ros_environment(domain, tmp_path, isolated=False)
        graph_env = subprocess.run([sys.executable, "-c", THREADS], env=env,
                                   capture_output=True, text=True, timeout=60)
        default = subprocess.run([sys.executable, "-c", THREADS], capture_output=True,
                                 text=True, timeout=60,
                                 env={k: v for k, v in env.items() if k not in PROFILE_VARIABLES
                                      and k != "FASTDDS_BUILTIN_TRANSPORTS"})
    assert graph_env.returncode == 0 and default.returncode == 0, graph_env.stderr
    threads = ast.literal_eval(graph_env.stdout)
    assert any(t.startswith("dds.udp") for t in threads), threads
    assert not any(t.startswith("dds.shm") for t in threads), threads
    assert any(t.startswith("dds.shm") for t in ast.literal_eval(default.stdout)), default.stdout


def test_a_bad_exported_domain_exits_2_with_one_line(tmp_path: Path) -> None:
    proc = graph(tmp_path, {**os.environ, "ROS_DOMAIN_ID": "banana"})
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    assert err.strip().splitlines() == [
        "hovercraft graph: error: ROS_DOMAIN_ID: 'banana' is not an integer in 0..232"]


# --- whole graphs --------------------------------------------------------------------------

@pytest.mark.ros
@pytest.mark.slow
def test_the_graph_joins_the_exported_domain(tmp_path: Path) -> None:
    with reserve_domain(None) as users, ros_harness(users) as h:
        odom = h.collect(Odometry, f"{NS}/ground_truth/odom")
        # The graph does not wait for an outside subscriber, which a loaded machine can match
        # seconds after the flight began: a flight long enough for it, stopped (SIGINT) once
        # the subscriber has received its share.
        proc = graph(tmp_path, {**os.environ, "ROS_DOMAIN_ID": str(users)}, duration=60.0)
        try:
            h.spin_until(lambda: len(odom) >= 100 or proc.poll() is not None, timeout=180.0)
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate(timeout=30)
    assert len(odom) >= 100, f"the outside subscriber received {len(odom)} odometry messages"
    assert proc.returncode == 128 + signal.SIGINT, err
    assert domain_line(out) == (users, "ROS_DOMAIN_ID")


@pytest.mark.ros
@pytest.mark.slow
def test_isolate_keeps_the_graph_out_of_the_exported_domain(tmp_path: Path) -> None:
    with reserve_domain(None) as users, ros_harness(users) as h:
        odom = h.collect(Odometry, f"{NS}/ground_truth/odom")
        proc = graph(tmp_path, {**os.environ, "ROS_DOMAIN_ID": str(users)}, "--isolate")
        try:
            h.spin_until(lambda: proc.poll() is not None, timeout=180.0)
        finally:
            if proc.poll() is None:
                proc.kill()
        out, err = proc.communicate(timeout=30)
    assert proc.returncode in (0, 1), err
    domain, how = domain_line(out)
    assert how == "isolated: --isolate" and domain != users
    assert "outcome:" in out, "the isolated flight flew"
    assert odom == [], "nothing of the isolated graph reached the exported domain"


@pytest.mark.ros
@pytest.mark.slow
def test_without_an_exported_domain_the_graph_isolates_itself(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    proc = graph(tmp_path, env)
    out, err = proc.communicate(timeout=180)
    assert proc.returncode in (0, 1), err
    domain, how = domain_line(out)
    assert how == "isolated: ROS_DOMAIN_ID is not set" and 1 <= domain <= 100
