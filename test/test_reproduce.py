"""The reproduction of section 4 of Serres & Ruffier (2015).

Two layers:

* **The paper's claims**, asserted on the flights of the paper's own start sets (seed = index
  of the flight in its experiment), each against the paper's number with the tolerance of
  docs/reproduction.md.  A claim the model does not meet yet is a strict xfail whose reason
  gives the gap measured at the time of writing; when the model meets it the test XPASSes,
  which fails the suite until the marker is removed.  Tolerances are never widened to pass.
* **The instrument**: the table holds every number, the files are written, --quick works end
  to end, the robustness counts add up, the failure classification on crafted flights, bad
  command-line input.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from no_ros import environment

from hovercraft_autopilot.saccade import SaccadeEvent
from hovercraft_sim.commands.cli import main
from hovercraft_sim.runs import reproduce as rp
from hovercraft_sim.runs import robustness as rb
from hovercraft_sim.sim.flight import FlightLog, FlightResult
from hovercraft_sim.world import shipped_worlds, world_from_dict

DEG = math.pi / 180.0

# The numbers of section 4, written down from the paper (not from the code under test).
PAPER = {
    "steady_vf": 0.48, "steady_d": 0.31,                       # Eqs. 6-7, Figs. 3c-d
    "fig3_s1_t": 6.6, "fig3_s1_amp": 29.0,                     # sec. 4.1
    "fig3_s2_t": 10.0, "fig3_s2_amp": 30.0, "fig3_final_setpoint": 149.0,
    "lmaze_speed_0.8": 0.29, "lmaze_speed_1.0": 0.34, "lmaze_speed_1.2": 0.39,   # sec. 4.2
    "fig4d_speed": 0.35, "fig4d_speed_first": 0.47, "fig4d_min_d": 0.32,
    "fig6_mode": 4.0,                                          # sec. 4.4, Fig. 6e
}
PAPER_SD = {"lmaze_speed_0.8": 0.02, "lmaze_speed_1.0": 0.02, "lmaze_speed_1.2": 0.03,
            "fig4d_speed": 0.21, "fig4d_speed_first": 0.07, "fig4d_min_d": 0.09}


@pytest.fixture(scope="module")
def flights() -> dict[str, list[rp.Flight]]:
    """Every experiment of section 4 at full size, flown once (no sensitivity, no maps)."""
    return rp.run_experiments(quick=False, sensitivity=False, progress=False).groups


def single(groups: dict[str, list[rp.Flight]], key: str) -> rp.Flight:
    i = rp.single_index(rp.EXP[key], rp.EXP[key].spec().load())
    return next(f for f in groups[key] if f.index == i)


# ---------------------------------------------------------------------------------------------
# The paper's claims

EXIT_CASES = [
    pytest.param("fig3", None, id="fig3a-bend45"),
    pytest.param("fig4a", None, id="fig4a-lmaze_0.8"),
    pytest.param("fig4b", None, id="fig4b-lmaze_1.2"),
    pytest.param("fig4c", None, id="fig4c-lmaze_1.0"),
    pytest.param("fig5", None, id="fig5a-tapered"),
    pytest.param("fig6", 8, id="fig6a-s_turn"),
    pytest.param("fig6", 30, id="fig6e-s_turn-n30"),
    pytest.param("u_turn", None, id="u_turn"),
]


@pytest.mark.slow
@pytest.mark.parametrize("key,first", EXIT_CASES)
def test_every_flight_exits_without_collision(flights, key: str, first: int | None) -> None:
    """Section 4: no collision in any experiment; every trajectory leaves through the exit."""
    fl = flights[key][:first] if first else flights[key]
    assert len(fl) == (first or len(flights[key]))
    outcomes = Counter(f.outcome for f in fl)
    assert outcomes["collided"] == 0, outcomes
    assert outcomes["exited"] == len(fl), outcomes


def eq6_eq7(width: float = 1.0) -> tuple[float, float]:
    """Eqs. 6-7 from the paper's set-points (130 and 90 deg/s): V_f [m/s], D [m]."""
    fwd, side = 130.0 * DEG, 90.0 * DEG
    return side * (fwd - side) / fwd * width, (fwd - side) / fwd * width


