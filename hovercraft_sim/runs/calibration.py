"""Calibration of the values the paper leaves open, against the paper's own numbers.

``hovercraft calibrate`` searches the :data:`UNKNOWNS` (each a named parameter of the model,
with the sentence of the paper behind its range, or "assumption") with Optuna's TPE sampler.
Each trial writes a parameter file, flies section 4's experiments exactly as
``hovercraft reproduce`` does (same worlds, starts, seeds, claims and tolerances) plus the
paper's start sets again under other noise seeds, and scores

    score = FAIL_WEIGHT x (flights that do not exit) + sum over the judged claims of
            min(3, |ours - paper| / tolerance)        (0 or 1 for yes/no claims, 3 if missing)

so that every exit counts more than any number, and the numbers pull the search towards the
paper's timeline and speeds.  The corridors the paper did not fly
(``hovercraft_sim.world.generator.NEW_WORLDS``) are never flown during the search: the best
trial and the starting point are flown there afterwards, so that the report says how the
result generalises.  Optuna is an optional dependency
(``pip install saccadic_hovercraft[calibrate]``).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hovercraft_sim.errors import CalibrationError

FAIL_WEIGHT = 20.0
"""Score of one flight that does not exit (more than all claims together can add)."""
CLAIM_CAP = 3.0
"""Largest contribution of one claim (in tolerances)."""


@dataclass(frozen=True)
class Unknown:
    """One value the paper does not give, searched within [low, high]."""

    node: str        #: section of the parameter file (node name)
    name: str        #: dotted parameter name in that section
    low: float
    high: float
    log: bool        #: search on a log scale
    basis: str       #: the sentence behind the range, or "assumption"

    @property
    def key(self) -> str:
        """``node.name``, the name of the search dimension."""
        return f"{self.node}.{self.name}"


UNKNOWNS: tuple[Unknown, ...] = (
    Unknown("simulator", "hovercraft.zeta", 0.1, 1.5, True,
            "2.2: zeta 'depend[s] on the lift fan control signal'; value cited from Roubieu "
            "et al. 2014, not printed (Table I's G_Vf = 2 K_T U_batt / (1 + m/zeta s) prints "
            "the static gain as if zeta = 1 kg/s; C_Vf's tau_2 = 7 s would cancel m / zeta "
            "at 0.12 kg/s)"),
    Unknown("simulator", "hovercraft.zeta_lift_exponent", 0.0, 4.0, False,
            "assumption: the law zeta ~ (mu / mu_42)^p of the lift fan (2.2 says only that "
            "the friction depends on it)"),
    Unknown("heading_lock", "k_psi", 0.3, 2.0, True,
            "Table I prints K_psi = 4, but 4.1's timeline (alignment within 2.2 s, 29 deg "
            "reached 2.6 s after the trigger) and 3.2.2's Tr = 2.2 s need a loop of ~1 s"),
    Unknown("intersaccadic", "forward_scale", 0.25, 1.0, False,
            "Table I's units for C_Vf are not given (K_2 = 0.14); 1: K_2 in 1/rad as printed"),
)


def unknowns_named(keys: Sequence[str] | None,
                   ranges: Sequence[str] = ()) -> tuple[Unknown, ...]:
    """The unknowns named by ``keys`` (all if None), with the ranges ``NODE.PARAM=LO:HI`` of
    ``ranges`` (to search again around a first result); CalibrationError on a bad name or
    range."""
    from dataclasses import replace

    by_key = {u.key: u for u in UNKNOWNS}
    bad = [k for k in keys or () if k not in by_key]
    if bad:
        raise CalibrationError(f"--unknowns: {bad[0]!r} is not one of {', '.join(by_key)}")
    chosen = {k: by_key[k] for k in (keys or by_key)}
    for text in ranges:
        key, _, span = text.partition("=")
        lo_text, _, hi_text = span.partition(":")
        if key not in chosen:
            raise CalibrationError(f"--range: {key!r} is not one of the searched unknowns "
                                   f"{', '.join(chosen)}")
        try:
            lo, hi = float(lo_text), float(hi_text)
        except ValueError as e:
            raise CalibrationError(f"--range: {text!r} is not NODE.PARAM=LO:HI") from e
        u = chosen[key]
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) or (u.log and lo <= 0):
            raise CalibrationError(f"--range: {text!r}: need finite LO < HI"
                                   f"{' and LO > 0 (log scale)' if u.log else ''}")
        chosen[key] = replace(u, low=lo, high=hi)
    return tuple(chosen.values())


# ---------------------------------------------------------------------------------------------
# Parameter files


def read_base(path: str | Path | None) -> dict[str, dict[str, Any]]:
    """The node sections of a base parameter file ({} for the defaults), checked by loading."""
    if path is None:
        return {}
    from hovercraft_sim.data.config import read_params

    sections = read_params(path)[0]  # refuses a bad file with the file, node and key named
    return {n: dict(v) for n, v in sections.items() if n != "**"}


def write_params(path: Path, base: dict[str, dict[str, Any]],
                 values: dict[str, float]) -> Path:
    """A parameter file: ``base``'s node sections with ``values`` ({'node.name': value})
    written over them.  Only what differs from the defaults needs to be there."""
    sections = {n: dict(v) for n, v in base.items()}
    for key, value in values.items():
        node, _, name = key.partition(".")
        sections.setdefault(node, {})[name] = float(value)
    doc = {f"/**/{node}": {"ros__parameters": params} for node, params in sections.items()}
    path.write_text("# Calibrated values (hovercraft calibrate); every other parameter keeps "
                    "its default.\n" + yaml.safe_dump(doc, sort_keys=True))
    return path


# ---------------------------------------------------------------------------------------------
# Scoring


def claim_distance(row: dict[str, Any]) -> float | None:
    """How far one row of the reproduction table is from the paper, in tolerances (None for
    rows that are only reported)."""
    rule = row["rule"]
    if rule == "info":
        return None
    if row["within"] is None or row["ours"] is None or not row["valid"]:
        return CLAIM_CAP
    if rule in ("abs", "rel"):
        tol = row["tolerance"] if rule == "abs" else row["tolerance"] * abs(row["paper"])
        if tol <= 0.0 or not math.isfinite(row["ours"]):
            return CLAIM_CAP
        return min(CLAIM_CAP, abs(row["ours"] - row["paper"]) / tol)
    return 0.0 if row["within"] else 1.0


@dataclass
class Evaluation:
    """What one set of values gives on the paper's experiments."""

    values: dict[str, float]
    score: float
    n_flights: int
    n_failed: int                       #: flights that did not exit
    n_within: int                       #: judged claims within tolerance
    n_judged: int
    failed: dict[str, int] = field(default_factory=dict)    #: per experiment
    claims: dict[str, float | None] = field(default_factory=dict)   #: ours, per claim key
    within: dict[str, bool | None] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON summary."""
        return {"values": self.values, "score": round(self.score, 4),
                "n_flights": self.n_flights, "n_failed": self.n_failed,
                "failed": self.failed, "n_within": self.n_within, "n_judged": self.n_judged,
                "claims": self.claims, "within": self.within}


def extra_seed_jobs(params_file: str, seeds: Sequence[int]) -> list:
    """The paper's start sets once per seed of ``seeds`` (each pose its own seed, so that no
    two flights share their noise with the reproduction's nominal flights)."""
    from hovercraft_sim.runs.reproduce import EXPERIMENTS, ExperimentJob

    jobs = []
    for s in seeds:
        for exp in EXPERIMENTS:
            if exp.key == "steady":
                continue
            spec = exp.spec()
            poses = spec.load().start_sets[exp.start_set].poses
            for i, p in enumerate(poses):
                jobs.append(ExperimentJob(spec, (p.x, p.y, p.psi, p.psi_set),
                                          10_000 * (s + 1) + i, exp.time_limit(), params_file,
                                          experiment=exp.key, index=i))
    return jobs


