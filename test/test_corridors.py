"""Every corridor, flown with the shipped defaults: the paper's start sets under five noise
seeds, and corridors the paper did not fly (held out of the calibration)."""

from __future__ import annotations

from collections import Counter

import pytest

from hovercraft_sim.runs.batch import run_tasks
from hovercraft_sim.runs.robustness import default_duration, make_worlds_module
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import load_world

SEEDS = (0, 1, 2, 3, 4)


def _fly(job: tuple[str, int, int]) -> tuple[str, int, int, str]:
    name, index, seed = job
    world = load_world(name)
    poses = [p for s in world.start_sets.values() for p in s.poses]
    r = fly(world, poses[index], seed=seed, duration=default_duration(name), keep_log=False)
    return name, index, seed, r.outcome


def fly_all(names: tuple[str, ...], seeds: tuple[int, ...]) -> list[tuple[str, int, int, str]]:
    jobs = [(n, i, s) for n in names
            for i in range(sum(len(ss.poses) for ss in load_world(n).start_sets.values()))
            for s in seeds]
    return run_tasks(_fly, jobs, [1] * len(jobs), workers=2, progress=False)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured with the calibrated defaults: 271 of 275 exit; 4 collide (lmaze_1.0 start 1 seed "
    "0, s_turn start 1 seeds 0 and 2, u_turn start 1 seed 0): the hull's turn in place clips "
    "a wall the craft rides within 0.21 m of (docs/model.md, 'What is still wrong')"))
def test_every_paper_start_exits_under_five_seeds() -> None:
    """Section 4 reports no collision: all 55 starts of its figures (and the U-turn's) exit,
    none collides or times out, for each of 5 noise seeds (275 flights)."""
    names = make_worlds_module().PAPER_WORLDS
    results = fly_all(names, SEEDS)
    assert len(results) == 55 * len(SEEDS)
    failed = [r for r in results if r[3] != "exited"]
    assert not failed, f"{len(failed)} of {len(results)} flights did not exit: {failed}"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured with the calibrated defaults, seed 0: zigzag60 15/15, tjunction 15/15, "
    "lmaze_right_0.9 13/15 and wide_1.5 13/15 exit (87 %, under 95 %); the calibration's "
    "starting point did better there (docs/model.md, 'Calibration')"))
def test_corridors_the_paper_did_not_fly_are_flown_too() -> None:
    """Other widths (0.9, 1.5 m), turn angles (60 deg bends), turn orders (right first) and a
    T-junction, never seen by the calibration: at least 95 % of their starts exit in each."""
    names = make_worlds_module().GENERALITY_WORLDS
    results = fly_all(names, (0,))
    shares = {}
    for name in names:
        outcomes = Counter(r[3] for r in results if r[0] == name)
        assert sum(outcomes.values()) == 15
        shares[name] = outcomes["exited"] / 15
    assert all(v >= 0.95 for v in shares.values()), shares
