"""Corridor families: seeded, validated, within their ranges; the seed ranges kept apart;
``hovercraft worlds generate`` writes files that load and fly."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from fuzzing import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from hovercraft_sim.commands.cli import main
from hovercraft_sim.data.plots import series_from_log, unwrapped_heading
from hovercraft_sim.errors import WorldError
from hovercraft_sim.world import families as fam
from hovercraft_sim.world.loading import load_world, world_from_dict

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


def _legs(centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leg lengths [m] and turns [deg] of a centre polyline."""
    d = np.diff(np.asarray(centre, dtype=float), axis=0)
    heading = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    turns = (np.diff(heading) + 180.0) % 360.0 - 180.0
    return np.hypot(d[:, 0], d[:, 1]), turns


# ---------------------------------------------------------------------------------------------
# Determinism


@pytest.mark.parametrize("family", list(fam.FAMILIES))
def test_the_same_family_and_seed_give_the_same_corridor_bit_for_bit(family: str) -> None:
    later = fam.corridor(family, 12)
    for seed in range(3):                      # other corridors drawn in between
        fam.corridor(family, seed)
    again = fam.corridor(family, 12)
    assert json.dumps(later) == json.dumps(again)
    assert json.dumps(later) != json.dumps(fam.corridor(family, 13))
    assert later["geometry"]["family"] == family and later["geometry"]["seed"] == 12


def test_the_world_file_holds_the_corridor_exactly(tmp_path: Path) -> None:
    data = fam.corridor("blind", 3)
    path = tmp_path / "blind_3.yaml"
    path.write_text(fam.corridor_yaml(data), encoding="utf-8")
    assert yaml.safe_load(path.read_text()) == data
    a, b = load_world(path), world_from_dict(data)
    assert np.array_equal(a.segments, b.segments) and a.textured == b.textured


# ---------------------------------------------------------------------------------------------
# Validation


def _world(walls: list, exits: list, starts: list) -> dict:
    return {"name": "probe", "bounds": [-3.0, -1.0, 3.0, 8.0],
            "walls": [{"points": w} for w in walls], "exits": exits,
            "start_sets": {"entrance": {"poses": [
                {"x": x, "y": y, "psi_deg": 90.0} for x, y in starts]}}}


def test_validation_accepts_a_plain_corridor() -> None:
    data = _world([[[-0.5, 5.0], [-0.5, 0.0], [0.5, 0.0], [0.5, 5.0]]],
                  [[[-0.5, 5.0], [0.5, 5.0]]], [(0.0, 0.35)])
    assert fam.validate_corridor(data).name == "probe"


def test_validation_names_the_segments_of_a_self_intersecting_corridor() -> None:
    # the right wall swings across the left one and back
    data = _world([[[-0.5, 5.0], [-0.5, 0.0], [0.5, 0.0], [0.5, 2.0], [-1.0, 3.0],
                    [0.5, 4.0], [0.5, 5.0]]], [[[-0.5, 5.0], [0.5, 5.0]]], [(0.0, 0.35)])
    with pytest.raises(WorldError, match=r"^world 'probe': walls\[0\]\.points\[0\]-\[1\]: "
                                         r"crosses walls\[0\]\.points\[3\]-\[4\] at .*"
                                         r"self-intersecting") as e:
        fam.validate_corridor(data)
    assert "\n" not in str(e.value)


def test_validation_refuses_a_corridor_the_hull_cannot_pass() -> None:
    # 1 m wide but pinched to 0.25 m: the hull (0.21 m) fits, not with 5 cm either side
    data = _world([[[-0.5, 5.0], [-0.5, 0.0], [0.5, 0.0], [0.5, 2.0], [-0.25, 2.5],
                    [0.5, 3.0], [0.5, 5.0]]], [[[-0.5, 5.0], [0.5, 5.0]]], [(0.0, 0.35)])
    with pytest.raises(WorldError, match=r"start_sets\.entrance\.poses\[0\]: no passage .* "
                                         r"to the exit .* \(too narrow\)"):
        fam.validate_corridor(data)
    wide_enough = _world([[[-0.5, 5.0], [-0.5, 0.0], [0.5, 0.0], [0.5, 2.0], [0.0, 2.5],
                           [0.5, 3.0], [0.5, 5.0]]], [[[-0.5, 5.0], [0.5, 5.0]]],
                         [(0.0, 0.35)])
    fam.validate_corridor(wide_enough)