@pytest.mark.slow
def test_steady_state_matches_eqs_6_7(flights) -> None:
    """Straight 1 m corridor, Fig. 3b's start: over the last 10 s of 50 s, V_f within
    0.03 m/s and the distance to the nearer wall within 0.03 m of Eqs. 6-7."""
    v_pred, d_pred = eq6_eq7()
    assert abs(v_pred - PAPER["steady_vf"]) < 0.005 and abs(d_pred - PAPER["steady_d"]) < 0.005
    f = single(flights, "steady")
    s, ex = f.series, f.extras
    v = s.v_f[s.t >= s.t[-1] - 10.0].mean()
    near = np.fmin(ex["d_left"], ex["d_right"])[ex["t_of"] >= s.t[-1] - 10.0].mean()
    assert abs(v - v_pred) <= 0.03, v
    assert abs(near - d_pred) <= 0.03, near


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    'Fig. 3b run, 2.2 s <= t <= 6.6 s: V_f = 0.396 m/s (paper 0.48) and the nearer '
    'wall at 0.259 m (paper 0.31); no trial of the 300-trial Pareto search reached V_f '
    '0.48 (nearest 0.422 m/s, failing 155 of 187 flights; 0.398 on the front)'))
def test_fig3_first_section_is_at_the_operating_point(flights) -> None:
    """Sec. 4.1: between 2.2 and 6.6 s the Fig. 3b run follows the right wall at the final
    operating point (0.48 m/s, 0.31 m) of Eqs. 6-7."""
    f = single(flights, "fig3")
    s, ex = f.series, f.extras
    w = (s.t >= 2.2) & (s.t <= 6.6)
    wo = (ex["t_of"] >= 2.2) & (ex["t_of"] <= 6.6)
    assert abs(s.v_f[w].mean() - 0.48) <= 0.03
    assert abs(np.fmin(ex["d_left"], ex["d_right"])[wo].mean() - 0.31) <= 0.03


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    'the Fig. 3b run aligns in 1.40 s (paper 2.2 s): the calibrated K_psi = 0.75 is faster '
    'than the 0.55-0.58 the timeline asks for; with 0.578 the same reading exits 271 of 275 '
    'flights instead of 275 (docs/model.md)'))
def test_fig3_startup_alignment_takes_2_2_s(flights) -> None:
    """Sec. 4.1: 'during the first 2.2 seconds of the simulation, the robot aligns its
    heading with the corridor axis' (within 0.5 s)."""
    s = single(flights, "fig3").series
    err = np.abs(np.angle(np.exp(1j * (s.setpoint - s.psi))))
    assert abs(s.t[np.argmax(err < 2.0 * DEG)] - 2.2) <= 0.5


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    'the Fig. 3b run fires two saccades, +30 deg at 7.75 s (paper 6.6 s, late by the slow '
    'speed climb) and +30 deg at 10.42 s (paper 10 s, within), and exits with its set-point '
    'at 150 deg (paper 149 deg, within); no trial of the Pareto search (bend measured along '
    'the axis) fired the first before 7.17 s (7.75 s on the front)'))
def test_fig3_saccades(flights) -> None:
    """Sec. 4.1: two saccades, +29 deg at t = 6.6 s and +30 deg at t = 10 s (+- 0.5 s,
    +- 5 deg), final set-point 149 deg (+- 7 deg)."""
    f = single(flights, "fig3")
    assert len(f.saccades) == 2
    for e, (t, amp) in zip(f.saccades, ((6.6, 29.0), (10.0, 30.0)), strict=True):
        assert abs(e["t"] - t) <= 0.5
        assert abs(e["amplitude"] / DEG - amp) <= 5.0
    assert abs(f.saccades[-1]["setpoint_after"] / DEG % 360.0 - 149.0) <= 7.0


@pytest.mark.slow
def test_maze_speed_increases_with_width(flights) -> None:
    """Sec. 4.2: mean speed 0.29, 0.34, 0.39 m/s in the 0.8, 1.0, 1.2 m mazes: strictly
    increasing with the width, each within 20 % of the paper's, over flights that exit."""
    speeds = []
    for key, width in (("fig4a", "0.8"), ("fig4c", "1.0"), ("fig4b", "1.2")):
        fl = flights[key]
        assert all(f.outcome == "exited" for f in fl), Counter(f.outcome for f in fl)
        v = float(np.mean([f.mean_speed for f in fl]))
        assert abs(v - PAPER[f"lmaze_speed_{width}"]) <= 0.20 * PAPER[f"lmaze_speed_{width}"]
        speeds.append(v)
    assert speeds[0] < speeds[1] < speeds[2]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    'the Fig. 4d run exits; its speed is 0.330 m/s over the run (paper 0.35, -6 %, within) '
    'but 0.385 m/s over 2.2-10 s (paper 0.47 +- 0.07); min(D_90, D_-90) 0.385 m is within; '
    'the Pareto search met 0.47 only in trials failing 46 of 187 flights or more'))
