"""The closed loop in-process: steady state (Eqs. 6-7), determinism, bags, the paper's
claims that the model must meet."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from hovercraft_autopilot.conventions import BATTERY, FUSED_HEADING, full_name
from hovercraft_sim.data.recording import TF_BAG_TOPICS, TOPICS, write_flight_bag
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import load_world

DEG = math.pi / 180.0


def test_steady_state_matches_eqs_6_and_7(corridor_1m, fig3_start) -> None:
    """The dual OF regulator's operating point in a 1 m corridor: V_f and the distance to
    the nearer wall from the set-points alone (Eqs. 6-7, computed here), within 0.03, once
    settled: averaged over 50-70 s, since with the calibrated friction and forward gain the
    slowest pole of the forward loop is about 10 s (docs/model.md; the paper's Fig. 3 is
    there by 6.6 s, a gap that `hovercraft reproduce` reports)."""
    w_fwd, w_side, width = 130.0 * DEG, 90.0 * DEG, 1.0
    v_expected = w_side * (w_fwd - w_side) / w_fwd * width
    d_expected = (w_fwd - w_side) / w_fwd * width
    assert v_expected == pytest.approx(0.48, abs=0.005)
    assert d_expected == pytest.approx(0.31, abs=0.005)
    result = fly(corridor_1m, fig3_start, seed=1, duration=70.0)
    log = result.log
    settled = log.t > 50.0
    d_near = np.minimum(log.x[settled] - 4.0, 5.0 - log.x[settled])
    assert result.outcome == "timed_out"            # still flying down the 40 m corridor
    assert np.mean(log.v_f[settled]) == pytest.approx(v_expected, abs=0.03)
    assert np.mean(d_near) == pytest.approx(d_expected, abs=0.03)
    assert np.std(log.v_f[settled]) < 0.02          # settled, not oscillating


def test_same_seed_same_trajectory_bit_for_bit(corridor_1m, fig3_start) -> None:
    a = fly(corridor_1m, fig3_start, seed=5, duration=6.0).log
    b = fly(corridor_1m, fig3_start, seed=5, duration=6.0).log
    for field in ("x", "y", "psi", "v_f", "v_s", "r", "fx", "fy", "tz"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    np.testing.assert_array_equal(a.of, b.of)
    c = fly(corridor_1m, fig3_start, seed=6, duration=6.0).log
    assert not np.array_equal(a.of, c.of)
    assert not np.array_equal(a.x, c.x)


def test_bag_reads_back_with_rosbags(tmp_path: Path, corridor_1m, fig3_start) -> None:
    from rosbags.highlevel import AnyReader

    result = fly(corridor_1m, fig3_start, seed=2, duration=3.0)
    bag = write_flight_bag(result, corridor_1m, tmp_path / "flight")
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    expected = {t["topic_metadata"]["name"]: t["message_count"]
                for t in meta["topics_with_message_count"]}
    # every topic but the battery's and the fused heading's: an ideal battery publishes no
    # readings, and a heading lock without fused_heading no fused heading
    assert set(expected) == {full_name(t) for t, _, _ in (*TOPICS, *TF_BAG_TOPICS)
                             if t not in (BATTERY, FUSED_HEADING)}
    counted: dict[str, int] = {}
    last = 0
    with AnyReader([bag]) as reader:
        for conn, stamp, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counted[conn.topic] = counted.get(conn.topic, 0) + 1
            assert stamp >= last
            last = stamp
    assert counted == expected
    n_ticks = len(result.log.t)
    assert expected["/hovercraft/imu"] == n_ticks
    assert expected["/hovercraft/eye/left_15"] == len(result.log.of_tick)
    assert sum(expected.values()) == meta["message_count"]


def test_bend45_fig3a_start_set_exits() -> None:
    world = load_world("bend45")
    results = [fly(world, p, seed=i, duration=60.0, keep_log=False)
               for i, p in enumerate(world.start_sets["fig3a"].poses)]
    assert [r.outcome for r in results] == ["exited"] * 7
    assert all(r.min_wall_distance > 0.105 for r in results)    # hull half-width
