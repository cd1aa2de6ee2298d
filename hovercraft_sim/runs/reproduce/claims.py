"""The numbers of section 4 (:data:`CLAIMS`): the paper's value, its tolerance and why, and
how each is measured from the flights (:func:`measure`)."""


from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hovercraft_sim.runs.reproduce.experiments import DEG, EXP, FIG6A_N, Flight, single_index

# ---------------------------------------------------------------------------------------------
# The table


@dataclass(frozen=True)
class Claim:
    """A number section 4 reports, and how ours is judged against it.

    ``rule``: 'abs' (|ours - paper| <= tolerance), 'rel' (|ours - paper| <= tolerance x
    paper), 'equal', 'within' (ours in ``allowed``), 'at_least' (ours >= tolerance), 'true'
    (ours is 1: a property holds), 'info' (reported, not judged)."""

    key: str
    quantity: str
    source: str
    unit: str
    paper: float
    paper_sd: float | None = None
    rule: str = "abs"
    tolerance: float | None = None
    allowed: tuple[float, ...] = ()
    why: str = ""
    paper_text: str | None = None

    def judge(self, value: float | None) -> bool | None:
        """Whether ``value`` meets the claim (None for 'info'; False when missing)."""
        if self.rule == "info":
            return None
        if value is None or not math.isfinite(value):
            return False
        if self.rule == "abs":
            return abs(value - self.paper) <= self.tolerance + 1e-12
        if self.rule == "rel":
            return abs(value - self.paper) <= self.tolerance * abs(self.paper) + 1e-12
        if self.rule == "equal":
            return value == self.paper
        if self.rule == "within":
            return value in self.allowed
        if self.rule == "at_least":
            return value >= self.tolerance
        if self.rule == "true":
            return value == 1.0
        raise ValueError(self.rule)

    def tolerance_text(self) -> str:
        """The tolerance as the table prints it."""
        u = f" {self.unit}" if self.unit not in ("", "count") else ""
        if self.rule == "abs":
            return f"+- {self.tolerance:g}{u}"
        if self.rule == "rel":
            return f"+- {100 * self.tolerance:g} %"
        if self.rule == "equal":
            return "exact"
        if self.rule == "within":
            return "in {" + ", ".join(f"{a:g}" for a in self.allowed) + "}"
        if self.rule == "at_least":
            return f">= {self.tolerance:g}"
        if self.rule == "true":
            return "must hold"
        return "none (reported only)"


@dataclass
class Measured:
    """Our value of a claim."""

    value: float | None
    sd: float | None = None
    n: int = 0
    text: str | None = None         #: how to print it, when not a plain number
    note: str = ""
    valid: bool = True              #: False: not the paper's quantity (e.g. over a partial
    #: run that collided): printed in parentheses, and judged as not met


WHY_STEADY = ("Eqs. 6-7 are exact for the converged loops; 0.03 m/s and 0.03 m (6 % and 10 %) "
              "leave room for the LMS's Delta_t noise and 0.5 ms quantisation, which bias the "
              "measured OF by a few %, and for the 10 s averaging window")
WHY_TIME = ("0.5 s: 6 eye refreshes (12 Hz) and the time to cover 0.24 m at 0.48 m/s, the "
            "order of the uncertainty of the inferred wall positions")
WHY_ANGLE = ("5 deg: the OF noise moves i_hat (Eq. 15) by a few degrees from run to run, and "
             "the paper reads its values off Fig. 3e")
WHY_SPEED = ("20 %: the mean over a whole maze depends on the time spent braking in the "
             "junctions, i.e. on the inferred maze geometry and on the surge friction the "
             "paper does not give; the paper's own spread is 7 %")
WHY_SD = "one of the paper's own standard deviations along its trajectory"
WHY_ALL = "the paper reports no collision in any experiment: every flight must exit"
WHY_MODE = ("one saccade more or less: one wall met at a different angle; Fig. 6e spreads "
            "over several counts and the typical run of Fig. 6g has 5")

