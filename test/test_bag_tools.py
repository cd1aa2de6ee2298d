"""``hovercraft bag`` tools on batch bags: round trips read by ``rosbags``, replay-autopilot,
info, plot, export, repair, the player's timing (fake clock, then over ROS) and bad input.

The batch bags come from ``hovercraft run`` (S-turn start, 5 s); the ROS tests play a bag
from a subprocess into subscribers of this process on a domain id of their own.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from mcap.writer import Writer
from rosbags.highlevel import AnyReader
from std_msgs.msg import String

from hovercraft_sim.bag import BagError, BagReader, BagWriter, QosSpec, repair
from hovercraft_sim.commands import cli
from hovercraft_sim.commands.bag_cli import csv_name, export_csv
from hovercraft_sim.data.config import load_params
from hovercraft_sim.data.player import Player, PlayOptions, parse_remaps
from hovercraft_sim.data.replay import replay_autopilot, replay_from_files

NS = "/hovercraft"
START = "0.5,0.35,45"
ROOT = Path(__file__).resolve().parents[1]


def run_batch(out: Path, *extra: str) -> Path:
    """``hovercraft run`` of the S-turn start for 5 s; returns the bag directory."""
    code = cli.main(["run", "--world", "s_turn", "--start", START, "--duration", "5",
                     "--out", str(out), "--quiet", *extra])
    assert code in (0, 1)
    (bag,) = [p for p in out.iterdir() if p.is_dir()]
    return bag


@pytest.fixture(scope="module")
def batch_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_batch(tmp_path_factory.mktemp("batch"))


@pytest.fixture(scope="module")
def setpoint_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A parameter file with another forward optic-flow set-point (2.0 rad/s, not 130 deg/s)."""
    path = tmp_path_factory.mktemp("params") / "setpoint.yaml"
    path.write_text("intersaccadic:\n  ros__parameters:\n    omega_set_fwd: 2.0\n")
    return path


@pytest.fixture(scope="module")
def other_setpoint_bag(tmp_path_factory: pytest.TempPathFactory, setpoint_file: Path) -> Path:
    return run_batch(tmp_path_factory.mktemp("other"), "--params", str(setpoint_file))


def rosbags_read(path: Path) -> list[tuple[str, int, object]]:
    """Every message of a bag through the independent rosbags reader, decoded."""
    out = []
    with AnyReader([path]) as reader:
        for connection, timestamp, raw in reader.messages():
            out.append((connection.topic, timestamp,
                        reader.deserialize(raw, connection.msgtype)))
    return out


# --- round trip ----------------------------------------------------------------------------

