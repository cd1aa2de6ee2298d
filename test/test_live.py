"""The live view (``hovercraft graph --live``) and the shipped Foxglove layout.

A WebSocket client speaking Foxglove's protocol (as the Foxglove app does) subscribes to
the live stream of a flight and decodes what it receives with the schemas the server
advertises (rosbags builds the decoders from the schema text, as Foxglove does).  The
layout's topics and message paths must exist, with the same types, in a recorded bag.
"""

from __future__ import annotations

import itertools
import json
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from test_graph import straight_world

from hovercraft_sim.bag import BagReader
from hovercraft_sim.data.foxglove_layout import SHIPPED, build_layout, series_paths
from hovercraft_sim.data.recording import write_flight_bag
from hovercraft_sim.sim.flight import fly

pytest.importorskip("foxglove")
websockets_sync = pytest.importorskip("websockets.sync.client")

NS = "/hovercraft"
WANTED = [f"{NS}/walls", f"{NS}/ground_truth/odom", "/tf", "/tf_static", f"{NS}/eye/left_15",
          f"{NS}/cmd_wrench", "/diagnostics"]


def layout_topics(node: object) -> set[str]:
    """Every topic a layout names: 3D panel topics and plotted message paths."""
    found: set[str] = set()
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "topics" and isinstance(value, dict):
                found |= set(value)
            elif key == "value" and isinstance(value, str) and value.startswith("/"):
                found.add(value)
            else:
                found |= layout_topics(value)
    elif isinstance(node, list):
        for item in node:
            found |= layout_topics(item)
    return found


def test_the_shipped_layout_is_the_one_built() -> None:
    assert SHIPPED.read_text() == build_layout()


def test_a_recorded_bag_has_every_topic_and_field_of_the_layout(corridor_1m, fig3_start,
                                                                 tmp_path: Path) -> None:
    bag = write_flight_bag(fly(corridor_1m, fig3_start, duration=1.0), corridor_1m,
                           tmp_path / "bag")
    reader = BagReader(bag)
    named = layout_topics(json.loads(SHIPPED.read_text()))
    assert set(series_paths()) <= named
    for name in named:
        topic, _, path = name.partition(".")       # topic names have no dots
        assert topic in reader.topics, name
        if path:
            _, _, msg = next(iter(reader.messages([topic])))
            for part in path.split("."):
                msg = getattr(msg, part)
            assert isinstance(msg, float), name
    assert {"/tf", "/tf_static"} <= set(reader.topics), "the 3D panel's frames"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def connect(port: int, deadline: float):
    while True:
        try:
            return websockets_sync.connect(f"ws://127.0.0.1:{port}",
                                           subprotocols=["foxglove.sdk.v1"], open_timeout=2)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