def test_fig4d_speed_and_distance(flights) -> None:
    """Sec. 4.2, Fig. 4d: V = 0.35 m/s over the run (within 20 %), 0.47 m/s over
    2.2-10 s (within the paper's 0.07 m/s), min lateral distance 0.32 m (within 0.09 m)."""
    f = single(flights, "fig4c")
    assert f.outcome == "exited"
    s, ex = f.series, f.extras
    speed = np.hypot(s.v_f, s.v_s)
    assert abs(speed.mean() - 0.35) <= 0.20 * 0.35
    w = (s.t >= 2.2) & (s.t <= 10.0)
    assert abs(speed[w].mean() - 0.47) <= 0.07
    near = np.fmin(ex["d_left"], ex["d_right"])
    assert abs(near[np.isfinite(near)].mean() - 0.32) <= 0.09


def sturn_saccades(flights) -> tuple[np.ndarray, np.ndarray]:
    fl = flights["fig6"]
    assert len(fl) == 30
    counts = np.array([len(f.saccades) for f in fl])
    amps = np.round(np.array([e["amplitude"] / DEG for f in fl for e in f.saccades]))
    return counts, amps


@pytest.mark.slow
def test_sturn_most_frequent_saccade_count(flights) -> None:
    """Fig. 6e: most trajectories involve four saccades (accepted: 3, 4 or 5)."""
    counts, _ = sturn_saccades(flights)
    values, freq = np.unique(counts, return_counts=True)
    assert values[np.argmax(freq)] in (3, 4, 5)


@pytest.mark.slow
def test_sturn_saccade_amplitudes(flights) -> None:
    """Fig. 6f: every amplitude within [-90, 90] deg, most at least 30 deg in magnitude;
    tested on at least one saccade per trajectory (the paper's ~4)."""
    _, amps = sturn_saccades(flights)
    assert len(amps) >= 30
    assert np.all(np.abs(amps) <= 90.0)
    assert np.mean(np.abs(amps) >= 30.0) > 0.5


@pytest.mark.slow
def test_sturn_typical_run_saccades(flights) -> None:
    """Fig. 6g: the typical trajectory needs 5 saccades (+- 1)."""
    counts, _ = sturn_saccades(flights)
    values, freq = np.unique(counts, return_counts=True)
    typ = rp.typical_run(flights["fig6"], float(values[np.argmax(freq)]))
    assert abs(len(typ.saccades) - 5) <= 1


@pytest.mark.slow
def test_at_least_27_of_the_33_judged_numbers_are_within(flights) -> None:
    """The paper as far as it goes: at least 27 of the 33 judged claims of the table within
    their tolerance, with the shipped defaults (measured: 28; outside fig3_vf_first,
    fig3_d_first, fig3_align_t, fig3_s1_t, fig4d_speed_first)."""
    rows = [r for r in rp.table_rows(flights) if r["rule"] != "info"]
    assert len(rows) == 33
    outside = [r["key"] for r in rows if not r["within"]]
    assert len(rows) - len(outside) >= 27, outside


# ---------------------------------------------------------------------------------------------
# The instrument: the table


def test_table_has_every_paper_number() -> None:
    """Every number the issue lists is a claim of the table, with the paper's value."""
    for key, value in PAPER.items():
        assert rp.CLAIM[key].paper == pytest.approx(value), key
    for key, sd in PAPER_SD.items():
        assert rp.CLAIM[key].paper_sd == pytest.approx(sd), key
    assert rp.CLAIM["fig6_amp_in_range"].rule == "at_least"
    assert rp.CLAIM["fig6_amp_ge30"].tolerance == 0.5
    for key in ("fig3", "fig4a", "fig4b", "fig4c", "fig5", "fig6", "u_turn"):
        assert rp.CLAIM[f"exits_{key}"].rule == "true"
    for c in rp.CLAIMS:
        assert c.why, f"{c.key} has no reason for its tolerance"
        assert c.rule in ("abs", "rel", "equal", "within", "at_least", "true", "info")


