"""Reproduction of section 4 of Serres & Ruffier (2015), figure by figure, number by number.

``hovercraft reproduce [--out DIR] [--quick]`` flies every experiment of section 4 from the
paper's own start sets (the worlds' start sets, seed = index of the flight in its
experiment) and writes into DIR:

* one PNG per figure panel that has data (Figs. 3a-g, 4a-d, 5a-c, 6a-c, 6e-g, the U-turn);
* ``results.md`` and ``results.json``: every number section 4 reports, ours beside it, the
  difference, the tolerance (and why), and whether we are within it; then how each number
  moves when the surge/sway friction is halved or doubled and when the inferred corridor
  geometry is varied within what the captions allow;
* a robustness map per shipped world (:mod:`hovercraft_sim.robustness`).

``hovercraft robustness --world NAME [--n N]`` flies one map.  ``docs/reproduction.md``
explains the figures, the tolerances, the sensitivity method and the differences.

Exit status: 0 when every number with a tolerance is within it, 1 when one is not (the
report is written either way), 2 on bad input.  Units are SI inside; degrees only in the
table, the figures and the flags.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hovercraft_autopilot.facets import L15, L90, R15, R90
from hovercraft_sim.args import check_out_dir, positive_int
from hovercraft_sim.batch import (
    Chunk,
    FlightJob,
    Flown,
    WorldSpec,
    check_cluster,
    fly_chunk,
    fly_many,
    load_job_params,
)
from hovercraft_sim.classify import FAILURE_KINDS
from hovercraft_sim.errors import RobustnessError
from hovercraft_sim.robustness import (
    default_duration,
    fly_maps,
    make_worlds_module,
    plan_map,
    write_map,
)

DEG = math.pi / 180.0
SETTLED = 2.0 * DEG
"""[rad] heading error below which a turn counts as done (the saccade's end, section 4.2)."""

# ---------------------------------------------------------------------------------------------
# Worlds and experiments

STRAIGHT_LENGTH = 30.0
"""[m] length of the straight 1 m corridor of the steady state (the craft covers ~23 m in
the 50 s flight)."""
STEADY_DURATION = 50.0
"""[s] the steady-state flight; the steady state is its mean over the last 10 s."""
STEADY_WINDOW = 10.0


def straight_world() -> dict[str, Any]:
    """A straight corridor 1 m wide, walls x = 0 and x = 1 m, closed at y = 0, exit gate at
    y = 30 m, built in code: where Eqs. 6-7 predict V_f = 0.48 m/s and D = 0.31 m.  Its start
    pose is Fig. 3b's, relative to the corridor: 0.1 m right of the axis, y0 = 0.35 m,
    psi0 = 75 deg, set-point 90 deg."""
    length = STRAIGHT_LENGTH
    return {
        "name": "straight_1m",
        "description": "straight corridor 1 m wide (Eqs. 6-7)",
        "bounds": [-1.0, -1.0, 2.0, length + 1.0],
        "corridor_axis_deg": 90.0,
        "walls": [{"points": [[0.0, length], [0.0, 0.0], [1.0, 0.0], [1.0, length]]}],
        "exits": [[[0.0, length], [1.0, length]]],
        "start_sets": {"steady": {"description": "Fig. 3b's start, relative to the corridor",
                                  "poses": [{"x": 0.6, "y": 0.35, "psi_deg": 75.0,
                                             "psi_set_deg": 90.0}]}},
    }


@dataclass(frozen=True)
class Experiment:
    """One experiment of section 4: a world's start set flown once per pose (or ``n`` times,
    cycling the poses), with the pose of its single-run panel, if any."""

    key: str
    world: str                  #: shipped world name ("straight_1m": :func:`straight_world`)
    start_set: str
    panel: str                  #: the figure panel of its trajectories
    single: tuple[str, float] | None = None   #: ("x" | "y", value [m]) of the single run
    n: int | None = None        #: flights (cycling the poses); None: one per pose
    duration: float | None = None

    def spec(self, overrides: Sequence[tuple[str, float]] = ()) -> WorldSpec:
        """The world, nominal or with generator parameters ``overrides``."""
        if self.world == "straight_1m":
            return WorldSpec(data=json.dumps(straight_world(), sort_keys=True))
        if not overrides:
            return WorldSpec(source=self.world)
        data = make_worlds_module().build_world(self.world, **dict(overrides))
        data["name"] = self.world
        return WorldSpec(data=json.dumps(data, sort_keys=True))

    def time_limit(self) -> float:
        """Longest flight [s]."""
        return self.duration if self.duration is not None else default_duration(self.world)


EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment("steady", "straight_1m", "steady", "Eqs. 6-7", ("x", 0.6),
               duration=STEADY_DURATION),
    Experiment("fig3", "bend45", "fig3a", "Fig. 3a", ("x", 4.60)),
    Experiment("fig4a", "lmaze_0.8", "fig4", "Fig. 4a"),
    Experiment("fig4b", "lmaze_1.2", "fig4", "Fig. 4b"),
    Experiment("fig4c", "lmaze_1.0", "fig4", "Fig. 4c", ("x", 4.80)),
    Experiment("fig5", "tapered", "fig5a", "Fig. 5a", ("y", 1.75)),
    Experiment("fig6", "s_turn", "fig6a", "Fig. 6a", n=30),
    Experiment("u_turn", "u_turn", "default", "U-turn"),
)
"""Every experiment.  Fig. 6's n = 30 flights cycle the 8 start poses of Fig. 6a (flight i:
pose i mod 8, seed i), so its first 8 flights are Fig. 6a's trajectories: the paper's n = 30
(Fig. 6e) has more trajectories than Fig. 6a's 8, so they were flown from more than one
start; cycling the paper's own starts, each with fresh noise, samples both."""
EXP = {e.key: e for e in EXPERIMENTS}
FIG6A_N = 8
QUICK_N6 = 4
QUICK_MAP_N = 6


def flight_indices(exp: Experiment, n_poses: int, quick: bool) -> list[int]:
    """Indices i of the flights of ``exp`` (pose i mod n_poses, seed i).  Quick: the single
    run and the last pose (Fig. 6: the first 4 of Fig. 6a)."""
    n = exp.n if exp.n is not None else n_poses
    if not quick:
        return list(range(n))
    if exp.n is not None:
        return list(range(min(QUICK_N6, n)))
    keep = {n_poses - 1}
    if exp.single is not None:
        keep.add(single_index(exp, None, n_poses))
    else:
        keep.add(0)
    return sorted(keep)


