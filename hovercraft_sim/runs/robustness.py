"""Robustness maps: where, across a corridor's entrance and over start headings, the
autopilot gets through, and why it fails elsewhere.

A map flies a dense grid of start poses on the world's start line (the line through its
first start set, e.g. y0 = 0.35 m across the first leg of the L-mazes) times start headings
about the corridor axis, each with several noise seeds, and classifies every flight into one
:data:`FAILURE_KINDS` entry from its own log (pose, heading set-point, saccade events), never
from what the paper says should happen.

A map is a reducer over the batch engine (:mod:`hovercraft_sim.runs.batch`): its flights are
flown by the fleet engine in chunks of one world, over ``os.cpu_count()`` processes or a
Dask cluster (``--cluster``), without their log; the engine keeps the hull poses of the last
10 s (:class:`hovercraft_sim.sim.classify.FlightTail`), which is all the classification
(:mod:`hovercraft_sim.sim.classify`) needs.

Units are SI inside (m, rad, s); degrees only in the JSON's ``*_deg`` fields, the figure
and the command line.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from hovercraft_sim.errors import RobustnessError
from hovercraft_sim.runs.batch import Chunk, FlightJob, Flown, WorldSpec, fly_many, plan_chunks
from hovercraft_sim.sim.classify import (  # noqa: F401  (re-exported: a map's kinds and rules)
    CORNER_TOLERANCE,
    FAILURE_KINDS,
    RECENT_SACCADE,
    STUCK_PATH,
    STUCK_WINDOW,
    Corner,
    classify,
    classify_end,
    wall_corners,
)
from hovercraft_sim.world.base import HULL_LENGTH, HULL_WIDTH
from hovercraft_sim.world.generator import default_duration  # noqa: F401  (re-exported)

# ---------------------------------------------------------------------------------------------
# The grid


@dataclass(frozen=True)
class StartLine:
    """The line across a corridor's entrance the map's start positions lie on."""

    origin: tuple[float, float]     #: a point of the line [m]
    direction: float                #: direction of the line [rad]
    lo: float                       #: first wall along -direction from origin [m] (negative)
    hi: float                       #: first wall along +direction [m]
    axis: float                     #: corridor axis [rad] (headings are about it)

    def point(self, s: float) -> tuple[float, float]:
        """The point at abscissa ``s`` [m] along the line."""
        return (self.origin[0] + s * math.cos(self.direction),
                self.origin[1] + s * math.sin(self.direction))

    @property
    def coordinate(self) -> str:
        """'x' or 'y' when the line runs along a world axis (abscissas are then that world
        coordinate), else 's' (abscissa along the line from ``origin``)."""
        c, s = abs(math.cos(self.direction)), abs(math.sin(self.direction))
        if s < 1e-9:
            return "x"
        if c < 1e-9:
            return "y"
        return "s"

    def label(self, s: float) -> float:
        """The abscissa shown for ``s``: the world coordinate when axis-aligned."""
        x, y = self.point(s)
        return {"x": x, "y": y}.get(self.coordinate, s)


def start_line(world) -> StartLine:
    """The line through the world's first start set (its two most distant poses), or, for a
    set of one position, the line through it across the corridor axis; its ends are the
    first walls met along it."""
    if not world.start_sets:
        raise RobustnessError(f"--world: world {world.name} has no start set to place the "
                              "entrance line on")
    poses = next(iter(world.start_sets.values())).poses
    pts = np.array([(p.x, p.y) for p in poses])
    d = pts[:, None, :] - pts[None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    i, j = np.unravel_index(int(np.argmax(dist)), dist.shape)
    if dist[i, j] > 1e-9:
        a, b = pts[min(i, j)], pts[max(i, j)]
        direction = math.atan2(b[1] - a[1], b[0] - a[0])
        origin = 0.5 * (a + b)
    else:
        direction = world.corridor_axis + 0.5 * math.pi
        origin = pts[0]
    # a direction in [0, pi), so that abscissas grow with x (with y on a vertical line)
    direction %= math.pi
    if abs(direction - math.pi) < 1e-9:
        direction = 0.0
    ox, oy = float(origin[0]), float(origin[1])
    hits = world.raycast(ox, oy, np.array([direction, direction + math.pi]))
    hi, lo = float(hits[0]), -float(hits[1])
    if not (math.isfinite(hi) and math.isfinite(lo)):
        raise RobustnessError(f"--world: world {world.name}'s start line through "
                              f"({ox:g}, {oy:g}) m does not end on walls")
    return StartLine((ox, oy), direction, lo, hi, world.corridor_axis)


@dataclass(frozen=True)
class Grid:
    """Start positions x headings of a map; ``valid[i, j]``: the hull at position i, heading
    j clears every wall."""

    line: StartLine
    offsets: np.ndarray     #: (P,) abscissas along the line [m]
    headings: np.ndarray    #: (H,) start headings psi0 [rad]
    valid: np.ndarray       #: (P, H) bool
    seeds: tuple[int, ...]

    @property
    def n_runs(self) -> int:
        """Flights the grid flies."""
        return int(self.valid.sum()) * len(self.seeds)


def build_grid(world, n: int = 500, n_seeds: int = 3, heading_span: float = math.radians(60.0),
               seed0: int = 0, hull: tuple[float, float] = (HULL_LENGTH, HULL_WIDTH),
               margin: float = 0.01) -> Grid:
    """A square grid of start positions on :func:`start_line` (from ``margin`` [m] beyond the
    hull's half width off each wall) and headings axis +- ``heading_span`` [rad], the
    smallest with at least ``n`` flights over ``n_seeds`` seeds once poses whose hull would
    touch a wall are left out."""
    if n < 1:
        raise RobustnessError(f"--n: {n!r} must be a positive number of flights")
    if n_seeds < 1:
        raise RobustnessError(f"--seeds: {n_seeds!r} must be a positive number of seeds")
    if not (0.0 <= heading_span < 0.5 * math.pi):
        raise RobustnessError(f"--heading-span: {math.degrees(heading_span):g} deg must lie in "
                              "[0, 90) deg")
    line = start_line(world)
    half = 0.5 * hull[1] + margin
    lo, hi = line.lo + half, line.hi - half
    if hi < lo:
        raise RobustnessError(f"--world: world {world.name}'s entrance ({line.hi - line.lo:.3f}"
                              " m) is narrower than the hull")
    k = max(1, math.ceil(math.sqrt(n / n_seeds)))
    while True:
        n_pos = k
        # an odd number of headings, so that the corridor axis itself is one of them
        n_head = (k if k % 2 else k + 1) if heading_span > 0.0 else 1
        offsets = np.linspace(lo, hi, n_pos) if n_pos > 1 else np.array([0.5 * (lo + hi)])
        rel = (np.linspace(-heading_span, heading_span, n_head) if n_head > 1
               else np.zeros(1))
        headings = line.axis + rel
        valid = np.zeros((n_pos, n_head), dtype=bool)
        for i, s in enumerate(offsets):
            x, y = line.point(float(s))
            for j, psi in enumerate(headings):
                valid[i, j] = world.in_bounds(x, y) and not world.hull_collides(
                    x, y, float(psi), hull[0], hull[1])
        grid = Grid(line, offsets, headings, valid, tuple(range(seed0, seed0 + n_seeds)))
        if grid.n_runs >= n:
            return grid
        if k > 10 * math.sqrt(n) + 10:
            raise RobustnessError(f"--world: no start pose of world {world.name}'s entrance "
                                  "clears the walls")
        k += 1


# ---------------------------------------------------------------------------------------------
# Flights of a map


@dataclass(frozen=True, kw_only=True)
class MapJob(FlightJob):
    """One flight of a map: a batch job with its cell (picklable)."""

    i: int                      #: position index
    j: int                      #: heading index


@dataclass
class MapRun:
    """What a map keeps of one flight."""

    i: int
    j: int
    seed: int
    kind: str
    outcome: str
    duration: float             #: [s]
    end: tuple[float, float, float]   #: final x, y [m], psi [rad]
    saccades: int
    last_saccade_age: float     #: [s] from the last saccade to the end (inf if none)
    speed_end: float            #: [m/s] ground speed over the last control period

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly (degrees in *_deg fields; null where a value is unknown)."""
        def num(v: float, digits: int) -> float | None:
            return round(v, digits) if math.isfinite(v) else None

        return {"i": self.i, "j": self.j, "seed": self.seed, "kind": self.kind,
                "outcome": self.outcome, "duration": round(self.duration, 3),
                "end": ([num(self.end[0], 4), num(self.end[1], 4)]
                        if math.isfinite(self.end[0]) else None),
                "end_heading_deg": num(math.degrees(self.end[2]), 2),
                "saccades": self.saccades,
                "last_saccade_age": num(self.last_saccade_age, 3),
                "speed_end": num(self.speed_end, 4)}


def map_run(flown: Flown) -> MapRun:
    """What a map keeps of a flown :class:`MapJob` (the batch engine's reducer)."""
    r, job = flown.result, flown.job
    ages = flown.saccade_ages
    return MapRun(job.i, job.j, job.seed, flown.kind, r.outcome, r.duration,
                  flown.end_pose or (math.nan, math.nan, math.nan), len(r.saccades),
                  min(ages) if ages else math.inf, flown.end_speed)


@dataclass
class RobustnessMap:
    """A flown map: the grid, every run, and the counts per cell and in all."""

    world: str
    grid: Grid
    duration: float
    runs: list[MapRun] = field(default_factory=list)
    n_requested: int = 0
    params_file: str | None = None
    #: parameter overrides over the file: (``node.name``, value) pairs
    set_params: tuple[tuple[str, Any], ...] = ()

    def counts(self) -> np.ndarray:
        """(P, H, K) flights per cell and kind (K = len(FAILURE_KINDS), in its order)."""
        kinds = list(FAILURE_KINDS)
        c = np.zeros((*self.grid.valid.shape, len(kinds)), dtype=int)
        for r in self.runs:
            c[r.i, r.j, kinds.index(r.kind)] += 1
        return c

    def totals(self) -> dict[str, int]:
        """Flights of each kind over the whole map."""
        out = dict.fromkeys(FAILURE_KINDS, 0)
        for r in self.runs:
            out[r.kind] += 1
        return out

    @property
    def success_rate(self) -> float:
        """Fraction of flights that exited."""
        return self.totals()["exited"] / len(self.runs) if self.runs else math.nan

    def as_dict(self) -> dict[str, Any]:
        """The JSON content (degrees in *_deg fields)."""
        g = self.grid
        line = g.line
        c = self.counts()
        kinds = list(FAILURE_KINDS)
        cells = []
        for i, s in enumerate(g.offsets):
            x, y = line.point(float(s))
            for j, psi in enumerate(g.headings):
                runs = int(c[i, j].sum())
                cells.append({
                    "i": i, "j": j, "position": round(line.label(float(s)), 4),
                    "x": round(x, 4), "y": round(y, 4),
                    "heading_deg": round(math.degrees(float(psi)), 3),
                    "valid": bool(g.valid[i, j]), "runs": runs,
                    "counts": {k: int(c[i, j, n]) for n, k in enumerate(kinds) if c[i, j, n]},
                    "success_rate": (round(float(c[i, j, 0]) / runs, 4) if runs else None)})
        return {
            "world": self.world,
            "n_requested": self.n_requested,
            "n_runs": len(self.runs),
            "seeds": list(g.seeds),
            "duration": self.duration,
            "params_file": self.params_file,
            "set_params": {name: list(v) if isinstance(v, tuple) else v
                           for name, v in self.set_params},
            "start_line": {"origin": [round(v, 6) for v in line.origin],
                           "direction_deg": round(math.degrees(line.direction), 6),
                           "coordinate": line.coordinate,
                           "walls_at": [round(line.lo, 6), round(line.hi, 6)]},
            "positions": [round(line.label(float(s)), 4) for s in g.offsets],
            "headings_deg": [round(math.degrees(float(h)), 3) for h in g.headings],
            "axis_deg": round(math.degrees(line.axis), 6),
            "setpoint_deg": round(math.degrees(line.axis), 6),
            "kinds": dict(FAILURE_KINDS),
            "totals": self.totals(),
            "success_rate": round(self.success_rate, 4) if self.runs else None,
            "rules": {"corner_tolerance_m": CORNER_TOLERANCE,
                      "recent_saccade_s": RECENT_SACCADE, "stuck_window_s": STUCK_WINDOW,
                      "stuck_path_m": STUCK_PATH},
            "cells": cells,
            "runs": [r.as_dict() for r in self.runs],
        }


def plan_map(world: WorldSpec, *, n: int = 500, n_seeds: int = 3,
             heading_span: float = math.radians(60.0), duration: float = 90.0,
             params_file: str | None = None, set_params: tuple[tuple[str, Any], ...] = ()
             ) -> tuple[RobustnessMap, list[MapJob]]:
    """The empty map of ``world`` (at least ``n`` flights, ``n_seeds`` noise seeds per pose,
    each at most ``duration`` [s]; initial set-point: the corridor axis) and its flights."""
    if not (duration > 0.0 and math.isfinite(duration)):
        raise RobustnessError(f"--duration: {duration!r} must be a positive number of seconds")
    w = world.load()
    grid = build_grid(w, n, n_seeds, heading_span)
    jobs_list = []
    for i, s in enumerate(grid.offsets):
        x, y = grid.line.point(float(s))
        for j, psi in enumerate(grid.headings):
            if not grid.valid[i, j]:
                continue
            for seed in grid.seeds:
                jobs_list.append(MapJob(world, (x, y, float(psi), grid.line.axis), seed,
                                        duration, params_file, set_params, i=i, j=j))
    return RobustnessMap(w.name, grid, duration, [], n, params_file, set_params), jobs_list


def map_chunks(plans: Sequence[tuple[RobustnessMap, list[MapJob]]], workers: int,
               progress: bool = True) -> list[Chunk]:
    """The maps' flights as the batch engine cuts them into fleet chunks (see
    :func:`hovercraft_sim.runs.batch.plan_chunks`)."""
    return plan_chunks([j for _, js in plans for j in js], workers, reduce=map_run,
                       progress=progress)


def fly_maps(plans: Sequence[tuple[RobustnessMap, list[MapJob]]], *, jobs: int | None = None,
             progress: bool = True, desc: str = "robustness", cluster: str | None = None,
             engine: str = "fleet") -> list[RobustnessMap]:
    """Fly several planned maps and fill their runs, with the batch engine
    (:func:`hovercraft_sim.runs.batch.fly_many`): the fleet engine on ``jobs`` local processes
    or on the Dask ``cluster``, or flight by flight with the scalar runner
    (``engine="scalar"``, the reference)."""
    every = [j for _, js in plans for j in js]
    runs = fly_many(every, map_run, workers=jobs, cluster=cluster, engine=engine, desc=desc,
                    progress=progress)
    k = 0
    for m, js in plans:
        m.runs = runs[k:k + len(js)]
        k += len(js)
    return [m for m, _ in plans]


def fly_map(world: WorldSpec, *, n: int = 500, n_seeds: int = 3,
            heading_span: float = math.radians(60.0), duration: float = 90.0,
            params_file: str | None = None, set_params: tuple[tuple[str, Any], ...] = (),
            jobs: int | None = None,
            progress: bool = True, cluster: str | None = None,
            engine: str = "fleet") -> RobustnessMap:
    """Plan and fly one map (see :func:`plan_map` and :func:`fly_maps`)."""
    plan = plan_map(world, n=n, n_seeds=n_seeds, heading_span=heading_span, duration=duration,
                    params_file=params_file, set_params=set_params)
    return fly_maps([plan], jobs=jobs, progress=progress, desc=f"robustness {plan[0].world}",
                    cluster=cluster, engine=engine)[0]


# ---------------------------------------------------------------------------------------------
# Figure and files

KIND_COLOURS = {"exited": "tab:green", "salient_corner": "tab:red", "after_saccade": "tab:orange",
                "no_trigger": "tab:purple", "stuck": "tab:brown", "timed_out": "tab:olive",
                "left_world": "tab:gray"}


def draw_map(m: RobustnessMap, world, png: str | Path) -> Path:
    """Two panels: the success rate over start position x heading (grey: the hull would touch
    a wall; crosses: the paper's start poses), and the world with where each failed flight
    ended, coloured by failure kind."""
    from hovercraft_sim.data.plots import _pyplot, draw_walls, save_figure

    plt = _pyplot()
    g = m.grid
    line = g.line
    c = m.counts()
    runs = c.sum(axis=2)
    rate = np.where(runs > 0, c[..., 0] / np.maximum(runs, 1), np.nan)
    pos = np.array([line.label(float(s)) for s in g.offsets])
    hdg = np.degrees(g.headings)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12.5, 5.4),
                                   gridspec_kw={"width_ratios": [1.15, 1.0]})

    def edges(v: np.ndarray) -> np.ndarray:
        if len(v) == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = 0.5 * (v[1:] + v[:-1])
        return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])

    ax0.set_facecolor("0.8")
    mesh = ax0.pcolormesh(edges(pos), edges(hdg), np.ma.masked_invalid(rate.T), cmap="RdYlGn",
                          vmin=0.0, vmax=1.0, shading="flat")
    fig.colorbar(mesh, ax=ax0, label="success rate (exit reached, no collision)")
    for ss in world.start_sets.values():
        for p in ss.poses:
            s = ((p.x - line.origin[0]) * math.cos(line.direction)
                 + (p.y - line.origin[1]) * math.sin(line.direction))
            ax0.plot(line.label(s), math.degrees(p.psi), "kx", ms=6, mew=1.2)
    coord = {"x": "x0 [m]", "y": "y0 [m]"}.get(line.coordinate, "start abscissa s [m]")
    ax0.set_xlabel(coord + " on the start line")
    ax0.set_ylabel("start heading psi0 [deg]")
    ax0.set_title(f"{m.world}: {m.totals()['exited']}/{len(m.runs)} flights exit "
                  f"({100 * m.success_rate:.0f} %), {len(g.seeds)} seeds per pose\n"
                  "grey: hull would touch a wall; x: the paper's start poses", fontsize=9)
    lines = [np.asarray(w) for w in world.wall_polylines()]
    textured = getattr(world, "textured", None) or [True] * len(lines)
    draw_walls(ax1, [w for w, t in zip(lines, textured, strict=True) if t],
               [np.array([[a, b], [cc, d]]) for a, b, cc, d in world.exits],
               [w for w, t in zip(lines, textured, strict=True) if not t])
    (x0, y0), (x1, y1) = line.point(float(g.offsets[0])), line.point(float(g.offsets[-1]))
    ax1.plot([x0, x1], [y0, y1], "b-", lw=2.5, alpha=0.5, label="start line")
    totals = m.totals()
    for kind, colour in KIND_COLOURS.items():
        if kind == "exited":
            continue
        pts = np.array([r.end[:2] for r in m.runs if r.kind == kind])
        if len(pts):
            ax1.plot(pts[:, 0], pts[:, 1], "o", color=colour, ms=3.5, alpha=0.6,
                     label=f"{kind.replace('_', ' ')} ({totals[kind]})")
    xmin, ymin, xmax, ymax = world.bounds
    ax1.set_xlim(xmin, xmax)
    ax1.set_ylim(ymin, ymax)
    ax1.legend(fontsize=7, loc="best")
    ax1.set_title("where the failed flights ended, by failure kind", fontsize=9)
    return save_figure(fig, png)


def write_map(m: RobustnessMap, world, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``robustness_<world>.png`` and ``robustness_<world>.json`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    png = draw_map(m, world, out / f"robustness_{m.world}.png")
    js = out / f"robustness_{m.world}.json"
    js.write_text(json.dumps(m.as_dict(), indent=1) + "\n", encoding="utf-8")
    return png, js


# ---------------------------------------------------------------------------------------------
# Command line

@lru_cache(maxsize=1)
def make_worlds_module():
    """The world generator :mod:`hovercraft_sim.world.generator` (``build_world``,
    ``centre_line``, ``DEFAULTS``, the world tables), part of the installed package."""
    from hovercraft_sim.world import generator

    return generator