@pytest.mark.slow
def test_table_rows_from_the_flights(flights) -> None:
    """Each claim has a row computed from the flights; the steady state row equals the
    test's own mean; verdicts follow the rules."""
    rows = {r["key"]: r for r in rp.table_rows(flights)}
    assert set(rows) == set(rp.CLAIM)
    assert all(r["flown"] for r in rows.values())
    f = single(flights, "steady")
    v = f.series.v_f[f.series.t >= f.series.t[-1] - 10.0].mean()
    assert rows["steady_vf"]["ours"] == pytest.approx(v, abs=1e-9)
    for r in rows.values():
        if r["rule"] == "info":
            assert r["within"] is None
        elif r["ours"] is None or not r["valid"]:
            assert r["within"] is False
    fl = flights["fig4c"]
    ok = sum(f.outcome == "exited" for f in fl)
    assert rows["exits_fig4c"]["ours_text"].startswith(f"{ok} of {len(fl)}")


def test_claim_rules() -> None:
    """The judging rules on values at and beyond the tolerance."""
    c = rp.Claim("x", "x", "s", "m/s", 0.48, rule="abs", tolerance=0.03, why="w")
    assert c.judge(0.51) and c.judge(0.45) and not c.judge(0.5101) and not c.judge(None)
    r = rp.Claim("x", "x", "s", "m/s", 0.30, rule="rel", tolerance=0.2, why="w")
    assert r.judge(0.36) and not r.judge(0.3601) and r.judge(0.24)
    w = rp.Claim("x", "x", "s", "count", 4.0, rule="within", allowed=(3.0, 4.0, 5.0), why="w")
    assert w.judge(3.0) and not w.judge(6.0)
    assert rp.Claim("x", "x", "s", "", 1.0, rule="true", why="w").judge(1.0)
    assert rp.Claim("x", "x", "s", "", 1.0, rule="info", why="w").judge(0.0) is None


def test_amplitude_classes() -> None:
    """Fig. 6f's six classes, plus the ones the paper has none of, cover every amplitude."""
    amps = np.array([-120.0, -90.0, -75.0, -45.0, 0.0, 45.0, 75.0, 90.0, 150.0])
    labels, shares, paper = rp.amplitude_classes(amps)
    assert labels == ["< -90", "-90", "-89..-60", "-59..-30", "-29..29", "30..59", "60..89",
                      "90", "> 90"]
    assert shares == pytest.approx([1 / 9] * 9)
    assert sum(paper) == 6


def test_flight_is_deterministic() -> None:
    """One job flown twice gives the same flight, number for number."""
    exp = rp.EXP["fig6"]
    job = rp.make_jobs([exp], True, None, None, keep_series=False)[0]
    a, b = rp.fly_job(job), rp.fly_job(job)
    assert a.as_dict() == b.as_dict()


# ---------------------------------------------------------------------------------------------
# The instrument: files, --quick end to end


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[Path, int, float]:
    """``hovercraft reproduce --quick`` in a process (and its workers) where rclpy and the
    message packages cannot be imported: the reproduction needs no ROS."""
    out = tmp_path_factory.mktemp("reproduction")
    env = environment(tmp_path_factory.mktemp("no_ros"))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "hovercraft_sim.commands.cli", "reproduce",
                           "--out",
                           str(out), "--quick", "--quiet"], env=env, capture_output=True,
                          text=True, timeout=1200)
    assert "Traceback" not in proc.stderr, proc.stderr
    return out, proc.returncode, time.perf_counter() - t0


PANELS = ["fig3a", "fig3b", "fig3c", "fig3d", "fig3e", "fig3f", "fig3g", "fig4a", "fig4b",
          "fig4c", "fig4d", "fig5a", "fig5b", "fig5c", "fig6a", "fig6b", "fig6c", "fig6e",
          "fig6f", "fig6g", "u_turn"]


def _strict_json(path: Path):
    def no_nan(name: str):
        raise ValueError(f"{path}: non-standard JSON constant {name}")

    return json.loads(path.read_text(), parse_constant=no_nan)


