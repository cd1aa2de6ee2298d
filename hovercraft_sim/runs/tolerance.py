"""How much of the real world the autopilot tolerates: success rate against a disturbance's
magnitude.

``hovercraft tolerance`` flies one set of flights at each of a range of magnitudes of one
parameter (a named disturbance of the simulator, ``simulator.disturbances.<name>``, or any
parameter ``NODE.NAME``), under each parameter set to compare, and reduces them to a curve:
the exit rate at each magnitude with its 95 % Wilson interval
(:func:`hovercraft_sim.runs.generalise.wilson_interval`), and per parameter set the
magnitudes over which it keeps >= 95 % and >= 99 %: for a disturbance that is off at 0, the
largest magnitude up to which it keeps them (:func:`kept_span`).

The flights are those of ``hovercraft generalise`` (a family's test corridors, each with its
:data:`~hovercraft_sim.world.families.START_COUNT` starts and their noise seeds,
:func:`family_jobs`) or of ``hovercraft reproduce`` (the paper's corridors, each
experiment's start set, :func:`paper_jobs`): the same flights at every magnitude, so that
only the magnitude changes along a curve, and at a magnitude that leaves the craft as it is
the flights are generalise's own, bit for bit.  They fly on every core with the batch
engine (:func:`hovercraft_sim.runs.batch.fly_many`, the fleet engine chunk by chunk).

Units: the magnitudes in the parameter's own unit (SI); the command converts degrees.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hovercraft_sim.runs.batch import FlightJob, Flown, fly_many
from hovercraft_sim.runs.generalise import FamilyJob, _corridor_spec, wilson_interval
from hovercraft_sim.sim.classify import FAILURE_KINDS
from hovercraft_sim.world import families as fam

THRESHOLDS = (0.95, 0.99)
"""The success rates whose largest kept magnitude the table gives."""
PAPER_REPEATS_SEED = 1_000
"""Noise seeds of the k-th repeat of a paper experiment's pose: index + k * this."""


@dataclass(frozen=True)
class Sweep:
    """The parameter swept: its dotted name (``simulator.disturbances.wind_force``), the
    name shown, its unit and the magnitudes [in ``unit``], the factor from that unit to
    the one shown (e.g. deg per rad), and its nominal value, the one that leaves the craft
    as it is (0 for a disturbance that is off, 1 for a scale; None: the first magnitude),
    from which the kept range is read (:func:`kept_span`)."""

    parameter: str
    name: str
    unit: str
    magnitudes: tuple[float, ...]
    shown_unit: str = ""
    shown_scale: float = 1.0
    nominal: float | None = None

    def shown(self, magnitude: float) -> float:
        """A magnitude in the unit shown."""
        return magnitude * self.shown_scale

    @property
    def label_unit(self) -> str:
        """The unit shown."""
        return self.shown_unit or self.unit


@dataclass(frozen=True, kw_only=True)
class ToleranceJob(FlightJob):
    """One flight of a curve (picklable)."""

    label: str                  #: the parameter set's label
    magnitude: float            #: [the sweep's unit]
    place: str                  #: corridor or experiment, for the record
    index: int


def family_jobs(family: str, count: int) -> list[FamilyJob]:
    """The flights of ``hovercraft generalise`` on ``count`` test corridors of ``family``
    with the defaults (one :class:`~hovercraft_sim.runs.generalise.FamilyJob` per start)."""
    jobs = []
    for seed in fam.test_seeds(count):
        spec, duration, starts = _corridor_spec(family, seed)
        jobs += [FamilyJob(spec, start, fam.flight_seed(family, seed, i), duration,
                           family=family, corridor=seed, index=i, label="")
                 for i, start in enumerate(starts)]
    return jobs


def paper_jobs(repeats: int) -> list[FlightJob]:
    """The flights of the paper's corridors: each experiment of ``hovercraft reproduce``
    but the steady state's (a straight corridor flown for a fixed time, not to its exit)
    with its world and start set, each pose flown as the reproduction flies it,
    ``repeats`` times with noise seeds ``index + k * PAPER_REPEATS_SEED``."""
    from hovercraft_sim.runs.reproduce.experiments import EXPERIMENTS, make_jobs

    exits = [e for e in EXPERIMENTS if e.key != "steady"]
    base = make_jobs(exits, False, None, None, False)
    return [FlightJob(j.world, j.start, j.seed + k * PAPER_REPEATS_SEED, j.duration)
            for k in range(repeats) for j in base]


def _place(job: FlightJob) -> tuple[str, int]:
    if isinstance(job, FamilyJob):
        return f"{job.family}:{job.corridor}", job.index
    return job.world.label, job.seed


