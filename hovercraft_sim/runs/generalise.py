"""How the autopilot generalises: success rates on corridor families it was not tuned on.

``hovercraft generalise`` flies the test range of each family
(:mod:`hovercraft_sim.world.families`: corridors no search may draw) for one or more
parameter files: each corridor's :data:`~hovercraft_sim.world.families.START_COUNT` starts
(across the entrance, headings uniform within +-30 deg of the axis, eye noise on) with the
fleet engine, corridor after corridor, on every core (:func:`hovercraft_sim.runs.batch.
run_tasks`; a worker draws and validates its corridors itself).  Each flight is classified
as a robustness map classifies it (:mod:`hovercraft_sim.sim.classify`); the report gives
per family and parameter file the exit rate with its 95 % Wilson interval
(:func:`wilson_interval`), the outcomes counted by kind and the mean time of the exits.

On the ``blind`` family every failure is also judged **unobservable** or **the
autopilot's** (:func:`blind_verdict`), after the flight, from its log: the wall the hull hit
(the wall of the world file, ``walls[i]``, holding the segment nearest the hull at its end
pose: a textureless stretch is a wall of its own) is unobservable when facet rays met it
during the last :data:`BLIND_WINDOW` of the flight and every one met it textureless; the 8
rays are cast again at each eye refresh with the world's kernel
:func:`hovercraft_sim.world.kernels.raycast`.  A stricter reading is counted beside it:
the straight stretch of wall the segment lies on (its textured and textureless pieces
together, :func:`wall_face`) met only where it is textureless.

:func:`fly_split` flies a split of the families for a search (``hovercraft calibrate``,
``bench/tune_robust.py``): train or validation only (:func:`~hovercraft_sim.world.families.
search_seeds` refuses the test range).

Units: SI inside; degrees only in the report's ``*_deg`` fields.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from hovercraft_sim.runs.batch import FlightJob, WorldSpec, fly_group, run_tasks
from hovercraft_sim.sim.classify import FAILURE_KINDS, point_hull_distance
from hovercraft_sim.world import families as fam

Z95 = 1.959963984540054
"""The standard normal's 97.5 % quantile: a two-sided 95 % interval."""
DEFAULT_COUNT = 334
"""Corridors per family by default: 1,002 flights of 3 starts."""
BLIND_WINDOW = 2.0
"""[s] the end of a flight over which the rays that met the hit wall are judged."""
CORRIDORS_PER_TASK = 8
"""Corridors a worker draws and flies as one task."""


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a proportion of ``k`` successes in ``n``
    trials (``z``: the normal quantile; 95 % by default); (nan, nan) for n = 0."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


# ---------------------------------------------------------------------------------------------
# Which wall a flight hit, and whether its eye could see it


def _wall_segments(world) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every wall segment (N, 4) x1, y1, x2, y2 [m] in the world's order, its texture flag
    (N,) and the index of its wall in the world file's ``walls`` (N,)."""
    segs, flags, owner = [], [], []
    for i, ((pts, closed), textured) in enumerate(zip(world.walls, world.textured,
                                                      strict=True)):
        ring = np.vstack([pts, pts[:1]]) if closed else pts
        for a, b in itertools.pairwise(ring):
            if float(np.hypot(*(b - a))) > 0.0:
                segs.append([a[0], a[1], b[0], b[1]])
                flags.append(textured)
                owner.append(i)
    return (np.asarray(segs, dtype=float).reshape(-1, 4), np.asarray(flags, dtype=bool),
            np.asarray(owner, dtype=int))