def test_validation_names_a_bad_field_in_one_line() -> None:
    data = _world([[[-0.5, 5.0], [-0.5, 0.0], [0.5, 0.0], [0.5, 5.0]]],
                  [[[-0.5, 5.0], [0.5, 5.0]]], [(0.0, 0.35)])
    data["walls"][0]["points"][1] = [-0.5, "x"]
    with pytest.raises(WorldError, match=r"walls\[0\]\.points\[1\]: y coordinate must be a "
                                         r"number, got 'x'"):
        fam.validate_corridor(data)


def test_a_bad_family_or_seed_is_a_one_line_error() -> None:
    with pytest.raises(fam.UsageError, match=r"--family: 'spiral' is not a family"):
        fam.corridor("spiral", 0)
    with pytest.raises(fam.UsageError, match=r"--seed: -1 is not a corridor seed"):
        fam.corridor("maze", -1)


# ---------------------------------------------------------------------------------------------
# Each family's ranges (drawn corridors measured from their walls, not from the draw)


def _check_starts(data: dict) -> None:
    poses = data["start_sets"]["entrance"]["poses"]
    assert len(poses) == fam.START_COUNT
    for p in poses:
        assert abs(p["psi_deg"] - fam.AXIS_DEG) <= fam.HEADING_SPAN_DEG + 1e-6
        assert p["psi_set_deg"] == fam.AXIS_DEG
    world = world_from_dict(data)
    for p in world.start_sets["entrance"].poses:
        assert not world.hull_collides(p.x, p.y, p.psi)


def _one_wall_sides(data: dict) -> tuple[np.ndarray, np.ndarray]:
    """Left and right walls (start -> exit) of a corridor written as one polyline."""
    pts = np.asarray(data["walls"][0]["points"], dtype=float)
    half = len(pts) // 2
    return pts[:half][::-1], pts[half:]


@given(seed=SEEDS)
@fuzz_settings(quick=12)
def test_polyline_corridors_keep_their_ranges(seed: int) -> None:
    data = fam.corridor("polyline", seed)
    lengths, turns = _legs(data["geometry"]["centre_line"])
    assert 2 <= len(lengths) <= 6
    assert np.all((lengths >= 1.2 - 1e-5) & (lengths <= 3.5 + 1e-5))
    assert np.all((np.abs(turns) >= 20.0 - 1e-3) & (np.abs(turns) <= 150.0 + 1e-3))
    gate = np.asarray(data["exits"][0], dtype=float)    # across the last leg's end
    width = float(np.hypot(*(gate[0] - gate[1])))
    assert 0.6 - 1e-5 <= width <= 1.6 + 1e-5
    _check_starts(data)


@given(seed=SEEDS)
@fuzz_settings(quick=12)
def test_maze_corridors_keep_their_ranges(seed: int) -> None:
    data = fam.corridor("maze", seed)
    _, turns = _legs(data["geometry"]["centre_line"])
    assert np.allclose(np.abs(turns), 90.0, atol=1e-3)
    pts = np.asarray(data["walls"][0]["points"], dtype=float)
    d = np.diff(pts, axis=0)
    assert np.all(np.isclose(d[:, 0], 0.0, atol=1e-5) | np.isclose(d[:, 1], 0.0, atol=1e-5))
    gate = np.asarray(data["exits"][0], dtype=float)
    width = float(np.hypot(*(gate[0] - gate[1])))
    assert 0.7 - 1e-5 <= width <= 1.4 + 1e-5
    kinds = data["geometry"]["junctions"]
    assert 3 <= len(kinds) <= 6 and set(kinds) <= {"L", "U", "T"}
    for stub in data["geometry"]["stub_lengths"]:
        assert 0.4 - 1e-5 <= stub <= 1.5 + 1e-5
    _check_starts(data)


