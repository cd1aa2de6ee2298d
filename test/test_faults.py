"""Faults injected into the realtime node graph (``hovercraft graph --faults``, docs/faults.md).

Two flights on bend45's first straight (start 4.5 m, 0.35 m, 90 deg), each flown once for
the tests of its faults:

* messages: the eye's refreshes and the heading lock's commands go through fault relays that
  drop, duplicate, delay and reorder them (one test per fault kind, each asserting what
  docs/faults.md says the craft does);
* nodes: the heading lock is killed and restarted, then the intersaccadic node.

Each flight must end without touching a wall, and its bag must be intact.  The file's
checks (a bad topic, node, rate or time: exit 2 naming it) and the fault core's draws are
tested without ROS.  The faults of
each message are drawn again here from the seed (:func:`hovercraft_sim.sim.faults.fates`):
the relay's decisions are known without reading its log, which must agree.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from hovercraft_sim.commands.graph import reserve_domain
from hovercraft_sim.sim.faults import DELAY, DROP, DUPLICATE, PASS, REORDER, FaultParams, fates

NS = "/hovercraft"
TICK = 10_000_000                   #: control period [ns]
ORIGIN = 1_000_000_000              #: stamp of tick 0 [ns] (the simulator's clock_origin)
ISI_TIMEOUT = 2.5 / 12.0            #: the arbiter's intersaccadic timeout [s]
START = "4.5,0.35,90"
EYE_FAULTS = {"drop_rate": 0.1, "duplicate_rate": 0.1, "delay_rate": 0.1, "delay": 0.03,
              "reorder_rate": 0.1}
HL_FAULTS = {"drop_rate": 0.04, "duplicate_rate": 0.04, "delay_rate": 0.04, "delay": 0.03,
             "reorder_rate": 0.04}
SEED = 11


def graph_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "hovercraft_sim.commands.graph", *args]


@dataclass
class Flight:
    """A flight of the graph: its output directory, stdout and stderr, and its bag."""

    out: Path
    stdout: str
    stderr: str
    returncode: int
    bag: Path

    def series(self, topic: str) -> list[tuple[int, int, object]]:
        """(stamp [ns], log time [ns], message) of a recorded topic, in log-time order."""
        from hovercraft_autopilot.messages import time_ns
        from hovercraft_sim.bag import BagReader

        return [(time_ns(m.header.stamp), log, m)
                for _, log, m in BagReader(self.bag).messages([f"{NS}/{topic}"])]

    def series_untimed(self, topic: str) -> list[tuple[None, int, object]]:
        """(None, log time [ns], message) of a recorded topic without a header."""
        from hovercraft_sim.bag import BagReader

        return [(None, log, m) for _, log, m in BagReader(self.bag).messages([f"{NS}/{topic}"])]

    def relay_counts(self, name: str) -> dict[str, int]:
        text = (self.out / "logs" / f"fault_relay_{name}.log").read_text()
        m = re.search(r"fault_relay: (\d+) messages: (\d+) passed, (\d+) dropped, (\d+) "
                      r"duplicated, (\d+) delayed, (\d+) reordered", text)
        assert m, text[-2000:]
        return dict(zip((PASS, DROP, DUPLICATE, DELAY, REORDER),
                        (int(v) for v in m.groups()[1:]), strict=True))


def fly(tmp: Path, faults: dict, duration: float) -> Flight:
    path = tmp / "faults.yaml"
    path.write_text(yaml.safe_dump(faults))
    out = tmp / "run"
    with reserve_domain(None) as domain:
        proc = subprocess.run(
            graph_command("--world", "bend45", "--start", START, "--mode", "realtime",
                          "--duration", str(duration), "--domain-id", str(domain), "--out",
                          str(out), "--faults", str(path)),
            capture_output=True, text=True, timeout=240)
    m = re.search(r"^bag: (.+)$", proc.stdout, flags=re.M)
    assert m, proc.stdout + proc.stderr
    return Flight(out, proc.stdout, proc.stderr, proc.returncode, Path(m.group(1)))


def wrench(m) -> tuple[float, float, float]:
    return (m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z)


def assert_no_contact_and_bag_intact(flight: Flight, duration: float) -> None:
    """The flight ran to its time limit without touching a wall, and its bag opens, its
    chunks pass their CRCs, and every topic's count agrees between the MCAP summary,
    metadata.yaml and the messages read."""
    from hovercraft_sim.bag import BagReader

    assert f"outcome: timed_out after {duration:.2f} s" in flight.stdout, \
        flight.stdout + flight.stderr[-3000:]
    reader = BagReader(flight.bag)
    assert reader.damaged_chunks() == []
    read = Counter(topic for topic, *_ in reader.raw_messages())
    assert read == {t: info.count for t, info in reader.topics.items() if info.count}
    meta = reader.metadata["rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert {t: n for t, n in listed.items() if n} == dict(read)
    assert meta["message_count"] == sum(read.values()) == reader.message_count


# --- lost, late, duplicated and reordered messages -----------------------------------------

MESSAGE_DURATION = 4.0


@pytest.fixture(scope="module")
def message_flight(tmp_path_factory) -> Flight:
    tmp = tmp_path_factory.mktemp("message_faults")
    return fly(tmp, {"seed": SEED, "topics": {"eye": EYE_FAULTS,
                                              "heading_lock/cmd": HL_FAULTS}},
               MESSAGE_DURATION)


def eye_fates(flight: Flight) -> dict[int, str]:
    """The fate of every eye refresh the simulator published (from the recorded facet)."""
    stamps = sorted({s for s, _, _ in flight.series("eye/left_15")})
    return fates(FaultParams(**EYE_FAULTS, seed=SEED), "eye", stamps)


def heading_lock_fates(flight: Flight) -> dict[int, str]:
    stamps = sorted({s for s, _, _ in flight.series("heading_lock/cmd")})
    return fates(FaultParams(**HL_FAULTS, seed=SEED), "heading_lock/cmd", stamps)


@pytest.mark.ros
@pytest.mark.slow
def test_the_seed_gives_the_relays_decisions_and_the_flight_ends_clear(
        message_flight: Flight) -> None:
    """The relays decided as the seed says (every eye refresh on its eight facets), no wall
    was touched and the bag is intact."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    eye = Counter(eye_fates(message_flight).values())
    assert message_flight.relay_counts("eye") == {k: 8 * eye.get(k, 0)
                                                  for k in (PASS, DROP, DUPLICATE, DELAY,
                                                            REORDER)}
    hl = Counter(heading_lock_fates(message_flight).values())
    assert message_flight.relay_counts("heading_lock_cmd") == {
        k: hl.get(k, 0) for k in (PASS, DROP, DUPLICATE, DELAY, REORDER)}
    assert all(eye[k] > 0 and hl[k] > 0 for k in (DROP, DUPLICATE, DELAY, REORDER))