def _segment_hull_distance(seg: np.ndarray, pose: tuple[float, float, float],
                           hull: tuple[float, float]) -> float:
    """[m] from a segment to the hull rectangle at ``pose`` (0 when they touch)."""
    from hovercraft_sim.world.kernels import hull_hits_segment

    x, y, psi = pose
    c, s = math.cos(psi), math.sin(psi)
    a, b = 0.5 * hull[0], 0.5 * hull[1]
    if hull_hits_segment(x, y, c, s, a, b, _arrays(seg), 0):
        return 0.0
    ends = min(point_hull_distance(seg[0], seg[1], x, y, psi, *hull),
               point_hull_distance(seg[2], seg[3], x, y, psi, *hull))
    ex, ey = seg[2] - seg[0], seg[3] - seg[1]
    ee = ex * ex + ey * ey
    corners = []
    for u, v in ((a, b), (-a, b), (-a, -b), (a, -b)):
        px, py = x + u * c - v * s, y + u * s + v * c
        t = min(max(((px - seg[0]) * ex + (py - seg[1]) * ey) / ee, 0.0), 1.0)
        corners.append(math.hypot(px - seg[0] - t * ex, py - seg[1] - t * ey))
    return min(ends, *corners)


def hit_segment(world, pose: tuple[float, float, float],
                hull: tuple[float, float]) -> int:
    """Index (in :func:`_wall_segments`' order) of the wall segment nearest the hull at
    ``pose`` (x, y, psi) [m, m, rad]: the one it hit, for a collision."""
    segs = _wall_segments(world)[0]
    return int(np.argmin([_segment_hull_distance(s, pose, hull) for s in segs]))


def wall_face(segs: np.ndarray, k: int) -> np.ndarray:
    """Indices of the straight stretch of wall that holds segment ``k``: the segments on its
    line joined to it end to end (a stretch cut into textured and textureless pieces is one
    wall)."""
    a, b = segs[k, :2], segs[k, 2:]
    d = (b - a) / float(np.hypot(*(b - a)))

    def on_line(s: np.ndarray) -> bool:
        for p in (s[:2], s[2:]):
            if abs(float(d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0]))) > 1e-6:
                return False
        return True

    face = {k}
    grown = True
    while grown:
        grown = False
        ends = [segs[j, :2] for j in face] + [segs[j, 2:] for j in face]
        for j in range(len(segs)):
            if j in face or not on_line(segs[j]):
                continue
            if any(min(np.hypot(*(segs[j, :2] - e)), np.hypot(*(segs[j, 2:] - e))) < 1e-6
                   for e in ends):
                face.add(j)
                grown = True
    return np.array(sorted(face), dtype=int)


def _arrays(segs: np.ndarray):
    """The (N, 4) segments x1, y1, x2, y2 [m] as the world kernels'
    :class:`~hovercraft_sim.world.kernels.Segments` (every segment of non-zero length)."""
    from hovercraft_sim.world.kernels import Segments

    segs = np.asarray(segs, dtype=float).reshape(-1, 4)
    ax = np.ascontiguousarray(segs[:, 0])
    ay = np.ascontiguousarray(segs[:, 1])
    ex = np.ascontiguousarray(segs[:, 2] - segs[:, 0])
    ey = np.ascontiguousarray(segs[:, 3] - segs[:, 1])
    length = np.hypot(ex, ey)
    return Segments(ax=ax, ay=ay, ex=ex, ey=ey, length=length, inv_ee=1.0 / (length * length))


@dataclass(frozen=True)
class BlindVerdict:
    """Whether a failure of a blind-family flight was unobservable."""

    segment: int            #: the wall segment hit (or nearest at the end pose)
    wall: int               #: its wall in the world file (``walls[wall]``)
    rays_met: int           #: facet rays that met that wall in the window
    rays_textured: int      #: of those, rays that met it on a textured segment
    face_met: int           #: facet rays that met the straight stretch of wall (wall_face)
    face_textured: int      #: of those, rays that met it on a textured segment

    @property
    def unobservable(self) -> bool:
        """The wall hit was met, and only where it is textureless."""
        return self.rays_met > 0 and self.rays_textured == 0

    @property
    def unobservable_face(self) -> bool:
        """The stricter reading: the whole straight stretch of wall was met, and only
        where it is textureless."""
        return self.face_met > 0 and self.face_textured == 0


