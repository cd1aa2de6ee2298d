"""The blind side (beyond the paper, #24): one side's facets read no flow (a textureless wall,
or nothing in range) while the other side's do.  The forward loop's mechanisms for it
(``IntersaccadicParams.silent_side_share``), checked against an
oracle, off in the paper's reading, on in config/robust.yaml (docs/model.md, "Beyond the
paper")."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import FACET_NAMES, L30, L45, L90, R30, R45, R90
from hovercraft_autopilot.intersaccadic import DualOFRegulator, IntersaccadicParams
from hovercraft_autopilot.schemas import AUTOPILOT_SCHEMAS
from hovercraft_sim.data.config import load_params

ROOT = Path(__file__).resolve().parents[1]
TIMES = np.arange(0.0, 4.0, 1.0 / 12.0)


def flows(left: tuple[float, float, float], right: tuple[float, float, float]) -> list[float]:
    """The 8 OF magnitudes [rad/s] with the +-30, +-45, +-90 deg facets of each side given
    (the +-15 deg facets read 0: the intersaccadic layer does not read them)."""
    of = [0.0] * len(FACET_NAMES)
    of[L30], of[L45], of[L90] = left
    of[R30], of[R45], of[R90] = right
    return of


def seen_side(t: float) -> tuple[float, float, float]:
    """A left wall whose flow changes with time [rad/s] (a craft that speeds up and drifts)."""
    return (0.05 + 0.02 * t, 0.3 + 0.1 * math.sin(t), 0.9 + 0.2 * t)


def run(p: IntersaccadicParams, of_at) -> list[tuple[float, float]]:
    reg = DualOFRegulator(p)
    return [(o.u_f, o.u_s) for o in (reg.update(t, of_at(t)) for t in TIMES)]


def test_the_blind_side_is_off_in_the_paper_reading() -> None:
    p = IntersaccadicParams()
    assert p.silent_side_share == 0.0
    for name in ("hovercraft.yaml", "paper_literal.yaml"):
        _, ap = load_params(ROOT / "config" / name)
        assert ap.intersaccadic.silent_side_share == 0.0, name


def test_robust_yaml_turns_the_blind_side_on() -> None:
    _, ap = load_params(ROOT / "config" / "robust.yaml")
    i = ap.intersaccadic
    assert 0.0 < i.silent_side_share <= 1.0


@pytest.mark.parametrize("share", [1.0, 0.4])
def test_a_silent_side_reads_as_share_of_the_seen_side(share: float) -> None:
    """Oracle: a regulator with the mechanism, its right side silent, commands what the
    paper's regulator commands when the right side reads ``share`` times the left side's
    flow on every facet (Eq. 5 is a max of positive gains, so the right side's feedback is
    ``share`` times the left's, and the sum is (1 + share) times the left's)."""
    blind = run(IntersaccadicParams(silent_side_share=share),
                lambda t: flows(seen_side(t), (0.0, 0.0, 0.0)))
    oracle = run(IntersaccadicParams(),
                 lambda t: flows(seen_side(t), tuple(share * v for v in seen_side(t))))
    np.testing.assert_allclose(blind, oracle, rtol=1e-12, atol=1e-15)
    # and it is not the paper's regulator on the silent side
    plain = run(IntersaccadicParams(), lambda t: flows(seen_side(t), (0.0, 0.0, 0.0)))
    assert max(abs(a[0] - b[0]) for a, b in zip(blind, plain, strict=True)) > 0.05


def test_the_share_is_mirror_symmetric_and_leaves_two_seen_sides_alone() -> None:
    p = IntersaccadicParams(silent_side_share=0.7)
    left = run(p, lambda t: flows(seen_side(t), (0.0, 0.0, 0.0)))
    right = run(p, lambda t: flows((0.0, 0.0, 0.0), seen_side(t)))
    np.testing.assert_allclose([u for u, _ in left], [u for u, _ in right], rtol=1e-12)
    np.testing.assert_allclose([s for _, s in left], [-s for _, s in right], rtol=1e-12)
    both = lambda t: flows(seen_side(t), (0.1, 0.2, 0.5 + 0.1 * t))     # noqa: E731
    assert run(p, both) == run(IntersaccadicParams(), both)
    nothing = lambda t: flows((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))          # noqa: E731
    assert run(p, nothing) == run(IntersaccadicParams(), nothing)


def test_the_nodes_declare_the_blind_side() -> None:
    names = {d.name for d in AUTOPILOT_SCHEMAS["intersaccadic"]()}
    assert "silent_side_share" in names
    with pytest.raises(ParameterError, match=r"silent_side_share: 1\.5 is above"):
        IntersaccadicParams(silent_side_share=1.5)


# ---------------------------------------------------------------------------------------------
# In flight: robust.yaml with and without it on the blind family's training corridors


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured: with the values of the families' second search (#24) the share gains on 60 "
    "validation blind corridors (35.6 % of 180 flights exit against 26.7 % with the share "
    "at 0: bench/sensitivity.py --compare) but not on these 40 training corridors (with "
    "the creep trigger: 43 against 43 of 120 exit; 70 against 71 crash into a wall no facet "
    "saw)"))
def test_the_blind_side_exits_more_blind_corridors(tmp_path: Path) -> None:
    """robust.yaml against robust.yaml with the share at 0 (the ablation of docs/model.md
    on a sample small enough for a test: 40 training corridors, 120 flights each): more
    flights exit with it, fewer crash into a wall they could not see."""
    from hovercraft_sim.runs.generalise import fly_tasks, plan_tasks
    from hovercraft_sim.world.families import search_seeds

    robust = ROOT / "config" / "robust.yaml"
    text = robust.read_text()
    off = tmp_path / "robust_no_share.yaml"
    off.write_text(re.sub(r"(\n\s+silent_side_share:\s*)[0-9.]+", r"\g<1>0.0", text))
    assert load_params(off)[1].intersaccadic.silent_side_share == 0.0
    runs = fly_tasks(plan_tasks(["blind"], search_seeds("train", 40),
                                [("on", str(robust)), ("off", str(off))], search=True),
                     progress=False)
    exited = {k: sum(r.kind == "exited" for r in runs if r.label == k) for k in ("on", "off")}
    unseen = {k: sum(r.unobservable is True for r in runs if r.label == k)
              for k in ("on", "off")}
    assert sum(r.label == "on" for r in runs) == 120
    assert exited["on"] >= exited["off"] + 6, (exited, unseen)
    assert unseen["on"] < unseen["off"], (exited, unseen)
