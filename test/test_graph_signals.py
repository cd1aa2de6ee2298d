"""``hovercraft graph`` owns its nodes: whatever stops it, no node outlives it and the bag
is closed (or, after SIGKILL of every process at once, repaired up to its last second).

Each test flies a long lockstep flight along a straight corridor, follows it from this
process (its own subscriber on the graph's domain), and stops the run once the flight is
well under way.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_harness import Harness, ros_harness
from test_graph import straight_world

from hovercraft_autopilot.messages import time_ns
from hovercraft_sim.bag import BagError, BagReader, repair
from hovercraft_sim.commands.graph import reserve_domain

pytestmark = [pytest.mark.ros, pytest.mark.slow]
NS = "/hovercraft"
DEEP = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)
SECOND = 10**9


def gone(pid: int) -> bool:
    """The process has exited (no such process, or a zombie nobody reaped yet)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


@dataclass
class Run:
    """A running ``hovercraft graph`` and what this process received from it."""

    proc: subprocess.Popen
    out: Path
    harness: Harness
    odom: list

    @property
    def pids(self) -> dict[str, int]:
        return json.loads((self.out / "pids.json").read_text())

    @property
    def bag(self) -> Path:
        (bag,) = [p for p in self.out.iterdir() if p.is_dir() and p.name.endswith("straight_1")]
        return bag

    def wait_gone(self, pids: list[int], timeout: float = 60.0) -> bool:
        """Spin until every pid has exited (at most ``timeout`` s)."""
        return self.harness.spin_until(lambda: all(gone(p) for p in pids), timeout)


@contextmanager
def flying(tmp_path: Path, *layout: str) -> Iterator[Run]:
    """A lockstep flight of 60 s recorded under ``tmp_path/run``, 3 s of it flown
    (``layout``: ``--composed`` for the nodes in the graph's process)."""
    world = straight_world(tmp_path / "straight.yaml")
    out = tmp_path / "run"
    with reserve_domain(None) as domain, ros_harness(domain) as h:
        odom = h.collect(Odometry, f"{NS}/ground_truth/odom", DEEP)
        proc = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", str(world),
             "--start",
             "4.5,0.35,90", "--duration", "60", "--mode", "lockstep", "--domain-id",
             str(domain), "--out", str(out), *layout],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        run = Run(proc, out, h, odom)
        try:
            assert h.spin_until(lambda: odom and time_ns(odom[-1].header.stamp) >= 3 * SECOND,
                                timeout=120.0), "the flight did not start"
            assert "simulator" in run.pids
            yield run
        finally:
            for pid in run.pids.values():
                if not gone(pid):
                    os.kill(pid, signal.SIGKILL)
            if proc.poll() is None:
                proc.kill()
            proc.communicate(timeout=30)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_stop_signal_stops_every_node_and_closes_the_bag(sig: signal.Signals,
                                                          tmp_path: Path) -> None:
    with flying(tmp_path) as run:
        nodes = list(run.pids.values())
        run.proc.send_signal(sig)
        assert run.harness.spin_until(lambda: run.proc.poll() is not None, 60.0)
        _, stderr = run.proc.communicate(timeout=30)
        assert run.proc.returncode == 128 + sig, stderr
        assert all(gone(p) for p in nodes), "a node outlived the graph"
        assert f"stopped by {sig.name}" in stderr
        reader = BagReader(run.bag)              # closed: it has its summary
        assert reader.metadata is not None
        recorded = [m for _, _, m in reader.messages([f"{NS}/ground_truth/odom"])]
        assert max(time_ns(m.header.stamp) for m in recorded) >= 3 * SECOND