def blind_verdict(world, log, end_pose: tuple[float, float, float],
                  hull: tuple[float, float], max_range: float,
                  window: float = BLIND_WINDOW) -> BlindVerdict:
    """Judge a failed flight from its :class:`~hovercraft_sim.sim.results.FlightLog`: the
    wall hit is the world file's wall holding :func:`hit_segment` at ``end_pose`` (and, for
    the stricter reading, :func:`wall_face`); at each eye refresh of the last ``window``
    [s] the 8 facet rays (the eye's azimuths about the logged heading, ``max_range`` [m])
    are cast with the world's kernel against every wall, against the wall hit and against
    its textured segments: a ray meets the wall when the wall is its first hit, on a
    textured segment when a textured segment of it is."""
    from hovercraft_autopilot.facets import FACET_AZIMUTHS
    from hovercraft_sim.world.kernels import raycast

    segs, textured, owner = _wall_segments(world)
    k = hit_segment(world, end_pose, hull)
    groups = [np.flatnonzero(owner == owner[k]), wall_face(segs, k)]
    every = _arrays(segs)
    own = [_arrays(segs[g]) for g in groups]
    own_tex = [_arrays(segs[g][textured[g]]) if textured[g].any() else None for g in groups]
    t = np.asarray(log.t, dtype=float)
    ticks = np.asarray(log.of_tick, dtype=int)
    ticks = ticks[ticks < len(t)]
    recent = ticks[t[ticks] >= t[-1] - window] if len(ticks) else ticks
    az = np.asarray(FACET_AZIMUTHS, dtype=float)
    met = [0, 0]
    seen = [0, 0]
    for i in recent:
        x, y = float(log.x[i]), float(log.y[i])
        angles = np.ascontiguousarray(float(log.psi[i]) + az)
        d_all = raycast(x, y, angles, every, max_range)
        for g in range(2):
            d_own = raycast(x, y, angles, own[g], max_range)
            d_tex = (raycast(x, y, angles, own_tex[g], max_range) if own_tex[g] is not None
                     else np.full(len(az), np.inf))
            hit = np.isfinite(d_own) & (d_own <= d_all + 1e-9)
            met[g] += int(np.sum(hit))
            seen[g] += int(np.sum(hit & (d_tex <= d_all + 1e-9)))
    return BlindVerdict(k, int(owner[k]), met[0], seen[0], met[1], seen[1])


# ---------------------------------------------------------------------------------------------
# Flights


@dataclass(frozen=True, kw_only=True)
class FamilyJob(FlightJob):
    """One flight of a family corridor (picklable)."""

    family: str
    corridor: int               #: the corridor's seed
    index: int                  #: its start
    label: str                  #: the parameter file's label in the report


