"""hovercraft generalise: Wilson intervals, the blind family's verdicts, the report, and the
searches kept off the test range."""

from __future__ import annotations

import ast
import importlib.util
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import binomtest

from hovercraft_sim.commands.cli import main
from hovercraft_sim.runs import calibration as cal
from hovercraft_sim.runs import generalise as gen
from hovercraft_sim.world import families as fam
from hovercraft_sim.world.base import HULL_LENGTH, HULL_WIDTH
from hovercraft_sim.world.vector import VectorWorld

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(("k", "n"), [(0, 1), (1, 1), (0, 10), (3, 10), (10, 10), (274, 300),
                                      (218, 300), (8, 63), (995, 1002), (1, 1002)])
def test_the_wilson_interval_is_scipys(k: int, n: int) -> None:
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = gen.wilson_interval(k, n)
    assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)


def test_the_wilson_interval_of_no_flight_is_unknown() -> None:
    assert all(math.isnan(v) for v in gen.wilson_interval(0, 0))


# ---------------------------------------------------------------------------------------------
# The blind family's verdict


def _tunnel(right_textured: bool) -> VectorWorld:
    """A 1 m corridor north whose right wall x = 0.5 m is textureless for y in [1, 3] m when
    ``right_textured`` is False (the rest of that wall, and the left wall, textured)."""
    return VectorWorld([np.array([[-0.5, 6.0], [-0.5, 0.0], [0.5, 0.0], [0.5, 1.0]]),
                        np.array([[0.5, 1.0], [0.5, 3.0]]),
                        np.array([[0.5, 3.0], [0.5, 6.0]])],
                       textured=[True, right_textured, True], validate=False)


def _log(poses: list[tuple[float, float, float]], dt: float = 1.0 / 12.0) -> SimpleNamespace:
    """A log with one eye refresh at each of ``poses``."""
    n = len(poses)
    x, y, psi = (np.array(v, dtype=float) for v in zip(*poses, strict=True))
    return SimpleNamespace(t=np.arange(n) * dt, x=x, y=y, psi=psi, of_tick=np.arange(n))


HULL = (HULL_LENGTH, HULL_WIDTH)


def test_a_crash_into_a_wall_seen_only_where_it_is_textureless_is_unobservable() -> None:
    # heading north-east into the blank stretch: the right-hand facets meet it at 1 < y < 3 m
    poses = [(0.0, 1.5 + 0.05 * k, math.radians(60.0)) for k in range(12)]
    end = (0.35, 1.7, math.radians(60.0))
    world = _tunnel(right_textured=False)
    v = gen.blind_verdict(world, _log(poses), end, HULL, max_range=1.2)
    segs = gen._wall_segments(world)[0]
    assert segs[v.segment].tolist() == [0.5, 1.0, 0.5, 3.0] and v.wall == 1
    assert v.rays_met > 0 and v.rays_textured == 0 and v.unobservable
    assert v.face_met >= v.rays_met and v.face_textured == 0 and v.unobservable_face


def test_the_strict_reading_counts_the_textured_rest_of_a_straight_wall() -> None:
    world = _tunnel(right_textured=False)
    # rays of 8 m reach the textured part of the same straight wall beyond y = 3 m
    v = gen.blind_verdict(world, _log([(0.0, 1.5 + 0.05 * k, math.radians(60.0))
                                       for k in range(12)]),
                          (0.35, 1.7, math.radians(60.0)), HULL, max_range=8.0)
    assert v.unobservable                               # the blank wall itself: no texture
    assert v.face_textured > 0 and not v.unobservable_face


def test_a_crash_into_a_textured_wall_is_the_autopilots() -> None:
    v = gen.blind_verdict(_tunnel(right_textured=True), _log([(0.0, 1.5, 1.0)]),
                          (0.35, 1.7, 1.0), HULL, max_range=1.2)
    assert v.rays_met > 0 and v.rays_met == v.rays_textured
    assert not v.unobservable and not v.unobservable_face