@pytest.mark.ros
@pytest.mark.slow
def test_a_lost_refresh_is_held_until_the_arbiters_timeout(message_flight: Flight) -> None:
    """drop: a dropped refresh gets no intersaccadic command, and until the next refresh's
    command the arbiter flies the last one (surge and sway) while it is younger than its
    timeout (2.5 refresh periods), then zero."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    assert "saccades: 0 " in message_flight.stdout, "a saccade would mask the regulators"
    eye = eye_fates(message_flight)
    isi = {s: wrench(m) for s, _, m in message_flight.series("intersaccadic/cmd")}
    dropped = sorted(s for s, f in eye.items() if f == DROP)
    assert dropped and not set(dropped) & set(isi)
    cmds = message_flight.series("cmd_wrench")
    held = expired = 0
    for d in dropped:
        before = [s for s in isi if s < d]
        after = [s for s in isi if s > d]
        if not before or not after:
            continue
        p, n = max(before), min(after)
        for stamp, _, m in cmds:
            w = wrench(m)
            if not d + TICK <= stamp <= n or w == (0.0, 0.0, 0.0):
                continue        # a watchdog zero: a lost heading-lock command (below)
            live = (stamp - p) * 1e-9 <= ISI_TIMEOUT + 1e-9
            assert w[:2] == (isi[p][:2] if live else (0.0, 0.0)), (d, stamp)
            held += live
            expired += not live
    assert held > 0, "no command was flown past a dropped refresh"


@pytest.mark.ros
@pytest.mark.slow
def test_a_reordered_refresh_is_lost_and_a_late_one_used(message_flight: Flight) -> None:
    """reorder: a refresh that arrives after the next one is older than the last complete
    set: dropped by the nodes (no command).  delay (30 ms, within the 83 ms refresh
    period): the refresh is answered, late."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    eye = eye_fates(message_flight)
    commanded = {s for s, _, _ in message_flight.series("intersaccadic/cmd")}
    reordered = {s for s, f in eye.items() if f == REORDER}
    delayed = {s for s, f in eye.items() if f == DELAY}
    # the last refresh of the flight may have no command (the simulator stopped with it),
    # or one (a reordered one goes out after REORDER_HOLD when no next one comes)
    last = max(eye)
    assert reordered - {last} and not (reordered - {last}) & commanded
    assert delayed - {last} <= commanded
    assert {s for s, f in eye.items() if f in (PASS, DUPLICATE, DELAY)} - {last} == \
        commanded - {last}


