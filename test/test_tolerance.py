"""``hovercraft tolerance``: exit rate against a disturbance's magnitude, the kept ranges,
the files it writes, and its flags' one-line errors."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import pytest

from hovercraft_sim.commands.cli import main
from hovercraft_sim.runs.tolerance import Point, kept_span, paper_jobs

HAS_DISTURBANCES = importlib.util.find_spec("hovercraft_sim.sim.disturbances") is not None
needs_disturbances = pytest.mark.skipif(
    not HAS_DISTURBANCES, reason="the simulator has no named disturbances yet "
                                 "(hovercraft_sim.sim.disturbances)")
#: the shipped defaults' friction, the value that leaves the craft as it is
ZETA = "0.4518"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def points(rates: list[tuple[float, int]], n: int = 100) -> list[Point]:
    return [Point("p", m, {"exited": k, "timed_out": n - k}) for m, k in rates]


def test_the_kept_range_is_read_from_the_nominal_magnitude() -> None:
    one_sided = points([(0.0, 100), (1.0, 97), (2.0, 96), (3.0, 90), (4.0, 99)])
    assert kept_span(one_sided, 0.95, 0.0) == (0.0, 2.0)    # 4.0 is not reached through 3.0
    assert kept_span(one_sided, 0.99, 0.0) == (0.0, 0.0)
    two_sided = points([(0.8, 90), (0.9, 99), (1.0, 100), (1.1, 96), (1.2, 94)])
    assert kept_span(two_sided, 0.95, 1.0) == (0.9, 1.1)
    assert kept_span(two_sided, 0.99, 1.02) == (0.9, 1.0)   # the magnitude flown nearest
    assert kept_span(points([(0.0, 94), (1.0, 100)]), 0.95, 0.0) is None
    assert kept_span(one_sided, 0.95) == (0.0, 2.0)         # no nominal: the smallest


def test_the_paper_flights_are_reproduces_exits_with_distinct_seeds() -> None:
    one, two = paper_jobs(1), paper_jobs(2)
    assert len(two) == 2 * len(one) and len(one) == 77      # every pose but the steady state
    assert "straight_1m" not in {j.world.label for j in one}
    assert len({(j.world, j.start, j.seed) for j in two}) == len(two)


def test_a_small_run_writes_the_table_and_the_figure(tmp_path: Path, capsys) -> None:
    code, out, err = run(capsys, "tolerance", "--parameter", "simulator.hovercraft.zeta",
                         "--magnitudes", f"0.3,{ZETA}", "--count", "1", "--family",
                         "polyline", "--jobs", "1", "--quiet", "--out", str(tmp_path))
    assert code == 0, err
    report = json.loads((tmp_path / "tolerance.json").read_text())
    assert report["flights_per_magnitude"] == 3
    assert [c["magnitude"] for c in report["curves"]] == [0.3, 0.4518]
    assert all(c["flights"] == 3 for c in report["curves"])
    assert len(report["flights"]) == 6
    rows = list(csv.DictReader((tmp_path / "tolerance.csv").open()))
    assert [(r["magnitude"], r["flights"]) for r in rows] == [("0.3", "3"), ("0.4518", "3")]
    for r in rows:      # the kinds add up to the flights
        kinds = sum(int(r[k]) for k in r if k not in ("params", "parameter", "magnitude", "unit",
                                                      "flights", "exited", "rate",
                                                      "wilson_low", "wilson_high"))
        assert kinds + int(r["exited"]) == int(r["flights"])
    md = (tmp_path / "tolerance.md").read_text()
    assert "| hovercraft | 3 |" in md and ">= 95 %" in md
    assert (tmp_path / "tolerance.png").stat().st_size > 1000
    assert "report:" in out


def _generalise_kinds(tmp_path: Path, capsys) -> list[tuple]:
    code, _, err = run(capsys, "generalise", "--families", "polyline", "--count", "2",
                       "--jobs", "1", "--quiet", "--out", str(tmp_path / "g"))
    assert code == 0, err
    g = json.loads((tmp_path / "g" / "generalise.json").read_text())
    return sorted((r["corridor"], r["index"], r["kind"]) for r in g["runs"])


def _tolerance_kinds(tmp_path: Path, capsys, *sweep: str) -> tuple[list[tuple], list]:
    code, _, err = run(capsys, "tolerance", *sweep, "--count", "2", "--family", "polyline",
                       "--jobs", "1", "--quiet", "--out", str(tmp_path / "t"))
    assert code == 0, err
    t = json.loads((tmp_path / "t" / "tolerance.json").read_text())
    first = t["magnitudes"][0]
    kinds = sorted((int(f["place"].split(":")[1]), f["index"], f["kind"])
                   for f in t["flights"] if f["magnitude"] == first)
    return kinds, t["curves"]


def test_the_nominal_magnitude_flies_generalises_flights(tmp_path: Path, capsys) -> None:
    """At the value that leaves the craft as it is, each flight's outcome is generalise's
    on the same corridor and start, so the rate is generalise's."""
    kinds, curves = _tolerance_kinds(tmp_path, capsys, "--parameter",
                                     "simulator.hovercraft.zeta", "--magnitudes", ZETA)
    assert kinds == _generalise_kinds(tmp_path, capsys)
    g = json.loads((tmp_path / "g" / "generalise.json").read_text())["rows"][0]
    assert (curves[0]["exited"], curves[0]["flights"]) == (g["exited"], g["flights"])