def evaluate(values: dict[str, float], workdir: Path, *, base: dict[str, dict[str, Any]],
             seeds: Sequence[int] = (1, 2), quick: bool = False, jobs: int | None = None,
             progress: bool = False, tag: str = "trial") -> Evaluation:
    """Fly section 4 with ``values`` (the reproduction's flights, then ``seeds`` more noise
    seeds of every paper start) and score it."""
    from hovercraft_sim.runs.reproduce import fly_jobs, run_experiments

    params = write_params(workdir / f"{tag}.yaml", base, values)
    rep = run_experiments(quick=quick, params_file=str(params), jobs=jobs, progress=progress,
                          sensitivity=False)
    flights = [f for fl in rep.groups.values() for f in fl if f.experiment != "steady"]
    extra = fly_jobs(extra_seed_jobs(str(params), seeds), jobs=jobs, desc="extra seeds",
                     progress=progress) if seeds else []
    failed: dict[str, int] = {}
    for f in [*flights, *extra]:
        if f.outcome != "exited":
            failed[f.experiment] = failed.get(f.experiment, 0) + 1
    n_failed = sum(failed.values())
    score = FAIL_WEIGHT * n_failed
    claims: dict[str, float | None] = {}
    within: dict[str, bool | None] = {}
    n_within = n_judged = 0
    for row in rep.rows:
        claims[row["key"]] = row["ours"]
        within[row["key"]] = row["within"]
        d = claim_distance(row)
        if d is None:
            continue
        score += d
        n_judged += 1
        n_within += bool(row["within"]) and row["valid"]
    return Evaluation(dict(values), score, len(flights) + len(extra), n_failed, n_within,
                      n_judged, failed, claims, within)


