"""Faults injected into the realtime node graph (``hovercraft graph --faults``, docs/faults.md).

Two flights on bend45's first straight (start 4.5 m, 0.35 m, 90 deg), each flown once for
the tests of its faults:

* messages: the eye's refreshes and the heading lock's commands go through fault relays that
  drop, duplicate, delay and reorder them (one test per fault kind, each asserting what
  docs/faults.md says the craft does);
* nodes: the heading lock is killed and restarted, then the intersaccadic node; in a
  third flight the saccade generator, after the bend.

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

    # the simulator's own word (the summary's duration is the monitor's, which may miss the
    # last poses under load)
    ended = (flight.out / "logs" / "simulator.log").read_text()
    assert f"flight ended: timed_out after {duration:.2f} s" in ended, \
        flight.stdout + flight.stderr[-3000:]
    assert "outcome: timed_out after " in flight.stdout and flight.returncode == 1
    reader = BagReader(flight.bag)
    outcome = [m.data for _, _, m in reader.messages([f"{NS}/sim/outcome"])]
    assert outcome == ["timed_out"], outcome
    assert reader.damaged_chunks() == []
    read = Counter(topic for topic, *_ in reader.raw_messages())
    assert read == {t: info.count for t, info in reader.topics.items() if info.count}
    meta = reader.metadata["rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert {t: n for t, n in listed.items() if n} == dict(read)
    assert meta["message_count"] == sum(read.values()) == reader.message_count


# --- lost, late, duplicated and reordered messages -----------------------------------------
#
# Under load the recorder may lose messages (it says how many); every assertion below holds
# whatever it lost: the faults of each message come from the seed and the simulator's
# schedule of ticks and eye refreshes, the bag only shows what happened to what it holds,
# and each kind of fault must have been seen at work at least once.

MESSAGE_DURATION = 4.0


@pytest.fixture(scope="module")
def message_flight(tmp_path_factory) -> Flight:
    tmp = tmp_path_factory.mktemp("message_faults")
    return fly(tmp, {"seed": SEED, "topics": {"eye": EYE_FAULTS,
                                              "heading_lock/cmd": HL_FAULTS}},
               MESSAGE_DURATION)


def schedule(duration: float) -> tuple[list[int], list[int]]:
    """The stamps [ns] of every tick the simulator publishes in a flight of ``duration``
    and of its eye refreshes (the simulator's own rule, ROS-free)."""
    from hovercraft_sim.sim.simulator import SimParams, Simulator
    from hovercraft_sim.world import StartPose, load_world

    sim = Simulator(load_world("bend45"), StartPose(4.5, 0.35, math.pi / 2, math.pi / 2),
                    SimParams(), 0)
    ticks = range(round(duration * 100))
    return [sim.stamp_ns(k) for k in ticks], [sim.stamp_ns(k) for k in ticks
                                                if sim.eye_refreshes(k)]


def eye_fates() -> dict[int, str]:
    """The fate of every eye refresh of the message flight."""
    return fates(FaultParams(**EYE_FAULTS, seed=SEED), "eye", schedule(MESSAGE_DURATION)[1])


def heading_lock_fates() -> dict[int, str]:
    """The fate a heading-lock command of each tick of the message flight gets."""
    return fates(FaultParams(**HL_FAULTS, seed=SEED), "heading_lock/cmd",
                 schedule(MESSAGE_DURATION)[0])


#: fates after which the nodes never use a message (reordered: older than a newer set)
LOST_REFRESH = (DROP, REORDER)


@pytest.mark.ros
@pytest.mark.slow
def test_the_seed_gives_the_relays_decisions_and_the_flight_ends_clear(
        message_flight: Flight) -> None:
    """The relays decided as the seed says: the eye's relay every refresh of the flight on
    its eight facets; what the bag holds of each relay's output never carries a dropped
    message.  No wall was touched and the bag is intact."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    eye = eye_fates()
    counts = Counter(eye.values())
    assert all(counts[k] > 0 for k in (DROP, DUPLICATE, DELAY, REORDER))
    # Every refresh of the flight: the seed's fates, exactly.  The graph starts the clock
    # once each relay has said it is ready, which it does once its own readers have matched
    # the simulator's writers (discovery is per side: before the relays waited for that, a
    # relay in a loaded fresh-clone suite run missed the first 19 refreshes, 1.6 s).
    relayed = message_flight.relay_counts("eye")
    expected = {k: 8 * n for k, n in counts.items()}
    assert {k: v for k, v in relayed.items() if v} == expected, (relayed, expected)
    hl = heading_lock_fates()
    relayed = message_flight.relay_counts("heading_lock_cmd")
    recorded = {s for s, _, _ in message_flight.series("heading_lock/cmd")}
    seen = Counter(hl[s] for s in recorded)
    assert all(relayed[k] >= seen.get(k, 0) for k in relayed), (relayed, seen)
    assert sum(relayed.values()) <= len(hl) and all(relayed[k] > 0 for k in relayed)
    out = {s for name in ("faults/eye/left_15", "faults/eye/right_90")
           for s, _, _ in message_flight.series(name)}
    assert out and all(eye[s] != DROP for s in out)
    out = {s for s, _, _ in message_flight.series("faults/heading_lock/cmd")}
    assert out and all(hl[s] != DROP for s in out)


@pytest.mark.ros
@pytest.mark.slow
def test_a_lost_refresh_is_held_until_the_arbiters_timeout(message_flight: Flight) -> None:
    """drop: a dropped refresh gets no intersaccadic command, and the arbiter flies the last
    command (surge and sway) while it is younger than its timeout (2.5 refresh periods):
    thrust only while a command is live, one of the live ones, and at least one tick past
    a dropped refresh flown with the command before it."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    assert "saccades: 0 " in message_flight.stdout, "a saccade would mask the regulators"
    eye = eye_fates()
    refreshes = sorted(eye)
    isi = {s: wrench(m) for s, _, m in message_flight.series("intersaccadic/cmd")}
    dropped = [s for s, f in eye.items() if f == DROP]
    assert dropped and not set(dropped) & set(isi)
    answered = [s for s in refreshes if eye[s] not in LOST_REFRESH]
    timeout = round(ISI_TIMEOUT * 1e9)
    held = 0
    for stamp, _, m in message_flight.series("cmd_wrench"):
        fx, fy, _tz = wrench(m)
        if (fx, fy) == (0.0, 0.0):
            continue
        live = [q for q in answered if stamp - timeout <= q < stamp]
        assert live, f"surge and sway at {stamp} ns from an expired command"
        if all(q in isi for q in live):
            assert (fx, fy) in {isi[q][:2] for q in live}, stamp
        # past a dropped refresh, with the command before it
        last_live = max(live)
        if any(last_live < d < stamp for d in dropped) and last_live in isi and \
                (fx, fy) == isi[last_live][:2]:
            held += 1
    assert held > 0, "no command was flown past a dropped refresh"


@pytest.mark.ros
@pytest.mark.slow
def test_a_reordered_refresh_is_lost_and_a_late_one_used(message_flight: Flight) -> None:
    """reorder: the relay publishes the refresh after the next one, which the nodes then
    drop as older than the last complete set (no command).  delay (30 ms, within the 83 ms
    refresh period): it is answered."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    eye = eye_fates()
    refreshes = sorted(eye)
    commanded = {s for s, _, _ in message_flight.series("intersaccadic/cmd")}
    # the last refresh of the flight may be answered or not: the simulator stopped with it
    # (a reordered one goes out after REORDER_HOLD when no next one comes)
    reordered = {s for s, f in eye.items() if f == REORDER} - {refreshes[-1]}
    delayed = {s for s, f in eye.items() if f == DELAY}
    assert reordered and not reordered & commanded
    assert commanded - {refreshes[-1]} <= {s for s, f in eye.items()
                                           if f not in LOST_REFRESH}
    assert delayed & commanded, "no delayed refresh was answered"
    # the recorder receives the relay's output in the order the relay published it
    relayed = {s: log for s, log, _ in message_flight.series("faults/eye/left_15")}
    after = [(s, min(n for n in refreshes if n > s)) for s in reordered]
    order = [(relayed[s], relayed[n]) for s, n in after if s in relayed and n in relayed]
    assert order and all(a >= b for a, b in order), "a reordered refresh went out first"


@pytest.mark.ros
@pytest.mark.slow
def test_a_duplicated_message_changes_nothing(message_flight: Flight) -> None:
    """duplicate: the relay publishes the message twice; a refresh or a heading-lock
    command received twice is answered once, and a repeated answer is the same message (one
    command per stamp)."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    for topic in ("intersaccadic/cmd", "cmd_wrench"):
        by_stamp: dict[int, set] = {}
        for stamp, _, m in message_flight.series(topic):
            by_stamp.setdefault(stamp, set()).add(wrench(m))
        assert all(len(v) == 1 for v in by_stamp.values()), topic
    eye = eye_fates()
    twice = Counter(s for s, _, _ in message_flight.series("faults/eye/left_15"))
    # as often as the simulator sent it (tick 0 again while unanswered), twice if duplicated
    sent = Counter(s for s, _, _ in message_flight.series("eye/left_15"))
    assert any(n == 2 * sent[s] for s, n in twice.items() if eye[s] == DUPLICATE)
    assert all(n == sent[s] for s, n in twice.items() if eye[s] != DUPLICATE)
    commanded = {s for s, _, _ in message_flight.series("intersaccadic/cmd")}
    assert {s for s, f in eye.items() if f == DUPLICATE} & commanded


@pytest.mark.ros
@pytest.mark.slow
def test_a_lost_late_or_reordered_heading_lock_command_gives_no_thrust_at_its_tick(
        message_flight: Flight) -> None:
    """heading_lock/cmd dropped, delayed past the arbiter's 15 ms timeout, or reordered: the
    arbiter never arbitrates with it; its tick is flown with the previous command (the
    simulator's hold) or a watchdog zero; every command with thrust carries the heading
    lock's own torque for its stamp."""
    assert_no_contact_and_bag_intact(message_flight, MESSAGE_DURATION)
    hl = heading_lock_fates()
    torque = {s: wrench(m)[2] for s, _, m in message_flight.series("heading_lock/cmd")}
    lost = {s for s, f in hl.items() if f in (DROP, DELAY, REORDER)}
    zeros = 0
    for stamp, _, m in message_flight.series("cmd_wrench"):
        w = wrench(m)
        if w == (0.0, 0.0, 0.0):
            zeros += stamp in lost or stamp - TICK in lost
            continue
        assert stamp not in lost, f"thrust at {stamp} ns from a lost heading-lock command"
        if stamp in torque:
            assert w[2] == torque[stamp], stamp
    assert zeros > 0, "no watchdog zero: the lost commands were not missed"


# --- a node killed and restarted -----------------------------------------------------------

#: [s] ends on the first straight: the restarted nodes rejoin in 0.1-0.5 s (warm), and by
#: 6-7 s of flight the craft reaches the bend (docs/faults.md, "A restart's start-up")
KILL_DURATION = 5.5
HL_KILL, HL_RESTART = 1.0, 1.5
ISI_KILL, ISI_RESTART = 3.5, 4.0


@pytest.fixture(scope="module")
def kill_flight(tmp_path_factory) -> Flight:
    tmp = tmp_path_factory.mktemp("node_faults")
    return fly(tmp, {"nodes": {
        "heading_lock": {"kill_at": HL_KILL, "restart_at": HL_RESTART},
        "intersaccadic": {"kill_at": ISI_KILL, "restart_at": ISI_RESTART}}}, KILL_DURATION)


def events(flight: Flight) -> dict[tuple[str, str], int]:
    """(node, kill or restart) -> the stamp of the simulated time it happened at [ns]."""
    return {(e["node"], e["action"]): ORIGIN + round(e["flight_time"] * 1e9)
            for e in json.loads((flight.out / "faults.json").read_text())}


def outage(flight: Flight, topic: str, killed: int, restarted: int) -> tuple[int, int, int]:
    """The node's outage as the bag shows it: (its last stamp on ``topic`` before the kill,
    the first after the restart, that one's log time) [ns].  The outage is the longest gap
    in the topic's stamps from the kill on: the kill's and the restart's recorded stamps
    are the seconds of flight the graph's monitor saw, which under load lag the flight (a
    kill recorded at 3.5 s of flight was carried out later: the node's commands went on),
    and the recorder may have lost the node's last messages, so the outage is taken to
    start no earlier than 0.1 s after the recorded kill either."""
    series = sorted((s, log) for s, log, _ in flight.series(topic))
    before = [s for s, _ in series if s <= killed]
    stamps = [s for s, _ in series if s >= (before[-1] if before else killed)]
    assert len(stamps) >= 2, (killed, restarted, stamps)
    _, before_gap, after_gap = max((b - a, a, b) for a, b in itertools.pairwise(stamps))
    assert after_gap - before_gap >= 30 * TICK and after_gap > restarted, \
        f"no outage of {topic} in the bag after the kill: {(killed, restarted, before_gap)}"
    last = max(before_gap, killed + 10 * TICK)
    first, first_log = min(((s, log) for s, log in series if s >= after_gap),
                           key=lambda p: p[1])
    return last, first, first_log


def dead_until(last: int, first: int, restarted: int) -> int:
    """Where a node's outage surely ends [ns]: at its recorded restart (the recorder may
    have lost the new process's first messages), unless the monitor's lag put that within
    0.12 s of the last message (then at the first message the bag holds)."""
    return restarted if restarted > last + 12 * TICK else first


def assert_warm_restart(flight: Flight, node: str) -> None:
    """The node was restarted warm: by its standby, which had joined the graph and loaded
    its first kernel before the flight's first kill, and made the node when released."""
    log = (flight.out / "logs" / f"{node}.restart1.log").read_text()
    standing, released = (f"standing by to make {node}: joined the graph, first kernel "
                          "loaded", f"released: making {node}")
    assert standing in log and released in log, log[-2000:]
    assert log.index(standing) < log.index(released), log[-2000:]
    arbiter = (flight.out / "logs" / "thrust_arbiter.log").read_text()
    killed = re.search(r"\[(\d+\.\d+)\] \[hovercraft\.thrust_arbiter\]: \S+ has fallen "
                       "silent", arbiter)
    stood = re.search(r"\[(\d+\.\d+)\] \[hovercraft\._standby_" + node, log)
    assert killed and stood and float(stood.group(1)) < float(killed.group(1)), \
        "the standby stood by only after the first kill"


def arbiter_rejoins(flight: Flight, topic: str) -> list[tuple[int, int]]:
    """(stamp of the first command, stamp of the arbitration it came after) [ns] for each
    return of ``topic`` after a silence, as the thrust arbiter logged it on receipt."""
    log = (flight.out / "logs" / "thrust_arbiter.log").read_text()
    found = re.findall(rf"\]: {topic} is back \(silent since [\d.]+ s\): its first "
                       r"command, stamped (\d+\.\d+) s, came after the arbitration at "
                       r"(\d+\.\d+) s", log)
    return [(round(float(s) * 1e9), round(float(a) * 1e9)) for s, a in found]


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
    (the arbiter's required input times out), every tick until it is back (one watchdog
    trip a tick); the craft coasts (its speed falls) and touches no wall; restarted, it
    rejoins within one control period of its first command reaching the arbiter."""
    assert_no_contact_and_bag_intact(kill_flight, KILL_DURATION)
    ev = events(kill_flight)
    killed, restarted = ev[("heading_lock", "kill")], ev[("heading_lock", "restart")]
    assert killed >= ORIGIN + HL_KILL * 1e9 and restarted >= ORIGIN + HL_RESTART * 1e9
    last, first, first_log = outage(kill_flight, "heading_lock/cmd", killed, restarted)
    # the rejoin is judged by the arbiter's own receipt of the restarted node's first
    # command: the recorder may match the new process's writer later or earlier than the
    # arbiter does (discovery is per side), and so lose or hold commands the arbiter did not
    back = [(s, after) for s, after in arbiter_rejoins(kill_flight, "heading_lock/cmd")
            if s > last]
    assert back, "the arbiter did not log the heading lock's return"
    stamp, after = back[0]
    first = min(first, stamp)
    cmds = [(s, wrench(m)) for s, _, m in kill_flight.series("cmd_wrench")]
    # dead for sure until its new process started
    until = dead_until(last, first, restarted)
    dead = [w for s, w in cmds if last + 2 * TICK <= s < until]
    assert dead and all(w == (0.0, 0.0, 0.0) for w in dead)
    trips = int(re.search(r"watchdog trips: (\d+)", kill_flight.stdout).group(1))
    assert trips >= 0.9 * (until - last - 2 * TICK) / TICK, kill_flight.stdout
    rejoined = min(s for s, w in cmds if s >= stamp and w != (0.0, 0.0, 0.0))
    assert rejoined <= max(after, stamp) + 2 * TICK, (rejoined, stamp, after, first, first_log)
    speed = {s: math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y)
             for s, _, m in kill_flight.series("ground_truth/odom")}
    coasting = [speed[s] for s in sorted(speed) if last + 2 * TICK <= s < until]
    assert len(coasting) > 10 and 0.0 < coasting[-1] < 0.9 * coasting[0], coasting
    assert_warm_restart(kill_flight, "heading_lock")


@pytest.mark.ros
@pytest.mark.slow
def test_a_dead_intersaccadic_node_stops_surge_and_sway_and_the_heading_is_held(
        kill_flight: Flight) -> None:
    """The intersaccadic node killed: surge and sway fall to zero once its last command is
    older than the arbiter's timeout, the heading lock alone commands (yaw) and the heading
    is held; restarted, its commands are flown again within one control period of the first
    reaching the arbiter while the heading lock is live (the arbiter idles while its
    required input is silent, and a restarted process's start-up can silence the heading
    lock on a loaded machine: docs/faults.md, "A restart's start-up")."""
    from hovercraft_autopilot.messages import odom_yaw

    assert_no_contact_and_bag_intact(kill_flight, KILL_DURATION)
    ev = events(kill_flight)
    killed, restarted = ev[("intersaccadic", "kill")], ev[("intersaccadic", "restart")]
    assert killed >= ORIGIN + ISI_KILL * 1e9 and restarted >= ORIGIN + ISI_RESTART * 1e9
    last, first, _first_log = outage(kill_flight, "intersaccadic/cmd", killed, restarted)
    timeout = round(ISI_TIMEOUT * 1e9)
    cmds = [(s, wrench(m)) for s, _, m in kill_flight.series("cmd_wrench")]
    until = dead_until(last, first, restarted)
    dead = [w for s, w in cmds if last + timeout + TICK <= s < until]
    assert dead and all(w[:2] == (0.0, 0.0) for w in dead)
    changes = sorted(((log, m.data) for _, log, m in
                      kill_flight.series_untimed("thrust_arbiter/active")), key=lambda c: c[0])
    active = [d for _, d in changes]
    assert "tz:heading_lock" in active, active
    truth = {s: m for s, _, m in kill_flight.series("ground_truth/odom")}
    setpoints = {s: m.vector.z for s, _, m in kill_flight.series("heading_setpoint")}
    errors = [abs(math.remainder(odom_yaw(truth[s]) - setpoints[s], 2 * math.pi))
              for s, _ in cmds if last + timeout <= s < until and s in setpoints
              and s in truth]
    assert errors and max(errors) < math.radians(2.0), max(errors)
    isi = {s: (log, wrench(m)) for s, log, m in kill_flight.series("intersaccadic/cmd")}

    def idle_near(stamp: int, arrival: int) -> bool:
        """The arbiter idle at some time from two control periods before ``stamp`` to
        three after ``arrival`` (the recorder's receipt)."""
        state = [d for log, d in changes if log <= stamp - 2 * TICK][-1:]
        state += [d for log, d in changes if stamp - 2 * TICK < log <= arrival + 3 * TICK]
        return any(d.startswith("idle") for d in state)

    arrived = sorted((log, s) for s, (log, _) in isi.items() if s >= first)
    live = [(log, s) for log, s in arrived if not idle_near(s, log)]
    assert live, (arrived[:5], changes)
    log = live[0][0]
    # the newest command that had come by then is the one flown (two can arrive together)
    stamp = max(s for a, s in arrived if a <= log)
    flown = min(s for s, w in cmds if s > stamp and w[:2] == isi[stamp][1][:2])
    # not before the arbiter itself received the new process's first command (its log):
    # the recorder may match the new writer before the arbiter does (discovery is per side)
    back = [after for s, after in arbiter_rejoins(kill_flight, "intersaccadic/cmd")
            if s > last][:1]
    bound = max(rejoin_bound(kill_flight, log), stamp + TICK, *(a + 2 * TICK for a in back))
    assert flown <= bound, (flown, stamp, first, back)
    assert_warm_restart(kill_flight, "intersaccadic")


# --- a saccade generator killed after the bend and restarted --------------------------------

SG_DURATION = 12.0
SG_KILL, SG_RESTART = 9.0, 9.5          #: after the bend (docs/faults.md)


@pytest.fixture(scope="module")
def generator_flight(tmp_path_factory) -> Flight:
    tmp = tmp_path_factory.mktemp("generator_restart")
    return fly(tmp, {"nodes": {"saccade_generator": {"kill_at": SG_KILL,
                                                     "restart_at": SG_RESTART}}},
               SG_DURATION)


@pytest.mark.ros
@pytest.mark.slow
def test_a_restarted_saccade_generator_resumes_from_the_held_set_point(
        generator_flight: Flight) -> None:
    """Killed after the bend, the generator is started again with nothing from the graph's
    command (no parameter of the flight's): it takes the set-point the heading lock holds,
    so its first set-point is the last one before the kill (not the start corridor's axis,
    which turned the craft back into the wall before), and the flight ends clear."""
    assert_no_contact_and_bag_intact(generator_flight, SG_DURATION)
    ev = events(generator_flight)
    killed, restarted = ev[("saccade_generator", "kill")], ev[("saccade_generator", "restart")]
    setpoints = sorted((s, m.vector.z) for s, _, m in generator_flight.series("heading_setpoint"))
    before = [z for s, z in setpoints if s <= killed]
    after = [z for s, z in setpoints if s > restarted]
    assert before and after, generator_flight.stdout
    assert abs(before[-1] - math.pi / 2.0) > math.radians(20.0), \
        f"no saccade before the kill: the test shows nothing ({math.degrees(before[-1]):.1f})"
    assert after[0] == before[-1], (before[-1], after[0])
    log = (generator_flight.out / "logs" / "saccade_generator.restart1.log").read_text()
    assert_warm_restart(generator_flight, "saccade_generator")
    assert "resuming from the set-point the heading lock holds: " \
        f"{math.degrees(before[-1]):.1f} deg" in log, log[-2000:]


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
    ({"nodes": {"heading_lock": {"kill_at": 1.0, "restart_at": 2.0, "restart": "hot"}}},
     "nodes.heading_lock.restart: 'hot' is not one of warm, cold"),
    ({"seed": -3, "nodes": {"heading_lock": {"kill_at": 1.0}}}, "seed: -3 is below"),
    ({"nodes": {}}, "no fault: give topics or nodes"),
    ({"topic": {}}, "topic: unknown field"),
    (["eye"], "expected a mapping"),
], ids=["topic", "not-relayable", "rate", "rate-type", "rate-sum", "field", "no-rate",
        "relayed-twice", "window", "node", "time", "no-kill", "restart-first", "duration",
        "clock", "restart-kind", "seed", "empty", "top-field", "not-a-mapping"])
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
        assert topic in SUBSCRIBERS or subs == 0, f"{topic}: subscribed, not relayable"
        if topic in SUBSCRIBERS:
            assert sum(n in KILLABLE for n in SUBSCRIBERS[topic]) == subs, topic
    relay = Relay("compass", ("compass",), FaultParams(drop_rate=0.1))
    plan = FaultPlan(Path("f.yaml"), relays=(relay,), relayed={"compass": "compass"})
    assert plan.remaps("heading_lock") == ["-r", "compass:=faults/compass"]
    assert plan.remaps("thrust_arbiter") == [] and plan.remaps("simulator") == []
    endpoints = plan.endpoints()
    assert endpoints["compass"] == (0, 1) and endpoints["faults/compass"] == (1, 3)
    assert relay.node_name == "fault_relay_compass"