def plan(base: Sequence[FlightJob], sweep: Sweep,
         params: Sequence[tuple[str, str | tuple[str, ...] | None]]) -> list[ToleranceJob]:
    """``base``'s flights at each magnitude of ``sweep`` under each parameter set ((label,
    file(s)) pairs), the magnitude set over the files as ``--set`` sets a value."""
    out = []
    for label, files in params:
        for m in sweep.magnitudes:
            over = ((sweep.parameter, m),)
            for j in base:
                place, index = _place(j)
                out.append(ToleranceJob(j.world, j.start, j.seed, j.duration, files, over,
                                        label=label, magnitude=m, place=place, index=index))
    return out


def outcome(flown: Flown) -> tuple[str, float, str, str, int, str]:
    """What a curve keeps of a flight: (label, magnitude, place, kind, index, outcome)."""
    j = flown.job
    return j.label, j.magnitude, j.place, flown.kind, j.index, flown.result.outcome


@dataclass
class Point:
    """One magnitude of one parameter set's curve."""

    label: str
    magnitude: float
    kinds: dict[str, int] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Flights."""
        return sum(self.kinds.values())

    @property
    def exited(self) -> int:
        """Flights that left through the exit."""
        return self.kinds.get("exited", 0)

    def row(self, sweep: Sweep) -> dict[str, Any]:
        """The point as a table row (the magnitude in the unit shown)."""
        lo, hi = wilson_interval(self.exited, self.n)
        return {"params": self.label, "magnitude": round(sweep.shown(self.magnitude), 9),
                "unit": sweep.label_unit, "flights": self.n, "exited": self.exited,
                "rate": round(self.exited / self.n, 4) if self.n else None,
                "wilson_95": [round(lo, 4), round(hi, 4)],
                "kinds": {k: self.kinds[k] for k in FAILURE_KINDS if self.kinds.get(k)}}


def kept_span(points: Sequence[Point], threshold: float, nominal: float | None = None
              ) -> tuple[float, float] | None:
    """The range of magnitudes (low, high) about ``nominal`` (the magnitude flown nearest
    it; None: the smallest) over which the rate is >= ``threshold`` at every magnitude
    flown (the point estimates): a one-sided disturbance (off at 0) keeps it from 0 up to
    ``high``.  None if the nominal magnitude itself falls short."""
    pts = sorted(points, key=lambda p: p.magnitude)
    if not pts:
        return None
    ok = [p.n > 0 and p.exited / p.n >= threshold for p in pts]
    start = 0 if nominal is None else min(range(len(pts)),
                                          key=lambda i: abs(pts[i].magnitude - nominal))
    if not ok[start]:
        return None
    lo = hi = start
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < len(pts) - 1 and ok[hi + 1]:
        hi += 1
    return pts[lo].magnitude, pts[hi].magnitude


def curves(results: Sequence[tuple], sweep: Sweep,
           labels: Sequence[str]) -> dict[str, list[Point]]:
    """{label: its points in magnitude order} from :func:`outcome`'s records."""
    points = {(lab, m): Point(lab, m) for lab in labels for m in sweep.magnitudes}
    for label, m, _, kind, *_ in results:
        p = points[(label, m)]
        p.kinds[kind] = p.kinds.get(kind, 0) + 1
    return {lab: [points[(lab, m)] for m in sweep.magnitudes] for lab in labels}


def _fmt(span: tuple[float, float] | None, sweep: Sweep) -> str:
    if span is None:
        return "none"
    lo, hi = (sweep.shown(v) for v in span)
    text = f"{hi:g}" if lo == hi else f"{lo:g} to {hi:g}"
    return f"{text} {sweep.label_unit}".strip()


def thresholds(by_label: dict[str, list[Point]], sweep: Sweep) -> list[dict[str, Any]]:
    """Per parameter set the range of magnitudes kept at each of :data:`THRESHOLDS`
    (:func:`kept_span`; in the unit shown, None where the nominal falls short)."""
    rows = []
    for label, points in by_label.items():
        row: dict[str, Any] = {"params": label, "flights_per_magnitude": points[0].n}
        for t in THRESHOLDS:
            v = kept_span(points, t, sweep.nominal)
            row[f"kept_{round(100 * t)}"] = None if v is None else [
                round(sweep.shown(m), 9) for m in v]
        rows.append(row)
    return rows