@pytest.mark.ros
@pytest.mark.slow
def test_a_duplicated_message_changes_nothing(message_flight: Flight) -> None:
    """duplicate: a refresh or a heading-lock command received twice is answered once; a
    repeated answer is the same message (one command per stamp)."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    for topic in ("intersaccadic/cmd", "cmd_wrench"):
        by_stamp: dict[int, set] = {}
        for stamp, _, m in message_flight.series(topic):
            by_stamp.setdefault(stamp, set()).add(wrench(m))
        assert all(len(v) == 1 for v in by_stamp.values()), topic
    eye = eye_fates(message_flight)
    commanded = {s for s, _, _ in message_flight.series("intersaccadic/cmd")}
    assert {s for s, f in eye.items() if f == DUPLICATE} - {max(eye)} <= commanded


@pytest.mark.ros
@pytest.mark.slow
def test_a_lost_late_or_reordered_heading_lock_command_gives_no_thrust_at_its_tick(
        message_flight: Flight) -> None:
    """heading_lock/cmd dropped, delayed past the arbiter's 15 ms timeout, or reordered: the
    arbiter never arbitrates with it; its tick is flown with the previous command (the
    simulator's hold) or a watchdog zero; every command with thrust carries the heading
    lock's own torque for its stamp."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    hl_fates = heading_lock_fates(message_flight)
    torque = {s: wrench(m)[2] for s, _, m in message_flight.series("heading_lock/cmd")}
    lost = {s for s, f in hl_fates.items() if f in (DROP, DELAY, REORDER)}
    assert lost
    zeros = 0
    for stamp, _, m in message_flight.series("cmd_wrench"):
        w = wrench(m)
        if w == (0.0, 0.0, 0.0):
            zeros += stamp not in torque or stamp in lost
            continue
        assert stamp not in lost, f"thrust at {stamp} ns from a lost heading-lock command"
        assert w[2] == torque[stamp], stamp
    assert zeros > 0, "no watchdog zero: the lost commands were not missed"


# --- a node killed and restarted -----------------------------------------------------------

KILL_DURATION = 7.0
HL_KILL, HL_RESTART = 1.0, 1.5
ISI_KILL, ISI_RESTART = 3.5, 4.0


@pytest.fixture(scope="module")
def kill_flight(tmp_path_factory) -> Flight:
    tmp = tmp_path_factory.mktemp("node_faults")
    return fly(tmp, {"nodes": {
        "heading_lock": {"kill_at": HL_KILL, "restart_at": HL_RESTART},
        "intersaccadic": {"kill_at": ISI_KILL, "restart_at": ISI_RESTART}}}, KILL_DURATION)


def events(flight: Flight) -> dict[tuple[str, str], dict]:
    return {(e["node"], e["action"]): e
            for e in json.loads((flight.out / "faults.json").read_text())}


def outage(flight: Flight, topic: str, longer_than: float) -> tuple[int, int, int]:
    """The one gap longer than ``longer_than`` [s] between two stamps of ``topic``: (last
    stamp before it, first stamp after it, log time of that first message) [ns]."""
    series = sorted((s, log) for s, log, _ in flight.series(topic))
    gaps = [(a, b) for a, b in itertools.pairwise(series)
            if (b[0] - a[0]) * 1e-9 > longer_than]
    assert len(gaps) == 1, [(a[0], b[0]) for a, b in gaps]
    (last, _), (first, first_log) = gaps[0]
    return last, first, first_log


def rejoin_bound(flight: Flight, first_log: int) -> int:
    """The stamp of the newest tick recorded before the restarted node's first message
    reached the recorder, plus one control period, plus one for the order in which the
    recorder and the arbiter received them [ns]."""
    ticks = [s for s, log, _ in flight.series("ground_truth/odom") if log <= first_log]
    return max(ticks) + 2 * TICK


@pytest.mark.ros
@pytest.mark.slow
def test_a_dead_heading_lock_zeroes_thrust_and_the_craft_coasts(kill_flight: Flight) -> None:
    """The heading lock killed: zero thrust within two control periods of its last command
    (the arbiter's required input times out), every tick until it is back; the craft coasts
    (its speed falls) and touches no wall; restarted, it rejoins within one control period of
    its first command reaching the arbiter."""
    assert_no_contact_and_bag_intact(kill_flight, KILL_DURATION)
    ev = events(kill_flight)
    assert ev[("heading_lock", "kill")]["flight_time"] >= HL_KILL
    assert ev[("heading_lock", "restart")]["flight_time"] >= HL_RESTART
    last, first, first_log = outage(kill_flight, "heading_lock/cmd", 0.1)
    assert abs((last - ORIGIN) * 1e-9 - ev[("heading_lock", "kill")]["flight_time"]) < 0.1
    cmds = [(s, wrench(m)) for s, _, m in kill_flight.series("cmd_wrench")]
    dead = [w for s, w in cmds if last + 2 * TICK <= s < first]
    assert dead and all(w == (0.0, 0.0, 0.0) for w in dead)
    rejoined = min(s for s, w in cmds if s >= first and w != (0.0, 0.0, 0.0))
    assert rejoined <= rejoin_bound(kill_flight, first_log), (rejoined, first)
    speed = {s: math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y)
             for s, _, m in kill_flight.series("ground_truth/odom")}
    v_kill, v_back = speed[last + 2 * TICK], speed[first]
    assert 0.0 < v_back < 0.9 * v_kill, (v_kill, v_back)