@needs_disturbances
def test_a_disturbance_at_zero_flies_generalises_flights(tmp_path: Path, capsys) -> None:
    kinds, _ = _tolerance_kinds(tmp_path, capsys, "--disturbance", "wind_force",
                                "--magnitudes", "0,0.1")
    assert kinds == _generalise_kinds(tmp_path, capsys)


@needs_disturbances
def test_a_disturbance_sweeps_its_range_by_default(tmp_path: Path, capsys) -> None:
    code, _, err = run(capsys, "tolerance", "--disturbance", "wind_force", "--steps", "2",
                       "--count", "1", "--jobs", "1", "--quiet", "--out", str(tmp_path))
    assert code == 0, err
    report = json.loads((tmp_path / "tolerance.json").read_text())
    assert report["magnitudes"] == [0.0, 0.1]
    assert report["parameter"] == "simulator.disturbances.wind_force"


@needs_disturbances
def test_the_paper_corridors_fly_every_pose_at_every_magnitude(tmp_path: Path, capsys) -> None:
    code, _, err = run(capsys, "tolerance", "--disturbance", "gyro_bias", "--magnitudes",
                       "0,3", "--worlds", "paper", "--count", "1", "--jobs", "1", "--quiet",
                       "--out", str(tmp_path))
    assert code == 0, err
    report = json.loads((tmp_path / "tolerance.json").read_text())
    assert report["flights_per_magnitude"] == 77 and report["unit"] == "deg/s"
    assert report["magnitudes"] == [0.0, 3.0]
    places = {f["place"] for f in report["flights"]}
    assert places == {"bend45", "lmaze_0.8", "lmaze_1.0", "lmaze_1.2", "tapered", "s_turn",
                      "u_turn"}
    # 3 deg/s of gyro bias: a steady heading error of b K_g / (K_psi K_c) = 2.2 deg, more
    # than the saccade lock's end error (2 deg): the first lock never releases
    at_3 = [f for f in report["flights"] if f["magnitude"] == 3.0]
    assert all(f["kind"] == "stuck" for f in at_3)


