"""Reproduction of section 4 of Serres & Ruffier (2015), figure by figure, number by number.

``hovercraft reproduce [--out DIR] [--quick]`` flies every experiment of section 4 from the
paper's own start sets (the worlds' start sets, seed = index of the flight in its
experiment) and writes into DIR:

* one PNG per figure panel that has data (Figs. 3a-g, 4a-d, 5a-c, 6a-c, 6e-g, the U-turn);
* ``results.md`` and ``results.json``: every number section 4 reports, ours beside it, the
  difference, the tolerance (and why), and whether we are within it; then how each number
  moves when the surge/sway friction is halved or doubled and when the inferred corridor
  geometry is varied within what the captions allow;
* a robustness map per shipped world (:mod:`hovercraft_sim.runs.robustness`).

``hovercraft robustness --world NAME [--n N]`` flies one map.  ``docs/reproduction.md``
explains the figures, the tolerances, the sensitivity method and the differences.

Exit status: 0 when every number with a tolerance is within it, 1 when one is not (the
report is written either way), 2 on bad input.  Units are SI inside; degrees only in the
table, the figures and the flags.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hovercraft_sim.runs.batch import WorldSpec, load_job_params
from hovercraft_sim.runs.reproduce.claims import (  # noqa: F401  (the package's public names)
    CLAIM,
    CLAIMS,
    Claim,
    Measured,
    measure,
    row_dict,
    typical_run,
)
from hovercraft_sim.runs.reproduce.experiments import (  # noqa: F401
    DEG,
    EXP,
    EXPERIMENTS,
    QUICK_MAP_N,
    VARIANTS,
    Experiment,
    ExperimentJob,
    Flight,
    Variant,
    flight_metrics,
    flight_of,
    fly_job,
    fly_job_chunk,
    fly_jobs,
    group,
    make_jobs,
    quick_variants,
    single_index,
)
from hovercraft_sim.runs.reproduce.figures import amplitude_classes, draw_figures  # noqa: F401
from hovercraft_sim.runs.reproduce.report import git_commit, write_report
from hovercraft_sim.runs.robustness import (
    default_duration,
    fly_maps,
    plan_map,
    write_map,
)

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
                    cluster: str | None = None,
                    set_params: tuple[tuple[str, Any], ...] = ()) -> Reproduction:
    """Fly the nominal experiments (with series, for the figures) and, if ``sensitivity``,
    every variant; compute the table.  ``set_params``: (``node.name``, value) overrides
    over ``params_file`` (``--set``).  Wall times [s] of the phases go into ``timing``."""
    say = log or (lambda _m: None)
    timing = {} if timing is None else timing
    t0 = time.perf_counter()
    jobs_nominal = make_jobs(experiments, quick, None, params_file, keep_series=True,
                             set_params=set_params)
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
            vjobs += [(v.key, j) for j in make_jobs(exps, quick, v, params_file, False,
                                                    set_params)]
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
                "description": v.description, "scale": dict(v.scale), "world": v.world,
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
              cluster: str | None = None,
              set_params: tuple[tuple[str, Any], ...] = ()) -> dict[str, Any]:
    """Fly everything, draw every figure, write the report; returns the report (JSON dict).
    ``set_params``: (``node.name``, value) overrides over ``params_file`` (``--set``), for
    every flight that flies the run's parameters."""
    import datetime
    import os

    from hovercraft_sim.world.loading import load_world, shipped_worlds

    say = log or (lambda _m: None)
    t0 = time.perf_counter()
    timing: dict[str, float] = {}
    out.mkdir(parents=True, exist_ok=True)
    rep = run_experiments(quick=quick, params_file=params_file, jobs=jobs, progress=progress,
                          sensitivity=sensitivity, log=say, timing=timing, cluster=cluster,
                          set_params=set_params)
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
                          duration=default_duration(name), params_file=params_file,
                          set_params=set_params)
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
    sim, _ = load_job_params(params_file, set_params)
    judged = [r for r in rep.rows if r["within"] is not None]
    report = {
        "paper": "Serres J R, Ruffier F (2015) J. Bionic Eng. 12(1):47-60, section 4",
        "quick": quick, "commit": git_commit(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "params_file": params_file, "set": {k: v for k, v in set_params},
        "zeta": sim.hovercraft.zeta,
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