def single_index(exp: Experiment, world, n_poses: int | None = None) -> int:
    """Index of the pose of ``exp``'s single-run panel (RobustnessError if absent)."""
    if exp.single is None:
        raise RobustnessError(f"{exp.key}: no single-run panel")
    if world is None:
        world = exp.spec().load()
    axis, value = exp.single
    poses = world.start_sets[exp.start_set].poses
    for i, p in enumerate(poses):
        if abs((p.x if axis == "x" else p.y) - value) < 1e-6:
            return i
    raise RobustnessError(f"{exp.key}: world {world.name} has no start {axis}0 = {value} m "
                          f"in start set {exp.start_set}")


# ---------------------------------------------------------------------------------------------
# Flights


@dataclass(frozen=True, kw_only=True)
class ExperimentJob(FlightJob):
    """One flight of an experiment: a batch job (flown with its log) with its experiment's
    key and index (picklable)."""

    experiment: str
    index: int
    keep_series: bool = False
    keep_log: bool = True


@dataclass
class Flight:
    """What the reproduction keeps of one flight."""

    experiment: str
    index: int
    start: tuple[float, float, float, float]
    seed: int
    outcome: str
    kind: str                   #: robustness.FAILURE_KINDS key
    duration: float             #: [s]
    mean_speed: float           #: [m/s] path length / duration
    min_wall_distance: float    #: [m]
    saccades: list[dict[str, float]]   #: t [s from start], side, incidence, amplitude [rad],
    #: setpoint_after [rad], reach_t [s] (set-point reached within 2 deg; None if never)
    metrics: dict[str, float | None]
    end: tuple[float, float, float] = (math.nan, math.nan, math.nan)  #: last x, y [m], psi
    series: Any = None          #: plots.FlightSeries (nominal flights)
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON summary (degrees in *_deg fields)."""
        x, y, psi, psi_set = self.start
        return {
            "index": self.index, "seed": self.seed,
            "start": {"x": x, "y": y, "psi_deg": round(psi / DEG, 6),
                      "psi_set_deg": round(psi_set / DEG, 6)},
            "outcome": self.outcome, "kind": self.kind, "duration": round(self.duration, 3),
            "end": {"x": round(self.end[0], 4), "y": round(self.end[1], 4),
                    "psi_deg": round(self.end[2] / DEG, 2)},
            "mean_speed": round(self.mean_speed, 5),
            "min_wall_distance": round(self.min_wall_distance, 5),
            "saccades": [{"t": round(s["t"], 3), "side": s["side"],
                          "incidence_deg": round(s["incidence"] / DEG, 2),
                          "amplitude_deg": round(s["amplitude"] / DEG, 2),
                          "setpoint_after_deg": round(s["setpoint_after"] / DEG, 2),
                          "reach_t": None if s["reach_t"] is None else round(s["reach_t"], 3)}
                         for s in self.saccades],
            "metrics": {k: (None if v is None else round(v, 5)) for k, v in self.metrics.items()},
        }


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _stats(values: np.ndarray) -> tuple[float | None, float | None]:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return None, None
    return float(np.mean(v)), float(np.std(v))


def flight_metrics(log, saccade_times: Sequence[float]) -> tuple[dict[str, float | None],
                                                                 list[float | None]]:
    """Per-flight quantities the table needs, from the log (SI units): ground speed |V| over
    the flight and over 2.2-10 s (Fig. 4d), V_f and the nearest lateral wall's distance
    min(D_90, D_-90) over 2.2-6.6 s (Fig. 3's first section) and over the last 10 s (steady
    state), D_90, D_-90 and their minimum over the flight (Fig. 4d), the end of the start-up
    alignment (Fig. 3e), the largest omega_15 + omega_-15 read over the last 3 s (how close
    the trigger came before the end), and the time each saccade's set-point is reached."""
    t = np.asarray(log.t, dtype=float)
    speed = np.hypot(log.v_f, log.v_s)
    v_f = np.asarray(log.v_f, dtype=float)
    t_of = t[np.asarray(log.of_tick, dtype=int)] if len(log.of_tick) else np.zeros(0)
    dist = np.asarray(log.distances, dtype=float).reshape(-1, 8)
    d_left, d_right = dist[:, L90], dist[:, R90]
    d_near = np.fmin(d_left, d_right)
    m: dict[str, float | None] = {}
    m["speed_mean"], m["speed_sd"] = _stats(speed)
    w = (t >= 2.2) & (t <= 10.0)
    m["speed_2.2_10_mean"], m["speed_2.2_10_sd"] = _stats(speed[w])
    w = (t >= 2.2) & (t <= 6.6)
    m["vf_2.2_6.6_mean"], _ = _stats(v_f[w])
    wo = (t_of >= 2.2) & (t_of <= 6.6)
    m["dnear_2.2_6.6_mean"], _ = _stats(d_near[wo])
    end = t[-1] if len(t) else 0.0
    w = t >= end - STEADY_WINDOW
    m["vf_last10_mean"], _ = _stats(v_f[w])
    wo = t_of >= end - STEADY_WINDOW
    m["dnear_last10_mean"], _ = _stats(d_near[wo])
    m["dnear_mean"], m["dnear_sd"] = _stats(d_near)
    m["dleft_mean"], m["dleft_sd"] = _stats(d_left)
    m["dright_mean"], m["dright_sd"] = _stats(d_right)
    err = np.abs(_wrap(np.asarray(log.setpoint) - np.asarray(log.psi)))
    settled = np.nonzero(err < SETTLED)[0]
    m["align_t"] = float(t[settled[0]]) if len(settled) else None
    of = np.asarray(log.of, dtype=float).reshape(-1, 8)
    last3 = t_of >= end - 3.0
    m["trigger_max_last3"] = float(np.max(of[last3, L15] + of[last3, R15])) \
        if np.any(last3) else None
    m["speed_end"] = float(speed[-1]) if len(speed) else None
    reach: list[float | None] = []
    for ts in saccade_times:
        after = np.nonzero((t > ts) & (err < SETTLED))[0]
        # the set-point steps at the tick after the trigger's OF stamp: skip that tick
        after = after[t[after] > ts + 0.02]
        reach.append(float(t[after[0]]) if len(after) else None)
    return m, reach


def fly_job(job: ExperimentJob) -> Flight:
    """Fly one job with the scalar runner and reduce it to a :class:`Flight` (the
    reference of :func:`fly_jobs`)."""
    return flight_of(fly_chunk(Chunk((job,), engine="scalar"))[0])


