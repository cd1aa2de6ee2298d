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

    for u in cal.UNKNOWNS:
        names = {n for n, _, _ in flatten(NODE_CLASSES[u.node])}
        assert u.name in names, u.key
        assert u.low < u.high and u.basis
    defaults = cal.defaults_of(cal.UNKNOWNS, {})
    sim, ap = load_params(None)
    assert defaults["simulator.hovercraft.zeta"] == sim.hovercraft.zeta
    assert defaults["heading_lock.k_psi"] == ap.heading_lock.k_psi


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


@pytest.mark.parametrize(("args", "message"), [
    (["--trials", "0"], "--trials: must be at least 1"),
    (["--range", "heading_lock.k_psi=2:1"], "--range: 'heading_lock.k_psi=2:1'"),
    (["--range", "simulator.nope=1:2"], "--range: 'simulator.nope'"),
    (["--unknowns", "heading_lock.k1"], "--unknowns: 'heading_lock.k1'"),
    (["--seeds", "1,x"], "--seeds: '1,x'"),
])
def test_bad_flags_are_one_line_errors(tmp_path: Path, capsys, args, message) -> None:
    rc = main(["calibrate", "--out", str(tmp_path / "c"), "--no-progress", *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err and err.count("\n") == 1