@dataclass
class FamilyRun:
    """What the report keeps of one flight."""

    family: str
    corridor: int
    index: int
    label: str
    kind: str
    duration: float             #: [s]
    end: tuple[float, float, float]
    unobservable: bool | None = None    #: blind family failures only
    unobservable_face: bool | None = None
    rays_met: int | None = None
    rays_textured: int | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly (degrees in the end heading)."""
        def num(v: float) -> float | None:
            return round(v, 4) if math.isfinite(v) else None

        out = {"family": self.family, "corridor": self.corridor, "index": self.index,
               "params": self.label, "kind": self.kind, "duration": round(self.duration, 3),
               "end": [num(self.end[0]), num(self.end[1])],
               "end_heading_deg": num(math.degrees(self.end[2]))}
        if self.unobservable is not None:
            out.update(unobservable=self.unobservable,
                       unobservable_face=self.unobservable_face, rays_met=self.rays_met,
                       rays_textured=self.rays_textured)
        return out


@dataclass(frozen=True)
class CorridorTask:
    """Corridors of one family a worker draws and flies under every parameter file."""

    family: str
    seeds: tuple[int, ...]
    params: tuple[tuple[str, str | None], ...]      #: (label, file or None: defaults)
    search: bool = False        #: a search's task: test-range seeds are refused


@lru_cache(maxsize=16)
def _corridor_spec(family: str, seed: int) -> tuple[WorldSpec, float, tuple]:
    data = fam.corridor(family, seed)
    spec = WorldSpec(data=json.dumps(data, sort_keys=True))
    poses = spec.load().start_sets["entrance"].poses
    return spec, fam.flight_duration(data), tuple((p.x, p.y, p.psi, p.psi_set) for p in poses)


def fly_corridors(task: CorridorTask) -> list[FamilyRun]:
    """Draw each corridor of ``task``, fly its starts under each parameter file with the
    fleet engine and keep a :class:`FamilyRun` of each flight (the blind family's failures
    judged by :func:`blind_verdict`)."""
    if task.search:
        fam.check_search_seeds(task.seeds)
    blind = task.family == "blind"
    out: list[FamilyRun] = []
    for seed in task.seeds:
        spec, duration, starts = _corridor_spec(task.family, seed)
        for label, params in task.params:
            jobs = [FamilyJob(spec, start, fam.flight_seed(task.family, seed, i), duration,
                              params, keep_log=blind, family=task.family, corridor=seed,
                              index=i, label=label) for i, start in enumerate(starts)]
            for flown in fly_group(jobs):
                r = flown.result
                end = flown.end_pose or (math.nan, math.nan, math.nan)
                run = FamilyRun(task.family, seed, flown.job.index, label, flown.kind,
                                r.duration, end)
                if blind and flown.kind != "exited" and flown.end_pose is not None:
                    hp = flown.sim_params.hovercraft
                    v = blind_verdict(flown.world, r.log, flown.end_pose, (hp.length, hp.width),
                                      flown.sim_params.eye.max_range)
                    run.unobservable = v.unobservable
                    run.unobservable_face = v.unobservable_face
                    run.rays_met, run.rays_textured = v.rays_met, v.rays_textured
                out.append(run)
    return out


def plan_tasks(families: Sequence[str], seeds: Sequence[int],
               params: Sequence[tuple[str, str | None]], search: bool = False,
               per_task: int = CORRIDORS_PER_TASK) -> list[CorridorTask]:
    """The tasks that fly ``seeds`` of every family under every parameter file."""
    tasks = []
    for f in families:
        for k in range(0, len(seeds), per_task):
            tasks.append(CorridorTask(f, tuple(seeds[k:k + per_task]), tuple(params), search))
    return tasks


def fly_tasks(tasks: Sequence[CorridorTask], *, jobs: int | None = None,
              cluster: str | None = None, progress: bool = True,
              desc: str = "corridors") -> list[FamilyRun]:
    """Every task's runs, in task order (:func:`~hovercraft_sim.runs.batch.run_tasks`)."""
    sizes = [len(t.seeds) * len(t.params) * fam.START_COUNT for t in tasks]
    done = run_tasks(fly_corridors, list(tasks), sizes, workers=jobs, cluster=cluster,
                     desc=desc, progress=progress)
    return [r for runs in done for r in runs]


def fly_split(params_file: str | None, families: Sequence[str], split: str, count: int, *,
              jobs: int | None = None, progress: bool = False,
              unobservable: bool = False) -> dict[str, dict[str, int]]:
    """{family: {kind: flights}} of ``count`` corridors of ``split`` (train or validation:
    :func:`~hovercraft_sim.world.families.search_seeds` refuses the test range) of each
    family under ``params_file``: what a search flies.  ``unobservable``: a blind failure
    judged unobservable (:func:`blind_verdict`) counts as the kind ``unobservable``
    instead of its own, so that the rest are the autopilot's failures."""
    seeds = fam.search_seeds(split, count)
    runs = fly_tasks(plan_tasks(families, seeds, [("candidate", params_file)], search=True),
                     jobs=jobs, progress=progress, desc=f"{split} corridors")
    out: dict[str, dict[str, int]] = {f: {} for f in families}
    for r in runs:
        kind = "unobservable" if unobservable and r.unobservable else r.kind
        out[r.family][kind] = out[r.family].get(kind, 0) + 1
    return out


# ---------------------------------------------------------------------------------------------
# The report