@given(seed=SEEDS)
@fuzz_settings(quick=12)
def test_baffle_corridors_keep_their_ranges(seed: int) -> None:
    data = fam.corridor("baffles", seed)
    tunnel = np.asarray(data["walls"][0]["points"], dtype=float)
    width = float(tunnel[2, 0] - tunnel[1, 0])
    assert 1.2 - 1e-5 <= width <= 2.2 + 1e-5
    baffles = [np.asarray(w["points"], dtype=float) for w in data["walls"][1:]]
    assert 2 <= len(baffles) <= 5
    ys = [b[0, 1] for b in baffles]
    for b in baffles:
        passage = width - abs(b[1, 0] - b[0, 0])
        assert 0.6 - 1e-5 <= passage <= 1.0 + 1e-5
    gaps = np.diff(ys)
    assert np.all((gaps >= 0.8 - 1e-5) & (gaps <= 1.8 + 1e-5))
    sides = [b[0, 0] < 0 for b in baffles]
    assert all(a != b for a, b in itertools.pairwise(sides))   # alternate
    _check_starts(data)


@given(seed=SEEDS)
@fuzz_settings(quick=12)
def test_tapered_corridors_keep_their_ranges(seed: int) -> None:
    data = fam.corridor("tapered", seed)
    left, right = _one_wall_sides(data)
    widths = right[:, 0] - left[:, 0]
    narrow = float(widths.min())
    assert 0.5 - 1e-5 <= narrow <= 1.2 + 1e-5
    assert 1.0 - 1e-4 <= widths[0] / narrow <= 3.0 + 1e-4
    assert 1.0 - 1e-4 <= widths[-1] / narrow <= 3.0 + 1e-4
    for side in (left, right):
        d = np.diff(side, axis=0)
        assert np.all(np.abs(d[:, 0]) <= d[:, 1] + 1e-5)   # at most 45 deg off the axis
    _check_starts(data)


@given(seed=SEEDS)
@fuzz_settings(quick=12)
def test_blind_corridors_keep_their_ranges(seed: int) -> None:
    data = fam.corridor("blind", seed)
    stretches = data["geometry"]["textureless"]
    assert 1 <= len(stretches) <= 3
    assert data["geometry"]["base_family"] in fam.BASE_FAMILIES
    for s in stretches:
        assert s["side"] in ("left", "right") and s["at"] in ("corner", "straight")
        assert s["length"] <= 3.0 + 1e-5
    blank = [np.asarray(w["points"], dtype=float) for w in data["walls"]
             if w.get("textured") is False]
    assert blank
    blank_length = sum(float(np.sum(np.hypot(*np.diff(b, axis=0).T))) for b in blank)
    assert blank_length <= sum(s["length"] for s in stretches) + 1e-4
    assert blank_length >= max(s["length"] for s in stretches) - 1e-4
    _check_starts(data)


# ---------------------------------------------------------------------------------------------
# Seed ranges


def test_the_splits_are_disjoint_and_searches_cannot_draw_the_test_range() -> None:
    names = list(fam.SPLITS)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not set(fam.SPLITS[a]) & set(fam.SPLITS[b])
    assert fam.search_seeds("train", 3) == [0, 1, 2]
    assert fam.search_seeds("validation", 2) == [10_000, 10_001]
    assert fam.test_seeds(2) == [1_000_000, 1_000_001]
    with pytest.raises(fam.SplitError, match=r"split: a search draws corridors from train or "
                                             r"validation, not 'test'"):
        fam.search_seeds("test", 1)
    with pytest.raises(fam.SplitError, match=r"corridor seed 1000005 lies in the test range"):
        fam.check_search_seeds([7, 1_000_005])
    with pytest.raises(fam.SplitError, match=r"do not fit its 10,000 seeds"):
        fam.search_seeds("train", 10_001)