@pytest.mark.slow
def test_quick_writes_every_file(quick_run) -> None:
    """--quick flies end to end and writes every figure, the table, the paper-literal
    comparison and a map per shipped world (its speed: bench/bench_reproduce.py)."""
    out, rc, _ = quick_run
    text = (out / "results.md").read_text()
    assert "## The letter of the paper beside our readings" in text
    # the robust autopilot flies beside them, said to go beyond the paper
    assert "| robust (beyond the paper) | within |" in text
    assert "The robust autopilot (beyond the paper (config/robust.yaml)" in text
    for name in PANELS:
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    for w in shipped_worlds():
        assert (out / f"robustness_{w}.png").is_file()
        assert (out / f"robustness_{w}.json").is_file()
    report = _strict_json(out / "results.json")
    md = (out / "results.md").read_text()
    assert rc == (1 if report["summary"]["outside"] else 0)
    assert {r["key"] for r in report["rows"]} == set(rp.CLAIM)
    for r in report["rows"]:
        assert r["quantity"] in md
    assert set(report["sensitivity"]) == {v.key for v in rp.quick_variants(rp.VARIANTS)}
    for key, e in report["experiments"].items():
        assert e["seeds"] == [f["index"] for f in e["flights"]], key
        assert e["seeds"] == [f["seed"] for f in e["flights"]], key
    assert set(report["robustness"]) == set(shipped_worlds())


@pytest.mark.slow
def test_robustness_counts_add_up(quick_run) -> None:
    """In every map's JSON: per cell the kinds sum to its runs, the cells to the totals, the
    totals to the flights; runs only on valid cells; at least the requested number."""
    out, _, _ = quick_run
    for w in shipped_worlds():
        d = _strict_json(out / f"robustness_{w}.json")
        assert d["n_runs"] == len(d["runs"]) >= d["n_requested"]
        assert sum(d["totals"].values()) == d["n_runs"]
        assert set(d["totals"]) == set(rb.FAILURE_KINDS)
        per_kind: Counter = Counter()
        for c in d["cells"]:
            assert sum(c["counts"].values()) == c["runs"]
            assert c["runs"] == 0 or c["valid"]
            if c["valid"]:
                assert c["runs"] == len(d["seeds"])
            per_kind.update(c["counts"])
        assert {k: per_kind.get(k, 0) for k in rb.FAILURE_KINDS} == d["totals"]
        assert Counter(r["kind"] for r in d["runs"]) == +Counter(d["totals"])
        assert d["success_rate"] == pytest.approx(d["totals"]["exited"] / d["n_runs"],
                                                  abs=1e-4)


def test_robustness_cli(tmp_path: Path, capsys) -> None:
    """`hovercraft robustness` on the S-turn (short flights): files, counts, at least n."""
    rc = main(["robustness", "--world", "s_turn", "--n", "6", "--seeds", "2", "--out",
               str(tmp_path), "--quiet"])
    assert rc == 0
    d = _strict_json(tmp_path / "robustness_s_turn.json")
    assert d["n_runs"] >= 6 and d["seeds"] == [0, 1]
    assert (tmp_path / "robustness_s_turn.png").is_file()
    assert "flights exit" in capsys.readouterr().out
    for r in d["runs"]:
        assert r["kind"] in rb.FAILURE_KINDS
        if r["kind"] != "exited":
            assert r["end"] is not None


def test_grid_covers_the_entrance() -> None:
    """bend45's default grid: at least 500 flights, positions between the walls x = 4 and
    5 m on y0 = 0.35 m, headings 90 +- 60 deg with 90 deg itself, every flown hull clear."""
    from hovercraft_sim.world import load_world

    world = load_world("bend45")
    g = rb.build_grid(world, 500, 3)
    assert g.n_runs >= 500
    assert g.line.coordinate == "x"
    xs = [g.line.point(float(s))[0] for s in g.offsets]
    assert 4.0 < min(xs) < max(xs) < 5.0
    assert all(g.line.point(float(s))[1] == pytest.approx(0.35) for s in g.offsets)
    h = np.degrees(g.headings)
    assert h.min() == pytest.approx(30.0) and h.max() == pytest.approx(150.0)
    assert np.any(np.isclose(h, 90.0))
    for i, s in enumerate(g.offsets):
        x, y = g.line.point(float(s))
        for j, psi in enumerate(g.headings):
            assert g.valid[i, j] == (not world.hull_collides(x, y, float(psi)))
    tapered = rb.start_line(load_world("tapered"))
    assert tapered.coordinate == "y"
    assert tapered.point(tapered.lo)[1] == pytest.approx(0.35 * math.tan(28.5 * DEG), abs=1e-3)