@pytest.mark.ros
@pytest.mark.slow
def test_a_dead_intersaccadic_node_stops_surge_and_sway_and_the_heading_is_held(
        kill_flight: Flight) -> None:
    """The intersaccadic node killed: surge and sway fall to zero once its last command is
    older than the arbiter's timeout, the heading lock alone commands (yaw) and the heading
    is held; restarted, its commands are flown again within one control period of the first
    reaching the arbiter."""
    assert_no_contact_and_bag_intact(kill_flight, KILL_DURATION)
    from hovercraft_autopilot.messages import odom_yaw

    ev = events(kill_flight)
    assert ev[("intersaccadic", "restart")]["flight_time"] >= ISI_RESTART
    last, first, first_log = outage(kill_flight, "intersaccadic/cmd", 0.3)
    assert abs((last - ORIGIN) * 1e-9 - ev[("intersaccadic", "kill")]["flight_time"]) < 0.2
    timeout_ns = round(ISI_TIMEOUT * 1e9)
    cmds = [(s, wrench(m)) for s, _, m in kill_flight.series("cmd_wrench")]
    dead = [w for s, w in cmds if last + timeout_ns + TICK <= s <= first]
    assert dead and all(w[:2] == (0.0, 0.0) for w in dead)
    active = [m.data for _, _, m in kill_flight.series_untimed("thrust_arbiter/active")]
    assert "tz:heading_lock" in active, active
    truth = {s: m for s, _, m in kill_flight.series("ground_truth/odom")}
    setpoints = {s: m.vector.z for s, _, m in kill_flight.series("heading_setpoint")}
    errors = [abs(math.remainder(odom_yaw(truth[s]) - setpoints[s], 2 * math.pi))
              for s, _ in cmds if last + timeout_ns <= s <= first and s in setpoints]
    assert errors and max(errors) < math.radians(2.0), max(errors)
    first_cmd = {s: wrench(m) for s, _, m in kill_flight.series("intersaccadic/cmd")}[first]
    flown = min(s for s, w in cmds if s > first and w[:2] == first_cmd[:2])
    assert flown <= max(rejoin_bound(kill_flight, first_log), first + TICK), (flown, first)


# --- the file, checked at the edge ---------------------------------------------------------