@pytest.mark.ros
@pytest.mark.slow
def test_graph_live_streams_decodable_messages(tmp_path: Path) -> None:
    world = straight_world(tmp_path / "straight.yaml")
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", str(world), "--start",
         "4.5,0.35,90", "--mode", "realtime", "--duration", "60", "--no-record", "--live",
         "--live-port", str(port)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    received: dict[str, list[bytes]] = {}
    log_times: list[tuple[int, str]] = []      # every message's log time [ns], as it came
    # A flight long enough for a client that connects late on a loaded machine, stopped
    # (SIGINT) once the client has received what it waits for.
    try:
        deadline = time.monotonic() + 90
        with connect(port, deadline) as ws:
            channels: dict[int, dict] = {}
            info = json.loads(ws.recv(timeout=10))
            assert info["op"] == "serverInfo"
            while not set(WANTED) <= {c["topic"] for c in channels.values()}:
                msg = json.loads(ws.recv(timeout=10))
                if msg["op"] == "advertise":
                    channels.update({c["id"]: c for c in msg["channels"]})
            by_topic = {c["topic"]: c for c in channels.values()}
            topics = sorted(by_topic)               # every channel, not only those decoded
            subs = [{"id": i, "channelId": by_topic[t]["id"]} for i, t in enumerate(topics)]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            while time.monotonic() < deadline and not (
                    all(received.get(t) for t in WANTED) and
                    len(received.get(f"{NS}/ground_truth/odom", [])) >= 100):
                frame = ws.recv(timeout=10)
                if isinstance(frame, bytes) and frame[0] == 1:
                    sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                    received.setdefault(topics[sub_id], []).append(frame[13:])
                    log_times.append((log_time, topics[sub_id]))
        proc.send_signal(signal.SIGINT)
        output = proc.communicate(timeout=60)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGINT, output
    assert "stopped by SIGINT" in output
    assert all(received.get(t) for t in WANTED), (sorted(received), output)
    store = get_typestore(Stores.EMPTY)
    for topic in WANTED:
        c = by_topic[topic]
        assert (c["encoding"], c["schemaEncoding"]) == ("cdr", "ros2msg")
        store.register(get_types_from_msg(c["schema"], c["schemaName"]))
    decoded = {t: [store.deserialize_cdr(d, by_topic[t]["schemaName"]) for d in received[t]]
               for t in WANTED}
    odom = decoded[f"{NS}/ground_truth/odom"]
    assert odom[-1].pose.pose.position.y > odom[0].pose.pose.position.y, "the craft flies"
    assert by_topic["/tf"]["schemaName"] == "tf2_msgs/msg/TFMessage"
    assert decoded["/tf"][-1].transforms[0].child_frame_id == "base_link"
    assert {t.child_frame_id for t in decoded["/tf_static"][-1].transforms} == {
        f"facet_{n}" for n in ("left_15", "right_15", "left_30", "right_30", "left_45",
                               "right_45", "left_90", "right_90")}
    assert len(decoded[f"{NS}/walls"][-1].markers) >= 1
    assert decoded[f"{NS}/eye/left_15"][-1].header.frame_id == "facet_left_15"
    assert any(s.name.endswith("control deadlines")
               for a in decoded["/diagnostics"] for s in a.status)
    # One clock per stream: every log time is simulated time (the flight's clock starts at
    # 1 s and runs at most 60 s here; the wall clock reads ~1.8e9 s), and never decreases.
    assert all(1_000_000_000 <= t <= 61_000_000_000 for t, _ in log_times), \
        [(t, topic) for t, topic in log_times if not 1e9 <= t <= 6.1e10][:5]
    steps_back = [(a, b) for a, b in itertools.pairwise(log_times) if b[0] < a[0]]
    assert steps_back == [], steps_back[:5]
    # ... and so is every /diagnostics header, the simulator's and the arbiter's alike
    stamps = {(s.name, a.header.stamp.sec) for a in decoded["/diagnostics"] for s in a.status}
    assert {name.split(": ")[1] for name, _ in stamps} >= {"control deadlines", "watchdog"}
    assert all(1 <= sec <= 61 for _, sec in stamps), sorted(stamps)


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("layout", [[], ["--composed"]], ids=["processes", "composed"])
def test_graph_prints_the_address_the_live_view_listens_on(tmp_path: Path,
                                                           layout: list[str]) -> None:
    """``--live-port 0``: the server binds a free port; the graph prints that port, and only
    once the server listens: one connection attempt at the moment the line is read is
    accepted."""
    world = straight_world(tmp_path / "straight.yaml")
    proc = subprocess.Popen(
        [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", str(world), "--start",
         "4.5,0.35,90", "--mode", "realtime", "--duration", "60", "--no-record", "--live",
         "--live-port", "0", *layout], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    lines: list[str] = []
    try:
        port = None
        deadline = time.monotonic() + 300
        while port is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            found = re.match(r"live view: ws://127\.0\.0\.1:(\d+) ", line)
            if found:
                port = int(found.group(1))
        assert port is not None, "".join(lines)
        assert port != 0, "the port the server bound, not the one asked for"
        with websockets_sync.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                     open_timeout=10) as ws:        # once: no retry
            assert json.loads(ws.recv(timeout=10))["op"] == "serverInfo"
        proc.send_signal(signal.SIGINT)
        output = "".join(lines) + proc.communicate(timeout=60)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGINT, output
    assert sum(line.startswith("live view: ") for line in output.splitlines()) == 1, output


# --- subprotocols --------------------------------------------------------------------------

@pytest.mark.ros
def test_the_live_view_speaks_foxglove_sdk_v1_only(tmp_path: Path) -> None:
    """foxglove-sdk's server (rust/foxglove/src/websocket/handshake.rs) selects only
    ``foxglove.sdk.v1`` and answers HTTP 400 to a client that does not offer it, with no
    option to add another; the README says which clients connect.  Pinned here, so that a
    foxglove-sdk that accepts ``foxglove.websocket.v1`` is noticed (and the README updated)."""
    from websockets.exceptions import InvalidStatus

    from hovercraft_sim.commands.graph import reserve_domain, ros_environment

    port = free_port()
    with reserve_domain(None) as domain:
        proc = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_sim.nodes.live_node", "--ros-args", "-p",
             f"port:={port}"],
            env=ros_environment(domain, tmp_path), stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 60
            with connect(port, deadline) as ws:          # offers foxglove.sdk.v1
                assert ws.subprotocol == "foxglove.sdk.v1"
                assert json.loads(ws.recv(timeout=10))["op"] == "serverInfo"
            with websockets_sync.connect(
                    f"ws://127.0.0.1:{port}", open_timeout=5,
                    subprotocols=["foxglove.websocket.v1", "foxglove.sdk.v1"]) as ws:
                assert ws.subprotocol == "foxglove.sdk.v1"     # both offered: the SDK's
            with pytest.raises(InvalidStatus) as refused:
                websockets_sync.connect(f"ws://127.0.0.1:{port}", open_timeout=5,
                                        subprotocols=["foxglove.websocket.v1"])
            assert refused.value.response.status_code == 400
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(20)