@pytest.mark.ros
def test_a_relay_says_it_is_ready_only_once_its_inputs_have_matched_a_publisher() -> None:
    """The graph starts the clock once every relay has said on ``ready`` that its own
    readers have matched their publishers: a relay whose input has no publisher yet is not
    ready; once one publisher of its two topics appears it is still not; with both, it
    says so, once, under its node name."""
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness
    from std_msgs.msg import String

    from hovercraft_autopilot.conventions import GRAPH_TOPICS
    from hovercraft_autopilot.nodes.qos import QOS_LATCHED
    from hovercraft_autopilot.nodes.readiness import READY
    from hovercraft_sim.bag.schema import full_type, message_class
    from hovercraft_sim.nodes.fault_relay_node import FaultRelayNode, topic_qos

    topic = {t.name: t for t in GRAPH_TOPICS}

    def publisher(name: str) -> None:
        h.publisher(message_class(full_type(topic[name].type)), name, topic_qos(topic[name]))

    with ros_harness() as h:
        ready = h.collect(String, READY, QOS_LATCHED)
        h.add(FaultRelayNode(context=h.context, parameter_overrides=[
            Parameter("topics", value=["imu", "compass"]),
            Parameter("drop_rate", value=0.1)]))
        h.spin_for(0.5)
        assert ready == []
        publisher("imu")
        h.spin_for(0.5)
        assert ready == [], "ready with the compass unmatched"
        publisher("compass")
        assert h.spin_until(lambda: len(ready) > 0)
        h.spin_for(0.3)
        assert [m.data for m in ready] == ["fault_relay"]


