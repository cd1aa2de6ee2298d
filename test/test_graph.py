"""Graph-level tests: every node in its own OS process (or, ``--composed``, all in one), over
real topics.

* lockstep: the S-turn start (0.5 m, 0.35 m, 45 deg) flies the batch runner's trajectory,
  tick by tick (positions bit for bit; the heading through the odometry's quaternion within
  1e-15 rad), and prints the batch runner's summary, with the nodes as processes (its first
  12 s, from an empty kernel cache) and composed in one process (to its exit), recorded
  either way; so does the robust autopilot's flight in the textureless world (to its exit,
  as processes, the kernels from the cache);
* faults: heading_lock killed mid-run (zero thrust within two control periods, the flight
  goes on to a clear outcome); the simulator killed (the autopilot stops commanding and no
  command stays latched);
* the simulator alone publishes its sensors at their rates; bad flags exit with status 2.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_harness import ros_harness

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from busy_load import busy_load
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Range

from hovercraft_autopilot.messages import time_ns
from hovercraft_autopilot.nodes.qos import QOS_DEFAULT
from hovercraft_sim.bag import BagReader
from hovercraft_sim.commands.graph import (
    AUTOPILOT_NODES,
    SIMULATOR_NODE,
    RunPlan,
    node_parameters,
    reserve_domain,
    ros_environment,
    start_node,
    stop_node,
    write_params_file,
)
from hovercraft_sim.data.config import load_params
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import StartPose, load_world

pytestmark = pytest.mark.ros
NS = "/hovercraft"
DEEP = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)
TICK = 10_000_000


def straight_world(path: Path) -> Path:
    """A closed straight corridor 1 m wide, 40 m long, running north (a world file)."""
    doc = {"name": "straight_1", "description": "straight corridor for tests",
           "bounds": [0.0, -1.0, 10.0, 41.0],
           "walls": [{"points": [[4.0, 40.0], [4.0, 0.0], [5.0, 0.0], [5.0, 40.0]]}],
           "exits": [[[4.0, 39.5], [5.0, 39.5]]], "corridor_axis_deg": 90.0}
    path.write_text(yaml.safe_dump(doc))
    return path


def graph_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "hovercraft_sim.commands.graph", *args]


def stamps(messages: list) -> list[int]:
    return [time_ns(m.header.stamp) for m in messages]


def wrench(m: WrenchStamped) -> tuple[float, float, float]:
    return (m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z)


# --- lockstep equals the batch runner ------------------------------------------------------

@pytest.mark.slow
@pytest.mark.lockstep
def test_lockstep_graph_flies_the_batch_runners_trajectory(tmp_path: Path) -> None:
    """The S-turn start, composed: the whole flight to its exit (29.96 s, four saccades).
    As processes its first 12 s (the start-up alignment and two saccades, then the time
    limit's outcome) are flown, recorded, by the empty kernel cache's test below, which
    checks this same trajectory; the processes' exit is the robust flight's, next."""
    lockstep_equals_batch(tmp_path, "s_turn", (0.5, 0.35, 45.0), 60.0, layout=["--composed"])


@pytest.mark.slow
@pytest.mark.lockstep
def test_lockstep_graph_flies_robust_yaml_as_the_batch_runner(tmp_path: Path) -> None:
    """The robust autopilot's mechanisms (beyond the paper) live in the cores the nodes use,
    and the textureless walls in the simulator's eye: the graph flies the batch's flight."""
    lockstep_equals_batch(tmp_path, "textureless", (4.0, 0.35, 80.0), 30.0,
                          str(Path(__file__).resolve().parents[1] / "config" / "robust.yaml"))


def lockstep_equals_batch(tmp_path: Path, world_name: str, pose: tuple[float, float, float],
                          duration: float, params: str | None = None,
                          layout: list[str] | None = None, env: dict[str, str] | None = None,
                          timeout: float = 240.0) -> None:
    """A lockstep graph from ``pose`` (x, y [m], psi [deg]) is the batch runner's flight;
    ``layout`` ``["--composed"]``: its nodes in one process, and its bag holds every pose
    (``--no-record``: no bag); ``env``: the graph's environment."""
    extra = (["--params", params] if params else []) + list(layout or [])
    with reserve_domain(None) as domain:
        proc = subprocess.run(
            graph_command("--world", world_name, "--start", ",".join(f"{v:g}" for v in pose),
                          "--mode", "lockstep", "--duration", str(duration), "--domain-id",
                          str(domain), "--out", str(tmp_path / "run"), *extra),
            capture_output=True, text=True, timeout=timeout, env=env)
    tmp_path = tmp_path / "run"
    world = load_world(world_name)
    start = StartPose(pose[0], pose[1], math.radians(pose[2]), world.corridor_axis)
    sim, ap = load_params(params)
    batch = fly(world, start, seed=0, duration=duration, sim_params=sim, autopilot_params=ap)
    assert proc.returncode == (0 if batch.outcome == "exited" else 1), proc.stderr
    assert batch.summary() in proc.stdout
    # /diagnostics: no watchdog trip in lockstep; every tick stepped is counted, none at zero
    # thrust (a lockstep timeout of a late intersaccadic command under load is a miss)
    # (a stall after the flight's end is the graph outliving it on a loaded machine)
    assert "watchdog trips: 0 (stalls: 0 during the flight" in proc.stdout, proc.stdout
    ticks = re.search(r"missed control deadlines: \d+ of (\d+) ticks \(0 at zero thrust\)",
                      proc.stdout)
    assert ticks and int(ticks.group(1)) == len(batch.log.x), proc.stdout
    started = (os.environ if env is None else env).get("HOVERCRAFT_NODE_START", "exec")
    if "--composed" not in (layout or []) and started == "fork":
        # the nodes were forked from the spawner, which said nothing (no warning, no error)
        assert (tmp_path / "logs" / "spawner.log").read_text() == ""
    lines = (tmp_path / "trajectory.csv").read_text().splitlines()[1:]
    rows = [tuple(float(v) for v in line.split(",")) for line in lines]
    log = batch.log
    n = len(log.x)
    assert len(rows) == n + 1, "one pose per tick, and the final one"
    assert [int(r[0]) for r in rows[:n]] == [int(s) for s in log.stamp_ns]
    assert [r[1] for r in rows[:n]] == list(log.x)           # bit for bit
    assert [r[2] for r in rows[:n]] == list(log.y)
    dpsi = max(abs(math.remainder(r[3] - p, 2 * math.pi))
               for r, p in zip(rows[:n], log.psi, strict=True))
    assert dpsi < 1e-15
    if "--composed" in (layout or []) and "--no-record" not in (layout or []):
        # the composed recorder holds the flight: every pose once, but tick 0's, which the
        # simulator publishes twice, and once more every 0.25 s while it is unanswered (a
        # node that matched late: under two busy processes a third time was seen, the bag's
        # one "extra" pose); no other tick is ever repeated (the recorder in its own
        # process is test_recorder.py's)
        bag = Path(re.search(r"^bag: (.+)$", proc.stdout, flags=re.M).group(1))
        reader = BagReader(bag)
        poses = Counter(time_ns(m.header.stamp)
                        for _, _, m in reader.messages([f"{NS}/ground_truth/odom"]))
        flown = [int(r[0]) for r in rows]
        assert sorted(poses) == sorted(set(flown)), "every pose of the flight, and no other"
        assert poses[flown[0]] >= 2, "tick 0 is published at least twice"
        assert all(poses[s] == 1 for s in flown[1:] if s != flown[0]), \
            "only tick 0 is published again"


#: A process that makes the five nodes of a lockstep graph (each compiles or loads its
#: kernels while it starts), flies 2 s and prints how many kernels numba compiled in flight.
WARM_PROBE = '''"""The five nodes of a lockstep graph in one process, then 2 s of flight."""
import sys
import time

import rclpy
from numba.core import event
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode
from hovercraft_autopilot.nodes.intersaccadic_node import IntersaccadicNode
from hovercraft_autopilot.nodes.saccade_generator_node import SaccadeGeneratorNode
from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode
from hovercraft_sim.nodes.simulator_node import SimulatorNode

if sys.argv[2:] == ["--no-warm"]:       # the control: kernels at their first use
    import hovercraft_autopilot.nodes.heading_lock_node as hl
    import hovercraft_autopilot.nodes.intersaccadic_node as isi
    import hovercraft_autopilot.nodes.saccade_generator_node as sg
    import hovercraft_autopilot.nodes.thrust_arbiter_node as ta
    import hovercraft_sim.nodes.simulator_node as sn

    for module in (hl, isi, sg, ta, sn):
        module.warm_kernels = lambda *args: None
rclpy.init(domain_id=int(sys.argv[1]))
sim_time = [Parameter("use_sim_time", value=True)]
nodes = [cls(parameter_overrides=sim_time) for cls in
         (ThrustArbiterNode, HeadingLockNode, IntersaccadicNode, SaccadeGeneratorNode)]
sim = SimulatorNode(parameter_overrides=[
    Parameter("mode", value="lockstep"), Parameter("duration", value=2.0),
    Parameter("start_x", value=0.5), Parameter("start_y", value=0.35),
    Parameter("start_psi", value=0.7853981633974483), Parameter("lockstep_timeout", value=60.0)])
executor = SingleThreadedExecutor()
for n in (*nodes, sim):
    executor.add_node(n)
with event.install_recorder("numba:compile") as rec:
    end = time.monotonic() + 300
    while sim.outcome is None and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
starts = [e for _, e in rec.buffer if e.is_start]
names = sorted({str(e.data.get("dispatcher", "?")) for e in starts})
print(f"outcome {sim.outcome} ticks {sim.sim.k} compiled during the flight: {len(starts)} {names}")
'''


@pytest.mark.slow
@pytest.mark.lockstep
@pytest.mark.parametrize(("flags", "compiled"), [([], "0 []"), (["--no-warm"], None)],
                         ids=["warmed", "control-without-warm-up"])
def test_no_kernel_is_compiled_once_the_clock_runs(tmp_path: Path, flags: list[str],
                                                   compiled: str | None) -> None:
    """From an empty kernel cache: every kernel a tick runs, in every node, is compiled
    while the node starts, none once the flight's clock runs; the control (the nodes'
    warm-ups replaced by nothing) compiles dozens in flight, so the probe sees them."""
    script = tmp_path / "warm_probe.py"
    script.write_text(WARM_PROBE)
    cache = tmp_path / "numba_cache"
    cache.mkdir()
    with reserve_domain(None) as domain:
        proc = subprocess.run([sys.executable, str(script), str(domain), *flags],
                              capture_output=True, text=True, timeout=900,
                              env={**os.environ, "NUMBA_CACHE_DIR": str(cache)})
    found = re.search(r"outcome timed_out ticks 200 compiled during the flight: (\d+) (.*)",
                      proc.stdout)
    assert proc.returncode == 0 and found, proc.stdout + proc.stderr
    if compiled is not None:
        assert f"{found.group(1)} {found.group(2)}" == compiled, found.group(0)
    else:
        assert int(found.group(1)) >= 10, found.group(0)


@pytest.mark.slow
@pytest.mark.parametrize("layout", [[], ["--composed", "--no-record"]],
                         ids=["processes", "composed"])
def test_lockstep_with_an_empty_kernel_cache_is_the_batch_runners(tmp_path: Path,
                                                                 layout: list[str]) -> None:
    """Every kernel compiled from nothing while the graph starts (an empty NUMBA_CACHE_DIR):
    the clock starts once every node has compiled its own, and no node's compile time
    reaches the flight (no watchdog trip, no stall, the batch runner's trajectory).  As
    processes this is also the S-turn's first 12 s flown, recorded, as the batch runner
    flies them (the processes' case of the trajectory test above: the same flight, the
    same checks, its kernels compiled here instead of loaded; the robust flight loads
    them)."""
    cache = tmp_path / "numba_cache"
    cache.mkdir()
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    lockstep_equals_batch(tmp_path, "s_turn", (0.5, 0.35, 45.0), 12.0, layout=layout,
                          env=env, timeout=900.0)
    assert any(cache.rglob("*.nbi")), "the graph compiled into the empty cache"


@pytest.mark.slow
@pytest.mark.lockstep
def test_nodes_forked_from_the_spawner_fly_the_batch_runners_flight(tmp_path: Path) -> None:
    """The environment's two other choices in one flight: HOVERCRAFT_NODE_START=fork (each
    node forked from the spawner, not ``python -m``) and HOVERCRAFT_EXECUTOR=single (each
    spinning on rclpy's single-threaded executor, not its events executor, which
    test_node_process.py shows the variable chooses): the batch runner's flight too, the
    S-turn's first 6 s (the start-up alignment, the first saccade), and the spawner said
    nothing."""
    lockstep_equals_batch(tmp_path, "s_turn", (0.5, 0.35, 45.0), 6.0, layout=["--no-record"],
                          env={**os.environ, "HOVERCRAFT_NODE_START": "fork",
                               "HOVERCRAFT_EXECUTOR": "single"})
    assert (tmp_path / "run" / "logs" / "spawner.log").exists()


@pytest.mark.slow
@pytest.mark.parametrize("layout", [["--no-record"], ["--composed"]],
                         ids=["processes", "composed"])
def test_lockstep_under_two_busy_processes_is_the_batch_runners(tmp_path: Path,
                                                               layout: list[str]) -> None:
    """Two busy processes on the machine's cores for the whole flight, started and stopped
    here: the nodes run late, the flight does not change."""
    with busy_load(2) as busy:
        lockstep_equals_batch(tmp_path, "s_turn", (0.5, 0.35, 45.0), 12.0, layout=layout,
                              timeout=900.0)
        assert all(p.poll() is None for p in busy), "the load lasted the whole flight"


# --- faults --------------------------------------------------------------------------------

@pytest.mark.slow
def test_killing_heading_lock_gives_zero_thrust_and_a_clear_outcome(tmp_path: Path) -> None:
    """Realtime, as a craft flies: the arbiter's watchdog, on the simulated clock, answers
    every tick the dead heading lock leaves without a command with zero thrust."""
    world = straight_world(tmp_path / "straight.yaml")
    out = tmp_path / "run"
    with reserve_domain(None) as domain, ros_harness(domain) as h:
        cmds = h.collect(WrenchStamped, f"{NS}/cmd_wrench", DEEP)
        hl = h.collect(WrenchStamped, f"{NS}/heading_lock/cmd", DEEP)
        clock = h.collect(Clock, "/clock", DEEP)
        proc = subprocess.Popen(
            graph_command("--world", str(world), "--start", "4.5,0.35,90", "--duration", "8",
                          "--mode", "realtime", "--domain-id", str(domain), "--out", str(out)),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            # The probe's own subscriptions may match after the graph's (discovery on a loaded
            # machine): wait until it has seen the heading lock and thrust, not just the clock.
            assert h.spin_until(lambda: clock and time_ns(clock[-1].clock) >= 3 * 10**9
                                and hl and any(wrench(m) != (0.0, 0.0, 0.0) for m in cmds),
                                timeout=60.0), "no flight, or the probe saw no thrust"
            pids = json.loads((out / "pids.json").read_text())
            os.kill(pids["heading_lock"], signal.SIGKILL)
            killed_at = time_ns(clock[-1].clock) / 1e9      # [s] simulated time at the kill
            h.spin_until(lambda: proc.poll() is not None, timeout=120.0)
            stdout, stderr = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
    # The probe may miss the heading lock's last messages: a SIGKILLed writer never resends
    # what a loaded reader dropped, so the arbiter may have had a tick or more the probe did
    # not.  The reference is the arbiter's own last command with thrust, which must come
    # with the heading lock's death (the probe's last stamp), not 4.5 s later at the end.
    last = max(stamps(hl))
    live = max(time_ns(m.header.stamp) for m in cmds if wrench(m) != (0.0, 0.0, 0.0))
    assert live < last + 10**9 // 2, "thrust went on after the heading lock died"
    after = [m for m in cmds if time_ns(m.header.stamp) > live]
    assert after, "the arbiter must keep commanding (zero) after its input died"
    assert time_ns(after[0].header.stamp) <= live + 2 * TICK
    assert time_ns(clock[-1].clock) > live + 10**9, "the simulator keeps running"
    assert proc.returncode == 1, stderr
    assert "outcome: timed_out after 8.00 s" in stdout
    # one watchdog trip per tick without heading_lock: its summary line says so
    trips = int(re.search(r"watchdog trips: (\d+)", stdout).group(1))
    assert killed_at < 7.0, "the probe matched too late to test the rest of the flight"
    assert trips >= (8.0 - killed_at - 0.5) * 100 * 0.9, stdout


@pytest.mark.slow
def test_a_dead_node_fails_a_lockstep_flight(tmp_path: Path) -> None:
    """Lockstep: a dead heading lock leaves the tick without a command; after the one
    wall-clock guard (lockstep_timeout) the run fails naming it, instead of flying on with
    zero thrust the batch runner would never command.  The arbiter's stall zero, which
    repeats the last command's stamp, answers no tick."""
    world = straight_world(tmp_path / "straight.yaml")
    out = tmp_path / "run"
    with reserve_domain(None) as domain, ros_harness(domain) as h:
        cmds = h.collect(WrenchStamped, f"{NS}/cmd_wrench", DEEP)
        clock = h.collect(Clock, "/clock", DEEP)
        proc = subprocess.Popen(
            graph_command("--world", str(world), "--start", "4.5,0.35,90", "--duration", "30",
                          "--mode", "lockstep", "--domain-id", str(domain), "--out", str(out),
                          "--no-record", "--set", "simulator.lockstep_timeout=4"),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert h.spin_until(lambda: clock and time_ns(clock[-1].clock) >= 10**9
                                and any(wrench(m) != (0.0, 0.0, 0.0) for m in cmds),
                                timeout=120.0), "no flight, or the probe saw no thrust"
            pids = json.loads((out / "pids.json").read_text())
            os.kill(pids["heading_lock"], signal.SIGKILL)
            h.spin_until(lambda: proc.poll() is not None, timeout=120.0)
            stdout, stderr = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 1, stderr
    assert "outcome:" not in stdout, "the flight must not end as if it had been flown"
    assert re.search(r"lockstep: no cmd_wrench stamped t = [0-9.]+ s within 4\.0 s of wall "
                     r"time \(lockstep_timeout\)", stderr), stderr
    # the clock stopped at the tick that never got its command: the stall zero repeated the
    # last command's stamp, older than that tick
    last_tick = time_ns(clock[-1].clock)
    assert wrench(cmds[-1]) == (0.0, 0.0, 0.0), "the arbiter's stall zero came last"
    assert max(stamps(cmds)) < last_tick


@pytest.mark.slow
def test_killing_the_simulator_stops_every_command(tmp_path: Path) -> None:
    world = straight_world(tmp_path / "straight.yaml")
    w = load_world(world)
    plan = RunPlan(w, str(world), StartPose(4.5, 0.35, math.pi / 2, math.pi / 2), 0, 30.0,
                   "realtime", 1.0, None, None, 60.0)
    params = tmp_path / "params.yaml"
    values = node_parameters(plan)
    values["simulator"]["paused"] = False        # no monitor here to release it
    write_params_file(values, params)
    with reserve_domain(None) as domain, ros_harness(domain) as h:
        env = ros_environment(domain, tmp_path)
        children = [start_node(name, module, params, env, tmp_path)
                    for name, module in (*AUTOPILOT_NODES, SIMULATOR_NODE)]
        try:
            topics = ("cmd_wrench", "heading_lock/cmd", "intersaccadic/cmd")
            # Each message with the wall time its publisher sent it at [ns] (the host's one
            # system clock): what came after the kill is judged by when it was published,
            # not by when a probe that runs late under load got to it.
            got: dict[str, list] = {t: [] for t in topics}
            for t in topics:
                h.probe.create_subscription(
                    WrenchStamped, f"{NS}/{t}",
                    lambda m, info, t=t: got[t].append((info["source_timestamp"], m)), DEEP)
            h.collect(Odometry, f"{NS}/ground_truth/odom")   # the simulator waits for one
            # The autopilot commands thrust: waited for, since under load the heading lock or
            # the 12 Hz command can come late, and the watchdog then documents zero thrust.
            assert h.spin_until(
                lambda: any(wrench(m) != (0.0, 0.0, 0.0) for _, m in got["cmd_wrench"]),
                timeout=90.0), "the autopilot never commanded thrust"
            children[-1].process.kill()
            killed = time.time_ns()
            # The arbiter's stall zero comes after its 2 s stall timeout of silence, which
            # leaves out the time its process was not run (under load: seconds), as its log
            # says; then nothing may be published from 2 s after that on, with room for
            # messages still in flight (and a second and a half for them to arrive).
            log = tmp_path / "thrust_arbiter.log"
            stalled = re.compile(r"no command for [0-9.]+ s: zero thrust \(and ([0-9.]+) s "
                                 r"more in which this process was not run\)")
            assert h.spin_until(lambda: stalled.search(log.read_text()) is not None,
                                timeout=60.0), "no stall zero: " + log.read_text()[-2000:]
            h.spin_for(1.5)
            left_out = float(stalled.findall(log.read_text())[-1])
            quiet = killed + round((4.0 + left_out) * 1e9)
            h.spin_until(lambda: time.time_ns() > quiet + 5 * 10**8, timeout=30.0)
            # Every late message of every topic in the message (s after the kill, wrench), so
            # that a failure under load says which node published what.
            late = {t: [(round((at - killed) * 1e-9, 3), wrench(m)) for at, m in got[t]
                        if at > quiet] for t in topics}
            assert not any(late.values()), f"still commanded once the simulator died: {late}"
            # What the watchdog guarantees whatever the load: the last command is zero
            # thrust (the stall watchdog's, or the periodic watchdog's before the kill) ...
            cmds = [m for _, m in got["cmd_wrench"]]
            assert wrench(cmds[-1]) == (0.0, 0.0, 0.0)
            # ... and the stall watchdog fires once after the kill: its zero repeats the last
            # stamp (the clock stopped with the simulator); every arbitration is newer.
            newest, repeats = -1, []
            for at, m in got["cmd_wrench"]:
                ns = time_ns(m.header.stamp)
                if ns <= newest and at > killed:
                    repeats.append(m)
                newest = max(newest, ns)
            assert len(repeats) <= 1, "at most the one zero command of the stall watchdog"
            assert all(wrench(m) == (0.0, 0.0, 0.0) for m in repeats)
            latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            joiner = h.collect(WrenchStamped, f"{NS}/cmd_wrench", latched)
            h.spin_for(1.0)
            assert joiner == [], "no command may stay latched for a restarted simulator"
            assert all(c.process.poll() is None for c in children[:-1]), "autopilot alive"
        finally:
            for child in reversed(children):
                stop_node(child)


# --- the simulator alone -------------------------------------------------------------------

@pytest.mark.slow
def test_simulator_alone_publishes_its_sensors(tmp_path: Path) -> None:
    with reserve_domain(None) as domain, ros_harness(domain) as h:
        env = ros_environment(domain, tmp_path)
        arrivals: list[float] = []           # the readings' stamps [s], simulated time
        h.probe.create_subscription(Range, "/eye/left_15",
                                    lambda m: arrivals.append(time_ns(m.header.stamp) / 1e9),
                                    QOS_DEFAULT)
        imu = h.collect(Imu, "/imu", DEEP)
        proc = subprocess.Popen([sys.executable, "-m", "hovercraft_sim.nodes.simulator_node"],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            # The probe's two subscriptions match the simulator each in its own time (the
            # later one, on a loaded machine, a second or more after the other): wait until
            # both have seen their share of the readings.
            assert h.spin_until(lambda: len(arrivals) >= 30 and len(imu) > 200, timeout=90.0)
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(10)
    # 12 Hz on a 100 Hz control clock: readings 8 or 9 ticks apart (a reading a loaded
    # subscriber missed leaves a wider gap, never a narrower one)
    gaps = np.diff(sorted(set(arrivals)))
    assert gaps.min() >= 0.08 - 1e-9
    assert 0.08 - 1e-9 <= float(np.median(gaps)) <= 0.09 + 1e-9
    # the IMU at every 10 ms tick (the same rule: a missed reading widens a gap)
    imu_gaps = np.diff(sorted(set(stamps(imu)))) / 1e9
    assert imu_gaps.min() >= 0.01 - 1e-9 and float(np.median(imu_gaps)) == pytest.approx(0.01)
    assert proc.returncode == 0


# --- arguments -----------------------------------------------------------------------------

@pytest.mark.parametrize(("args", "flag"), [
    (["--start", "1,2"], "--start"),
    (["--start", "0.5,0.35,45", "--duration", "-1"], "--duration"),
    (["--start-set", "nope"], "--start-set"),
    (["--start", "0.5,0.35,45", "--world", "no_such_world"], "no_such_world"),
    (["--start", "0.5,0.35,45", "--params", "/no/such/file.yaml"], "/no/such/file.yaml"),
    (["--start", "0.5,0.35,45", "--params", "{bad}"], "k1: -5.0"),
], ids=["start", "duration", "start-set", "world", "params", "params-value"])
def test_bad_arguments_exit_2_naming_the_flag(args: list[str], flag: str, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**/heading_lock:\n  ros__parameters:\n    k1: -5.0\n")
    args = [a.replace("{bad}", str(bad)) for a in args]
    proc = subprocess.run(graph_command(*args), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0], proc.stderr


# --- composed ------------------------------------------------------------------------------

def test_a_failing_callback_of_a_composed_node_is_a_graph_error() -> None:
    """Composed, a node's callback that raises stops the run with one error naming it, as a
    node process that dies does with the separate processes."""
    from hovercraft_sim.commands.graph.monitor import FlightMonitor
    from hovercraft_sim.errors import GraphError

    with reserve_domain(None) as domain:
        monitor = FlightMonitor(domain, events=True)
        try:
            def fail() -> None:
                raise RuntimeError("the dynamics diverged")
            monitor.node.create_timer(0.01, fail)
            with pytest.raises(GraphError, match="callback failed: RuntimeError: the "
                                                 "dynamics diverged"):
                monitor.spin(2.0)
        finally:
            monitor.close()


def test_every_node_of_the_graph_can_be_composed() -> None:
    """Each node module the processes start has the class the composed graph makes."""
    from rclpy.node import Node

    from hovercraft_sim.commands.graph import LIVE_NODE, RECORDER_NODE
    from hovercraft_sim.commands.graph.composed import NODE_CLASSES, node_class

    modules = [m for _, m in (*AUTOPILOT_NODES, SIMULATOR_NODE, RECORDER_NODE, LIVE_NODE)]
    assert sorted(modules) == sorted(NODE_CLASSES)
    for module in modules:
        assert issubclass(node_class(module), Node), module