def flight_of(flown: Flown) -> Flight:
    """What the reproduction keeps of a flown :class:`ExperimentJob` (the batch engine's
    reducer)."""
    return reduce_flight(flown.job, flown.world, flown.sim_params, flown.result, flown.kind,
                         flown.end_pose)


def reduce_flight(job: FlightJob, world, sim, r, kind: str, end_pose) -> Flight:
    """A :class:`Flight` from the logged FlightResult ``r`` of ``job``, its failure kind and
    its final pose [m, m, rad]."""
    from hovercraft_sim.plots import series_from_log

    times = [e.t - sim.clock_origin for e in r.saccades]
    metrics, reach = flight_metrics(r.log, times)
    saccades = [{"t": t, "side": e.side, "incidence": e.incidence, "amplitude": e.amplitude,
                 "setpoint_after": e.setpoint_after, "reach_t": rt}
                for t, e, rt in zip(times, r.saccades, reach, strict=True)]
    log = r.log
    flight = Flight(job.experiment, job.index, job.start, job.seed, r.outcome, kind,
                    r.duration, r.mean_speed, r.min_wall_distance, saccades, metrics,
                    end_pose)
    if job.keep_series:
        flight.series = series_from_log(log, world, r.outcome)
        t = np.asarray(log.t)
        dist = np.asarray(log.distances).reshape(-1, 8)
        flight.extras = {"u_f": np.asarray(log.u_f), "u_s": np.asarray(log.u_s),
                         "u_psi": np.asarray(log.u_psi),
                         "t_of": t[np.asarray(log.of_tick, dtype=int)] if len(log.of_tick)
                         else np.zeros(0),
                         "d_left": dist[:, L90], "d_right": dist[:, R90]}
    return flight


def fly_job_chunk(chunk: tuple[ExperimentJob, ...]) -> list[Flight]:
    """Jobs of one world, parameter set and duration as one fleet chunk, each reduced as
    :func:`fly_job` does (fewer than the engine's MIN_FLEET: flight by flight)."""
    return fly_chunk(Chunk(tuple(chunk), flight_of))


def fly_jobs(jobs_list: Sequence[ExperimentJob], *, jobs: int | None = None,
             cluster: str | None = None, desc: str = "flights",
             progress: bool = True) -> list[Flight]:
    """:func:`fly_job` of every job, in order, by the batch engine
    (:func:`hovercraft_sim.batch.fly_many`: fleet chunks on ``jobs`` processes or the Dask
    ``cluster``)."""
    return fly_many(jobs_list, flight_of, workers=jobs, cluster=cluster, desc=desc,
                    progress=progress)


# ---------------------------------------------------------------------------------------------
# Variants (sensitivity)


@dataclass(frozen=True)
class Variant:
    """A change of what the paper does not give: the surge/sway friction (``zeta_scale``)
    or the inferred geometry of one world (``overrides`` of make_worlds' parameters)."""

    key: str
    description: str
    zeta_scale: float = 1.0
    world: str | None = None
    overrides: tuple[tuple[str, float], ...] = ()
    #: a shipped parameter file (``config/<params>``) flown instead of the run's parameters
    params: str | None = None

    def params_file(self, default: str | None) -> str | None:
        """The parameter file this variant flies (``default``: the run's)."""
        if self.params is None:
            return default
        from hovercraft_sim.config import config_file

        return str(config_file(self.params))

    def experiments(self) -> list[Experiment]:
        """The experiments this variant re-flies."""
        if self.world is None:
            return list(EXPERIMENTS)
        return [e for e in EXPERIMENTS if e.world == self.world]


VARIANTS: tuple[Variant, ...] = (
    Variant("paper_literal", "the letter of the paper (config/paper_literal.yaml): Eq. 10's raw "
            "sum against 35 deg/s, Table I's K_psi = 4 and K_2, the lift fan and zeta as between "
            "saccades, only the minimum ISI between saccades", params="paper_literal.yaml"),
    Variant("zeta_half", "surge/sway friction zeta halved", zeta_scale=0.5),
    Variant("zeta_double", "surge/sway friction zeta doubled", zeta_scale=2.0),
    Variant("bend45_axis_4.45", "bend45: corridor axis x = 4.45 m (the starts 4.2-4.8 m at "
            "75 deg fit axes 4.448-4.552 m)", world="bend45", overrides=(("axis_x", 4.45),)),
    Variant("bend45_axis_4.55", "bend45: corridor axis x = 4.55 m", world="bend45",
            overrides=(("axis_x", 4.55),)),
    Variant("bend45_bend_2.29", "bend45: the 2.5 m to the bend read to the outer corner "
            "(axis bend 2.29 m from the starts)", world="bend45",
            overrides=(("bend_distance", 2.29),)),
    Variant("bend45_bend_2.71", "bend45: the 2.5 m read to the inner corner (axis bend "
            "2.71 m)", world="bend45", overrides=(("bend_distance", 2.71),)),
    Variant("lmaze_0.8_top_4.55", "lmaze_0.8: top leg 0.25 m lower (16.5 m of the 'mean "
            "length of 17 m')", world="lmaze_0.8", overrides=(("top_y", 4.55),)),
    Variant("lmaze_0.8_top_5.05", "lmaze_0.8: top leg 0.25 m higher (17.5 m)",
            world="lmaze_0.8", overrides=(("top_y", 5.05),)),
    Variant("lmaze_1.0_axis_4.45", "lmaze_1.0: first leg axis x = 4.45 m (starts fit "
            "4.448-4.552 m)", world="lmaze_1.0", overrides=(("first_x", 4.45),)),
    Variant("lmaze_1.0_axis_4.55", "lmaze_1.0: first leg axis x = 4.55 m", world="lmaze_1.0",
            overrides=(("first_x", 4.55),)),
    Variant("lmaze_1.0_top_4.55", "lmaze_1.0: top leg 0.25 m lower (16.5 m)",
            world="lmaze_1.0", overrides=(("top_y", 4.55),)),
    Variant("lmaze_1.0_top_5.05", "lmaze_1.0: top leg 0.25 m higher (17.5 m)",
            world="lmaze_1.0", overrides=(("top_y", 5.05),)),
    Variant("lmaze_1.2_axis_4.35", "lmaze_1.2: first leg axis x = 4.35 m (starts 4.0-4.8 m "
            "fit 4.348-4.452 m)", world="lmaze_1.2", overrides=(("first_x", 4.35),)),
    Variant("lmaze_1.2_axis_4.45", "lmaze_1.2: first leg axis x = 4.45 m", world="lmaze_1.2",
            overrides=(("first_x", 4.45),)),
    Variant("lmaze_1.2_top_4.55", "lmaze_1.2: top leg 0.25 m lower (16.4 m)",
            world="lmaze_1.2", overrides=(("top_y", 4.55),)),
    Variant("lmaze_1.2_top_5.05", "lmaze_1.2: top leg 0.25 m higher (17.4 m)",
            world="lmaze_1.2", overrides=(("top_y", 5.05),)),
    Variant("tapered_straight_0.4", "tapered: straight 0.8 m section 0.4 m long (not given; "
            "0.6 m chosen)", world="tapered", overrides=(("straight_length", 0.4),)),
    Variant("tapered_straight_0.8", "tapered: straight section 0.8 m long", world="tapered",
            overrides=(("straight_length", 0.8),)),
    Variant("s_turn_width_1.8", "s_turn: tunnel 1.8 m wide (not given; 2 m chosen; the starts "
            "at x = 0.5 and 1.5 m need about 1.7 m)", world="s_turn",
            overrides=(("tunnel_width", 1.8),)),
    Variant("s_turn_width_2.2", "s_turn: tunnel 2.2 m wide", world="s_turn",
            overrides=(("tunnel_width", 2.2),)),
    Variant("s_turn_baffle_1.75", "s_turn: first baffle at y = 1.75 m (not given; 2.0 m "
            "chosen)", world="s_turn", overrides=(("first_baffle_y", 1.75),)),
    Variant("s_turn_baffle_2.25", "s_turn: first baffle at y = 2.25 m", world="s_turn",
            overrides=(("first_baffle_y", 2.25),)),
)