def test_only_the_last_two_seconds_count() -> None:
    world = _tunnel(right_textured=False)
    end = (0.35, 1.7, math.radians(60.0))
    # 3 s of refreshes: the first second looks at the blank stretch, the last two look back
    # down the corridor (no ray meets it): a wall not in view is the autopilot's failure
    early = [(0.0, 1.5 + 0.05 * k, math.radians(60.0)) for k in range(12)]
    late = [(0.0, 0.5, -math.radians(90.0))] * 26
    v = gen.blind_verdict(world, _log(early + late), end, HULL, max_range=1.2)
    assert v.rays_met == 0 and not v.unobservable
    assert gen.blind_verdict(world, _log(early + late), end, HULL, max_range=1.2,
                             window=3.5).unobservable
    # and the strict reading: the textured part seen only in the first second is forgotten
    seen_early = [(0.0, 4.5, -math.radians(60.0))] * 12
    late = [(0.0, 1.5 + 0.02 * k, math.radians(60.0)) for k in range(26)]
    assert gen.blind_verdict(world, _log(seen_early + late), end, HULL,
                             max_range=1.2).unobservable_face
    assert not gen.blind_verdict(world, _log(seen_early + late), end, HULL, max_range=1.2,
                                 window=3.5).unobservable_face


def test_the_wall_face_joins_a_straight_wall_cut_into_pieces() -> None:
    segs = gen._wall_segments(_tunnel(right_textured=False))[0]
    k = [s.tolist() for s in segs].index([0.5, 1.0, 0.5, 3.0])
    face = {tuple(segs[j]) for j in gen.wall_face(segs, k)}
    assert face == {(0.5, 0.0, 0.5, 1.0), (0.5, 1.0, 0.5, 3.0), (0.5, 3.0, 0.5, 6.0)}


# ---------------------------------------------------------------------------------------------
# The report


def test_a_small_report_counts_every_flight_with_its_interval(tmp_path: Path) -> None:
    report = gen.generalise(["tapered", "blind"], [("defaults", None)], count=2, jobs=1,
                            out=tmp_path, progress=False)
    rows = {r["family"]: r for r in report["rows"]}
    for f, row in rows.items():
        runs = [r for r in report["runs"] if r["family"] == f]
        assert row["flights"] == len(runs) == 2 * fam.START_COUNT
        assert {r["corridor"] for r in runs} == set(fam.test_seeds(2))
        assert row["exited"] == sum(r["kind"] == "exited" for r in runs)
        assert sum(row["kinds"].values()) == row["flights"]
        assert row["wilson_95"] == [round(v, 4) for v in
                                    gen.wilson_interval(row["exited"], row["flights"])]
    b = rows["blind"]["blind"]
    assert b["unobservable"] + b["autopilot"] == b["failures"] == (
        rows["blind"]["flights"] - rows["blind"]["exited"])
    assert "blind" not in rows["tapered"]
    for name in ("generalise.json", "generalise.md", "generalise_tapered.png",
                 "generalise_blind.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert json.loads((tmp_path / "generalise.json").read_text())["seeds"] == [1_000_000,
                                                                               1_000_001]


@pytest.mark.parametrize(("args", "message"), [
    (["--families", "polyline,spiral"], "--families: 'spiral' is not a family"),
    (["--count", "0"], "--count: 0 must be a positive integer"),
    (["--count", "10001"], "--count: 10001 exceeds the 10,000 corridors of the test range"),
    (["--jobs", "0"], "--jobs: 0 must be a positive integer"),
    (["--params", "/nonexistent/p.yaml"], "--params: "),
    (["--cluster", "nowhere"], "--cluster: 'nowhere'"),
])
def test_bad_flags_are_one_line_errors(tmp_path: Path, capsys, args, message) -> None:
    rc = main(["generalise", "--out", str(tmp_path / "g"), "--quiet", *args])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and err.count("\n") == 1


def test_help_lists_the_flags(capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["generalise", "--help"])
    out = capsys.readouterr().out
    assert e.value.code == 0
    for flag in ("--families", "--params", "--count", "--jobs", "--cluster", "--out"):
        assert flag in out


# ---------------------------------------------------------------------------------------------
# No search draws from the test range