# ---------------------------------------------------------------------------------------------
# The instrument: failure classification on crafted flights

L_WORLD = {
    "name": "crafted",
    "bounds": [-1.0, -1.0, 4.0, 4.0],
    # an L-shaped corridor turning left: outer wall x = 1, y = 3; inner wall x = 0 to the
    # salient corner (0, 2), then y = 2 westwards; a baffle from the inner wall at y = 0.6
    # (its root (0, 0.6) a T on the wall) to its free end (0.4, 0.6)
    "walls": [{"points": [[-1.0, 3.0], [1.0, 3.0], [1.0, 0.0], [0.0, 0.0], [0.0, 2.0],
                          [-1.0, 2.0]]},
              {"points": [[0.0, 0.6], [0.4, 0.6]]}],
    "exits": [[[-1.0, 2.0], [-1.0, 3.0]]],
}


def crafted(outcome: str, xs, ys, psis, t_end: float, saccade_at: float | None = None,
            ) -> FlightResult:
    """A FlightResult whose log holds the given path (other columns zero)."""
    n = len(xs)
    t = np.linspace(0.0, t_end, n)
    z = np.zeros(n)
    log = FlightLog(stamp_ns=np.arange(n), t=t, x=np.asarray(xs, float), y=np.asarray(ys, float),
                    psi=np.asarray(psis, float), v_f=z, v_s=z, r=z, gyro=z, compass=z,
                    setpoint=z, lock=z, u_f=z, u_s=z, u_psi=z, fx=z, fy=z, tz=z, lift_fan=z,
                    hl_tz=z, active=[""] * n, of_tick=np.zeros(0, int), of=np.zeros((0, 8)),
                    of_status=np.zeros((0, 8)), true_of=np.zeros((0, 8)),
                    distances=np.zeros((0, 8)), isi_u_f=np.zeros(0), isi_u_s=np.zeros(0))
    sacc = [] if saccade_at is None else [
        SaccadeEvent(1.0 + saccade_at, 1, 0.0, math.pi / 2, 0.0, math.pi / 2, 0.7)]
    return FlightResult("crafted", (0.5, 0.3, math.pi / 2, math.pi / 2), 0, outcome, t_end,
                        0.3, 0.0, sacc, log)


@pytest.fixture(scope="module")
def l_world():
    return world_from_dict(L_WORLD)


def _line(x0, y0, x1, y1, n=200):
    return np.linspace(x0, x1, n), np.linspace(y0, y1, n)