def quick_variants(variants: Sequence[Variant]) -> list[Variant]:
    """--quick: the friction variants and the first geometry variant of each world."""
    seen: set[str | None] = set()
    out = []
    for v in variants:
        if v.world is None or v.world not in seen:
            out.append(v)
            seen.add(v.world)
    return out


def make_jobs(experiments: Sequence[Experiment], quick: bool, variant: Variant | None,
              params_file: str | None, keep_series: bool) -> list[ExperimentJob]:
    """The flights of ``experiments`` (nominal, or under ``variant``)."""
    jobs = []
    for exp in experiments:
        overrides = variant.overrides if variant is not None and variant.world == exp.world \
            else ()
        spec = exp.spec(overrides)
        world = spec.load()
        poses = world.start_sets[exp.start_set].poses
        for i in flight_indices(exp, len(poses), quick):
            p = poses[i % len(poses)]
            jobs.append(ExperimentJob(spec, (p.x, p.y, p.psi, p.psi_set), i,
                                      exp.time_limit(),
                                      variant.params_file(params_file) if variant is not None
                                      else params_file,
                                      variant.zeta_scale if variant is not None else 1.0,
                                      experiment=exp.key, index=i, keep_series=keep_series))
    return jobs


def group(flights: Sequence[Flight]) -> dict[str, list[Flight]]:
    """Flights by experiment key, in index order."""
    out: dict[str, list[Flight]] = {}
    for f in sorted(flights, key=lambda f: (f.experiment, f.index)):
        out.setdefault(f.experiment, []).append(f)
    return out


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


# ---------------------------------------------------------------------------------------------
# Figures


def _save(fig, path: Path) -> Path:
    from hovercraft_sim.plots import save_figure

    return save_figure(fig, path)


def _arena(ax, world) -> None:
    xmin, ymin, xmax, ymax = world.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.grid(alpha=0.3)


def _trajectories(out: Path, name: str, title: str, world, flights: list[Flight],
                  highlight: int | None = None, pose_every: float = 0.0) -> Path:
    from hovercraft_sim.plots import _pyplot, draw_trajectory, draw_walls

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    f0 = flights[0].series
    draw_walls(ax, f0.walls, f0.exits)
    for n, f in enumerate(flights):
        blue = highlight is not None and f.index == highlight
        colour = "C0" if blue else f"C{(n % 8) + 1}"
        draw_trajectory(ax, f.series, pose_every=pose_every if blue or len(flights) == 1 else 0,
                        color=colour, label=f"#{f.index}: {f.outcome}")
        if f.outcome != "exited":
            ax.plot(f.series.x[-1], f.series.y[-1], "kx", ms=8, mew=2)
    ok = sum(f.outcome == "exited" for f in flights)
    ax.set_title(f"{title}\n{ok} of {len(flights)} exit (x: collision; red ^: saccade)",
                 fontsize=9)
    _arena(ax, world)
    if len(flights) <= 10:
        ax.legend(fontsize=6, loc="best")
    return _save(fig, out / name)