CLAIMS: tuple[Claim, ...] = (
    Claim("steady_vf", "steady forward speed V_f, straight 1 m corridor (last 10 s of 50 s)",
          "Eq. 6", "m/s", 0.48, rule="abs", tolerance=0.03, why=WHY_STEADY),
    Claim("steady_d", "steady distance to the nearer wall, straight 1 m corridor",
          "Eq. 7", "m", 0.31, rule="abs", tolerance=0.03, why=WHY_STEADY),
    Claim("fig3_vf_first", "Fig. 3b run: V_f over its first section (2.2 s <= t <= 6.6 s)",
          "Figs. 3c-d, sec. 4.1", "m/s", 0.48, rule="abs", tolerance=0.03,
          why="the paper says the final operating point is reached there; " + WHY_STEADY),
    Claim("fig3_d_first", "Fig. 3b run: distance to the followed (nearer) wall, 2.2-6.6 s",
          "Figs. 3c-d, sec. 4.1", "m", 0.31, rule="abs", tolerance=0.03, why=WHY_STEADY),
    Claim("fig3_align_t", "Fig. 3b run: start-up alignment done (|psi - psi_set| < 2 deg)",
          "sec. 4.1", "s", 2.2, rule="abs", tolerance=0.5, why=WHY_TIME),
    Claim("fig3_n_saccades", "Fig. 3b run: number of saccades", "sec. 4.1, Fig. 3e", "count",
          2.0, rule="equal", why="the text describes exactly two"),
    Claim("fig3_s1_t", "Fig. 3b run: first saccade, time", "sec. 4.1, Fig. 3f", "s", 6.6,
          rule="abs", tolerance=0.5, why=WHY_TIME),
    Claim("fig3_s1_amp", "Fig. 3b run: first saccade, amplitude", "sec. 4.1, Fig. 3e", "deg",
          29.0, rule="abs", tolerance=5.0, why=WHY_ANGLE),
    Claim("fig3_s1_incidence", "Fig. 3b run: first saccade, estimated incidence i_hat "
          "(45 deg bend + 16 deg bias)", "sec. 4.1", "deg", 61.0, rule="abs", tolerance=5.0,
          why=WHY_ANGLE),
    Claim("fig3_s1_reach_t", "Fig. 3b run: set-point 119 deg reached", "sec. 4.1, Fig. 3e",
          "s", 9.2, rule="abs", tolerance=0.5, why=WHY_TIME),
    Claim("fig3_setpoint1", "Fig. 3b run: set-point after the first saccade", "Fig. 3e",
          "deg", 119.0, rule="abs", tolerance=5.0, why=WHY_ANGLE),
    Claim("fig3_s2_t", "Fig. 3b run: second saccade, time", "sec. 4.1, Fig. 3f", "s", 10.0,
          rule="abs", tolerance=0.5, why=WHY_TIME),
    Claim("fig3_s2_amp", "Fig. 3b run: second saccade, amplitude", "sec. 4.1, Fig. 3f", "deg",
          30.0, rule="abs", tolerance=5.0, why=WHY_ANGLE),
    Claim("fig3_s2_reach_t", "Fig. 3b run: final set-point reached", "sec. 4.1, Fig. 3e",
          "s", 12.6, rule="abs", tolerance=0.5, why=WHY_TIME),
    Claim("fig3_final_setpoint", "Fig. 3b run: final heading set-point", "sec. 4.1, Fig. 3e",
          "deg", 149.0, rule="abs", tolerance=7.0,
          why="the sum of two saccades of +- 5 deg each (5 sqrt 2)"),
    Claim("lmaze_speed_0.8", "mean speed, 0.8 m maze (exited flights; +- over flights)",
          "sec. 4.2, Fig. 4a", "m/s", 0.29, 0.02, rule="rel", tolerance=0.20, why=WHY_SPEED),
    Claim("lmaze_speed_1.0", "mean speed, 1.0 m maze", "sec. 4.2, Fig. 4c", "m/s", 0.34, 0.02,
          rule="rel", tolerance=0.20, why=WHY_SPEED),
    Claim("lmaze_speed_1.2", "mean speed, 1.2 m maze", "sec. 4.2, Fig. 4b", "m/s", 0.39, 0.03,
          rule="rel", tolerance=0.20, why=WHY_SPEED),
    Claim("lmaze_speed_increasing", "mean speed strictly increasing with the maze width",
          "sec. 4.2", "", 1.0, rule="true", paper_text="yes (0.29 < 0.34 < 0.39)",
          why="the dual OF regulator makes speed proportional to width (Eq. 6)"),
    Claim("fig4d_speed", "Fig. 4d run: speed along the whole run", "sec. 4.2", "m/s", 0.35,
          0.21, rule="rel", tolerance=0.20, why=WHY_SPEED),
    Claim("fig4d_speed_first", "Fig. 4d run: speed over its first straight (2.2 s <= t <= 10 s)",
          "sec. 4.2", "m/s", 0.47, 0.07, rule="abs", tolerance=0.07, why=WHY_SD),
    Claim("fig4d_min_d", "Fig. 4d run: min(D_90, D_-90) along the run", "sec. 4.2", "m", 0.32,
          0.09, rule="abs", tolerance=0.09, why=WHY_SD),
    Claim("fig4d_d90", "Fig. 4d run: D_90 (left facet) along the run", "sec. 4.2", "m", 1.01,
          1.15, rule="info",
          why="not judged: the spread exceeds the mean; the value is set by the ray lengths "
              "at the junctions, i.e. by the inferred maze, not by the autopilot"),
    Claim("fig4d_d_90", "Fig. 4d run: D_-90 (right facet) along the run", "sec. 4.2", "m",
          0.76, 1.02, rule="info", why="as D_90"),
    Claim("fig6_mode", "S-turn: most frequent number of saccades per trajectory (n = 30)",
          "sec. 4.4, Fig. 6e", "count", 4.0, rule="within", allowed=(3.0, 4.0, 5.0),
          why=WHY_MODE),
    Claim("fig6_amp_in_range", "S-turn: share of saccade amplitudes within [-90, 90] deg",
          "sec. 4.4, Fig. 6f", "", 1.0, rule="at_least", tolerance=1.0,
          paper_text="all (classes -90 ... 90 deg)",
          why="Eq. 15 and the +-90 deg of sec. 3.2.2 bound every amplitude"),
    Claim("fig6_amp_ge30", "S-turn: share of saccades with |amplitude| >= 30 deg",
          "sec. 4.4, Fig. 6f", "", 1.0, rule="at_least", tolerance=0.5,
          paper_text="all ('between 30 and 90 deg')",
          why="'most' (> 50 %): Fig. 6f has no class under 30 deg, yet a near-parallel "
              "re-alignment saccade is small, and the text says 'most of the trajectories'"),
    Claim("fig6_saccades_per_run", "S-turn: saccades per trajectory, mean (n = 30)",
          "Fig. 6e", "count", 4.0, rule="info", paper_text="mostly 4",
          why="reported only; the claim is the mode"),
    Claim("fig6g_n", "S-turn typical run (Figs. 6c, 6g): number of saccades", "sec. 4.4",
          "count", 5.0, rule="abs", tolerance=1.0, why=WHY_MODE),
    *(Claim(f"exits_{k}", f"{EXP[k].panel} ({EXP[k].world}): flights that exit, none colliding",
            "sec. 4", "", 1.0, rule="true", paper_text="all", why=WHY_ALL)
      for k in ("fig3", "fig4a", "fig4b", "fig4c", "fig5", "fig6", "u_turn")),
)
"""Every number of section 4, with its tolerance and why it is that wide."""
CLAIM = {c.key: c for c in CLAIMS}


