"""Every corridor, flown with the shipped defaults: the paper's start sets under five noise
seeds, and corridors the paper did not fly (held out of the calibration)."""

from __future__ import annotations

from collections import Counter

import pytest

from hovercraft_sim.runs.batch import FlightJob, Flown, WorldSpec, fly_many
from hovercraft_sim.runs.robustness import default_duration, make_worlds_module
from hovercraft_sim.world import load_world

SEEDS = (0, 1, 2, 3, 4)


def _outcome(flown: Flown) -> str:
    return flown.result.outcome


def fly_all(plan: list[tuple[str, tuple[int, ...]]]) -> list[tuple[str, int, int, str]]:
    """Every start of every start set of each world under each of its seeds, with the
    shipped defaults, in one pool of the batch engine (the fleet engine, which flies each
    flight as the scalar runner does: test_fleet.py), as (world, start index, seed,
    outcome)."""
    keys, jobs = [], []
    for name, seeds in plan:
        poses = [p for s in load_world(name).start_sets.values() for p in s.poses]
        for index, p in enumerate(poses):
            for seed in seeds:
                keys.append((name, index, seed))
                jobs.append(FlightJob(WorldSpec(name), (p.x, p.y, p.psi, p.psi_set), seed,
                                      default_duration(name)))
    outcomes = fly_many(jobs, _outcome, workers=2, progress=False)
    return [(*k, o) for k, o in zip(keys, outcomes, strict=True)]


@pytest.fixture(scope="module")
def flights() -> list[tuple[str, int, int, str]]:
    """Both tests' flights, flown once: the paper's worlds under five seeds, the others
    under seed 0."""
    worlds = make_worlds_module()
    return fly_all([(n, SEEDS) for n in worlds.PAPER_WORLDS]
                   + [(n, (0,)) for n in worlds.GENERALITY_WORLDS])


@pytest.mark.slow
def test_every_paper_start_exits_under_five_seeds(flights) -> None:
    """Section 4 reports no collision: all 55 starts of its figures (and the U-turn's) exit,
    none collides or times out, for each of 5 noise seeds (275 flights)."""
    names = make_worlds_module().PAPER_WORLDS
    results = [r for r in flights if r[0] in names]
    assert len(results) == 55 * len(SEEDS)
    failed = [r for r in results if r[3] != "exited"]
    assert not failed, f"{len(failed)} of {len(results)} flights did not exit: {failed}"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured with the calibrated defaults (trial 72), seed 0: lmaze_right_0.9, wide_1.5 and "
    "tjunction 15/15, zigzag60 14/15 exit (93 %, under 95 %: start 7 collides; "
    "docs/model.md, 'What is still wrong')"))
def test_corridors_the_paper_did_not_fly_are_flown_too(flights) -> None:
    """Other widths (0.9, 1.5 m), turn angles (60 deg bends), turn orders (right first) and a
    T-junction, never seen by the calibration: at least 95 % of their starts exit in each."""
    names = make_worlds_module().GENERALITY_WORLDS
    results = [r for r in flights if r[0] in names]
    shares = {}
    for name in names:
        outcomes = Counter(r[3] for r in results if r[0] == name)
        assert sum(outcomes.values()) == 15
        shares[name] = outcomes["exited"] / 15
    assert all(v >= 0.95 for v in shares.values()), shares
