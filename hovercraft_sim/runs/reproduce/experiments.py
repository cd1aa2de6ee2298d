"""The experiments of section 4: their worlds and start sets, the flights each one flies
(reducers over :mod:`hovercraft_sim.runs.batch`), what is kept of each flight, and the variants
of the sensitivity study.

Units are SI (m, rad, s)."""


from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hovercraft_autopilot.facets import L15, L90, R15, R90
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_sim.errors import RobustnessError
from hovercraft_sim.runs import batch
from hovercraft_sim.runs.batch import (
    Chunk,
    FlightJob,
    Flown,
    WorldSpec,
    fly_chunk,
    fly_many,
)
from hovercraft_sim.runs.robustness import (
    default_duration,
    make_worlds_module,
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
    err = np.abs(wrap_angle(np.asarray(log.setpoint) - np.asarray(log.psi)))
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
    return flight_of(batch.fly_job(job))


def flight_of(flown: Flown) -> Flight:
    """What the reproduction keeps of a flown :class:`ExperimentJob` (the batch engine's
    reducer)."""
    return reduce_flight(flown.job, flown.world, flown.sim_params, flown.result, flown.kind,
                         flown.end_pose)


def reduce_flight(job: FlightJob, world, sim, r, kind: str, end_pose) -> Flight:
    """A :class:`Flight` from the logged FlightResult ``r`` of ``job``, its failure kind and
    its final pose [m, m, rad]."""
    from hovercraft_sim.data.plots import series_from_log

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
    :func:`fly_job` does."""
    return fly_chunk(Chunk(tuple(chunk), flight_of))


def fly_jobs(jobs_list: Sequence[ExperimentJob], *, jobs: int | None = None,
             cluster: str | None = None, desc: str = "flights",
             progress: bool = True) -> list[Flight]:
    """:func:`fly_job` of every job, in order, by the batch engine
    (:func:`hovercraft_sim.runs.batch.fly_many`: fleet chunks on ``jobs`` processes or the Dask
    ``cluster``)."""
    return fly_many(jobs_list, flight_of, workers=jobs, cluster=cluster, desc=desc,
                    progress=progress)


# ---------------------------------------------------------------------------------------------
# Variants (sensitivity)


@dataclass(frozen=True)
class Variant:
    """A change of what the paper does not give: a parameter scaled (``scale``: (``node.name``,
    factor) pairs, flown as overrides of the run's parameters, e.g. the surge/sway friction
    halved) or the inferred geometry of one world (``overrides`` of the world generator's
    parameters)."""

    key: str
    description: str
    scale: tuple[tuple[str, float], ...] = ()
    world: str | None = None
    overrides: tuple[tuple[str, float], ...] = ()
    #: a shipped parameter file (``config/<params>``) flown instead of the run's parameters
    params: str | None = None

    def params_file(self, default: str | None) -> str | None:
        """The parameter file this variant flies (``default``: the run's)."""
        if self.params is None:
            return default
        from hovercraft_sim.data.config import config_file

        return str(config_file(self.params))

    def set_params(self, params_file: str | None,
                   base: tuple[tuple[str, Any], ...] = ()) -> tuple[tuple[str, Any], ...]:
        """The overrides this variant flies over ``params_file`` and the run's overrides
        ``base``: each scaled parameter at its factor times the value they give (checked as
        the file is)."""
        if not self.scale:
            return ()
        from hovercraft_sim.data.config import read_params

        sections = read_params(params_file, base)[0]
        out = []
        for dotted, factor in self.scale:
            node, name = dotted.split(".", 1)
            value = sections.get(node, {}).get(name)
            if value is None:
                from hovercraft_sim.data.config import node_declarations

                value = node_declarations(node)[name].default
            out.append((dotted, float(value) * factor))
        return tuple(out)

    def experiments(self) -> list[Experiment]:
        """The experiments this variant re-flies."""
        if self.world is None:
            return list(EXPERIMENTS)
        return [e for e in EXPERIMENTS if e.world == self.world]


VARIANTS: tuple[Variant, ...] = (
    Variant("paper_literal", "the letter of the paper (config/paper_literal.yaml): Eq. 10's raw "
            "sum against 35 deg/s, Table I's K_psi = 4 and K_2, the lift fan and zeta as between "
            "saccades, only the minimum ISI between saccades, Eq. 1's Coriolis factor 2 and "
            "the full forward range", params="paper_literal.yaml"),
    Variant("robust", "beyond the paper (config/robust.yaml): the robust autopilot for a real "
            "craft, the same senses (OF, gyro, compass) with mechanisms the paper does not have "
            "(docs/model.md, 'Beyond the paper')", params="robust.yaml"),
    Variant("zeta_half", "surge/sway friction zeta halved",
            scale=(("simulator.hovercraft.zeta", 0.5),)),
    Variant("zeta_double", "surge/sway friction zeta doubled",
            scale=(("simulator.hovercraft.zeta", 2.0),)),
    Variant("bend45_axis_4.45", "bend45: corridor axis x = 4.45 m (the starts 4.2-4.8 m at "
            "75 deg fit axes 4.448-4.552 m)", world="bend45", overrides=(("axis_x", 4.45),)),
    Variant("bend45_axis_4.55", "bend45: corridor axis x = 4.55 m", world="bend45",
            overrides=(("axis_x", 4.55),)),
    Variant("bend45_bend_outer", "bend45: the 2.5 m to the bend read to the followed (outer) "
            "wall's corner, the axis bending 2.29 m from the starts (the default reads it "
            "along the axis)", world="bend45", overrides=(("bend_measured_to", "outer_corner"),)),
    Variant("bend45_bend_inner", "bend45: the 2.5 m read to the inner corner (axis bend "
            "2.71 m)", world="bend45", overrides=(("bend_measured_to", "inner_corner"),)),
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
              params_file: str | None, keep_series: bool,
              set_params: tuple[tuple[str, Any], ...] = ()) -> list[ExperimentJob]:
    """The flights of ``experiments`` (nominal, or under ``variant``), with the run's
    parameter overrides ``set_params`` (``--set``) over ``params_file``; a variant that flies
    a shipped file of its own flies it without them, as it does without ``params_file``."""
    jobs = []
    if variant is not None and variant.params is not None:
        file, set_params = variant.params_file(params_file), ()
    else:
        file = params_file
    if variant is not None:
        set_params = (*set_params, *variant.set_params(file, set_params))
    for exp in experiments:
        overrides = variant.overrides if variant is not None and variant.world == exp.world \
            else ()
        spec = exp.spec(overrides)
        world = spec.load()
        poses = world.start_sets[exp.start_set].poses
        for i in flight_indices(exp, len(poses), quick):
            p = poses[i % len(poses)]
            jobs.append(ExperimentJob(spec, (p.x, p.y, p.psi, p.psi_set), i,
                                      exp.time_limit(), file, set_params,
                                      experiment=exp.key, index=i, keep_series=keep_series))
    return jobs


def group(flights: Sequence[Flight]) -> dict[str, list[Flight]]:
    """Flights by experiment key, in index order."""
    out: dict[str, list[Flight]] = {}
    for f in sorted(flights, key=lambda f: (f.experiment, f.index)):
        out.setdefault(f.experiment, []).append(f)
    return out