def _saccade(flights: list[Flight], k: int) -> dict | None:
    if not flights or len(flights[0].saccades) <= k:
        return None
    return flights[0].saccades[k]


def _outcomes_note(flights: list[Flight]) -> str:
    kinds: dict[str, int] = {}
    for f in flights:
        if f.kind != "exited":
            kinds[f.kind] = kinds.get(f.kind, 0) + 1
    if not kinds:
        return ""
    return "; ".join(f"{n} {k.replace('_', ' ')}" for k, n in sorted(kinds.items()))


def measure(groups: dict[str, list[Flight]]) -> dict[str, Measured]:
    """Our value of every claim from the flights of each experiment (a claim whose flights
    were not flown is absent)."""
    out: dict[str, Measured] = {}

    def single(key: str) -> list[Flight]:
        exp = EXP[key]
        fl = groups.get(key, [])
        if not fl:
            return []
        world = exp.spec().load()
        i = single_index(exp, world)
        return [f for f in fl if f.index == i]

    s = single("steady")
    if s:
        f = s[0]
        out["steady_vf"] = Measured(f.metrics["vf_last10_mean"], n=1)
        out["steady_d"] = Measured(f.metrics["dnear_last10_mean"], n=1)
    s = single("fig3")
    if s:
        f = s[0]
        note = f"{f.outcome}, {len(f.saccades)} saccades"
        early = f.outcome != "exited" and f.duration < 6.6
        wnote = f"{f.outcome} at t = {f.duration:.1f} s, before the window's end" if early \
            else ""
        out["fig3_vf_first"] = Measured(f.metrics["vf_2.2_6.6_mean"], n=1, valid=not early,
                                        note=wnote)
        out["fig3_d_first"] = Measured(f.metrics["dnear_2.2_6.6_mean"], n=1, valid=not early,
                                       note=wnote)
        out["fig3_align_t"] = Measured(f.metrics["align_t"], n=1)
        out["fig3_n_saccades"] = Measured(float(len(f.saccades)), n=1, note=note)
        for k, tag in ((0, "s1"), (1, "s2")):
            e = _saccade(s, k)
            missing = "no such saccade fired" if e is None else ""
            out[f"fig3_{tag}_t"] = Measured(None if e is None else e["t"], n=1, note=missing)
            out[f"fig3_{tag}_amp"] = Measured(None if e is None else e["amplitude"] / DEG, n=1,
                                              note=missing)
            out[f"fig3_{tag}_reach_t"] = Measured(None if e is None else e["reach_t"], n=1,
                                                  note=missing)
        firsts = [g.saccades[0]["t"] for g in groups.get("fig3", []) if g.saccades]
        if firsts:
            out["fig3_s1_t"].note = (f"over Fig. 3a's {len(groups['fig3'])} flights: "
                                     f"{len(firsts)} fire one, at {min(firsts):.2f}-"
                                     f"{max(firsts):.2f} s")
        e = _saccade(s, 0)
        out["fig3_s1_incidence"] = Measured(None if e is None else e["incidence"] / DEG, n=1)
        out["fig3_setpoint1"] = Measured(None if e is None else e["setpoint_after"] / DEG % 360,
                                         n=1)
        last = f.saccades[-1]["setpoint_after"] if f.saccades else f.start[3]
        out["fig3_final_setpoint"] = Measured(last / DEG % 360, n=1, note=note)
    speeds: dict[str, float | None] = {}
    for key, width in (("fig4a", "0.8"), ("fig4c", "1.0"), ("fig4b", "1.2")):
        fl = groups.get(key)
        if not fl:
            continue
        ex = [f.mean_speed for f in fl if f.outcome == "exited"]
        allv = np.array([f.mean_speed for f in fl])
        if ex:
            m = Measured(float(np.mean(ex)), float(np.std(ex)), len(ex))
            if len(ex) < len(fl):
                m.note = f"{len(ex)} of {len(fl)} flights exited; mean over those"
        else:
            m = Measured(float(allv.mean()), float(allv.std()), len(fl), valid=False,
                         note=f"0 of {len(fl)} exited: over the partial paths up to the "
                              "collision")
        out[f"lmaze_speed_{width}"] = m
        speeds[width] = m.value
    if len(speeds) == 3:
        v = [speeds["0.8"], speeds["1.0"], speeds["1.2"]]
        inc = v[0] < v[1] < v[2]
        valid = all(out[f"lmaze_speed_{w}"].valid for w in ("0.8", "1.0", "1.2"))
        out["lmaze_speed_increasing"] = Measured(
            1.0 if inc else 0.0, text=("yes" if inc else "no") + " ("
            + ", ".join(f"{x:.3f}" for x in v) + ")", valid=valid,
            note="" if valid else "a maze has no exited flight: partial-path speeds")
    s = single("fig4c")
    if s:
        f = s[0]
        partial = "" if f.outcome == "exited" else \
            f"{f.outcome} at t = {f.duration:.1f} s: over the partial run"
        out["fig4d_speed"] = Measured(f.metrics["speed_mean"], f.metrics["speed_sd"], 1,
                                      note=partial)
        early = f.outcome != "exited" and f.duration < 10.0
        out["fig4d_speed_first"] = Measured(
            f.metrics["speed_2.2_10_mean"], f.metrics["speed_2.2_10_sd"], 1, valid=not early,
            note=f"{f.outcome} at t = {f.duration:.1f} s, before the window's end" if early
            else "")
        out["fig4d_min_d"] = Measured(f.metrics["dnear_mean"], f.metrics["dnear_sd"], 1,
                                      note=partial)
        out["fig4d_d90"] = Measured(f.metrics["dleft_mean"], f.metrics["dleft_sd"], 1,
                                    note=partial)
        out["fig4d_d_90"] = Measured(f.metrics["dright_mean"], f.metrics["dright_sd"], 1,
                                     note=partial)
        if f.outcome != "exited":
            for k in ("fig4d_speed", "fig4d_min_d", "fig4d_d90", "fig4d_d_90"):
                out[k].valid = False
    fl = groups.get("fig6")
    if fl:
        counts = np.array([len(f.saccades) for f in fl])
        amps = np.array([s["amplitude"] / DEG for f in fl for s in f.saccades])
        crossed = sum(f.outcome == "exited" for f in fl)
        note = f"{crossed} of {len(fl)} flights crossed; {len(amps)} saccades in all"
        values, freq = np.unique(counts, return_counts=True)
        mode = float(values[np.argmax(freq)])
        out["fig6_mode"] = Measured(mode, n=len(fl), note=note)
        out["fig6_saccades_per_run"] = Measured(float(counts.mean()), float(counts.std()),
                                                len(fl), note=note)
        enough = len(amps) >= len(fl)
        few = "" if enough else (f"only {len(amps)} saccades in {len(fl)} trajectories: too "
                                 "few to test the amplitudes (need one per trajectory)")
        if len(amps):
            inr = float(np.mean(np.abs(np.round(amps)) <= 90.0))
            ge = float(np.mean(np.abs(np.round(amps)) >= 30.0))
            rng = f"amplitudes {amps.min():+.0f} ... {amps.max():+.0f} deg"
        else:
            inr = ge = None
            rng = "no saccade"
        note = "; ".join(x for x in (rng, few) if x)
        out["fig6_amp_in_range"] = Measured(inr, n=len(amps), note=note, valid=enough)
        out["fig6_amp_ge30"] = Measured(ge, n=len(amps), note=note, valid=enough)
        typ = typical_run(fl, mode)
        if typ is not None:
            out["fig6g_n"] = Measured(float(len(typ.saccades)), n=1,
                                      note=f"flight {typ.index} ({typ.outcome})")
    for key in ("fig3", "fig4a", "fig4b", "fig4c", "fig5", "fig6", "u_turn"):
        fl = groups.get(key)
        if not fl:
            continue
        ok = sum(f.outcome == "exited" for f in fl)
        collided = sum(f.outcome == "collided" for f in fl)
        out[f"exits_{key}"] = Measured(1.0 if ok == len(fl) else ok / len(fl), n=len(fl),
                                       text=f"{ok} of {len(fl)} ({collided} collided)",
                                       note=_outcomes_note(fl))
    return out