@pytest.mark.parametrize("argv,needle", [
    (["--disturbance", "no_such_thing"], "--disturbance"),
    (["--parameter", "simulator.hovercraft.zeta"], "give --magnitudes"),
    (["--parameter", "zeta", "--magnitudes", "1"], "--parameter"),
    (["--parameter", "simulator.hovercraft.zetta", "--magnitudes", "1"], "zetta"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.4,x"], "--magnitudes"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.5,0.4"], "ascending"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "-1"], "-1"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.4", "--steps", "3"],
     "--steps"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.4", "--count", "0"],
     "--count"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.4", "--family", "nope"],
     "nope"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.4", "--worlds", "all"],
     "--worlds"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.4", "--worlds", "paper",
      "--family", "maze"], "--worlds"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.4", "--params",
      "/no/such.yaml"], "/no/such.yaml"),
    ([], "--disturbance"),
    (["--disturbance", "wind_force", "--parameter", "simulator.hovercraft.zeta"],
     "--disturbance"),
    (["--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.4", "--bogus"], "--bogus"),
], ids=["unknown-disturbance", "no-range", "not-node-name", "unknown-parameter",
        "not-a-number", "descending", "out-of-range", "magnitudes-and-steps", "count",
        "family", "worlds", "worlds-and-family", "params", "neither", "both", "unknown-flag"])
def test_a_bad_flag_exits_2_with_one_line(tmp_path: Path, capsys, argv: list[str],
                                          needle: str) -> None:
    code, _, err = run(capsys, "tolerance", "--out", str(tmp_path), *argv) \
        if "--bogus" not in argv else _argparse_exit(capsys, argv, tmp_path)
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert not list(tmp_path.iterdir())                      # nothing flown, nothing written


def _argparse_exit(capsys, argv: list[str], tmp_path: Path) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as e:
        main(["tolerance", "--out", str(tmp_path), *argv])
    out, err = capsys.readouterr()
    return int(e.value.code), out, err


@needs_disturbances
def test_a_shaping_disturbance_needs_the_one_it_shapes(tmp_path: Path, capsys) -> None:
    """wind_direction alone changes no flight: refused unless the wind is on."""
    argv = ["tolerance", "--disturbance", "wind_direction", "--magnitudes", "0,90",
            "--count", "1", "--jobs", "1", "--quiet", "--out", str(tmp_path / "out")]
    code, _, err = run(capsys, *argv)
    assert code == 2 and "only shapes 'wind_force'" in err and len(err.splitlines()) == 1
    wind = tmp_path / "wind.yaml"
    wind.write_text("simulator:\n  ros__parameters:\n    disturbances.wind_force: 0.01\n")
    code, _, err = run(capsys, *argv, "--craft", str(wind))
    assert code == 0, err
    report = json.loads((tmp_path / "out" / "tolerance.json").read_text())
    assert report["unit"] == "deg" and report["magnitudes"] == [0.0, 90.0]


def test_an_unknown_disturbance_lists_the_known_ones(capsys, tmp_path: Path) -> None:
    code, _, err = run(capsys, "tolerance", "--disturbance", "no_such_thing",
                       "--out", str(tmp_path))
    assert code == 2
    if HAS_DISTURBANCES:
        from hovercraft_sim.sim.disturbances import DISTURBANCES

        assert all(name in err for name in DISTURBANCES), err
    else:
        assert "no named disturbances" in err and "--parameter" in err


# ---------------------------------------------------------------------------------------------
# config/realistic_craft.yaml: the disturbances of a small real craft

ROOT = Path(__file__).resolve().parents[1]
REALISTIC = ROOT / "config" / "realistic_craft.yaml"
ROBUST = ROOT / "config" / "robust.yaml"
FAIL_SAFE = ROOT / "config" / "fail_safe.yaml"
SOURCES = ("assumption", "datasheet class", "Roubieu et al. 2014", "Expert et al. 2011",
           "the paper")