def test_a_stop_signal_stops_the_composed_graph_and_closes_the_bag(tmp_path: Path) -> None:
    with flying(tmp_path, "--composed") as run:
        assert set(run.pids.values()) == {run.proc.pid}, "every node in the graph's process"
        run.proc.send_signal(signal.SIGINT)
        assert run.harness.spin_until(lambda: run.proc.poll() is not None, 60.0)
        _, stderr = run.proc.communicate(timeout=30)
        assert run.proc.returncode == 128 + signal.SIGINT, stderr
        assert "stopped by SIGINT" in stderr
        reader = BagReader(run.bag)              # closed: it has its summary
        assert reader.metadata is not None
        recorded = [m for _, _, m in reader.messages([f"{NS}/ground_truth/odom"])]
        assert max(time_ns(m.header.stamp) for m in recorded) >= 3 * SECOND


def test_the_nodes_stop_and_close_the_bag_when_the_graph_is_killed(tmp_path: Path) -> None:
    with flying(tmp_path) as run:
        nodes = list(run.pids.values())
        run.proc.kill()
        run.proc.wait(30)
        assert run.wait_gone(nodes), "nodes kept running after the graph died"
        reader = BagReader(run.bag)              # the recorder closed it on SIGTERM
        assert reader.message_count > 0


def test_after_sigkill_of_every_process_repair_recovers_all_but_the_last_second(
        tmp_path: Path) -> None:
    with flying(tmp_path) as run:
        pids = run.pids
        run.harness.spin_for(2.0)
        for pid in (run.proc.pid, *pids.values()):
            os.kill(pid, signal.SIGKILL)
        assert run.wait_gone([run.proc.pid, *pids.values()])
        last = max(time_ns(m.header.stamp) for m in run.odom)
        with pytest.raises(BagError, match="truncated"):
            BagReader(run.bag)
        repaired = BagReader(repair(run.bag))
    recorded = [time_ns(m.header.stamp)
                for _, _, m in repaired.messages([f"{NS}/ground_truth/odom"])]
    assert max(recorded) >= last - SECOND, (max(recorded), last)


def test_a_node_asked_to_stop_ends_even_if_its_shutdown_hangs() -> None:
    """The stop deadline every node arms on its first stop signal: a shutdown stuck in the
    middleware is ended by SIGALRM; a second signal does not move the deadline."""
    code = ("import signal, time\n"
            "from hovercraft_autopilot.nodes.signals import arm_stop_deadline\n"
            "arm_stop_deadline(2)\n"
            "arm_stop_deadline(30)\n"
            "print(signal.getitimer(signal.ITIMER_REAL)[0], flush=True)\n"
            "time.sleep(120)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=100)
    assert proc.returncode == -signal.SIGALRM, proc.stderr
    assert 0.0 < float(proc.stdout) <= 2.0


def test_a_graph_frozen_for_longer_than_the_stall_timeout_counts_no_stall(
        tmp_path: Path) -> None:
    """Every node of a lockstep flight stopped (SIGSTOP) for 2.6 s, as a loaded machine's
    realtime processes once held every normally scheduled one off both cores, then let go:
    the arbiter's stall guard (2 s of wall time without a command) does not count the time
    its process was not run, so no stall zero comes; the flight goes on."""
    import time

    with flying(tmp_path) as run:
        pids = list(run.pids.values())
        for pid in pids:
            os.kill(pid, signal.SIGSTOP)
        time.sleep(2.6)
        for pid in pids:
            os.kill(pid, signal.SIGCONT)
        let_go = time.time()
        frozen_at = time_ns(run.odom[-1].header.stamp)
        assert run.harness.spin_until(
            lambda: time_ns(run.odom[-1].header.stamp) >= frozen_at + SECOND, 60.0), (
            f"the flight did not go on after the freeze: odometry stuck at "
            f"{time_ns(run.odom[-1].header.stamp) / SECOND:.2f} s")
        run.proc.send_signal(signal.SIGINT)
        assert run.harness.spin_until(lambda: run.proc.poll() is not None, 60.0), (
            "the graph did not exit within 60 s of SIGINT")
        run.proc.communicate(timeout=30)
    log = (run.out / "logs" / "thrust_arbiter.log").read_text()
    stalls = [float(t) for t in re.findall(r"\[(\d+\.\d+)\] \[[^\]]+\]: no command for", log)]
    assert [t for t in stalls if t < let_go + 1.5] == [], (let_go, stalls)