@pytest.mark.ros
def test_a_relay_forwards_a_repeated_stamp_by_its_fate_and_counts_it_once() -> None:
    """The simulator's tick 0, published again while it is unanswered: the relay gives the
    repeat its stamp's fate again (passed here: forwarded again) and counts the stamp once;
    a newer stamp is counted as usual."""
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness
    from sensor_msgs.msg import Imu

    from hovercraft_autopilot.conventions import GRAPH_TOPICS
    from hovercraft_autopilot.messages import time_ns
    from hovercraft_sim.nodes.fault_relay_node import FaultRelayNode, topic_qos

    qos = topic_qos({t.name: t for t in GRAPH_TOPICS}["imu"])
    with ros_harness() as h:
        out = h.collect(Imu, "faults/imu", qos)
        relay = FaultRelayNode(context=h.context, parameter_overrides=[
            Parameter("topics", value=["imu"])])            # every rate 0: every fate passes
        h.add(relay)
        pub = h.publisher(Imu, "imu", qos)
        assert h.spin_until(relay.matched)
        h.spin_for(0.3)
        for ns in (ORIGIN, ORIGIN, ORIGIN + TICK):
            m = Imu()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 10**9)
            pub.publish(m)
        assert h.spin_until(lambda: len(out) == 3)
        assert [time_ns(m.header.stamp) for m in out] == [ORIGIN, ORIGIN, ORIGIN + TICK]
        assert relay.counts[PASS] == 2 and sum(relay.counts.values()) == 2, relay.counts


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