def test_every_value_of_the_realistic_craft_says_where_it_comes_from() -> None:
    import yaml

    doc = yaml.safe_load(REALISTIC.read_text())
    assert list(doc) == ["/**/simulator"]           # the craft, never the autopilot
    values = doc["/**/simulator"]["ros__parameters"]["disturbances"]
    lines = {line.split(":")[0].strip(): line for line in REALISTIC.read_text().splitlines()
             if ":" in line and not line.lstrip().startswith("#")}
    for name in values:
        comment = lines[name].partition("#")[2]
        assert any(s in comment for s in SOURCES), (name, comment)


@needs_disturbances
def test_the_realistic_craft_layers_over_an_autopilot_without_changing_it() -> None:
    import yaml

    from hovercraft_sim.data.config import load_params

    sim, ap = load_params([str(ROBUST), str(REALISTIC)])
    _, robust = load_params(str(ROBUST))
    assert ap == robust
    values = yaml.safe_load(REALISTIC.read_text())["/**/simulator"]["ros__parameters"]
    for name, value in values["disturbances"].items():
        assert getattr(sim.disturbances, name) == pytest.approx(value), name


def test_the_fail_safe_file_switches_the_answers_on_and_changes_no_tuned_value() -> None:
    """config/fail_safe.yaml: the autopilot's answers to a craft that is not ideal, each
    value with its reason; layered over robust.yaml it sets those and keeps every other
    value robust.yaml's; the defaults have each off."""
    import dataclasses

    import yaml

    from hovercraft_autopilot.autopilot import AutopilotParams
    from hovercraft_sim.data.config import load_params

    doc = yaml.safe_load(FAIL_SAFE.read_text())
    assert set(doc) == {"/**/intersaccadic", "/**/heading_lock", "/**/thrust_arbiter"}
    for line in FAIL_SAFE.read_text().splitlines():
        if ":" in line and not line.lstrip().startswith("#") and "ros__parameters" not in line \
                and not line.startswith("/") and line.split(":", 1)[1].strip():
            assert "#" in line, line
    _, ap = load_params([str(ROBUST), str(FAIL_SAFE)])
    _, robust = load_params(str(ROBUST))
    assert (ap.eye_check.stuck_refreshes, ap.heading_lock.gyro_bias_bandwidth,
            ap.heading_lock.fused_heading, ap.battery.cutoff) == (2, 0.3, True, 7.0)
    assert dataclasses.replace(ap, eye_check=robust.eye_check, battery=robust.battery,
                               heading_lock=dataclasses.replace(
                                   ap.heading_lock, gyro_bias_bandwidth=0.0,
                                   fused_heading=False)) == robust
    off = AutopilotParams()
    assert (off.eye_check.stuck_refreshes, off.heading_lock.gyro_bias_bandwidth,
            off.heading_lock.fused_heading, off.battery.cutoff) == (0, 0.0, False, 0.0)


#: robust.yaml on the undisturbed craft, the same 240 flights (docs/model.md, "A craft that
#: is not ideal"): an upper bound of what it can reach on the realistic one
UNDISTURBED = "90.4 % (86.0-93.5 %), 217 of 240; 89.6 % with fail_safe.yaml"


@needs_disturbances
@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured: robust.yaml with config/fail_safe.yaml on the realistic craft 89.6 % "
    "(85.1-92.8 %), 215 of these 240 flights (20 test corridors of polyline, maze, baffles "
    "and tapered, 3 starts each; 85.4 %, 205, without fail_safe.yaml); it misses 97 % on "
    f"the ideal craft already ({UNDISTURBED}); docs/model.md, 'A craft that is not ideal'"))
def test_robust_yaml_on_the_realistic_craft_meets_97_percent() -> None:
    from hovercraft_sim.runs import generalise as gen

    report = gen.generalise(["polyline", "maze", "baffles", "tapered"],
                            [("robust+fail_safe+realistic",
                              (str(ROBUST), str(FAIL_SAFE), str(REALISTIC)))],
                            count=20, progress=False)
    exited = sum(r["exited"] for r in report["rows"])
    flights = sum(r["flights"] for r in report["rows"])
    assert exited / flights >= 0.97
