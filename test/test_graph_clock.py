"""One clock per stream, in a recorded bag: a ``hovercraft graph`` run's bag holds every
message at a log time of simulated time (the flight's clock starts at 1 s; the wall clock
reads ~1.8e9 s), never decreasing in the order the recorder wrote them, and every
``/diagnostics`` array, the simulator's and the arbiter's alike, is stamped in simulated
time too (the live stream's side is in test_live.py)."""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from test_graph import straight_world
from visualization_msgs.msg import MarkerArray

from hovercraft_autopilot.messages import time_ns

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SECOND = 1_000_000_000


def test_a_recorded_bag_is_in_simulated_time_throughout(tmp_path: Path) -> None:
    world = straight_world(tmp_path / "straight.yaml")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", str(world), "--start",
         "4.5,0.35,90", "--mode", "lockstep", "--duration", "3", "--isolate", "--out",
         str(out)], capture_output=True, text=True, timeout=240)
    assert proc.returncode in (0, 1), proc.stderr
    files = sorted(out.glob("*/*.mcap"))
    assert len(files) == 1, files
    log_times: list[tuple[int, str]] = []
    diagnostics: list[tuple[int, str]] = []
    walls: list[int] = []
    with files[0].open("rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            log_times.append((message.log_time, channel.topic))
            if channel.topic == "/diagnostics":
                array = deserialize_message(message.data, DiagnosticArray)
                diagnostics += [(time_ns(array.header.stamp), s.name) for s in array.status]
            elif channel.topic.endswith("/walls"):
                walls.append(time_ns(deserialize_message(message.data,
                                                         MarkerArray).markers[0].header.stamp))
    assert len(log_times) > 1000
    outside = [(t, topic) for t, topic in log_times if not SECOND <= t <= 10 * SECOND]
    assert outside == [], outside[:5]
    steps_back = [(a, b) for a, b in itertools.pairwise(log_times) if b[0] < a[0]]
    assert steps_back == [], steps_back[:5]
    names = {name.split(": ")[1] for _, name in diagnostics}
    assert {"control deadlines", "optic flow range", "watchdog"} <= names, diagnostics
    wrong = [(ns, name) for ns, name in diagnostics if not SECOND <= ns <= 10 * SECOND]
    assert wrong == [], wrong[:5]
    assert walls and all(SECOND <= ns <= 10 * SECOND for ns in walls), walls