def test_a_warm_restart_releases_its_standby_and_a_cold_one_starts_a_process(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    """``restart: warm`` (the default): a standby is started with the graph for the node
    (its socket passed, its log the restart's) and the restart releases it (``g``); ``cold``:
    no standby, the restart starts ``python -m`` under SCHED_FIFO at once; a warm restart
    whose standby has ended falls back to cold and says so."""
    import socket
    from types import SimpleNamespace

    from hovercraft_autopilot.environment import GO, STANDBY_VARIABLE
    from hovercraft_sim.commands.graph import faults as fl
    from hovercraft_sim.commands.graph import processes

    started: list[dict] = []
    made: list[processes.Child] = []

    def fake_start(name, module, params_file, env, log_dir, group=0, rt_priority=0,
                   extra_args=(), log_name=None, spawner=None, fifo_at_once=False,
                   pass_fds=()):
        started.append({"name": name, "standby": STANDBY_VARIABLE in env,
                        "log": log_name, "fifo_at_once": fifo_at_once, "fds": pass_fds})
        path = tmp_path / f"{log_name or name}.log"
        made.append(processes.Child(name, subprocess.Popen(["sleep", "60"]),
                                    open(path, "wb"), path))  # noqa: SIM115
        return made[-1]

    monkeypatch.setattr(processes, "start_node", fake_start)
    doc = {"nodes": {"heading_lock": {"kill_at": 1.0, "restart_at": 1.5},
                     "intersaccadic": {"kill_at": 2.0, "restart_at": 2.5, "restart": "cold"},
                     "saccade_generator": {"kill_at": 3.0, "restart_at": 3.5}}}
    (tmp_path / "f.yaml").write_text(yaml.safe_dump(doc))
    plan = fl.read_faults(tmp_path / "f.yaml")
    standbys = fl.start_standbys(plan, tmp_path / "p.yaml", {}, tmp_path, 0, 10)
    ends: list[socket.socket] = []
    try:
        assert [(s["name"], s["standby"], s["log"], len(s["fds"])) for s in started] == [
            ("heading_lock", True, "heading_lock.restart1", 1),
            ("saccade_generator", True, "saccade_generator.restart1", 1)]
        # the standbys' ends, to read what the graph says
        for s in standbys:
            ours, theirs = socket.socketpair()
            s.sock.close()
            s.sock = ours
            ends.append(theirs)
        started.clear()
        run = SimpleNamespace(rtf=1.0, mode="realtime", rt_priority=10)
        scheduler = fl.scheduler_for(plan, run, SimpleNamespace(), [SimpleNamespace(group=0)],
                                     tmp_path / "p.yaml",
                                     {}, tmp_path, tmp_path, fl.ClockFollower(None),
                                     standbys)
        assert scheduler._restart("heading_lock", 1) is standbys[0].child
        assert ends[0].recv(1) == GO and started == []
        scheduler._restart("intersaccadic", 1)
        assert started[-1] == {"name": "intersaccadic", "standby": False,
                               "log": "intersaccadic.restart1", "fifo_at_once": True,
                               "fds": ()}
        standbys[1].child.process.kill()
        standbys[1].child.process.wait()
        scheduler._restart("saccade_generator", 1)
        assert started[-1]["log"] == "saccade_generator.restart1.cold"
        assert "the standby of saccade_generator had exited with code -9: saccade_generator " \
            "restarted cold" in capsys.readouterr().err
        fl.stop_standbys(standbys)          # the released and the dead: nothing to stop
    finally:
        for c in made:
            c.process.kill()
            c.process.wait()
            c.log.close()
        for end in ends:
            end.close()


@pytest.mark.ros
def test_the_scheduler_reads_the_newest_clock_without_the_monitors_executor() -> None:
    """The flight's time comes from the newest /clock the middleware holds, taken at each
    look, not from the newest the monitor's executor has handed over: the lowered-priority
    monitor's callbacks run seconds behind on a loaded machine, and a kill timed by them
    (recorded at 1.02 s of flight) was carried out at the flight's end."""
    import time
    from types import SimpleNamespace

    from ros_harness import ros_harness

    from hovercraft_autopilot.messages import clock_msg
    from hovercraft_sim.commands.graph import faults as fl

    with ros_harness() as h:
        follower = fl.follow_clock(SimpleNamespace(node=h.probe))
        pub = h.publisher(type(clock_msg(0)), "/clock")
        h.connect(pub)
        assert follower.newest() is None
        sent = time.time()
        for k in range(1, 51):                  # 50 ticks, none handed over by a spin
            pub.publish(clock_msg(ORIGIN + k * TICK))
        end = time.monotonic() + 10.0
        while (newest := follower.newest()) is None or newest[0] < ORIGIN + 50 * TICK:
            assert time.monotonic() < end, newest
            time.sleep(0.01)
        assert newest[0] == ORIGIN + 50 * TICK and newest[1] >= sent - 1.0
        h.spin_for(0.1)                         # the executor finds nothing older to hand over
        assert follower.newest()[0] == ORIGIN + 50 * TICK


def test_a_late_kill_delays_its_restart_and_the_flight_time_runs_ahead_by_little(
        tmp_path: Path) -> None:
    """A kill due at 1.0 s carried out at 1.4 s of flight (the scheduler's process held off
    the cores) keeps the node dead for the file's 1.0 s: restarted at 2.4 s, not at its
    due 2.0 s.  And the seconds of flight run at most MAX_AHEAD beyond the newest /clock
    received, however long ago: a simulator held off the cores does not keep the wall
    clock's pace (a kill due at 3.5 s was carried out at about 1.9 s of flight)."""
    import time
    from types import SimpleNamespace

    from hovercraft_sim.commands.graph import faults as fl
    from hovercraft_sim.commands.graph.processes import Child

    path = tmp_path / "hl.log"
    log = open(path, "wb")  # noqa: SIM115 - closed by the scheduler
    children = [Child("heading_lock", subprocess.Popen(["sleep", "60"]), log, path)]
    plan = fl.FaultPlan(Path("f.yaml"), nodes=(fl.NodeFault("heading_lock", 1.0, 2.0),))
    clock: list[float | None] = [0.5]
    restarted: list[float | None] = []

    def restart(name: str, n: int) -> Child:
        restarted.append(clock[0])
        return children[0]

    scheduler = fl.FaultScheduler(plan, children, lambda: clock[0], restart)
    try:
        for now in (0.5, 1.4, 2.0, 2.39):
            clock[0] = now
            scheduler.poll()
        assert [e["action"] for e in scheduler.events] == ["kill"] and restarted == []
        clock[0] = 2.4
        scheduler.poll()
        assert restarted == [2.4]
    finally:
        children[0].process.kill()
        children[0].process.wait()
    run = SimpleNamespace(rtf=1.0, mode="realtime", rt_priority=0)
    monitor = SimpleNamespace(poses=SimpleNamespace(last_stamp=lambda: None))
    received = fl.ClockFollower(None)
    received._newest = (3_000_000_000, time.time() - 5.0)   # 3.0 s, received 5 s ago
    timed = fl.scheduler_for(plan, run, monitor, [SimpleNamespace(group=0)],
                             tmp_path / "p.yaml", {}, tmp_path, tmp_path, received)
    assert timed._flight_time() == pytest.approx(3.0 + fl.MAX_AHEAD)
