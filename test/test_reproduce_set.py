"""``hovercraft reproduce --set``: the run's parameter overrides reach every flight that flies
the run's parameters (experiments, maps, scaled and geometry variants), not the variants
that fly a shipped file of their own, and a bad one is refused before any flight."""

from __future__ import annotations

from pathlib import Path

import pytest

from hovercraft_sim.commands import cli
from hovercraft_sim.runs.batch import load_job_params
from hovercraft_sim.runs.reproduce import run_experiments
from hovercraft_sim.runs.reproduce.experiments import EXP, VARIANTS, make_jobs

ZETA = "simulator.hovercraft.zeta"
VARIANT = {v.key: v for v in VARIANTS}


def zeta_of(job) -> float:
    """[kg/s] the surge/sway friction a job flies."""
    return load_job_params(job.params_file, job.set_params)[0].hovercraft.zeta


def test_overrides_reach_the_nominal_and_scaled_flights_only() -> None:
    over = ((ZETA, 0.5),)
    (nominal,) = make_jobs([EXP["steady"]], True, None, None, False, over)
    assert zeta_of(nominal) == 0.5
    (half,) = make_jobs([EXP["steady"]], True, VARIANT["zeta_half"], None, False, over)
    assert zeta_of(half) == 0.25                     # scaled from the --set value
    (robust,) = make_jobs([EXP["steady"]], True, VARIANT["robust"], None, False, over)
    assert robust.set_params == ()                   # its shipped file, as shipped
    assert zeta_of(robust) != 0.5
    (plain,) = make_jobs([EXP["steady"]], True, None, None, False)
    assert zeta_of(plain) not in (0.5, 0.25)


def test_an_override_changes_the_flight() -> None:
    base = run_experiments(quick=True, experiments=[EXP["steady"]], sensitivity=False,
                           progress=False)
    slow = run_experiments(quick=True, experiments=[EXP["steady"]], sensitivity=False,
                           progress=False, set_params=((ZETA, 2.0),))
    (f0,), (f1,) = base.groups["steady"], slow.groups["steady"]
    assert f1.mean_speed < f0.mean_speed             # more friction, slower cruise


def test_a_bad_override_is_refused_before_any_flight(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["reproduce", "--quick", "--out", str(tmp_path / "r"),
                     "--set", "simulator.hovercraft.zeta=-1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "simulator.hovercraft.zeta" in err[0] and "-1" in err[0], err
    assert not (tmp_path / "r" / "results.json").exists()