@dataclass
class Cell:
    """One family under one parameter file."""

    family: str
    label: str
    runs: list[FamilyRun] = field(default_factory=list)

    @property
    def n(self) -> int:
        """Flights."""
        return len(self.runs)

    def count(self, kind: str) -> int:
        """Flights of ``kind``."""
        return sum(r.kind == kind for r in self.runs)

    def as_dict(self) -> dict[str, Any]:
        """The row of the table: rate and interval, kinds, mean exit time, blind shares."""
        n = self.n
        k = self.count("exited")
        lo, hi = wilson_interval(k, n)
        times = [r.duration for r in self.runs if r.kind == "exited"]
        row: dict[str, Any] = {
            "family": self.family, "params": self.label, "flights": n,
            "corridors": len({r.corridor for r in self.runs}), "exited": k,
            "rate": round(k / n, 4) if n else None,
            "wilson_95": [round(lo, 4), round(hi, 4)],
            "kinds": {kind: self.count(kind) for kind in FAILURE_KINDS if self.count(kind)},
            "mean_exit_time_s": round(float(np.mean(times)), 2) if times else None}
        if self.family == "blind":
            failed = [r for r in self.runs if r.kind != "exited"]
            unobs = sum(bool(r.unobservable) for r in failed)
            own = len(failed) - unobs
            never = sum(r.rays_met == 0 for r in failed if r.unobservable is not None)
            strict = sum(bool(r.unobservable_face) for r in failed)
            row["blind"] = {
                "failures": len(failed), "unobservable": unobs, "autopilot": own,
                "autopilot_never_met": never,
                "unobservable_rate": round(unobs / n, 4) if n else None,
                "unobservable_wilson_95": [round(v, 4) for v in wilson_interval(unobs, n)],
                "autopilot_rate": round(own / n, 4) if n else None,
                "autopilot_wilson_95": [round(v, 4) for v in wilson_interval(own, n)],
                "unobservable_face": strict, "autopilot_face": len(failed) - strict,
                "autopilot_face_rate": round((len(failed) - strict) / n, 4) if n else None,
                "autopilot_face_wilson_95": [
                    round(v, 4) for v in wilson_interval(len(failed) - strict, n)]}
        return row


def _pct(v: float) -> str:
    return f"{100.0 * v:.1f}"