@pytest.mark.parametrize(("doc", "named"), [
    ({"topics": {"eye/nope": {"drop_rate": 0.1}}}, "topics.eye/nope: 'eye/nope' is not a topic"),
    ({"topics": {"ground_truth/odom": {"drop_rate": 0.1}}}, "topics.ground_truth/odom"),
    ({"topics": {"eye": {"drop_rate": 1.5}}},
     "topics.eye.drop_rate: 1.5 is above its maximum 1.0"),
    ({"topics": {"eye": {"drop_rate": "often"}}}, "topics.eye.drop_rate: expected a number"),
    ({"topics": {"eye": {"drop_rate": 0.6, "delay_rate": 0.6}}}, "topics.eye.drop_rate + "),
    ({"topics": {"eye": {"drop": 0.1}}}, "topics.eye.drop: unknown field"),
    ({"topics": {"eye": {"delay": 0.1}}}, "topics.eye: no rate above 0"),
    ({"topics": {"eye": {"drop_rate": 0.1}, "eye/left_15": {"drop_rate": 0.1}}},
     "topics.eye/left_15: eye/left_15 is relayed by topics.eye"),
    ({"topics": {"compass": {"drop_rate": 0.1, "start": 3.0, "end": 2.0}}},
     "topics.compass.end: 3.0 s is not after start 4.0 s"),
    ({"nodes": {"simulator": {"kill_at": 1.0}}}, "nodes.simulator: 'simulator' is not a node"),
    ({"nodes": {"heading_lock": {"kill_at": -1}}}, "nodes.heading_lock.kill_at: -1 is not"),
    ({"nodes": {"heading_lock": {"restart_at": 2.0}}}, "nodes.heading_lock.kill_at: missing"),
    ({"nodes": {"heading_lock": {"kill_at": 2.0, "restart_at": 1.0}}},
     "nodes.heading_lock.restart_at: 1.0 s is not after kill_at 2.0 s"),
    ({"nodes": {"heading_lock": {"kill_at": 100.0}}},
     "nodes.heading_lock.kill_at: 100.0 s is not within the flight's --duration 4 s"),
    ({"nodes": {"heading_lock": {"kill_at": 1.0, "clock": "cpu"}}},
     "nodes.heading_lock.clock: 'cpu' is not one of simulated, wall"),
    ({"seed": -3, "nodes": {"heading_lock": {"kill_at": 1.0}}}, "seed: -3 is below"),
    ({"nodes": {}}, "no fault: give topics or nodes"),
    ({"topic": {}}, "topic: unknown field"),
    (["eye"], "expected a mapping"),
], ids=["topic", "not-relayable", "rate", "rate-type", "rate-sum", "field", "no-rate",
        "relayed-twice", "window", "node", "time", "no-kill", "restart-first", "duration",
        "clock", "seed", "empty", "top-field", "not-a-mapping"])
