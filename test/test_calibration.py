"""hovercraft calibrate: the search over the values the paper leaves open."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hovercraft_sim.commands.cli import main
from hovercraft_sim.data.config import load_params
from hovercraft_sim.runs import calibration as cal


def test_every_unknown_names_a_parameter_and_its_basis() -> None:
    from hovercraft_autopilot.params import flatten
    from hovercraft_sim.data.config import NODE_CLASSES

    for u in (*cal.UNKNOWNS, *cal.MORE_UNKNOWNS):
        names = {n for n, _, _ in flatten(NODE_CLASSES[u.node])}
        assert u.name in names, u.key
        assert u.low < u.high and u.basis
    defaults = cal.defaults_of(cal.UNKNOWNS, {})
    sim, ap = load_params(None)
    assert defaults["simulator.hovercraft.zeta"] == sim.hovercraft.zeta
    assert defaults["heading_lock.k_psi"] == ap.heading_lock.k_psi


def test_more_unknowns_are_searched_by_name_only() -> None:
    assert [u.key for u in cal.unknowns_named(None)] == [u.key for u in cal.UNKNOWNS]
    (u,) = cal.unknowns_named(["simulator.hovercraft.coriolis_factor"])
    assert (u.low, u.high) == (1.0, 2.0)
    assert cal.defaults_of([u], {}) == {u.key: load_params(None)[0].hovercraft.coriolis_factor}


def test_pareto_front() -> None:
    points = [(3, 5.0), (1, 9.0), (2, 5.0), (1, 9.0), (0, 12.0), (4, 1.0), (2, 7.0)]
    # (3, 5) is dominated by (2, 5), (2, 7) by (2, 5); the repeated (1, 9) counts once
    assert cal.pareto_front(points) == [4, 1, 2, 5]
    assert cal.pareto_front([(1, 1.0)]) == [0]


def test_claim_distance_in_tolerances() -> None:
    row = {"rule": "abs", "within": True, "ours": 0.50, "valid": True, "paper": 0.48,
           "tolerance": 0.03}
    assert cal.claim_distance(row) == pytest.approx(2 / 3)
    assert cal.claim_distance({**row, "ours": 9.0, "within": False}) == cal.CLAIM_CAP
    assert cal.claim_distance({**row, "rule": "info"}) is None
    assert cal.claim_distance({**row, "rule": "true", "within": False}) == 1.0
    rel = {**row, "rule": "rel", "tolerance": 0.2, "paper": 0.30, "ours": 0.33}
    assert cal.claim_distance(rel) == pytest.approx(0.5)


@pytest.mark.slow
def test_a_small_search_writes_its_report_and_a_loadable_parameter_file(tmp_path: Path) -> None:
    report = cal.calibrate(tmp_path, trials=2, seeds=(), quick=True, held_out=["tjunction"],
                           held_out_seeds=(0,), jobs=2, progress=False, log=lambda _m: None)
    first, best = report["trials"][0], report["best"]
    assert first["values"] == cal.defaults_of(cal.UNKNOWNS, {})      # the start is enqueued
    assert best["score"] == min(t["score"] for t in report["trials"])
    assert best["n_failed"] == sum(best["failed"].values())
    sim, ap = load_params(tmp_path / "calibrated.yaml")
    assert sim.hovercraft.zeta == pytest.approx(best["values"]["simulator.hovercraft.zeta"])
    assert ap.intersaccadic.forward_scale == pytest.approx(
        best["values"]["intersaccadic.forward_scale"])
    on_disk = json.loads((tmp_path / "calibration.json").read_text())
    assert on_disk["best_trial"] == report["best_trial"]
    gen = on_disk["generalisation"]["best"]["tjunction"]
    assert sum(gen.values()) == 15
    assert "| tjunction |" in (tmp_path / "calibration.md").read_text()


def test_a_pareto_search_reports_its_front(tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    # The flights are the small search's (above); here a made-up trade-off between the two
    # objectives stands in for them, so that the front has several members.
    def evaluate(values, workdir, **_kw) -> cal.Evaluation:
        z = values["simulator.hovercraft.zeta"]
        failed, distance = round(10 * (1.5 - z)), 30.0 * z
        return cal.Evaluation(dict(values), cal.FAIL_WEIGHT * failed + distance, 100, failed,
                              33 - failed, 33, distance)

    held: list[str] = []
    monkeypatch.setattr(cal, "evaluate", evaluate)
    monkeypatch.setattr(cal, "held_out_exits", lambda values, workdir, *, tag, worlds, **_kw:
                        held.append(tag) or {w: {"exited": 3} for w in worlds})
    flown: list[str] = []
    monkeypatch.setattr(cal, "map_rates", lambda values, workdir, *, worlds, n, tag, **_kw:
                        flown.append(tag) or {w: values["heading_lock.k_psi"] / 2 for w in worlds})
    report = cal.calibrate(tmp_path, trials=12, seeds=(), held_out=["tjunction"],
                           progress=False, pareto=True, front_maps=("s_turn",),
                           log=lambda _m: None)
    trials = report["trials"]
    points = [(t["n_failed"], t["distance"]) for t in trials]
    front = report["front"]
    assert front == cal.pareto_front(points) and front
    for i in front:                       # nothing on the front is dominated
        assert not any(a <= points[i][0] and b <= points[i][1] and (a, b) != points[i]
                       for a, b in points)
    best = report["best_trial"]
    assert best in front
    assert points[best] == min(points[i] for i in front)      # fewest failures, then distance
    assert report["closest_trial"] == min(front, key=lambda i: (points[i][1], points[i][0]))
    assert len(front) >= 3 and report["closest_trial"] != best
    assert held == ["held_out_start", "held_out_best", "held_out_closest"]
    for t in trials:
        assert t["score"] == pytest.approx(cal.FAIL_WEIGHT * t["n_failed"] + t["distance"])
    assert (tmp_path / "pareto.png").stat().st_size > 10_000
    md = (tmp_path / "calibration.md").read_text()
    assert "The front" in md and "| world | start | best | closest |" in md
    assert "| map s_turn |" in md
    members = list(dict.fromkeys([0, *front]))
    assert flown == [f"map_{i:03d}" for i in members]
    assert set(report["maps"]) == {str(i) for i in members}
    for i in members:
        rate = trials[i]["values"]["heading_lock.k_psi"] / 2
        assert report["maps"][str(i)] == {"s_turn": rate}
        assert f" {100 * rate:.1f} % |" in md
    assert all(f"\n| {i if i else '0 (start)'} | {points[i][0]} |" in md for i in front)
    sim, _ = load_params(tmp_path / "calibrated.yaml")
    assert sim.hovercraft.zeta == pytest.approx(trials[best]["values"]["simulator.hovercraft.zeta"])


@pytest.mark.parametrize(("args", "message"), [
    (["--trials", "0"], "--trials: must be at least 1"),
    (["--range", "heading_lock.k_psi=2:1"], "--range: 'heading_lock.k_psi=2:1'"),
    (["--range", "simulator.nope=1:2"], "--range: 'simulator.nope'"),
    (["--unknowns", "heading_lock.k1"], "--unknowns: 'heading_lock.k1'"),
    (["--seeds", "1,x"], "--seeds: '1,x'"),
    (["--front-maps", "s_turn,nowhere"], "--front-maps: "),
    (["--front-map-n", "0"], "--front-map-n: must be at least 1"),
])
def test_bad_flags_are_one_line_errors(tmp_path: Path, capsys, args, message) -> None:
    rc = main(["calibrate", "--out", str(tmp_path / "c"), "--no-progress", *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err and err.count("\n") == 1