def test_batch_bag_reads_back_with_rosbags(batch_bag: Path) -> None:
    messages = rosbags_read(batch_bag)
    info = yaml.safe_load((batch_bag / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]
    counts: dict[str, int] = {}
    for topic, _t, _msg in messages:
        counts[topic] = counts.get(topic, 0) + 1
    assert counts == {t["topic_metadata"]["name"]: t["message_count"]
                      for t in info["topics_with_message_count"]}
    assert counts == {t: i.count for t, i in BagReader(batch_bag).topics.items()}
    assert len(messages) == info["message_count"]
    times = [t for _, t, _ in messages]
    assert times == sorted(times)
    # The batch runner logs every message at its stamp: 100 Hz sensors, 12 Hz eye.
    ticks = counts[f"{NS}/imu"]
    assert counts[f"{NS}/compass"] == counts[f"{NS}/cmd_wrench"] == ticks
    assert all(counts[f"{NS}/eye/{n}"] == counts[f"{NS}/intersaccadic/cmd"]
               for n in ("left_15", "right_90"))
    assert counts[f"{NS}/walls"] == counts[f"{NS}/sim/outcome"] == 1


# --- replay-autopilot ----------------------------------------------------------------------

def test_replay_of_a_batch_bag_is_bit_for_bit(batch_bag: Path) -> None:
    report = replay_from_files(batch_bag)
    reader = BagReader(batch_bag)
    assert not report.diverged()
    assert report.ticks == reader.topics[f"{NS}/imu"].count
    assert report.of_sets == reader.topics[f"{NS}/eye/left_15"].count
    assert report.of_unaligned == 0 and report.dropped == {}
    for diff in report.topics:
        assert diff.note == ""
        assert diff.max_abs_diff == 0.0, diff          # exactly, not within a tolerance
        assert diff.compared == reader.topics[diff.topic].count, diff
        assert diff.recorded_only == diff.replayed_only == 0


def test_replay_cli_reports_zero_difference(batch_bag: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bag", "replay-autopilot", str(batch_bag), "--tolerance", "0"]) == 0
    out = capsys.readouterr().out
    assert "same behaviour: every difference <= 0" in out
    assert cli.main(["bag", "replay-autopilot", str(batch_bag), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["diverged"] is False
    assert {t["topic"]: t["max_abs_diff"] for t in doc["topics"]} == {
        f"{NS}/{t}": 0.0 for t in ("heading_setpoint", "saccade/active", "heading_lock/cmd",
                                   "intersaccadic/cmd", "cmd_wrench", "lift_fan")}


def test_replay_takes_the_eye_rate_from_the_parameter_file(tmp_path: Path) -> None:
    # An eye refreshing at 4 Hz: the arbiter's intersaccadic timeout is 2.5 periods of it
    # (0.625 s; 0.208 s at 12 Hz, shorter than the 0.25 s between two sets), and the
    # regulators' first step one period, so the replay must use the file's rate.
    params = tmp_path / "eye4.yaml"
    params.write_text("simulator:\n  ros__parameters:\n    eye:\n      refresh_rate: 4.0\n")
    bag = run_batch(tmp_path / "out", "--params", str(params))
    assert BagReader(bag).topics[f"{NS}/eye/left_15"].count == 20      # 5 s at 4 Hz
    report = replay_from_files(bag, params)
    assert not report.diverged()
    assert all(d.max_abs_diff == 0.0 and d.note == "" for d in report.topics), report.topics
    # the same bag replayed with the default eye's 12 Hz period differs: the check can fail
    wrong = replay_autopilot(bag, load_params(params)[1], tolerance=0.0)
    assert wrong.diverged()


def test_replay_reports_the_divergence_of_another_setpoint(
        other_setpoint_bag: Path, setpoint_file: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    report = replay_from_files(other_setpoint_bag)      # today's defaults: 130 deg/s
    assert report.diverged()
    by_topic = {d.topic: d for d in report.topics}
    isi = by_topic[f"{NS}/intersaccadic/cmd"]
    cmd = by_topic[f"{NS}/cmd_wrench"]
    assert isi.max_abs_diff > 0.1 and isi.first_divergence_ns is not None
    assert isi.first_divergence_field == "wrench.force.x"
    # The arbiter uses an intersaccadic command from the next tick on.
    assert cmd.first_divergence_ns == isi.first_divergence_ns + 10_000_000
    assert report.first_divergence() == (isi.first_divergence_ns, isi.topic, "wrench.force.x")
    # Before the first divergence everything was equal; the heading lock never differs
    # until the trajectory does.
    assert by_topic[f"{NS}/heading_setpoint"].first_divergence_ns is None or \
        by_topic[f"{NS}/heading_setpoint"].first_divergence_ns > isi.first_divergence_ns

    assert cli.main(["bag", "replay-autopilot", str(other_setpoint_bag)]) == 1
    out = capsys.readouterr().out
    t = (isi.first_divergence_ns - report.start_ns) / 1e9
    assert f"DIVERGED: first at t = {t:.3f} s" in out
    assert f"{NS}/intersaccadic/cmd wrench.force.x" in out
    # With the parameters it was flown with, the same bag replays exactly.
    assert cli.main(["bag", "replay-autopilot", str(other_setpoint_bag), "--params",
                     str(setpoint_file), "--tolerance", "0"]) == 0


def test_replay_with_another_initial_heading_diverges_at_once(batch_bag: Path) -> None:
    report = replay_autopilot(batch_bag, initial_setpoint=math.radians(80.0))
    first = report.first_divergence()
    assert first is not None
    assert first[0] == report.start_ns
    assert first[1] in (f"{NS}/heading_setpoint", f"{NS}/heading_lock/cmd")


def test_replay_tolerance_accepts_small_differences(batch_bag: Path) -> None:
    report = replay_autopilot(batch_bag, initial_setpoint=math.radians(90.0) + 1e-12,
                              tolerance=1e-6)
    assert not report.diverged()
    assert replay_autopilot(batch_bag, initial_setpoint=math.radians(90.0) + 1e-12,
                            tolerance=0.0).diverged()


# --- info, plot, export, repair ------------------------------------------------------------

def test_info_lists_topics_counts_rates_duration_and_size(
        batch_bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bag", "info", str(batch_bag)]) == 0
    out = capsys.readouterr().out
    reader = BagReader(batch_bag)
    assert f"Duration:          {reader.duration_ns / 1e9:.9f}s" in out
    assert f"Messages:          {reader.message_count}" in out
    for topic, info in reader.topics.items():
        line = next(ln for ln in out.splitlines() if f"Topic: {topic} " in ln)
        assert f"Type: {info.msg_type}" in line and f"Count: {info.count:7d}" in line
    imu_line = next(ln for ln in out.splitlines() if f"Topic: {NS}/imu " in ln)
    assert "Rate:   100.00 Hz" in imu_line
    assert cli.main(["bag", "info", str(batch_bag), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["size"] == sum(f.stat().st_size for f in batch_bag.glob("*.mcap"))
    rates = {t["name"]: t["rate"] for t in doc["topics"]}
    assert rates[f"{NS}/eye/left_15"] == pytest.approx(12.0, abs=0.05)
    assert rates[f"{NS}/walls"] is None


def test_plot_writes_the_figure(batch_bag: Path, tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fig" / "flight.png"
    assert cli.main(["bag", "plot", str(batch_bag), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"plot: {out}" in capsys.readouterr().out


def test_export_writes_one_csv_per_topic_with_exact_values(batch_bag: Path,
                                                           tmp_path: Path) -> None:
    files = export_csv(batch_bag, tmp_path / "csv")
    reader = BagReader(batch_bag)
    assert sorted(f.name for f in files) == sorted(csv_name(t) for t in reader.topics)
    with open(tmp_path / "csv" / "hovercraft.imu.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    imu = [m for _, _, m in reader.messages([f"{NS}/imu"])]
    assert len(rows) == len(imu)
    assert [float(r["angular_velocity.z"]) for r in rows] == [m.angular_velocity.z for m in imu]
    assert [int(r["header.stamp.nanosec"]) for r in rows] == [m.header.stamp.nanosec
                                                             for m in imu]
    assert rows[0]["orientation_covariance.0"] == "-1.0"       # fixed arrays: one column each
    with open(tmp_path / "csv" / "hovercraft.walls.csv", newline="") as stream:
        (walls,) = list(csv.DictReader(stream))
    markers = json.loads(walls["markers"])                      # sequences: one JSON cell
    (msg,) = [m for _, _, m in reader.messages([f"{NS}/walls"])]
    assert len(markers) == len(msg.markers)
    assert markers[0]["points"][1] == {"x": msg.markers[0].points[1].x,
                                       "y": msg.markers[0].points[1].y, "z": 0.0}


def cut_copy(bag: Path, target: Path, fraction: float) -> Path:
    """A copy of ``bag`` as a killed writer leaves it (cut .mcap, no metadata.yaml)."""
    shutil.copytree(bag, target)
    (target / "metadata.yaml").unlink()
    (mcap,) = target.glob("*.mcap")
    with open(mcap, "r+b") as stream:
        stream.truncate(int(mcap.stat().st_size * fraction))
    return mcap


def test_repair_cli_recovers_a_cut_bag(batch_bag: Path, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    cut = cut_copy(batch_bag, tmp_path / "cut", 0.6)
    assert cli.main(["bag", "info", str(tmp_path / "cut")]) == 2
    err = capsys.readouterr().err
    assert f"hovercraft bag: error: {cut}: truncated: no summary" in err
    assert cli.main(["bag", "repair", str(tmp_path / "cut")]) == 0
    out = capsys.readouterr().out
    reader = BagReader(tmp_path / "cut")
    assert f"recovered {reader.message_count} messages" in out
    assert 0 < reader.message_count < BagReader(batch_bag).message_count
    assert (tmp_path / "cut" / "metadata.yaml").is_file()
    assert len(rosbags_read(tmp_path / "cut")) == reader.message_count
    assert cli.main(["bag", "repair", str(tmp_path / "cut")]) == 0
    assert "intact, nothing to repair" in capsys.readouterr().out


# --- bad input -----------------------------------------------------------------------------

def unknown_type_bag(directory: Path) -> Path:
    """A closed bag with one topic of a type that is not installed (foo_msgs/msg/Bar)."""
    directory.mkdir()
    with open(directory / f"{directory.name}_0.mcap", "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("foo_msgs/msg/Bar", "ros2msg", b"int32 x\n")
        channel = writer.register_channel("/foo", "cdr", schema, {
            "offered_qos_profiles": QosSpec().to_yaml(), "topic_type_hash": ""})
        for i in range(3):
            writer.add_message(channel, 1_000_000_000 + i, b"\x00\x01\x00\x00\x05\x00\x00\x00",
                               1_000_000_000 + i)
        writer.finish()
    repair(directory)                                   # writes its metadata.yaml
    return directory


@pytest.mark.parametrize("command", ["info", "plot", "export", "repair", "play",
                                     "replay-autopilot"])
def test_bad_input_is_one_line_naming_the_path(command: str, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    extra = ["--csv", str(tmp_path / "csv")] if command == "export" else []
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("not a recording\n")
    empty_dir = tmp_path / "empty"
    empty_dir.mkdir()
    cases = {not_mcap: f"{not_mcap}: not an MCAP file",
             empty_dir: f"{empty_dir}: not a bag directory (no metadata.yaml and no .mcap",
             tmp_path / "missing": f"bag not found: {tmp_path / 'missing'}"}
    for path, message in cases.items():
        assert cli.main(["bag", command, str(path), *extra]) == 2, path
        err = capsys.readouterr().err
        assert err.startswith(f"hovercraft bag: error: {message}"), err
        assert err.count("\n") == 1


def test_truncated_file_is_refused_by_every_reader(batch_bag: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    cut = cut_copy(batch_bag, tmp_path / "cut", 0.5)
    for command in ("info", "plot", "replay-autopilot"):
        assert cli.main(["bag", command, str(cut)]) == 2
        assert f"{cut}: truncated: no summary (run `hovercraft bag repair`)" in \
            capsys.readouterr().err


def test_a_bag_with_an_unknown_type(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = unknown_type_bag(tmp_path / "foo")
    assert cli.main(["bag", "info", str(bag)]) == 0                 # listing needs no class
    assert "Type: foo_msgs/msg/Bar" in capsys.readouterr().out
    assert cli.main(["bag", "export", str(bag), "--csv", str(tmp_path / "csv")]) == 2
    err = capsys.readouterr().err
    assert f"{bag}: topic '/foo': unknown message type 'foo_msgs/msg/Bar'" in err
    assert cli.main(["bag", "play", str(bag)]) == 2
    assert f"{bag}: topic '/foo': unknown message type 'foo_msgs/msg/Bar'" in \
        capsys.readouterr().err
    assert cli.main(["bag", "replay-autopilot", str(bag)]) == 2
    assert f"{bag}: no '{NS}/compass' in bag" in capsys.readouterr().err


@contextlib.contextmanager
def tmpfs(path: Path, size: str, read_only: bool = False) -> Iterator[Path]:
    """A small tmpfs mounted at ``path`` (skips the test where mounting is not allowed)."""
    path.mkdir(parents=True, exist_ok=True)
    options = f"size={size}" + (",ro" if read_only else "")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs at {path} (needs root with CAP_SYS_ADMIN): "
                    f"{proc.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def test_export_to_a_full_or_read_only_directory(batch_bag: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    with tmpfs(tmp_path / "full", "32k") as full:
        assert cli.main(["bag", "export", str(batch_bag), "--csv", str(full / "csv")]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"hovercraft bag: error: cannot write {full / 'csv'}/")
        assert "No space left on device" in err
    with tmpfs(tmp_path / "ro", "64k", read_only=True) as ro:
        assert cli.main(["bag", "export", str(batch_bag), "--csv", str(ro / "csv")]) == 2
        err = capsys.readouterr().err
        assert f"cannot create CSV directory {ro / 'csv'}: Read-only file system" in err
        assert cli.main(["bag", "plot", str(batch_bag), "--out", str(ro / "f.png")]) == 2
        assert f"cannot write {ro / 'f.png'}" in capsys.readouterr().err


# --- the player's timing with a fake clock -------------------------------------------------

class FakeTime:
    """A monotonic clock that only moves when slept on."""

    def __init__(self) -> None:
        self.t = 100.0

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        assert seconds >= 0.0
        self.t += seconds


S = 1_000_000_000


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """/a at 1.0, 1.1, 1.5, 2.0 s; latched /walls at 1.0 and 1.2 s; /clock at 1.0-2.0 s."""
    directory = tmp_path_factory.mktemp("small") / "small"
    events = [(1.0, "/a"), (1.1, "/a"), (1.5, "/a"), (2.0, "/a"), (1.0, "/walls"),
              (1.2, "/walls")] + [(1.0 + 0.25 * i, "/clock") for i in range(5)]
    with BagWriter(directory) as bag:
        bag.add_topic("/a", "std_msgs/msg/String")
        bag.add_topic("/walls", "std_msgs/msg/String",
                      QosSpec(durability="transient_local", depth=1))
        bag.add_topic("/clock", "std_msgs/msg/String")
        for t, topic in sorted(events):
            bag.write(topic, String(data=f"{topic}@{t:.2f}"), round(t * S))
    return directory


def test_played_reliable_topics_keep_a_deep_history_latched_ones_their_depth() -> None:
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from hovercraft_sim.data.player import RELIABLE_PLAY_DEPTH, qos_profile

    imu = qos_profile(QosSpec(reliability="reliable", durability="volatile", depth=10))
    assert imu.depth == RELIABLE_PLAY_DEPTH >= 1000
    assert imu.reliability == ReliabilityPolicy.RELIABLE
    assert imu.durability == DurabilityPolicy.VOLATILE
    assert qos_profile(QosSpec(reliability="reliable", durability="volatile",
                               depth=5000)).depth == 5000
    walls = qos_profile(QosSpec(durability="transient_local", depth=1))
    assert walls.depth == 1 and walls.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos_profile(QosSpec(reliability="best_effort", depth=5)).depth == 5


def play(bag: Path, **options: object) -> tuple[list[tuple[float, str, str]],
                                                list[tuple[float, int]]]:
    """Play ``bag`` on a fake clock: ([(wall offset [s], topic, text)], [(offset, clock ns)])."""
    clock = FakeTime()
    sent: list[tuple[float, str, str]] = []
    ticks: list[tuple[float, int]] = []

    def publish(topic: str, data: bytes) -> None:
        sent.append((round(clock.t - 100.0, 9), topic, data[8:-1].decode()))

    player = Player(BagReader(bag), PlayOptions(**options), publish,  # type: ignore[arg-type]
                    lambda ns: ticks.append((round(clock.t - 100.0, 9), ns)),
                    now=clock.now, sleep=clock.sleep)
    player.run()
    return sent, ticks


def test_player_paces_by_log_time(small_bag: Path) -> None:
    sent, _ = play(small_bag)
    a = [(t, text) for t, topic, text in sent if topic == "/a"]
    assert a == [(0.0, "/a@1.00"), (0.1, "/a@1.10"), (0.5, "/a@1.50"), (1.0, "/a@2.00")]
    assert [text for _, _, text in sent][:2] == ["/a@1.00", "/clock@1.00"]  # file order
    fast, _ = play(small_bag, rate=2.0, delay=3.0)
    assert [t for t, topic, _ in fast if topic == "/a"] == [3.0, 3.05, 3.25, 3.5]


def test_player_start_offset_sends_the_latched_state_first(small_bag: Path) -> None:
    sent, _ = play(small_bag, start=0.3)
    assert sent[0] == (0.0, "/walls", "/walls@1.20")           # newest latched before 1.3 s
    assert [(t, x) for t, topic, x in sent if topic == "/a"] == [(0.2, "/a@1.50"),
                                                                 (0.7, "/a@2.00")]


def test_player_topics_remap_and_loop(small_bag: Path) -> None:
    passes = []

    def stop() -> bool:
        return len(passes) >= 1 and len(sent_a) >= 8

    sent_a: list[str] = []
    clock = FakeTime()
    player = Player(BagReader(small_bag),
                    PlayOptions(topics=("/a",), remap=parse_remaps(["/a:=/b"]), loop=True),
                    lambda topic, data: (sent_a.append(topic), passes.append(1)),
                    now=clock.now, sleep=clock.sleep)
    stats = player.run(stop)
    assert set(sent_a) == {"/b"} and len(sent_a) == 8 and stats.loops == 2
    assert clock.t - 100.0 == pytest.approx(2.0)               # two passes of 1 s each


def test_player_publishes_its_own_clock(small_bag: Path) -> None:
    sent, ticks = play(small_bag, clock_hz=10.0)
    assert "/clock" not in {topic for _, topic, _ in sent}     # the bag's own is not played
    assert len(ticks) == 11
    assert [ns for _, ns in ticks] == [S + i * S // 10 for i in range(11)]
    assert [t for t, _ in ticks] == pytest.approx([i / 10 for i in range(11)])


@pytest.mark.parametrize(("options", "match"), [
    ({"rate": 0.0}, "rate: 0.0 must be a finite number > 0"),
    ({"start": -1.0}, "start: -1.0 must be a finite number >= 0"),
    ({"topics": ("/nope",)}, "no topic '/nope' in bag"),
    ({"remap": {"/nope": "/b"}}, "no topic '/nope' in bag"),
])
def test_player_refuses_bad_options(small_bag: Path, options: dict, match: str) -> None:
    with pytest.raises(BagError, match=match):
        Player(BagReader(small_bag), PlayOptions(**options), lambda topic, data: None)


@pytest.mark.parametrize("item", ["/a", "/a:=", "a:=/b", ":=/b"])
def test_remap_needs_absolute_names_on_both_sides(item: str) -> None:
    with pytest.raises(BagError, match=f"remap '{item}' must look like /from:=/to"):
        parse_remaps([item])


# --- playing over ROS ----------------------------------------------------------------------

def ros_env(domain: int) -> dict[str, str]:
    from hovercraft_sim.commands.graph import ros_environment

    log_dir = Path(os.environ.get("TMPDIR", "/tmp"))
    return ros_environment(domain, log_dir)


@contextlib.contextmanager
def subscriber(domain: int, reader: BagReader, topics: dict[str, str]) -> Iterator[dict]:
    """Raw subscriptions (recorded QoS, deep queue) in a context of their own; yields
    {"got": [(topic, wall time, cdr)], "spin": spin(seconds)}."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from hovercraft_sim.bag.schema import message_class as _message_class

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=domain)
    node = rclpy.create_node("bag_test_subscriber", context=context)
    executor = EventsExecutor(context=context)
    got: list[tuple[str, float, bytes]] = []
    for recorded, published in topics.items():
        info = reader.topics[recorded]
        qos = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=(DurabilityPolicy.TRANSIENT_LOCAL
                                     if info.qos.durability == "transient_local"
                                     else DurabilityPolicy.VOLATILE))

        def callback(data: bytes, topic: str = published) -> None:
            got.append((topic, time.monotonic(), data))

        node.create_subscription(_message_class(info.msg_type), published, callback, qos,
                                 raw=True)
    executor.add_node(node)

    def spin(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)

    try:
        yield {"got": got, "spin": spin, "node": node}
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


def realtime_player() -> None:
    """Between fork and exec of a player: SCHED_FIFO 10 where permitted, as ``hovercraft
    graph`` runs its realtime nodes (docs/benchmarks.md).  At normal priority on a loaded
    machine a player stalled for half a second, then sent the late messages at once, more
    of them than the keep-last history of 10 a reliable writer holds until they are
    acknowledged."""
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))


def same_cdr(received: bytes, recorded: bytes) -> bool:
    """Equal CDR, allowing the up to 3 zero bytes that DDS pads a payload to 4 bytes with."""
    padding = received[len(recorded):]
    return received[:len(recorded)] == recorded and len(padding) < 4 and not any(padding)


@pytest.mark.ros
@pytest.mark.slow
def test_play_into_subscribers_message_by_message(batch_bag: Path) -> None:
    """Every message arrives, bytes equal, in order.  (At real speed: at twice the speed a
    subscriber on a loaded machine falls more than the writer's history of 10 messages
    behind on some topic, and reliable keep-last drops them.)  The pacing itself is tested
    on a fake clock above (test_player_paces_by_log_time); its wall-clock spacing on a real
    graph is a measurement, made by bench/bench_bags.py, not an assertion here."""
    from hovercraft_sim.commands.graph import reserve_domain

    reader = BagReader(batch_bag)
    # /tf, /tf_static: tf2_msgs is not installable here, so they are not played
    topics = {t: t for t in reader.topics if t not in ("/tf", "/tf_static")}
    with reserve_domain(None) as domain, subscriber(domain, reader, topics) as sub:
        player = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_sim.nodes.player_node", "--ros-args",
             "-p", f"bag:={batch_bag}", "-p", "delay:=0.5", "-p", "wait_for_subscribers:=30.0",
             "-p", "rate:=1.0"],
            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            preexec_fn=realtime_player)
        try:
            deadline = time.monotonic() + 60
            while player.poll() is None and time.monotonic() < deadline:
                sub["spin"](0.1)
            sub["spin"](0.5)
        finally:
            if player.poll() is None:
                player.kill()
        output = player.communicate()[0]
        assert player.returncode == 0, output
    got = sub["got"]
    recorded = list(reader.raw_messages(list(topics)))
    assert len(got) == len(recorded), output
    for topic in topics:
        mine = [data for name, _t, data in got if name == topic]
        theirs = [data for name, _log_ns, _p, data in recorded if name == topic]
        assert len(mine) == len(theirs), topic
        for received, sent in zip(mine, theirs, strict=True):             # content, in order
            assert same_cdr(received, sent), topic


@pytest.mark.ros
@pytest.mark.slow
def test_play_remaps_publishes_a_clock_and_keeps_the_walls_latched(batch_bag: Path) -> None:
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from rosgraph_msgs.msg import Clock
    from visualization_msgs.msg import MarkerArray

    from hovercraft_sim.bag.schema import message_class as _message_class
    from hovercraft_sim.commands.graph import reserve_domain

    reader = BagReader(batch_bag)
    with reserve_domain(None) as domain, \
            subscriber(domain, reader, {f"{NS}/walls": f"{NS}/walls"}) as sub:
        node = sub["node"]
        clocks: list[int] = []
        node.create_subscription(Clock, "/clock", lambda m: clocks.append(
            m.clock.sec * S + m.clock.nanosec), 100)
        player = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_sim.commands.cli", "bag", "play", str(batch_bag),
             "--topics", f"{NS}/imu", f"{NS}/walls", "--remap", f"{NS}/imu:=/replayed/imu",
             "--clock", "50", "--wait-for-subscribers", "30", "--rate", "2"],
            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            preexec_fn=realtime_player)
        try:
            # The player starts once its publishers see a subscriber on each topic, but
            # discovery is per side: a volatile reader takes nothing its writer sent before
            # the reader itself had matched it, and under load the first imu message was
            # lost that way (1 run of 3 under two busy processes).  So the imu subscription
            # is made once this process has discovered the player's imu publisher: it then
            # matches at creation, before the player can see it and start.
            deadline = time.monotonic() + 60
            while node.count_publishers("/replayed/imu") < 1 and time.monotonic() < deadline:
                sub["spin"](0.05)
            imu_info = reader.topics[f"{NS}/imu"]
            node.create_subscription(
                _message_class(imu_info.msg_type), "/replayed/imu",
                lambda data: sub["got"].append(("/replayed/imu", time.monotonic(), data)),
                QoSProfile(depth=10_000), raw=True)
            deadline = time.monotonic() + 60
            while not sub["got"] and time.monotonic() < deadline:
                sub["spin"](0.05)               # playing: the walls went out first
            late: list[MarkerArray] = []
            node.create_subscription(MarkerArray, f"{NS}/walls", late.append, QoSProfile(
                depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            infos = node.get_publishers_info_by_topic(f"{NS}/walls")
            deadline = time.monotonic() + 60
            while player.poll() is None and time.monotonic() < deadline:
                sub["spin"](0.1)
        finally:
            if player.poll() is None:
                player.kill()
        output = player.communicate()[0]
        assert player.returncode == 0, output
        assert len(late) == 1, "a late subscriber still gets the latched walls"
        assert [i.qos_profile.durability for i in infos] == [DurabilityPolicy.TRANSIENT_LOCAL]
        assert rclpy.ok(context=node.context)
    imu = [name for name, _, _ in sub["got"] if name != f"{NS}/walls"]
    assert imu == ["/replayed/imu"] * reader.topics[f"{NS}/imu"].count
    assert len(clocks) > 50 and clocks == sorted(clocks)
    assert reader.start_ns <= clocks[0] and clocks[-1] <= reader.end_ns + S // 10
    assert f"published {reader.topics[f'{NS}/imu'].count + 1} messages on 2 topics" in output


@pytest.mark.ros
def test_play_waits_for_the_last_messages_to_be_acknowledged(batch_bag: Path, capfd) -> None:
    """A player that exits right after its last message can leave it undelivered: the end of
    a play waits (at most ACK_TIMEOUT) for every publisher, and names the topic that was
    not acknowledged."""
    import rclpy

    from hovercraft_sim.data.player import ACK_TIMEOUT, BagPublishers

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("player", context=context)
        played = BagPublishers(node, BagReader(batch_bag),
                               PlayOptions(rate=1000.0, topics=(f"{NS}/walls", f"{NS}/imu")))
        waited: list[tuple[str, int]] = []
        for topic, pub in played.publishers_by_topic.items():
            def wait(timeout, topic=topic):
                waited.append((topic, timeout.nanoseconds))
                return topic != f"{NS}/imu"            # the imu's subscriber never answers
            pub.wait_for_all_acked = wait
        stats = played.play()
        assert stats is not None
        assert sorted(t for t, _ in waited) == [f"{NS}/imu", f"{NS}/walls"]
        assert all(0 <= ns <= ACK_TIMEOUT * 1e9 for _, ns in waited)
        assert f"the last messages on {NS}/imu were not acknowledged" in capfd.readouterr().err
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