def test_a_bad_faults_file_exits_2_naming_the_field(tmp_path: Path, capsys, doc,
                                                     named: str) -> None:
    from hovercraft_sim.commands.graph import main

    path = tmp_path / "faults.yaml"
    path.write_text(yaml.safe_dump(doc))
    code = main(["--world", "bend45", "--start", START, "--duration", "4", "--no-record",
                 "--faults", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"hovercraft graph: error: --faults {path}: ") and named in err[0]


@pytest.mark.parametrize(("extra", "named"), [
    (["--composed"], "--faults: needs the nodes as processes"),
    ([], "cannot read the file"),
], ids=["composed", "missing"])
def test_faults_a_run_cannot_take_exit_2(tmp_path: Path, capsys, extra: list[str],
                                         named: str) -> None:
    from hovercraft_sim.commands.graph import main

    path = tmp_path / "faults.yaml"
    if extra:
        path.write_text(yaml.safe_dump({"nodes": {"heading_lock": {"kill_at": 1.0}}}))
    code = main(["--world", "bend45", "--start", START, "--no-record", "--faults", str(path),
                 *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and named in err[0], err


def test_the_relays_sit_between_each_topics_publisher_and_its_subscribers() -> None:
    """The remappings and the endpoints the graph waits for: every autopilot subscriber of a
    relayed topic moves to faults/<topic> (the table agrees with the graph's endpoints)."""
    from hovercraft_autopilot.conventions import AUTOPILOT_ENDPOINTS
    from hovercraft_sim.commands.graph.faults import KILLABLE, SUBSCRIBERS, FaultPlan, Relay

    for topic, (_pubs, subs) in AUTOPILOT_ENDPOINTS.items():
        if topic in SUBSCRIBERS:
            assert sum(n in KILLABLE for n in SUBSCRIBERS[topic]) == subs, topic
    relay = Relay("compass", ("compass",), FaultParams(drop_rate=0.1))
    plan = FaultPlan(Path("f.yaml"), relays=(relay,), relayed={"compass": "compass"})
    assert plan.remaps("heading_lock") == ["-r", "compass:=faults/compass"]
    assert plan.remaps("thrust_arbiter") == [] and plan.remaps("simulator") == []
    endpoints = plan.endpoints()
    assert endpoints["compass"] == (0, 1) and endpoints["faults/compass"] == (1, 3)
    assert relay.node_name == "fault_relay_compass"


# --- the fault core ------------------------------------------------------------------------

def test_the_same_seed_gives_the_same_faults_and_another_seed_others() -> None:
    p = FaultParams(drop_rate=0.2, duplicate_rate=0.1, delay_rate=0.1, reorder_rate=0.1,
                    seed=5)
    stamps = [ORIGIN + k * 83_333_333 for k in range(400)]
    first = fates(p, "eye", stamps)
    assert fates(p, "eye", stamps) == first
    assert fates(FaultParams(**{**p.__dict__, "seed": 6}), "eye", stamps) != first
    assert fates(p, "compass", stamps) != first, "each stream draws its own faults"


def test_the_rates_are_the_shares_of_the_messages() -> None:
    """Over 20,000 messages each share is within 4.5 standard deviations of its rate."""
    p = FaultParams(drop_rate=0.2, duplicate_rate=0.05, delay_rate=0.1, reorder_rate=0.15)
    n = 20_000
    counts = Counter(fates(p, "imu", [ORIGIN + k * TICK for k in range(n)]).values())
    for kind, rate in ((DROP, 0.2), (DUPLICATE, 0.05), (DELAY, 0.1), (REORDER, 0.15),
                       (PASS, 0.5)):
        sigma = math.sqrt(rate * (1 - rate) / n)
        assert abs(counts[kind] / n - rate) < 4.5 * sigma, (kind, counts)


def test_messages_outside_the_window_pass() -> None:
    p = FaultParams(drop_rate=1.0, start=2.0, end=3.0)
    got = fates(p, "imu", [1_990_000_000, 2_000_000_000, 2_990_000_000, 3_000_000_000])
    assert list(got.values()) == [PASS, DROP, DROP, PASS]


def test_the_scheduler_kills_then_restarts_each_node_at_its_time(tmp_path: Path) -> None:
    """Kills and restarts come when the flight's clock (or the wall clock) reaches them, a
    restart only after its kill, the restarted process in its predecessor's place."""
    import signal

    from hovercraft_sim.commands.graph.faults import FaultPlan, FaultScheduler, NodeFault
    from hovercraft_sim.commands.graph.processes import Child

    def child(name: str, log_name: str = "") -> Child:
        path = tmp_path / f"{log_name or name}.log"
        log = open(path, "wb")  # noqa: SIM115 - closed by the scheduler
        return Child(name, subprocess.Popen(["sleep", "60"], stdout=log), log, path)

    children = [child("thrust_arbiter"), child("heading_lock")]
    plan = FaultPlan(Path("f.yaml"), nodes=(NodeFault("heading_lock", 1.0, 2.0),
                                            NodeFault("thrust_arbiter", 30.0, clock="wall")))
    clock: list[float | None] = [None]
    restarted: list[tuple[str, int]] = []

    def restart(name: str, n: int) -> Child:
        restarted.append((name, n))
        return child(name, f"{name}.restart{n}")

    scheduler = FaultScheduler(plan, children, lambda: clock[0], restart,
                               tmp_path / "faults.json", tmp_path / "pids.json")
    try:
        old = children[1].process
        for now in (None, 0.5, 0.99):
            clock[0] = now
            scheduler.poll()
            assert old.poll() is None and not scheduler.events
        clock[0] = 1.0
        scheduler.poll()
        assert old.returncode == -signal.SIGKILL and restarted == []
        clock[0] = 2.5
        scheduler.poll()
        assert restarted == [("heading_lock", 1)]
        assert children[1].process is not old and children[1].process.poll() is None
        assert children[0].process.poll() is None, "its wall time has not come"
        logged = json.loads((tmp_path / "faults.json").read_text())
        assert [(e["node"], e["action"], e["flight_time"]) for e in logged] == [
            ("heading_lock", "kill", 1.0), ("heading_lock", "restart", 2.5)]
        pids = json.loads((tmp_path / "pids.json").read_text())
        assert pids["heading_lock"] == children[1].process.pid
    finally:
        for c in children:
            c.process.kill()
            c.process.wait()
            c.log.close()