def markdown(by_label: dict[str, list[Point]], sweep: Sweep, where: str) -> str:
    """The curves and the thresholds as Markdown tables."""
    unit = f" [{sweep.label_unit}]" if sweep.label_unit else ""
    lines = [f"`{sweep.name}` ({sweep.parameter}) on {where}; rate: flights that exit, with "
             "its 95 % Wilson interval.", "",
             f"| parameters | {sweep.name}{unit} | flights | exit rate | 95 % interval "
             "| failures by kind |", "|---|---|---|---|---|---|"]
    for label, points in by_label.items():
        for p in points:
            r = p.row(sweep)
            lo, hi = r["wilson_95"]
            kinds = ", ".join(f"{k} {v}" for k, v in r["kinds"].items() if k != "exited")
            lines.append(f"| {label} | {r['magnitude']:g} | {r['flights']} | "
                         f"{100 * r['rate']:.1f} % | {100 * lo:.1f}-{100 * hi:.1f} % | "
                         f"{kinds or '-'} |")
    start = "the smallest" if sweep.nominal is None else f"{sweep.shown(sweep.nominal):g}"
    lines += ["", f"Magnitudes over which every magnitude flown, from {start} on, keeps the "
              "rate (point estimates; n flights per magnitude; none: not even there):", "",
              "| parameters | n | >= 95 % | >= 99 % |", "|---|---|---|---|"]
    for label, points in by_label.items():
        kept = [_fmt(kept_span(points, t, sweep.nominal), sweep) for t in THRESHOLDS]
        lines.append(f"| {label} | {points[0].n} | {kept[0]} | {kept[1]} |")
    return "\n".join(lines) + "\n"


def csv_text(by_label: dict[str, list[Point]], sweep: Sweep) -> str:
    """One row per parameter set and magnitude."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    failures = [k for k in FAILURE_KINDS if k != "exited"]
    w.writerow(["params", "parameter", "magnitude", "unit", "flights", "exited", "rate",
                "wilson_low", "wilson_high", *failures])
    for label, points in by_label.items():
        for p in points:
            r = p.row(sweep)
            w.writerow([label, sweep.parameter, r["magnitude"], r["unit"], r["flights"],
                        r["exited"], r["rate"], *r["wilson_95"],
                        *(p.kinds.get(k, 0) for k in failures)])
    return buf.getvalue()


def draw(by_label: dict[str, list[Point]], sweep: Sweep, where: str, png: Path) -> Path:
    """Exit rate against magnitude, one curve per parameter set, 95 % Wilson intervals."""
    import numpy as np

    from hovercraft_sim.data.plots import _pyplot, save_figure

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for label, points in by_label.items():
        xs = np.array([sweep.shown(p.magnitude) for p in points])
        rates = np.array([p.exited / p.n if p.n else np.nan for p in points])
        ci = np.array([wilson_interval(p.exited, p.n) for p in points]).reshape(-1, 2)
        ax.errorbar(xs, 100 * rates, yerr=100 * np.abs(ci.T - rates), marker="o",
                    capsize=3, label=f"{label} (n = {points[0].n})")
    for t in THRESHOLDS:
        ax.axhline(100 * t, color="0.6", lw=0.8, ls="--")
    unit = f" [{sweep.label_unit}]" if sweep.label_unit else ""
    ax.set_xlabel(f"{sweep.name}{unit}")
    ax.set_ylabel("exit rate [%] (95 % Wilson interval)")
    ax.set_title(f"tolerance of {sweep.name}: {where}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, png)


def tolerance(base: Sequence[FlightJob], where: str, sweep: Sweep,
              params: Sequence[tuple[str, str | tuple[str, ...] | None]], *,
              jobs: int | None = None, out: Path | None = None,
              progress: bool = True) -> dict[str, Any]:
    """Fly ``base`` at every magnitude of ``sweep`` under every parameter set ((label,
    file(s)) pairs; ``where`` says which flights they are); write ``tolerance.json``,
    ``tolerance.csv``, ``tolerance.md`` and ``tolerance.png`` into ``out`` (when given) and
    return the report."""
    results = fly_many(plan(base, sweep, params), outcome, workers=jobs,
                       desc=f"{sweep.name} magnitudes", progress=progress)
    labels = [label for label, _ in params]
    by_label = curves(results, sweep, labels)
    report = {
        "parameter": sweep.parameter, "name": sweep.name, "unit": sweep.label_unit,
        "where": where, "flights_per_magnitude": len(base),
        "magnitudes": [sweep.shown(m) for m in sweep.magnitudes],
        "params": [{"label": lab, "files": f} for lab, f in params],
        "curves": [p.row(sweep) for pts in by_label.values() for p in pts],
        "thresholds": thresholds(by_label, sweep),
        "flights": [{"params": r[0], "magnitude": sweep.shown(r[1]), "place": r[2],
                     "kind": r[3], "index": r[4]} for r in results],
        "markdown": markdown(by_label, sweep, where)}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "tolerance.json").write_text(json.dumps(report, indent=1) + "\n",
                                            encoding="utf-8")
        (out / "tolerance.csv").write_text(csv_text(by_label, sweep), encoding="utf-8")
        (out / "tolerance.md").write_text(f"# Tolerance of {sweep.name}\n\n"
                                          + report["markdown"], encoding="utf-8")
        draw(by_label, sweep, where, out / "tolerance.png")
    return report


def evenly(low: float, high: float, steps: int) -> tuple[float, ...]:
    """``steps`` magnitudes evenly from ``low`` to ``high`` (both included; one: ``low``)."""
    if steps == 1:
        return (low,)
    return tuple(low + (high - low) * k / (steps - 1) for k in range(steps))