def _time_panel(out: Path, name: str, title: str, curves: list[tuple], ylabel: str,
                hlines: Sequence[tuple[float, str]] = (), vlines: Sequence[float] = (),
                paper_points: Sequence[tuple[float, float]] = ()) -> Path:
    from hovercraft_sim.plots import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 3.2))
    for t, y, label, style in curves:
        ax.plot(t, y, style, label=label, lw=1.2)
    for y, label in hlines:
        ax.axhline(y, color="k", ls="--", lw=0.8, label=label)
    for i, t in enumerate(vlines):
        ax.axvline(t, color="r", ls=":", lw=0.8, label="our saccades" if i == 0 else None)
    if paper_points:
        pts = np.asarray(paper_points)
        ax.plot(pts[:, 0], pts[:, 1], "ks", mfc="none", ms=7, label="paper (text of sec. 4)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return _save(fig, out / name)


def draw_figures(out: Path, groups: dict[str, list[Flight]], quick: bool) -> list[Path]:
    """Every figure panel with data, as PNGs in ``out``."""
    from hovercraft_sim.plots import _pyplot, draw_trajectory, draw_walls

    plt = _pyplot()
    paths: list[Path] = []
    worlds = {e.key: e.spec().load() for e in EXPERIMENTS if e.key in groups}

    def one(key: str) -> Flight:
        i = single_index(EXP[key], worlds[key])
        return next(f for f in groups[key] if f.index == i)

    # Fig. 3
    fl = groups["fig3"]
    f3 = one("fig3")
    paths.append(_trajectories(out, "fig3a.png", "Fig. 3a: bend45, x0 = 4.2 ... 4.8 m, "
                               "psi0 = 75 deg", worlds["fig3"], fl, f3.index))
    paths.append(_trajectories(out, "fig3b.png", "Fig. 3b: x0 = 4.60 m, pose every 2.8 s",
                               worlds["fig3"], [f3], f3.index, pose_every=2.8))
    s, ex = f3.series, f3.extras
    times = [e["t"] for e in f3.saccades]
    paths.append(_time_panel(
        out, "fig3c.png", "Fig. 3c: distances D_90 (left) and D_-90 (right) to the lateral "
        "walls\n(ground truth along the +-90 deg facets; both drawn: see docs)",
        [(ex["t_of"], ex["d_left"], "D_90 (left facet)", "-"),
         (ex["t_of"], ex["d_right"], "D_-90 (right facet)", "-")], "distance [m]",
        [(0.31, "Eq. 7: 0.31 m")], times))
    paths.append(_time_panel(
        out, "fig3d.png", "Fig. 3d: forward and side speeds",
        [(s.t, s.v_f, "V_f", "C0-"), (s.t, s.v_s, "V_s", "C3-")], "speed [m/s]",
        [(0.48, "Eq. 6: 0.48 m/s")], times))
    paths.append(_time_panel(
        out, "fig3e.png", "Fig. 3e: heading psi (thick) and set-point (thin)",
        [(s.t, np.degrees(np.unwrap(s.psi)), "psi", "C0-"),
         (s.t_sp, np.degrees(np.unwrap(s.setpoint)), "psi set-point", "k-")],
        "heading [deg]", (), times,
        paper_points=[(6.6, 90.0), (6.6, 119.0), (9.2, 119.0), (10.0, 149.0),
                      (12.6, 149.0)]))
    paths.append(_time_panel(
        out, "fig3f.png", "Fig. 3f: omega_15 + omega_-15 (LMS readings)",
        [(s.t_of, np.degrees(s.of[:, L15] + s.of[:, R15]), "omega_15 + omega_-15", "C0-")],
        "OF [deg/s]", [(17.5, "trigger: 1/TTC = 35 deg/s"), (35.0, "Eq. 10 raw sum 35 deg/s")],
        times,
        paper_points=[(6.6, 35.0), (10.0, 35.0)]))
    paths.append(_time_panel(
        out, "fig3g.png", "Fig. 3g: control signals",
        [(s.t, ex["u_s"], "u_s", "C3-"), (s.t, ex["u_f"], "u_f", "C0-"),
         (s.t, ex["u_psi"], "u_psi", "C2-")], "control signal [-]", (), times))
    # Fig. 4
    for key, panel, width in (("fig4a", "4a", "0.8"), ("fig4b", "4b", "1.2"),
                              ("fig4c", "4c", "1.0")):
        hl = one(key).index if EXP[key].single else None
        paths.append(_trajectories(out, f"fig{panel}.png", f"Fig. {panel}: {width} m wide "
                                   "maze, four L-junctions", worlds[key], groups[key], hl))
    f4 = one("fig4c")
    paths.append(_trajectories(out, "fig4d.png", "Fig. 4d: 1.0 m maze, x0 = 4.80 m, pose "
                               "every 2.8 s", worlds["fig4c"], [f4], f4.index, pose_every=2.8))
    # Fig. 5
    f5 = one("fig5")
    paths.append(_trajectories(out, "fig5a.png", "Fig. 5a: tapered corridor, y0 = 0.50 ... "
                               "2.25 m, psi0 = 15 deg", worlds["fig5"], groups["fig5"],
                               f5.index))
    paths.append(_trajectories(out, "fig5b.png", "Fig. 5b: y0 = 1.75 m, pose every 2.8 s",
                               worlds["fig5"], [f5], f5.index, pose_every=2.8))
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    s5, e5 = f5.series, f5.extras
    ax.plot(s5.t, np.hypot(s5.v_f, s5.v_s), "C0-", label="ground speed |V|")
    ax.plot(s5.t, s5.v_f, "C1-", lw=0.8, label="V_f")
    for i, t in enumerate(e["t"] for e in f5.saccades):
        ax.axvline(t, color="r", ls=":", lw=0.8, label="saccade" if i == 0 else None)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("speed [m/s]")
    ax2 = ax.twinx()
    width = e5["d_left"] + e5["d_right"]
    ax2.plot(e5["t_of"], np.where(np.isfinite(width), width, np.nan), "k-", lw=0.6, alpha=0.5)
    ax2.set_ylabel("D_90 + D_-90 (local width seen) [m]", fontsize=8)
    ax.set_title("Fig. 5c: speed profile along the tapered corridor (grey: local width)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    paths.append(_save(fig, out / "fig5c.png"))
    # Fig. 6
    fl6 = groups["fig6"]
    first8 = [f for f in fl6 if f.index < FIG6A_N]
    paths.append(_trajectories(out, "fig6a.png", "Fig. 6a: S-turn, 8 starts of the paper",
                               worlds["fig6"], first8))
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    draw_walls(ax, first8[0].series.walls, first8[0].series.exits)
    for f in first8:
        ax.plot(f.series.x, f.series.y, "-", color="0.75", lw=0.8)
        for e in f.saccades:
            i = min(int(np.searchsorted(f.series.t, e["t"])), len(f.series.t) - 1)
            ax.plot(f.series.x[i], f.series.y[i], "^" if e["side"] > 0 else "v",
                    color="C3" if e["side"] > 0 else "C0", ms=7)
    ax.plot([], [], "^", color="C3", label="saccade to the left")
    ax.plot([], [], "v", color="C0", label="saccade to the right")
    ax.legend(fontsize=7)
    ax.set_title("Fig. 6b: where the saccades fired (Fig. 6a's flights)", fontsize=9)
    _arena(ax, worlds["fig6"])
    paths.append(_save(fig, out / "fig6b.png"))
    counts = np.array([len(f.saccades) for f in fl6])
    values, freq = np.unique(counts, return_counts=True)
    mode = float(values[np.argmax(freq)])
    typ = typical_run(fl6, mode)
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    draw_walls(ax, typ.series.walls, typ.series.exits)
    draw_trajectory(ax, typ.series, pose_every=0.4, color="C0")
    ax.set_title(f"Fig. 6c: typical run (#{typ.index}, {typ.outcome}, {len(typ.saccades)} "
                 "saccades), pose every 400 ms", fontsize=9)
    _arena(ax, worlds["fig6"])
    paths.append(_save(fig, out / "fig6c.png"))
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    hi = max(int(counts.max()), 6)
    rel = np.array([(counts == k).mean() for k in range(hi + 1)])
    ax.bar(np.arange(hi + 1), rel, color="C0")
    ax.axvline(4, color="k", ls="--", lw=0.8, label="paper: mostly 4")
    ax.set_xlabel("saccades per trajectory")
    ax.set_ylabel("relative frequency")
    ax.set_title(f"Fig. 6e: saccades per trajectory (n = {len(fl6)}, "
                 f"{sum(f.outcome == 'exited' for f in fl6)} crossed)", fontsize=9)
    ax.legend(fontsize=7)
    paths.append(_save(fig, out / "fig6e.png"))
    amps = np.round(np.array([e["amplitude"] / DEG for f in fl6 for e in f.saccades]))
    labels, shares, paper_class = amplitude_classes(amps)
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    ax.bar(range(len(labels)), shares,
           color=["C0" if p else "0.7" for p in paper_class])
    ax.set_xticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlabel("saccade amplitude [deg] (grey: outside the paper's classes)")
    ax.set_ylabel("relative frequency")
    ax.set_title(f"Fig. 6f: saccade amplitudes ({len(amps)} saccades, n = {len(fl6)})",
                 fontsize=9)
    paths.append(_save(fig, out / "fig6f.png"))
    paths.append(_time_panel(
        out, "fig6g.png", f"Fig. 6g: body yaw angle of the typical run (#{typ.index})",
        [(typ.series.t, np.degrees(np.unwrap(typ.series.psi)), "psi", "C0-")], "psi [deg]",
        [(90.0, "corridor Y axis (90 deg)")], [e["t"] for e in typ.saccades]))
    # U-turn
    paths.append(_trajectories(out, "u_turn.png", "U-turn (the title's claim): x0 = 4.3, 4.5, "
                               "4.7 m x psi0 = 75, 90, 105 deg", worlds["u_turn"],
                               groups["u_turn"]))
    return paths


AMPLITUDE_CLASSES: tuple[tuple[str, float, float, bool], ...] = (
    ("< -90", -math.inf, -91.0, False), ("-90", -90.0, -90.0, True),
    ("-89..-60", -89.0, -60.0, True), ("-59..-30", -59.0, -30.0, True),
    ("-29..29", -29.0, 29.0, False), ("30..59", 30.0, 59.0, True),
    ("60..89", 60.0, 89.0, True), ("90", 90.0, 90.0, True), ("> 90", 91.0, math.inf, False))
"""Fig. 6f's classes of amplitudes rounded to whole degrees (in the paper: True), and the
classes the paper has none of, so that no saccade goes uncounted."""


def amplitude_classes(amps_deg: np.ndarray) -> tuple[list[str], list[float], list[bool]]:
    """(labels, relative frequencies, is-a-paper-class) of rounded amplitudes [deg]."""
    n = max(len(amps_deg), 1)
    labels, shares, paper = [], [], []
    for label, lo, hi, in_paper in AMPLITUDE_CLASSES:
        labels.append(label)
        shares.append(float(np.sum((amps_deg >= lo) & (amps_deg <= hi))) / n)
        paper.append(in_paper)
    return labels, shares, paper


# ---------------------------------------------------------------------------------------------
# Report


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).resolve().parent, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def _ours_text(row: dict) -> str:
    text = row["ours_text"] if row["ours_text"] is not None else fmt(
        row["ours"], row["unit"], row["ours_sd"])
    return text if row.get("valid", True) else f"({text})"


def _paper_text(row: dict) -> str:
    if row["paper_text"] is not None:
        return row["paper_text"]
    return fmt(row["paper"], row["unit"], row["paper_sd"])


def _verdict(v: bool | None, flown: bool = True) -> str:
    if not flown:
        return "not flown"
    return {True: "yes", False: "**NO**", None: "info"}[v]


def write_report(out: Path, report: dict[str, Any]) -> tuple[Path, Path]:
    """Write results.json and results.md."""
    js = out / "results.json"
    js.write_text(json.dumps(report, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    lines = [
        "# Reproduction of Serres & Ruffier (2015), section 4",
        "",
        f"`hovercraft reproduce{' --quick' if report['quick'] else ''}`, commit "
        f"{report['commit'] or 'unknown'}, {report['date']}, {report['n_flights']} flights in "
        f"{report['elapsed_s']:.0f} s on {report['workers']} workers.",
        "Wall time by phase: " + ", ".join(
            f"{k.removesuffix('_s').replace('section4', 'section 4')} {v:.0f} s"
            for k, v in report["timing"].items()) + ".",
        "Surge/sway friction zeta = " + f"{report['zeta']:g} kg/s"
        + (f" (parameter file {report['params_file']})" if report["params_file"] else
           " (default)") + ".",
    ]
    if report["quick"]:
        lines += ["", "**Quick run**: reduced start sets (the single-run poses and the last "
                  "pose of each set, 4 S-turn flights), small robustness maps. The numbers "
                  "are not the reproduction's; run without --quick for those."]
    lines += [
        "",
        f"{report['summary']['within']} of {report['summary']['judged']} judged numbers are "
        "within their tolerance. Tolerances and why they are that wide, and the likely "
        "causes of every difference: docs/reproduction.md.",
        "",
        "## The numbers of section 4",
        "",
        "| claim | source | paper | ours | ours - paper | tolerance | within | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in report["rows"]:
        diff = row["difference"]
        dtext = "" if diff is None else fmt(diff, row["unit"])
        if row["relative_difference"] is not None:
            dtext += f" ({100 * row['relative_difference']:+.0f} %)"
        unit = f" {row['unit']}" if row["unit"] not in ("", "count") else ""
        ounit = unit if row["ours_text"] is None and row["ours"] is not None else ""
        lines.append(f"| {row['quantity']} | {row['source']} | {_paper_text(row)}{unit} | "
                     f"{_ours_text(row)}{ounit} | {dtext} | "
                     f"{row['tolerance_text']} | {_verdict(row['within'], row['flown'])} | "
                     f"{row['note']} |")
    lines += ["", "## Flights", "",
              "| experiment | world | flights | exited | collided | other | failure kinds |"
              " seeds |", "|---|---|---|---|---|---|---|---|"]
    for key, e in report["experiments"].items():
        fl = e["flights"]
        ok = sum(f["outcome"] == "exited" for f in fl)
        col = sum(f["outcome"] == "collided" for f in fl)
        kinds: dict[str, int] = {}
        for f in fl:
            if f["kind"] != "exited":
                kinds[f["kind"]] = kinds.get(f["kind"], 0) + 1
        seeds = e["seeds"]
        stext = f"{seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) \
            else ", ".join(map(str, seeds))
        lines.append(f"| {key} | {e['world']} | {len(fl)} | {ok} | {col} | "
                     f"{len(fl) - ok - col} | "
                     + (", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) or "-")
                     + f" | {stext} |")
    lines += ["", "The steady-state flight (`steady`) ends at its 50 s time limit by design "
              "(`timed_out`): its corridor is longer than what it covers."]
    literal = report["sensitivity"].get("paper_literal")
    if literal:
        nominal = {r["key"]: r for r in report["rows"]}
        judged = [k for k, r in nominal.items() if r["rule"] != "info"]
        n_def = sum(bool(nominal[k]["within"]) for k in judged)
        n_lit = sum(bool(literal["rows"][k]["within"]) for k in judged)
        lines += ["", "## The letter of the paper beside our readings", "",
                  f"The same flights with `config/paper_literal.yaml` ({literal['description']}): "
                  f"{n_lit} of {len(judged)} judged numbers within tolerance, against {n_def} "
                  "with the defaults. docs/model.md (\"Readings\") says which sentence each "
                  "default reads and what removing it costs.", "",
                  "| claim | paper | defaults | within | paper_literal | within |",
                  "|---|---|---|---|---|---|"]
        for k in judged:
            n = nominal[k]
            r = {**n, **literal["rows"][k]}
            lines.append(f"| {n['quantity']} | {_paper_text(n)} | {_ours_text(n)} | "
                         f"{_verdict(n['within'])} | {_ours_text(r)} | {_verdict(r['within'])} |")
    if report["sensitivity"]:
        lines += ["", "## Sensitivity to what the paper does not give", "",
                  "Each variant re-flies the experiments it touches (the friction: all of them; "
                  "a world's geometry: that world's), same seeds. Only the numbers that "
                  "moved are listed.", "",
                  "| variant | claim | nominal | variant | change | within |",
                  "|---|---|---|---|---|---|"]
        nominal = {r["key"]: r for r in report["rows"]}
        for vkey, v in report["sensitivity"].items():
            moved = 0
            for key, r in v["rows"].items():
                n = nominal[key]
                same = (r["ours"] == n["ours"] and r["ours_text"] == n["ours_text"])
                if same:
                    continue
                moved += 1
                ch = "" if r["ours"] is None or n["ours"] is None or n["rule"] == "true" \
                    else fmt(r["ours"] - n["ours"], n["unit"])
                lines.append(f"| {vkey} | {n['quantity']} | {_ours_text(n)} | "
                             f"{_ours_text({**n, **r})} | {ch} | {_verdict(r['within'])} |")
            if not moved:
                lines.append(f"| {vkey} | (no number moved) | | | | |")
        lines += ["", "Variants:", ""]
        lines += [f"* `{k}`: {v['description']}" for k, v in report["sensitivity"].items()]
    if report["robustness"]:
        lines += ["", "## Robustness maps", "",
                  "Start positions across the entrance x start headings (corridor axis +- 60 "
                  "deg), several noise seeds; `robustness_<world>.png` / `.json`.", "",
                  "| world | flights | success | " + " | ".join(
                      k for k in FAILURE_KINDS if k != "exited") + " |",
                  "|---|---|---|" + "---|" * (len(FAILURE_KINDS) - 1)]
        for w, r in report["robustness"].items():
            t = r["totals"]
            lines.append(f"| {w} | {r['n_runs']} | {100 * r['success_rate']:.1f} % | "
                         + " | ".join(str(t[k]) for k in FAILURE_KINDS if k != "exited")
                         + " |")
        lines += ["", "Failure kinds:", ""]
        lines += [f"* `{k}`: {v}" for k, v in FAILURE_KINDS.items()]
    lines += ["", "## Figures", ""]
    lines += [f"* [{p}]({p})" for p in report["figures"]]
    md = out / "results.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return js, md


# ---------------------------------------------------------------------------------------------
# Driver


@dataclass
class Reproduction:
    """Everything a reproduction flew and computed."""

    groups: dict[str, list[Flight]]
    rows: list[dict[str, Any]]
    sensitivity: dict[str, dict[str, Any]] = field(default_factory=dict)
    robustness: dict[str, Any] = field(default_factory=dict)
    n_flights: int = 0


def table_rows(groups: dict[str, list[Flight]], quick: bool = False) -> list[dict[str, Any]]:
    """The rows of the table (every claim, flown or not)."""
    measured = measure(groups)
    return [row_dict(c, measured.get(c.key)) for c in CLAIMS]


def run_experiments(*, quick: bool = False, params_file: str | None = None,
                    jobs: int | None = None, progress: bool = True,
                    sensitivity: bool = True,
                    experiments: Sequence[Experiment] = EXPERIMENTS,
                    variants: Sequence[Variant] = VARIANTS,
                    log: Callable[[str], None] | None = None,
                    timing: dict[str, float] | None = None,
                    cluster: str | None = None) -> Reproduction:
    """Fly the nominal experiments (with series, for the figures) and, if ``sensitivity``,
    every variant; compute the table.  Wall times [s] of the phases go into ``timing``."""
    say = log or (lambda _m: None)
    timing = {} if timing is None else timing
    t0 = time.perf_counter()
    jobs_nominal = make_jobs(experiments, quick, None, params_file, keep_series=True)
    say(f"section 4: {len(jobs_nominal)} flights")
    nominal = fly_jobs(jobs_nominal, jobs=jobs, cluster=cluster, desc="section 4",
                       progress=progress)
    groups = group(nominal)
    rep = Reproduction(groups, table_rows(groups, quick), n_flights=len(nominal))
    timing["section4_s"] = round(time.perf_counter() - t0, 1)
    t0 = time.perf_counter()
    if sensitivity:
        if quick:
            variants = quick_variants(variants)
        vjobs: list[tuple[str, ExperimentJob]] = []
        for v in variants:
            exps = [e for e in v.experiments() if e in experiments]
            vjobs += [(v.key, j) for j in make_jobs(exps, quick, v, params_file, False)]
        say(f"sensitivity: {len(vjobs)} flights over {len(variants)} variants")
        flown = fly_jobs([j for _, j in vjobs], jobs=jobs, cluster=cluster,
                         desc="sensitivity", progress=progress)
        rep.n_flights += len(flown)
        by_variant: dict[str, list[Flight]] = {}
        for (vkey, _), f in zip(vjobs, flown, strict=True):
            by_variant.setdefault(vkey, []).append(f)
        for v in variants:
            vg = dict(groups)
            vg.update(group(by_variant.get(v.key, [])))
            rows = table_rows(vg, quick)
            rep.sensitivity[v.key] = {
                "description": v.description, "zeta_scale": v.zeta_scale, "world": v.world,
                "overrides": dict(v.overrides),
                "experiments": [e.key for e in v.experiments() if e in experiments],
                "rows": {r["key"]: {k: r[k] for k in ("ours", "ours_sd", "ours_text",
                                                      "within", "valid", "note")}
                         for r in rows}}
        timing["sensitivity_s"] = round(time.perf_counter() - t0, 1)
    return rep


def reproduce(out: Path, *, quick: bool = False, params_file: str | None = None,
              jobs: int | None = None, progress: bool = True, maps: bool = True,
              sensitivity: bool = True, map_n: int | None = None,
              log: Callable[[str], None] | None = None,
              cluster: str | None = None) -> dict[str, Any]:
    """Fly everything, draw every figure, write the report; returns the report (JSON dict)."""
    import datetime
    import os

    from hovercraft_sim.world import load_world, shipped_worlds

    say = log or (lambda _m: None)
    t0 = time.perf_counter()
    timing: dict[str, float] = {}
    out.mkdir(parents=True, exist_ok=True)
    rep = run_experiments(quick=quick, params_file=params_file, jobs=jobs, progress=progress,
                          sensitivity=sensitivity, log=say, timing=timing, cluster=cluster)
    say("figures")
    t1 = time.perf_counter()
    figures = draw_figures(out, rep.groups, quick)
    timing["figures_s"] = round(time.perf_counter() - t1, 1)
    robustness: dict[str, Any] = {}
    if maps:
        t1 = time.perf_counter()
        n = map_n if map_n is not None else (QUICK_MAP_N if quick else 500)
        seeds = 1 if quick else 3
        names = shipped_worlds()
        plans = [plan_map(WorldSpec(source=name), n=n, n_seeds=seeds,
                          duration=default_duration(name), params_file=params_file)
                 for name in names]
        say(f"robustness maps: {sum(len(j) for _, j in plans)} flights over {len(names)} "
            "worlds")
        for name, m in zip(names, fly_maps(plans, jobs=jobs, progress=progress,
                                                       cluster=cluster), strict=True):
            png, js = write_map(m, load_world(name), out)
            rep.n_flights += len(m.runs)
            figures.append(png)
            robustness[name] = {"n_runs": len(m.runs), "success_rate": m.success_rate,
                                "totals": m.totals(), "json": js.name, "png": png.name}
        timing["robustness_s"] = round(time.perf_counter() - t1, 1)
    sim, _ = load_job_params(params_file)
    judged = [r for r in rep.rows if r["within"] is not None]
    report = {
        "paper": "Serres J R, Ruffier F (2015) J. Bionic Eng. 12(1):47-60, section 4",
        "quick": quick, "commit": _git_commit(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "params_file": params_file, "zeta": sim.hovercraft.zeta,
        "workers": jobs or os.cpu_count() or 1,
        "summary": {"judged": len(judged), "within": sum(bool(r["within"]) for r in judged),
                    "outside": [r["key"] for r in judged if not r["within"]]},
        "rows": rep.rows,
        "experiments": {
            k: {"world": EXP[k].world, "start_set": EXP[k].start_set, "panel": EXP[k].panel,
                "duration": EXP[k].time_limit(), "seeds": [f.seed for f in fl],
                "flights": [f.as_dict() for f in fl]}
            for k, fl in rep.groups.items()},
        "seed_rule": "flight i of an experiment uses noise seed i and start pose i mod "
                     "(poses in its start set)",
        "sensitivity": rep.sensitivity,
        "robustness": robustness,
        "figures": [p.name for p in figures],
        "n_flights": rep.n_flights,
        "timing": timing,
    }
    report["elapsed_s"] = round(time.perf_counter() - t0, 1)
    write_report(out, report)
    return report


# ---------------------------------------------------------------------------------------------
# Command line


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``hovercraft reproduce``."""
    import sys

    out = Path(args.out)
    check_out_dir(out)
    if args.jobs is not None:
        positive_int("--jobs", args.jobs)
    if args.map_n is not None:
        positive_int("--map-n", args.map_n)
    if args.params is not None:
        load_job_params(args.params)

    check_cluster(args.cluster)
    progress = not args.quiet

    def say(msg: str) -> None:
        if progress:
            print(msg, file=sys.stderr)

    report = reproduce(out, quick=args.quick, params_file=args.params, jobs=args.jobs,
                       progress=progress, maps=not args.no_maps,
                       sensitivity=not args.no_sensitivity, map_n=args.map_n, log=say,
                       cluster=args.cluster)
    s = report["summary"]
    print(f"{s['within']} of {s['judged']} numbers of section 4 within tolerance "
          f"({report['n_flights']} flights, {report['elapsed_s']:.0f} s)")
    if s["outside"]:
        print("outside: " + ", ".join(s["outside"]))
    print(f"report: {out / 'results.md'}")
    return 0 if not s["outside"] else 1


def register(subparsers) -> None:
    """Add ``reproduce`` and ``robustness`` to the ``hovercraft`` command."""
    from hovercraft_sim.robustness import add_cluster_argument, add_robustness_parser

    p = subparsers.add_parser("reproduce", help="fly section 4 of the paper; figures, table, "
                              "sensitivity and robustness maps")
    p.add_argument("--out", default="reproduction", help="output directory (default "
                   "reproduction/)")
    p.add_argument("--quick", action="store_true", help="reduced start sets and maps (tests)")
    p.add_argument("--params", help="parameter file (config/*.yaml format)")
    p.add_argument("--jobs", type=int, default=None, help="parallel flights (default: cores)")
    p.add_argument("--map-n", type=int, default=None,
                   help="least flights per robustness map "
                        f"(default 500; --quick: {QUICK_MAP_N})")
    p.add_argument("--no-maps", action="store_true", help="skip the robustness maps")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity runs")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    add_cluster_argument(p)
    p.set_defaults(func=cmd_reproduce)
    add_robustness_parser(subparsers)
