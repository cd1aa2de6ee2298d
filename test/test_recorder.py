"""The ``recorder`` node: graph runs recorded completely (read back with ``rosbags``), closed
on SIGINT/SIGTERM, recoverable after SIGKILL, and bad output directories.

Each test runs the recorder as its own OS process on a ROS domain id of its own, next to
``hovercraft graph`` or next to a publisher in this process that counts what it publishes.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy
import yaml
from mcap.exceptions import McapError
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from hovercraft_autopilot.messages import clock_msg, imu_msg, time_ns
from hovercraft_sim.bag import BagError, BagReader, QosSpec
from hovercraft_sim.commands import cli
from hovercraft_sim.commands.graph import reserve_domain, ros_environment
from hovercraft_sim.data.recording import TF_BAG_TOPICS, TOPICS, write_flight_bag
from hovercraft_sim.data.replay import replay_from_files
from hovercraft_sim.nodes.recorder_node import (
    LogClock,
    compatible,
    graph_topics,
    matched_qos,
    select_topics,
)
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import StartPose, load_world

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
NS = "/hovercraft"
TICK = 10_000_000
S = 1_000_000_000
START = "0.5,0.35,45"


# --- plain helpers -------------------------------------------------------------------------

def test_matched_qos_follows_the_publishers_like_rosbag2() -> None:
    assert matched_qos([("reliable", "transient_local")]) == QosSpec(
        durability="transient_local", depth=0)
    assert matched_qos([("reliable", "transient_local"), ("reliable", "volatile")]) == \
        QosSpec(depth=0)
    assert matched_qos([("best_effort", "volatile"), ("reliable", "volatile")]) == \
        QosSpec(reliability="best_effort", depth=0)
    assert matched_qos([], fallback=QosSpec(depth=1)) == QosSpec(depth=1)
    assert not compatible(QosSpec(), [("best_effort", "volatile")])
    assert not compatible(QosSpec(durability="transient_local"), [("reliable", "volatile")])
    assert compatible(QosSpec(reliability="best_effort"), [("reliable", "transient_local")])


def test_select_topics_names_regex_exclude() -> None:
    available = [("/a", ["std_msgs/msg/String"]), ("/b/x", ["std_msgs/msg/Bool"]),
                 ("/rosout", ["rcl_interfaces/msg/Log"]),
                 ("/two", ["std_msgs/msg/Bool", "std_msgs/msg/String"])]
    chosen, skipped = select_topics(available, [], "", r"^/rosout$")
    assert chosen == {"/a": "std_msgs/msg/String", "/b/x": "std_msgs/msg/Bool"}
    assert skipped == {"/two": "2 types (std_msgs/msg/Bool, std_msgs/msg/String)"}
    assert select_topics(available, ["/rosout"], "", r"^/rosout$")[0] == {
        "/rosout": "rcl_interfaces/msg/Log"}
    assert select_topics(available, ["/a"], "^/b/", "")[0] == {
        "/a": "std_msgs/msg/String", "/b/x": "std_msgs/msg/Bool"}


def test_log_clock_waits_for_the_clock_and_never_goes_back() -> None:
    clock = LogClock()
    assert clock.stamp(0) is None
    assert [clock.stamp(t) for t in (5, 7, 6, 9)] == [5, 7, 7, 9]


def test_graph_topics_cover_the_whole_graph() -> None:
    topics = graph_topics(NS)
    assert len(topics) == len(TOPICS) == 25
    assert topics[f"{NS}/battery"][0] == "sensor_msgs/msg/BatteryState"
    assert topics[f"{NS}/heading_lock/heading"][0] == "geometry_msgs/msg/Vector3Stamped"
    assert topics["/clock"][0] == "rosgraph_msgs/msg/Clock"
    assert topics[f"{NS}/walls"][1].durability == "transient_local"
    assert f"{NS}/eye/left_15" in topics


# --- processes -----------------------------------------------------------------------------

def recorder_command(output: Path, *params: str) -> list[str]:
    args = [sys.executable, "-m", "hovercraft_sim.nodes.recorder_node", "--ros-args",
            "-r", f"__ns:={NS}", "-p", f"output:={output}"]
    for p in params:
        args += ["-p", p]
    return args


@contextlib.contextmanager
def recorder(domain: int, output: Path, log: Path, *params: str) -> Iterator[subprocess.Popen]:
    """The recorder in its own process; killed if the test leaves it running."""
    env = ros_environment(domain, log.parent)
    with open(log, "wb") as stream:
        proc = subprocess.Popen(recorder_command(output, *params), env=env, stdout=stream,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        try:
            yield proc
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def wait_started(proc: subprocess.Popen, log: Path, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while b"recording to" not in log.read_bytes():
        assert proc.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "the recorder did not start"
        time.sleep(0.05)


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
    proc.send_signal(sig)
    return proc.wait(timeout)


def graph(domain: int, mode: str, duration: float, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", "s_turn", "--start",
         START,
         "--mode", mode, "--duration", str(duration), "--domain-id", str(domain), *extra],
        capture_output=True, text=True, timeout=300)


def read_back(bag: Path) -> dict[str, list]:
    """Every message through rosbags, decoded; checks counts and non-decreasing log times
    against metadata.yaml and BagReader.  Returns {topic: [rclpy message, ...]}."""
    counts: dict[str, int] = {}
    times: list[int] = []
    with AnyReader([bag]) as reader:
        for connection, timestamp, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            times.append(timestamp)
    assert times == sorted(times) and times[0] >= 1
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["ros_distro"] == "jazzy"
    assert counts == {t["topic_metadata"]["name"]: t["message_count"]
                      for t in info["topics_with_message_count"]}
    assert sum(counts.values()) == info["message_count"]
    bag_reader = BagReader(bag)
    assert counts == {t: i.count for t, i in bag_reader.topics.items()}
    out: dict[str, list] = {}
    for topic, _log, msg in bag_reader.messages():
        out.setdefault(topic, []).append(msg)
    return out


def batch_messages(tmp_path: Path, duration: float) -> dict[str, list]:
    """What the graph publishes in lockstep, from the batch runner (the same flight)."""
    world = load_world("s_turn")
    result = fly(world, StartPose(0.5, 0.35, math.radians(45.0), world.corridor_axis),
                 duration=duration)
    bag = write_flight_bag(result, world, tmp_path / "batch")
    out: dict[str, list] = {}
    for topic, _log, msg in BagReader(bag).messages():
        out.setdefault(topic, []).append(msg)
    return out


def contiguous(stamps: list[int]) -> bool:
    return stamps == list(range(stamps[0], stamps[0] + TICK * len(stamps), TICK))


# --- graph runs ----------------------------------------------------------------------------

@contextlib.contextmanager
def probe(domain: int) -> Iterator[tuple[dict[str, list[bytes]], object]]:
    """Raw subscriptions to every graph topic in this process: the other side's count.
    Yields ({topic: [cdr, ...]}, spin(seconds))."""
    from rclpy.experimental import EventsExecutor

    from hovercraft_sim.bag.schema import message_class as _message_class
    from hovercraft_sim.nodes.recorder_node import graph_topics

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=domain)
    node = rclpy.create_node("probe", context=context)
    executor = EventsExecutor(context=context)
    got: dict[str, list[bytes]] = {}
    for topic, (msg_type, qos) in graph_topics(NS).items():
        got[topic] = []
        profile = QoSProfile(depth=100_000, durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if qos.durability == "transient_local"
            else DurabilityPolicy.VOLATILE))
        node.create_subscription(_message_class(msg_type), topic, got[topic].append, profile,
                                 raw=True)
    executor.add_node(node)

    def spin(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)

    try:
        yield got, spin
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


def recorded_graph_run(tmp_path: Path, mode: str, duration: float
                       ) -> tuple[Path, dict[str, list[bytes]], str]:
    """The recorder and a probe, then ``hovercraft graph`` (its own recording off); returns
    (bag, what the probe received, the recorder's output)."""
    bag, log = tmp_path / "bag", tmp_path / "recorder.log"
    # The simulator starts once each of its topics has one subscriber; the recorder and the
    # probe, discovered by its new process at the same time as the autopilot, can be matched
    # a second or more later on a loaded machine.  Give discovery 3 s before tick 0.
    params = tmp_path / "start_delay.yaml"
    params.write_text("simulator:\n  ros__parameters:\n    start_delay: 3.0\n")
    with reserve_domain(None) as domain, probe(domain) as (got, spin), \
            recorder(domain, bag, log, "use_sim_time:=true", "graph_topics:=true") as proc:
        wait_started(proc, log)
        run = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", "s_turn", "--start",
             START,
             "--mode", mode, "--duration", str(duration), "--domain-id", str(domain),
             "--no-record", "--params", str(params),
             # This recorder is an outside process at normal priority: with the graph's
             # nodes under SCHED_FIFO it would compete with the whole loaded machine (an
             # outside recorder beside a realtime graph belongs under `chrt -f 9`).
             "--rt-priority", "0"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 240
        while run.poll() is None and time.monotonic() < deadline:
            spin(0.1)
        spin(0.5)
        stdout, stderr = run.communicate(timeout=60)
        assert "outcome:" in stdout, stderr
        assert stop(proc) == 0, log.read_text()
    return bag, got, log.read_text()


def is_subsequence(part: list[bytes], whole: list[bytes]) -> bool:
    it = iter(whole)
    return all(any(item == other for other in it) for item in part)


def check_both_sides(bag: Path, got: dict[str, list[bytes]]) -> dict[str, list]:
    """The bag holds every message the probe received, in order, byte for byte (the probe
    may miss the first ticks when the simulator starts before it is matched); and the
    simulator's topics hold every tick from tick 0 on (the eye at each refresh tick)."""
    recorded = read_back(bag)
    raw: dict[str, list[bytes]] = {}
    for topic, _log, _pub, data in BagReader(bag).raw_messages():
        raw.setdefault(topic, []).append(data)
    # /tf and /tf_static: the transforms as tf2 has them, written by the recorder itself;
    # /diagnostics: discovered (not a topic of the graph's own)
    assert set(raw) - {"/diagnostics"} == {t for t, v in got.items() if v} | {"/tf",
                                                                               "/tf_static"}
    for topic, data in raw.items():
        if topic not in ("/tf", "/tf_static", "/diagnostics"):
            assert len(got[topic]) <= len(data) and is_subsequence(got[topic], data), topic
    poses = [(m.transform.translation.x, m.transform.rotation.z)
             for m in recorded[f"{NS}/ground_truth/transform"]]
    assert [(m.transforms[0].transform.translation.x, m.transforms[0].transform.rotation.z)
             for m in recorded["/tf"]] == poses
    assert len(recorded["/tf_static"][-1].transforms) == 8
    ticks = sorted({time_ns(m.header.stamp) for m in recorded[f"{NS}/imu"]})
    assert ticks[0] == S and contiguous(ticks)
    for topic in ("compass", "ground_truth/odom"):
        stamps = sorted({time_ns(m.header.stamp) for m in recorded[f"{NS}/{topic}"]})
        assert stamps[:len(ticks)] == ticks, topic
    refresh = [s for s in ticks
               if s == S or ((s - S) // TICK * 12) // 100 != ((s - S) // TICK * 12 - 12) // 100]
    for name in ("left_15", "right_15", "left_30", "right_30", "left_45", "right_45",
                 "left_90", "right_90"):
        stamps = sorted({time_ns(m.header.stamp) for m in recorded[f"{NS}/eye/{name}"]})
        assert stamps == refresh, name
    return recorded


@pytest.mark.ros
@pytest.mark.slow
def test_lockstep_graph_run_is_recorded_completely(tmp_path: Path) -> None:
    """At the graph's fastest (lockstep) rate, every message published is in the bag."""
    bag, got, log = recorded_graph_run(tmp_path, "lockstep", 5.0)
    recorded = check_both_sides(bag, got)
    # every topic but the battery's, which an ideal battery does not publish, and the fused
    # heading's, which a heading lock without fused_heading does not publish
    assert f"{NS}/battery" not in recorded and f"{NS}/heading_lock/heading" not in recorded
    assert len(recorded) - ("/diagnostics" in recorded) == \
        len(TOPICS) - 2 + len(TF_BAG_TOPICS)
    assert "recorder: recorded" in log and "lost" not in log
    # The bag replays through the autopilot: every recorded command has its tick.  (Equal
    # values need the graph to have kept the visibility rules, which a node that falls
    # behind under load does not: replay-autopilot is how such a run is found.)
    report = replay_from_files(bag)
    reader = BagReader(bag)
    for diff in report.topics:
        assert diff.note == "" and diff.recorded_only == diff.replayed_only == 0, diff
        assert diff.compared + diff.outside == reader.topics[diff.topic].count, diff


@pytest.mark.ros
@pytest.mark.slow
def test_realtime_graph_run_is_recorded_completely(tmp_path: Path) -> None:
    bag, got, log = recorded_graph_run(tmp_path, "realtime", 3.0)
    recorded = check_both_sides(bag, got)
    imu = sorted({time_ns(m.header.stamp) for m in recorded[f"{NS}/imu"]})
    assert len(imu) >= 250
    odom = sorted({time_ns(m.header.stamp) for m in recorded[f"{NS}/ground_truth/odom"]})
    assert odom == [*imu, imu[-1] + TICK]            # and the final ground truth
    assert len(recorded[f"{NS}/walls"]) == len(recorded[f"{NS}/sim/outcome"]) == 1
    info = BagReader(bag).topics
    assert info[f"{NS}/walls"].qos.durability == "transient_local"
    assert info[f"{NS}/imu"].qos == QosSpec(depth=0)
    assert "lost" not in log


@pytest.mark.ros
@pytest.mark.slow
def test_full_disk_stops_the_recording_not_the_flight(tmp_path: Path) -> None:
    from test_bag_tools import tmpfs

    log = tmp_path / "recorder.log"
    with tmpfs(tmp_path / "full", "64k") as full, reserve_domain(None) as domain, \
            recorder(domain, full / "bag", log, "use_sim_time:=true",
                     "graph_topics:=true") as proc:
        wait_started(proc, log)
        run = graph(domain, "lockstep", 4.0, "--no-record")
        # The disk fills while recording (a chunk is written) or at the latest when the
        # bag is closed; either way the recorder ends with the error.
        code = proc.wait(5) if proc.poll() is not None else stop(proc)
        text = log.read_text()
    assert "outcome: " in run.stdout and run.returncode in (0, 1), run.stderr
    assert code == 1, text
    errors = [ln for ln in text.splitlines() if ln.startswith("recorder: error: ")]
    assert len(errors) == 1, text
    assert re.match(rf"recorder: error: cannot (write|finish|close) bag file "
                    rf"{re.escape(str(full / 'bag' / 'bag_0.mcap'))}: .*No space left on device",
                    errors[0]), text
    assert "Traceback" not in text


# --- signals -------------------------------------------------------------------------------

@contextlib.contextmanager
def publisher_node(domain: int) -> Iterator[rclpy.node.Node]:
    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=domain)
    node = rclpy.create_node("test_publisher", namespace=NS, context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def wait_matched(publishers: list, counts: list[int], timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not all(p.get_subscription_count() >= n for p, n in zip(publishers, counts,
                                                                   strict=True)):
        assert time.monotonic() < deadline, "the recorder did not subscribe"
        time.sleep(0.05)


def publish_ticks(clock_pub, imu_pub, first: int, last: int, rate: float) -> None:
    """Ticks ``first``..``last - 1``: /clock then imu, ``rate`` ticks per wall second.

    The first tick is waited for until every subscriber has acknowledged it: a publisher
    sees its subscriber before the subscriber has matched it (on a loaded machine, a second
    or more before), and what it sends meanwhile beyond its keep-last history is lost to
    the subscriber; once the first tick is acknowledged, both sides have matched."""
    t0 = time.monotonic()
    for k in range(first, last):
        while time.monotonic() < t0 + (k - first) / rate:
            time.sleep(0.0005)
        ns = S + k * TICK
        clock_pub.publish(clock_msg(ns))
        imu_pub.publish(imu_msg(ns, 0.001 * k))
        if k == first:
            for pub in (clock_pub, imu_pub):
                assert pub.wait_for_all_acked(Duration(seconds=30)), \
                    f"the recorder did not acknowledge {pub.topic_name}"
            t0 = time.monotonic() - 1 / rate


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_closes_the_bag_with_every_message_published(tmp_path: Path, sig: int) -> None:
    """Discovered topics (no list given), counted on both sides; the latched one keeps its
    QoS; the bag is closed (summary, metadata.yaml)."""
    bag, log = tmp_path / "bag", tmp_path / "recorder.log"
    n_ticks = 1500
    with reserve_domain(None) as domain, publisher_node(domain) as node, \
            recorder(domain, bag, log, "use_sim_time:=true") as proc:
        latched = node.create_publisher(String, "state", QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        latched.publish(String(data="before the recorder subscribed"))
        clock_pub = node.create_publisher(Clock, "/clock", 10)
        imu_pub = node.create_publisher(Imu, "imu", 10)
        wait_started(proc, log)
        # /clock: the recorder's own subscription and its time source's.
        wait_matched([latched, clock_pub, imu_pub], [1, 2, 1])
        publish_ticks(clock_pub, imu_pub, 0, n_ticks, rate=1500.0)   # 3000 messages/s
        latched.publish(String(data="after"))
        time.sleep(0.5)
        assert stop(proc, sig) == 0, log.read_text()
    recorded = read_back(bag)
    assert [m.data for m in recorded[f"{NS}/state"]] == ["before the recorder subscribed",
                                                          "after"]
    assert len(recorded[f"{NS}/imu"]) == len(recorded["/clock"]) == n_ticks
    assert [time_ns(m.header.stamp) for m in recorded[f"{NS}/imu"]] == \
        [S + k * TICK for k in range(n_ticks)]
    reader = BagReader(bag)
    assert reader.topics[f"{NS}/state"].qos.durability == "transient_local"
    assert set(reader.topics) == {f"{NS}/state", f"{NS}/imu", "/clock"}   # no /rosout
    # Log times are the recorder's simulated clock: from the first /clock on.
    assert reader.start_ns >= S and reader.end_ns <= S + n_ticks * TICK


@pytest.mark.ros
@pytest.mark.slow
def test_a_best_effort_publisher_joining_a_recorded_topic_is_recorded_too(
        tmp_path: Path) -> None:
    """A recorded topic whose second publisher is best effort: the recorder's reliable
    reader cannot match it, so its discovery (which reads the publishers' QoS only where
    the graph shows one it has not matched) subscribes again, best effort, and records
    that publisher's messages as well."""
    bag, log = tmp_path / "bag", tmp_path / "recorder.log"
    with reserve_domain(None) as domain, publisher_node(domain) as node, \
            recorder(domain, bag, log) as proc:
        reliable = node.create_publisher(String, "state", 10)
        wait_started(proc, log)
        wait_matched([reliable], [1])
        reliable.publish(String(data="reliable"))
        best_effort = node.create_publisher(String, "state", QoSProfile(
            depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        wait_matched([best_effort], [1])
        deadline = time.monotonic() + 30.0
        while "publisher QoS changed" not in log.read_text():
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        wait_matched([reliable, best_effort], [1, 1])
        time.sleep(0.5)                 # the new reader's matches on the writers' side too
        best_effort.publish(String(data="best effort"))
        time.sleep(0.5)
        assert stop(proc) == 0, log.read_text()
    recorded = read_back(bag)
    assert [m.data for m in recorded[f"{NS}/state"]][-1] == "best effort", recorded
    assert "subscribing again as best_effort/volatile" in log.read_text()


def complete_chunk_messages(path: Path) -> int:
    """Messages in the complete chunks of a cut .mcap, read with mcap's stream reader."""
    total = 0
    with open(path, "rb") as stream:
        records = StreamReader(stream, emit_chunks=True).records
        while True:
            try:
                record = next(records)
            except (StopIteration, McapError, ValueError):
                return total
            if isinstance(record, Chunk):
                total += sum(isinstance(r, Message) for r in breakup_chunk(record))


@pytest.mark.ros
@pytest.mark.slow
def test_sigkill_then_repair_recovers_every_complete_chunk(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]
                                                           ) -> None:
    bag, log = tmp_path / "killed", tmp_path / "recorder.log"
    kill_at = 450                           # 4.5 s of simulated time
    with reserve_domain(None) as domain, publisher_node(domain) as node, \
            recorder(domain, bag, log, "use_sim_time:=true",
                     "topics:=[/clock,imu]") as proc:
        clock_pub = node.create_publisher(Clock, "/clock", 10)
        imu_pub = node.create_publisher(Imu, "imu", 10)
        wait_started(proc, log)
        wait_matched([clock_pub, imu_pub], [2, 1])
        publish_ticks(clock_pub, imu_pub, 0, kill_at, rate=300.0)
        time.sleep(0.2)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(10) == -signal.SIGKILL
    mcap_file = bag / "killed_0.mcap"
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(BagError, match="truncated: no summary"):
        BagReader(bag)
    in_chunks = complete_chunk_messages(mcap_file)
    assert cli.main(["bag", "repair", str(bag)]) == 0
    assert "recovered" in capsys.readouterr().out
    recovered = read_back(bag)
    assert sum(len(v) for v in recovered.values()) == in_chunks
    imu = [time_ns(m.header.stamp) for m in recovered[f"{NS}/imu"]]
    assert imu[0] == S and contiguous(imu)              # a gap-free prefix
    lost = kill_at - len(imu)
    assert 0 <= lost <= 100 + 30, f"{lost} ticks lost: more than ~1 s of simulated data"
    assert (bag / "killed_0.mcap.truncated").is_file()


# --- bad output directories ----------------------------------------------------------------

def run_recorder(output: Path, log_dir: Path) -> subprocess.CompletedProcess:
    with reserve_domain(None) as domain:
        return subprocess.run(recorder_command(output), env=ros_environment(domain, log_dir),
                              capture_output=True, text=True, timeout=60)


@pytest.mark.ros
def test_unwritable_output_fails_at_start_naming_the_path(tmp_path: Path) -> None:
    from test_bag_tools import tmpfs

    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    not_empty = tmp_path / "not_empty"
    not_empty.mkdir()
    (not_empty / "notes.txt").write_text("x")
    cases = {a_file: f"bag directory {a_file} exists and is not a directory",
             not_empty: f"bag directory {not_empty} is not empty (notes.txt)"}
    with tmpfs(tmp_path / "ro", "64k", read_only=True) as ro:
        cases[ro / "bag"] = f"cannot create bag directory {ro / 'bag'}: [Errno 30] Read-only"
        for output, message in cases.items():
            proc = run_recorder(output, tmp_path)
            assert proc.returncode == 1, proc.stderr
            errors = [ln for ln in proc.stderr.splitlines() if "error" in ln]
            assert errors == [ln for ln in errors if ln.startswith("recorder: error: ")]
            assert len(errors) == 1 and message in errors[0], proc.stderr
            assert "Traceback" not in proc.stderr
