"""The flight monitor's per-tick record (:class:`~hovercraft_sim.commands.graph.monitor.
PoseLog`): compact, every tick once in stamp order, and a loss counted, not hidden."""

from __future__ import annotations

import itertools

from hovercraft_sim.commands.graph.monitor import PoseLog, saccades_from_setpoints

MS = 1_000_000


def test_every_tick_once_in_stamp_order_with_its_first_arrival() -> None:
    log = PoseLog()
    # tick 0 twice (the simulator repeats it while unanswered), then ticks out of order
    rows = [(0, 0.0, 0.0, 0.1, 1.0), (0, 0.0, 0.0, 0.1, 1.25), (20 * MS, 2.0, 0.0, 0.3, 1.5),
            (10 * MS, 1.0, 0.0, 0.2, 1.4)]
    for row in rows:
        log.append(*row)
    assert len(log) == 4 and log.last_stamp() == 10 * MS
    assert log.poses() == [(0, 0.0, 0.0, 0.1), (10 * MS, 1.0, 0.0, 0.2), (20 * MS, 2.0, 0.0, 0.3)]
    assert log.ticks()["arrival"].tolist() == [1.0, 1.4, 1.5]
    assert log.lost() == 0


def test_rows_cross_chunks_unchanged() -> None:
    log = PoseLog()
    n = 2 * PoseLog.CHUNK + 7
    for k in range(n):
        log.append(k * 10 * MS, k * 0.001, -k * 0.002, 0.5, 100.0 + k)
    poses = log.poses()
    assert len(log) == n and len(poses) == n
    assert poses[PoseLog.CHUNK] == (PoseLog.CHUNK * 10 * MS, PoseLog.CHUNK * 0.001,
                                    -PoseLog.CHUNK * 0.002, 0.5)
    assert log.last_stamp() == (n - 1) * 10 * MS
    assert log.rows().nbytes == n * 40, "40 bytes a tick"


def test_ticks_lost_between_the_first_and_the_last_are_counted() -> None:
    log = PoseLog()
    for k in [*range(0, 50), *range(80, 100)]:        # 30 ticks lost in the middle
        log.append(k * 10 * MS, 0.0, 0.0, 0.0, float(k))
    assert log.lost() == 30


def test_the_set_point_changes_alone_give_the_saccades() -> None:
    """The monitor keeps the first set-point and each change only; the saccades found are
    those of every tick's set-point."""
    every = [(k * 10 * MS, 1.5 if k < 40 else (2.0 if k < 90 else 1.2)) for k in range(150)]
    changes = [every[0]] + [b for a, b in itertools.pairwise(every) if b[1] != a[1]]
    assert len(changes) == 3
    assert saccades_from_setpoints(changes) == saccades_from_setpoints(every)


def test_a_stall_counts_in_the_flight_only_once_the_clock_has_started() -> None:
    """The arbiter's stall before the release (it answered tick 0, and the release came
    2.1 s later on a loaded machine) is not one of the flight: judged by the message's send
    time against the release; on the events executor, which hands over no send time, by
    whether a tick after the first came before it."""
    from types import SimpleNamespace

    from hovercraft_autopilot.arbiter import STALLED
    from hovercraft_sim.commands.graph.monitor import FlightMonitor

    def monitor(released_at: int | None) -> SimpleNamespace:
        return SimpleNamespace(outcome=None, active=[], stalls_in_flight=0, poses=PoseLog(),
                               released_at=released_at)

    stall, other = SimpleNamespace(data=STALLED), SimpleNamespace(data="heading_lock")
    m = monitor(None)                                   # not released yet
    FlightMonitor._on_active(m, stall, {"source_timestamp": 5})
    assert m.stalls_in_flight == 0 and m.active == [STALLED]
    m = monitor(1_000)
    FlightMonitor._on_active(m, stall, {"source_timestamp": 999})      # sent before
    FlightMonitor._on_active(m, other, {"source_timestamp": 1_500})
    assert m.stalls_in_flight == 0
    FlightMonitor._on_active(m, stall, {"source_timestamp": 1_000})
    assert m.stalls_in_flight == 1
    m.outcome = "exited"                                # after the flight: not counted
    FlightMonitor._on_active(m, stall, {"source_timestamp": 2_000})
    assert m.stalls_in_flight == 1 and len(m.active) == 3
    m = monitor(1_000)                                  # the events executor
    m.poses.append(0, 0.0, 0.0, 0.0, 1.0)
    FlightMonitor._on_active(m, stall)
    assert m.stalls_in_flight == 0
    m.poses.append(10 * MS, 0.0, 0.0, 0.0, 1.1)
    FlightMonitor._on_active(m, stall)
    assert m.stalls_in_flight == 1


def test_first_stamp_is_the_first_row_across_chunks() -> None:
    log = PoseLog()
    assert log.first_stamp() is None
    for k in range(PoseLog.CHUNK + 3):
        log.append((k + 5) * MS, 0.0, 0.0, 0.0, float(k))
    assert log.first_stamp() == 5 * MS and log.last_stamp() == (PoseLog.CHUNK + 7) * MS