def markdown(rows: Sequence[dict[str, Any]], meta: dict[str, Any]) -> str:
    """The report's table as Markdown."""
    lines = [f"Test corridors: seeds {meta['seeds'][0]:,}-{meta['seeds'][1]:,} of each family, "
             f"{meta['starts']} starts each (headings uniform within +-30 deg of the axis, eye "
             "noise on); rate: flights that exit, with its 95 % Wilson interval.", "",
             "| family | parameters | flights | exit rate | 95 % interval | failures by kind "
             "| mean exit time |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        kinds = ", ".join(f"{k} {v}" for k, v in r["kinds"].items() if k != "exited") or "-"
        lo, hi = r["wilson_95"]
        t = f"{r['mean_exit_time_s']:.1f} s" if r["mean_exit_time_s"] is not None else "-"
        lines.append(f"| {r['family']} | {r['params']} | {r['flights']} | "
                     f"{_pct(r['rate'])} % | {_pct(lo)}-{_pct(hi)} % | {kinds} | {t} |")
    blind = [r for r in rows if "blind" in r]
    if blind:
        lines += ["", "Blind family: each failure judged unobservable (facet rays met the "
                  f"wall hit, walls[i] of the world file, in the last {BLIND_WINDOW:g} s, and "
                  "every one met it textureless) or the autopilot's; shares of all flights, "
                  "95 % Wilson intervals.  Never met: failures at a wall no ray met in that "
                  "window (the autopilot's).  Strict: the same with the whole straight "
                  "stretch of wall (its textured and textureless pieces) as the wall hit.",
                  "", "| parameters | failures | unobservable | autopilot's | never met "
                  "| strict: unobservable | strict: autopilot's |",
                  "|---|---|---|---|---|---|---|"]
        for r in blind:
            b = r["blind"]
            ulo, uhi = b["unobservable_wilson_95"]
            alo, ahi = b["autopilot_wilson_95"]
            slo, shi = b["autopilot_face_wilson_95"]
            lines.append(f"| {r['params']} | {b['failures']} | {b['unobservable']} "
                         f"({_pct(b['unobservable_rate'])} %, {_pct(ulo)}-{_pct(uhi)} %) | "
                         f"{b['autopilot']} ({_pct(b['autopilot_rate'])} %, {_pct(alo)}-"
                         f"{_pct(ahi)} %) | {b['autopilot_never_met']} | "
                         f"{b['unobservable_face']} | {b['autopilot_face']} "
                         f"({_pct(b['autopilot_face_rate'])} %, {_pct(slo)}-{_pct(shi)} %) |")
    return "\n".join(lines) + "\n"


def draw_family(family: str, cells: Sequence[Cell], png: Path) -> Path:
    """One family's figure: the exit rate of each parameter file with its 95 % Wilson
    interval, and its flights stacked by outcome kind."""
    from hovercraft_sim.data.plots import _pyplot, save_figure
    from hovercraft_sim.runs.robustness import KIND_COLOURS

    plt = _pyplot()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10.0, 3.8))
    labels = [c.label for c in cells]
    xs = np.arange(len(cells))
    rates = np.array([c.count("exited") / c.n if c.n else np.nan for c in cells])
    ci = np.array([wilson_interval(c.count("exited"), c.n) for c in cells]).reshape(-1, 2)
    ax0.errorbar(xs, 100 * rates, yerr=100 * np.abs(ci.T - rates), fmt="o", capsize=4,
                 color="k")
    for x, r, c in zip(xs, rates, cells, strict=True):
        ax0.annotate(f"{100 * r:.1f} %\n({c.count('exited')}/{c.n})", (x, 100 * r),
                     textcoords="offset points", xytext=(8, -4), fontsize=7)
    ax0.set_xticks(xs, labels, fontsize=8)
    ax0.set_xlim(-0.5, len(cells) - 0.3)
    ax0.set_ylabel("exit rate [%] (95 % Wilson interval)")
    ax0.grid(alpha=0.3)
    ax0.set_title(f"{family}: test corridors", fontsize=9)
    bottom = np.zeros(len(cells))
    for kind, colour in KIND_COLOURS.items():
        counts = np.array([c.count(kind) for c in cells], dtype=float)
        if not counts.any():
            continue
        ax1.bar(xs, counts, bottom=bottom, color=colour, label=kind.replace("_", " "))
        bottom += counts
    ax1.set_xticks(xs, labels, fontsize=8)
    ax1.set_ylabel("flights")
    ax1.legend(fontsize=7, loc="lower right")
    ax1.set_title("outcomes by kind", fontsize=9)
    return save_figure(fig, png)


def generalise(families: Sequence[str], params: Sequence[tuple[str, str | None]], *,
               count: int = DEFAULT_COUNT, jobs: int | None = None, cluster: str | None = None,
               out: Path | None = None, progress: bool = True) -> dict[str, Any]:
    """Fly ``count`` test corridors of each family under each parameter file ((label,
    file) pairs); write ``generalise.json``, ``generalise.md`` and ``generalise_<family>.png``
    into ``out`` (when given) and return the report."""
    seeds = fam.test_seeds(count)
    runs = fly_tasks(plan_tasks(families, seeds, params), jobs=jobs, cluster=cluster,
                     progress=progress, desc="test corridors")
    cells = {(f, label): Cell(f, label) for f in families for label, _ in params}
    for r in runs:
        cells[(r.family, r.label)].runs.append(r)
    rows = [cells[(f, label)].as_dict() for f in families for label, _ in params]
    meta = {"families": list(families), "params": [{"label": lab, "file": f}
                                                   for lab, f in params],
            "count": count, "seeds": [seeds[0], seeds[-1]], "starts": fam.START_COUNT,
            "heading_span_deg": fam.HEADING_SPAN_DEG, "blind_window_s": BLIND_WINDOW,
            "kinds": dict(FAILURE_KINDS)}
    report = {**meta, "rows": rows, "runs": [r.as_dict() for r in runs],
              "markdown": markdown(rows, meta)}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "generalise.json").write_text(json.dumps(report, indent=1) + "\n",
                                             encoding="utf-8")
        (out / "generalise.md").write_text("# Generalisation\n\n" + report["markdown"],
                                           encoding="utf-8")
        for f in families:
            draw_family(f, [cells[(f, label)] for label, _ in params],
                        out / f"generalise_{f}.png")
    return report