def held_out_exits(values: dict[str, float], workdir: Path, *,
                   base: dict[str, dict[str, Any]], worlds: Sequence[str],
                   seeds: Sequence[int] = (0, 1, 2), jobs: int | None = None,
                   progress: bool = False, tag: str = "held_out") -> dict[str, dict[str, int]]:
    """{world: {outcome: count}} of every start of every start set of ``worlds`` (corridors
    kept out of the search), once per seed."""
    from hovercraft_sim.runs.batch import WorldSpec
    from hovercraft_sim.runs.reproduce import ExperimentJob, fly_jobs
    from hovercraft_sim.runs.robustness import default_duration

    params = str(write_params(workdir / f"{tag}.yaml", base, values))
    jobs_: list = []
    for w in worlds:
        spec = WorldSpec(source=w)
        for ss in spec.load().start_sets.values():
            for i, p in enumerate(ss.poses):
                for s in seeds:
                    jobs_.append(ExperimentJob(spec, (p.x, p.y, p.psi, p.psi_set), s,
                                               default_duration(w), params, experiment=w,
                                               index=i))
    out: dict[str, dict[str, int]] = {w: {} for w in worlds}
    for f in fly_jobs(jobs_, jobs=jobs, desc="held out", progress=progress):
        out[f.experiment][f.outcome] = out[f.experiment].get(f.outcome, 0) + 1
    return out


# ---------------------------------------------------------------------------------------------
# The search


def defaults_of(unknowns: Sequence[Unknown], base: dict[str, dict[str, Any]]) -> dict[str, float]:
    """The values the model has now (base file, else the dataclass defaults)."""
    from hovercraft_autopilot.params import flatten
    from hovercraft_sim.data.config import NODE_CLASSES

    out: dict[str, float] = {}
    for u in unknowns:
        if u.name in base.get(u.node, {}):
            out[u.key] = float(base[u.node][u.name])
            continue
        table = {n: d for n, d, _ in flatten(NODE_CLASSES[u.node])}
        out[u.key] = float(table[u.name])
    return out