@pytest.mark.parametrize("case,expected", [
    ("exited", "exited"),
    ("left_world", "left_world"),
    ("stuck", "stuck"),
    ("timed_out_moving", "timed_out"),
    ("salient_corner", "salient_corner"),
    ("baffle_tip", "salient_corner"),
    ("after_saccade", "after_saccade"),
    ("old_saccade", "no_trigger"),
    ("no_saccade", "no_trigger"),
    ("concave_corner", "no_trigger"),
])
def test_classify_crafted_flights(l_world, case: str, expected: str) -> None:
    """Each rule on a flight built by hand in an L-shaped corridor: a hull touching the salient
    corner (0, 2) or the baffle's free end (0.4, 0.6) is 'salient_corner'; touching the
    concave corner (1, 3) or a flat wall is not."""
    up = math.pi / 2
    if case in ("exited", "left_world"):
        xs, ys = _line(0.5, 0.3, -1.2, 2.5)
        r = crafted(case, xs, ys, np.full(len(xs), up), 20.0)
    elif case == "stuck":           # 0.3 m in its last 10 s of 60
        xs, ys = np.r_[np.full(100, 0.5), np.full(100, 0.5)], np.r_[np.linspace(0.3, 1.5, 100),
                                                                     np.linspace(1.5, 1.8, 100)]
        r = crafted("timed_out", xs, ys, np.full(200, up), 60.0)
        r.log.t[:] = np.r_[np.linspace(0.0, 50.0, 100), np.linspace(50.05, 60.0, 100)]
    elif case == "timed_out_moving":
        xs, ys = _line(0.5, 0.3, 0.5, 1.8)
        r = crafted("timed_out", xs, ys, np.full(len(xs), up), 12.0)
    elif case == "salient_corner":  # heading west past the inner corner, left side on its tip
        xs, ys = _line(0.5, 2.5, 0.1, 2.105)
        r = crafted("collided", xs, ys, np.full(len(xs), math.pi), 10.0)
    elif case == "baffle_tip":      # flying west, nose 5 mm from the baffle's free end
        xs, ys = _line(0.8, 0.6, 0.4 + 0.18 + 0.005, 0.6)
        r = crafted("collided", xs, ys, np.full(len(xs), math.pi), 10.0)
    elif case == "after_saccade":   # nose on the outer wall y = 3 after a saccade 1 s before
        xs, ys = _line(0.5, 2.0, 0.5, 2.82)
        r = crafted("collided", xs, ys, np.full(len(xs), up), 10.0, saccade_at=9.0)
    elif case == "old_saccade":
        xs, ys = _line(0.5, 2.0, 0.5, 2.82)
        r = crafted("collided", xs, ys, np.full(len(xs), up), 10.0, saccade_at=5.0)
    elif case == "no_saccade":
        xs, ys = _line(0.5, 2.0, 0.5, 2.82)
        r = crafted("collided", xs, ys, np.full(len(xs), up), 10.0)
    else:                           # nose tip on the concave corner (1, 3), hull at 45 deg
        d = 0.18
        xs, ys = _line(0.5, 2.5, 1.0 - d / math.sqrt(2), 3.0 - d / math.sqrt(2))
        r = crafted("collided", xs, ys, np.full(len(xs), math.pi / 4), 10.0)
    assert rb.classify(r, l_world) == expected


def test_corner_salience(l_world) -> None:
    """Corners of the crafted world: (0, 2) is salient from the corridor, not from inside
    the wall's other side; (1, 3) and (1, 0) are concave from the corridor; the baffle's
    free end is salient from anywhere; its root, a T on the wall, from nowhere."""
    corners = {(c.x, c.y): c for c in rb.wall_corners(l_world)}
    assert corners[(0.0, 2.0)].salient_from(0.5, 2.5)
    assert not corners[(0.0, 2.0)].salient_from(-0.5, 1.5)
    assert not corners[(1.0, 3.0)].salient_from(0.5, 2.5)
    assert not corners[(1.0, 0.0)].salient_from(0.5, 0.3)
    assert corners[(0.4, 0.6)].salient_from(0.5, 0.3)
    assert corners[(0.4, 0.6)].salient_from(0.2, 0.9)
    root = corners[(0.0, 0.6)]
    assert len(root.directions) == 3
    assert not root.salient_from(0.5, 0.3) and not root.salient_from(0.5, 0.9)
    assert not root.salient_from(-0.5, 0.6)


def test_classify_needs_the_log(l_world) -> None:
    r = crafted("collided", [0.5], [0.3], [0.0], 1.0)
    r.log = None
    with pytest.raises(rb.RobustnessError, match="no log"):
        rb.classify(r, l_world)


# ---------------------------------------------------------------------------------------------
# The instrument: bad input


@pytest.mark.parametrize("argv,flag", [
    (["reproduce", "--out", "{file}"], "--out"),
    (["reproduce", "--jobs", "0"], "--jobs"),
    (["reproduce", "--map-n", "0"], "--map-n"),
    (["robustness", "--world", "no_such_world"], "--world"),
    (["robustness", "--world", "bend45", "--n", "0"], "--n"),
    (["robustness", "--world", "bend45", "--seeds", "0"], "--seeds"),
    (["robustness", "--world", "bend45", "--duration", "-1"], "--duration"),
    (["robustness", "--world", "bend45", "--heading-span", "95"], "--heading-span"),
    (["robustness", "--world", "bend45", "--out", "{file}"], "--out"),
], ids=lambda v: v if isinstance(v, str) else " ".join(v[:3]))
def test_bad_input_exits_2_with_one_line(tmp_path: Path, capsys, argv: list[str],
                                         flag: str) -> None:
    """Bad flags: exit status 2 and one line on stderr naming the flag, before any flight."""
    file = tmp_path / "a_file"
    file.write_text("x")
    argv = [a.replace("{file}", str(file)) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert flag in err and "error" in err
    assert not (tmp_path / "out").exists()