# ---------------------------------------------------------------------------------------------
# The command, the pictures


def test_worlds_generate_writes_files_that_load_and_fly(tmp_path: Path, capsys) -> None:
    out = tmp_path / "worlds"
    assert main(["worlds", "generate", "--family", "tapered", "--count", "2", "--seed", "40",
                 "--out", str(out)]) == 0
    files = sorted(out.glob("*.yaml"))
    assert [f.name for f in files] == ["tapered_40.yaml", "tapered_41.yaml"]
    assert yaml.safe_load(files[0].read_text()) == fam.corridor("tapered", 40)
    capsys.readouterr()
    rc = main(["run", "--world", str(files[0]), "--start-set", "entrance", "--seed", "1",
               "--no-record", "--quiet", "--duration", "60", "--jobs", "1"])
    text = capsys.readouterr().out
    assert rc in (0, 1) and "of 3 flights exited the corridor" in text


@pytest.mark.parametrize(("args", "message"), [
    (["--family", "spiral"], "--family: 'spiral' is not a family"),
    (["--family", "maze", "--count", "0"], "--count: 0 must be a positive integer"),
    (["--family", "maze", "--seed", "-3"], "--seed: -3 is not a corridor seed"),
])
def test_worlds_generate_bad_flags_are_one_line_errors(tmp_path: Path, capsys, args,
                                                       message) -> None:
    rc = main(["worlds", "generate", "--out", str(tmp_path / "w"), *args])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and err.count("\n") == 1


def test_the_flight_plot_keeps_textureless_walls_apart_and_unwraps_the_heading() -> None:
    from types import SimpleNamespace

    world = fam.corridor_world("blind", 4)
    n = 5
    log = SimpleNamespace(t=np.arange(n) * 0.01, x=np.zeros(n), y=np.zeros(n),
                          psi=np.array([3.0, 3.1, -3.1, -3.0, -2.9]), v_f=np.zeros(n),
                          v_s=np.zeros(n), setpoint=np.full(n, 3.0), of_tick=np.zeros(0),
                          of=np.zeros((0, 8)), fx=np.zeros(n), fy=np.zeros(n), tz=np.zeros(n))
    s = series_from_log(log, world)
    assert len(s.textureless) == sum(not t for t in world.textured) > 0
    assert len(s.walls) + len(s.textureless) == len(world.wall_polylines())
    heading = unwrapped_heading(s.psi, np.unwrap(s.setpoint))
    assert np.all(np.abs(np.diff(heading)) < 0.2)            # no jump at +-180 deg
    assert heading[-1] == pytest.approx(2.0 * math.pi - 2.9)
    # a heading one turn away from its set-point is brought next to it
    assert unwrapped_heading(np.array([0.1]), np.array([2.0 * math.pi]))[0] == pytest.approx(
        0.1 + 2.0 * math.pi)


def test_a_bag_of_a_textureless_world_keeps_its_textureless_walls_apart(tmp_path: Path) -> None:
    from hovercraft_sim.data.plots import plot_series, read_series
    from hovercraft_sim.data.recording import write_flight_bag
    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.sim.simulator import SimParams

    world = load_world("textureless")
    result = fly(world, world.start_sets["entrance"].poses[7], seed=0, duration=2.0,
                 keep_log=True)
    bag = write_flight_bag(result, world, tmp_path / "bag", SimParams())
    s = read_series(bag)
    blank = [p for p, t in zip(world.wall_polylines(), world.textured, strict=True) if not t]
    assert len(s.textureless) == len(blank) == 2
    assert all(np.allclose(a, b) for a, b in zip(s.textureless, blank, strict=True))
    assert len(s.walls) == len(world.wall_polylines()) - 2
    assert plot_series(s, tmp_path / "flight.png").stat().st_size > 0