def typical_run(fl: list[Flight], mode: float) -> Flight | None:
    """Figs. 6c and 6g's 'typical trajectory' among Fig. 6a's 8: the first that exits with
    the most frequent saccade count of the n = 30; else the first with that count; else the
    first."""
    first8 = [f for f in fl if f.index < FIG6A_N]
    if not first8:
        return None
    for cond in (lambda f: f.outcome == "exited" and len(f.saccades) == mode,
                 lambda f: len(f.saccades) == mode, lambda f: True):
        for f in first8:
            if cond(f):
                return f
    return None


def fmt(value: float | None, unit: str, sd: float | None = None) -> str:
    """A value as the table prints it."""
    if value is None:
        return "n/a"
    digits = {"m/s": 3, "m": 3, "s": 2, "deg": 1, "count": 2, "": 2}.get(unit, 3)
    if unit == "count" and float(value).is_integer() and sd is None:
        text = f"{value:.0f}"
    else:
        text = f"{value:.{digits}f}"
    if sd is not None:
        text += f" +- {sd:.{digits}f}"
    return text


def row_dict(claim: Claim, m: Measured | None) -> dict[str, Any]:
    """One table row (JSON)."""
    value = None if m is None else m.value
    diff = None if value is None or claim.rule in ("true",) else value - claim.paper
    verdict = claim.judge(value) if m is not None else None
    if m is not None and not m.valid and verdict is not None:
        verdict = False
    return {
        "key": claim.key, "quantity": claim.quantity, "source": claim.source,
        "unit": claim.unit, "paper": claim.paper, "paper_sd": claim.paper_sd,
        "paper_text": claim.paper_text,
        "ours": value, "ours_sd": None if m is None else m.sd, "n": 0 if m is None else m.n,
        "ours_text": None if m is None else m.text,
        "difference": diff,
        "relative_difference": (None if diff is None or claim.paper == 0 or claim.rule != "rel"
                                else diff / claim.paper),
        "rule": claim.rule, "tolerance": claim.tolerance, "allowed": list(claim.allowed),
        "tolerance_text": claim.tolerance_text(), "why": claim.why,
        "within": verdict, "flown": m is not None, "valid": m is None or m.valid,
        "note": "" if m is None else m.note,
    }