def calibrate(out: Path, *, trials: int, seed: int = 0, unknowns: Sequence[Unknown] = UNKNOWNS,
              base_file: str | None = None, seeds: Sequence[int] = (1, 2),
              held_out: Sequence[str] | None = None,
              held_out_seeds: Sequence[int] = (0, 1, 2), quick: bool = False,
              jobs: int | None = None, progress: bool = True,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """Search ``unknowns`` for ``trials`` trials (the current values first), write
    ``calibration.json``, ``calibration.md`` and ``calibrated.yaml`` into ``out``; return the
    report."""
    try:
        import optuna
    except ModuleNotFoundError as e:
        raise CalibrationError("optuna is not installed: pip install "
                               "'saccadic_hovercraft[calibrate]'") from e
    from hovercraft_sim.runs.robustness import make_worlds_module

    if trials < 1:
        raise CalibrationError(f"--trials: must be at least 1, got {trials}")
    out.mkdir(parents=True, exist_ok=True)
    work = out / "trials"
    work.mkdir(exist_ok=True)
    base = read_base(base_file)
    held = list(make_worlds_module().GENERALITY_WORLDS if held_out is None else held_out)
    start = defaults_of(unknowns, base)
    evaluations: list[Evaluation] = []
    t0 = time.perf_counter()

    def objective(trial) -> float:
        values = {u.key: trial.suggest_float(u.key, u.low, u.high, log=u.log) for u in unknowns}
        ev = evaluate(values, work, base=base, seeds=seeds, quick=quick, jobs=jobs,
                      tag=f"trial_{trial.number:03d}")
        evaluations.append(ev)
        trial.set_user_attr("n_failed", ev.n_failed)
        trial.set_user_attr("n_within", ev.n_within)
        log(f"trial {trial.number}: score {ev.score:.2f}, {ev.n_failed} of {ev.n_flights} "
            f"flights fail, {ev.n_within}/{ev.n_judged} claims within  "
            + "  ".join(f"{k.split('.')[-1]}={v:.4g}" for k, v in values.items()))
        return ev.score

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=seed, multivariate=True))
    study.enqueue_trial({k: min(max(v, u.low), u.high)
                         for (k, v), u in zip(start.items(), unknowns, strict=True)})
    study.optimize(objective, n_trials=trials, show_progress_bar=False)
    best_ev = evaluations[study.best_trial.number]
    first_ev = evaluations[0]
    log(f"best: trial {study.best_trial.number}, score {best_ev.score:.2f}; flying the "
        f"held-out corridors ({', '.join(held)})")
    generalisation = {
        "start": held_out_exits(first_ev.values, work, base=base, worlds=held,
                                seeds=held_out_seeds, jobs=jobs, tag="held_out_start"),
        "best": held_out_exits(best_ev.values, work, base=base, worlds=held,
                               seeds=held_out_seeds, jobs=jobs, tag="held_out_best"),
    }
    write_params(out / "calibrated.yaml", base, best_ev.values)
    report = {
        "unknowns": [{"key": u.key, "low": u.low, "high": u.high, "log": u.log,
                      "basis": u.basis} for u in unknowns],
        "trials": [ev.as_dict() for ev in evaluations],
        "start": first_ev.as_dict(), "best": best_ev.as_dict(),
        "best_trial": study.best_trial.number, "seed": seed, "extra_seeds": list(seeds),
        "quick": quick, "held_out_worlds": held, "held_out_seeds": list(held_out_seeds),
        "generalisation": generalisation,
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
    (out / "calibration.json").write_text(json.dumps(report, indent=1, sort_keys=True))
    (out / "calibration.md").write_text(markdown(report))
    return report


def _share(counts: dict[str, int]) -> str:
    n = sum(counts.values())
    return f"{counts.get('exited', 0)}/{n}"


def markdown(report: dict[str, Any]) -> str:
    """The calibration report as a Markdown page."""
    lines = ["# Calibration", "",
             f"{len(report['trials'])} trials (TPE, seed {report['seed']}); extra noise seeds "
             f"{report['extra_seeds']}; score = {FAIL_WEIGHT:g} x failed flights + claims' "
             "distances in tolerances.", "",
             "| unknown | range | start | best | basis |", "|---|---|---|---|---|"]
    for u in report["unknowns"]:
        lines.append(f"| `{u['key']}` | {u['low']:g}-{u['high']:g}{' (log)' if u['log'] else ''}"
                     f" | {report['start']['values'][u['key']]:.4g}"
                     f" | {report['best']['values'][u['key']]:.4g} | {u['basis']} |")
    lines += ["", "| | score | failed flights | claims within |", "|---|---|---|---|"]
    for name in ("start", "best"):
        ev = report[name]
        lines.append(f"| {name} | {ev['score']:.2f} | {ev['n_failed']}/{ev['n_flights']} | "
                     f"{ev['n_within']}/{ev['n_judged']} |")
    seeds = ", ".join(str(s) for s in report["held_out_seeds"])
    lines += ["", f"Held out of the search (every start, seeds {seeds}): flights that exit.", "",
              "| world | start | best |", "|---|---|---|"]
    gen = report["generalisation"]
    for w in report["held_out_worlds"]:
        lines.append(f"| {w} | {_share(gen['start'][w])} | {_share(gen['best'][w])} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# Command line