def _tune_robust():
    spec = importlib.util.spec_from_file_location("tune_robust", ROOT / "bench" /
                                                  "tune_robust.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture()
def recorded(monkeypatch) -> list[gen.CorridorTask]:
    """The tasks the searches hand the batch engine (flown as no flights)."""
    tasks: list[gen.CorridorTask] = []

    def run_tasks(fn, items, sizes, **kwargs):
        tasks.extend(items)
        return [[] for _ in items]

    monkeypatch.setattr(gen, "run_tasks", run_tasks)
    return tasks


def test_the_searches_fly_only_training_and_validation_corridors(recorded) -> None:
    tune = _tune_robust()
    cal.family_evaluation(None, ("maze", "blind"), "train", 5)
    cal.family_evaluation(None, ("maze",), "validation", 4)
    tune.family_rates(None, ("polyline",), "train", 3)
    tune.family_rates(None, ("polyline",), "validation", 2)
    seeds = [s for t in recorded for s in t.seeds]
    assert len(seeds) == 2 * 5 + 4 + 3 + 2
    assert all(t.search for t in recorded)
    assert all(s in fam.SPLITS["train"] or s in fam.SPLITS["validation"] for s in seeds)
    for search in (lambda: cal.family_evaluation(None, ("maze",), "test", 1),
                   lambda: tune.family_rates(None, ("maze",), "test", 1),
                   lambda: gen.fly_split(None, ("maze",), "test", 1)):
        with pytest.raises(fam.SplitError, match="not 'test'"):
            search()
    assert len(recorded) == 5                       # nothing more was handed on


def test_a_search_task_refuses_a_test_seed_in_the_worker() -> None:
    task = gen.CorridorTask("maze", (3, fam.SPLITS["test"][0]), (("p", None),), search=True)
    with pytest.raises(fam.SplitError, match="lies in the test range"):
        gen.fly_corridors(task)


def test_no_search_names_the_test_range() -> None:
    """The search entry points reach family corridors only through the guarded helpers."""
    for path in (ROOT / "hovercraft_sim" / "runs" / "calibration.py",
                 ROOT / "bench" / "tune_robust.py"):
        tree = ast.parse(path.read_text())
        called = {n.func.attr if isinstance(n.func, ast.Attribute) else getattr(n.func, "id", "")
                  for n in ast.walk(tree) if isinstance(n, ast.Call)}
        assert not called & {"test_seeds", "split_seeds", "generalise", "plan_tasks",
                             "fly_tasks", "fly_corridors"}, path
        assert "fly_split" in called or "family_evaluation" in called, path
        strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)}
        assert "test" not in strings, path


# ---------------------------------------------------------------------------------------------
# The targets for robust.yaml (#24), measured on the test range; not met


MEASURED = {
    "polyline": "85.3 % (83.0-87.4 %), 22 timeouts of 1,002",
    "maze": "90.8 % (88.9-92.5 %), 30 timeouts of 1,002",
    "baffles": "87.2 % (85.0-89.1 %), 53 timeouts of 1,002",
}


@pytest.mark.parametrize("family", list(MEASURED))
def test_robust_yaml_meets_98_percent_without_a_timeout(family: str, request) -> None:
    request.applymarker(pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
        f"measured: robust.yaml on {family}'s 334 test corridors {MEASURED[family]} "
        "(target >= 98 %, no timeout; docs/model.md, 'How it generalises: corridor "
        "families')")))
    report = gen.generalise([family], [("robust", str(ROOT / "config" / "robust.yaml"))],
                            count=20, progress=False)
    row = report["rows"][0]
    assert row["rate"] >= 0.98 and row["kinds"].get("timed_out", 0) == 0


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured: robust.yaml on blind's 334 test corridors: the autopilot's failures 3.4 % "
    "(2.4-4.7 %) of 1,002 flights, 48.6 % (45.5-51.7 %) in the strict reading (target "
    "<= 2 %)"))
def test_robust_yaml_fails_at_most_2_percent_of_blind_flights_by_its_own_fault() -> None:
    report = gen.generalise(["blind"], [("robust", str(ROOT / "config" / "robust.yaml"))],
                            count=20, progress=False)
    assert report["rows"][0]["blind"]["autopilot_rate"] <= 0.02
