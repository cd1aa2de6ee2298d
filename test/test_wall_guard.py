"""The stall guard's wall-clock silence (hovercraft_autopilot/nodes/wall_guard.py)."""

from __future__ import annotations

import pytest

from hovercraft_autopilot.nodes.wall_guard import WallSilence


def test_a_process_that_runs_and_hears_nothing_counts_every_second() -> None:
    s = WallSilence(0.0, 0.1)
    t = 0.0
    for _ in range(25):
        t += 0.1
        silence = s.check(t)
    assert silence == pytest.approx(2.5)
    assert s.left_out == 0.0


def test_the_time_the_process_was_not_run_is_left_out() -> None:
    """A command at 1.0 s, checks every 0.1 s, then nothing run from 1.3 to 3.3 s: at 3.3 s
    the silence is 0.4 s (1.0-1.3 s and one period), not 2.3 s; it grows again after."""
    s = WallSilence(0.9, 0.1)
    s.heard(1.0)
    for t in (1.0, 1.1, 1.2, 1.3):
        s.check(t)
    assert s.check(3.3) == pytest.approx(0.4)
    assert s.left_out == pytest.approx(1.9)
    assert s.left_out_of_silence == pytest.approx(1.9)
    assert s.check(3.4) == pytest.approx(0.5)
    s.heard(3.45)
    assert s.check(3.5) == pytest.approx(0.05)
    assert s.left_out_of_silence == 0.0 and s.left_out == pytest.approx(1.9)


def test_a_gap_of_a_few_periods_is_still_counted() -> None:
    """A check late by less than ``starved`` periods (a busy executor) is silence."""
    s = WallSilence(0.0, 0.1)
    assert s.check(0.45) == pytest.approx(0.45)
    assert s.left_out == 0.0


@pytest.mark.parametrize(("period", "starved"), [(0.0, 5.0), (-1.0, 5.0), (0.1, 1.0)])
def test_bad_settings_are_refused(period: float, starved: float) -> None:
    with pytest.raises(ValueError, match="WallSilence: period"):
        WallSilence(0.0, period, starved)
