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
result generalises.  With ``families`` the search also flies ``train_count`` corridors of each
named family (:mod:`hovercraft_sim.world.families`) drawn from the training range in every
trial, each failed flight scored as a paper flight's, and chooses its best among the
``val_top`` best trials by their failures on ``val_count`` corridors of the validation
range; the test range stays for ``hovercraft generalise``.  Optuna is an optional dependency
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


#: more readings the search can take by name (``--unknowns``), outside the default set: the
#: forward loop's trade-off (docs/model.md, "The forward loop's trade-off") searches them too
MORE_UNKNOWNS: tuple[Unknown, ...] = (
    Unknown("simulator", "hovercraft.coriolis_factor", 1.0, 2.0, False,
            "Eqs. 1a-1b print the Coriolis terms with a factor 2; a rigid body's is 1 "
            "(docs/model.md)"),
    Unknown("intersaccadic", "u_f_max", 0.1, 1.0, True,
            "assumption: the thrusters' range in flight is not given; Table II's forward-signal "
            "column spans only -6 % to >= 0, which fits cruise commands of a few percent"),
)


def unknowns_named(keys: Sequence[str] | None,
                   ranges: Sequence[str] = ()) -> tuple[Unknown, ...]:
    """The unknowns named by ``keys`` (all if None), with the ranges ``NODE.PARAM=LO:HI`` of
    ``ranges`` (to search again around a first result); CalibrationError on a bad name or
    range."""
    from dataclasses import replace

    by_key = {u.key: u for u in (*UNKNOWNS, *MORE_UNKNOWNS)}
    bad = [k for k in keys or () if k not in by_key]
    if bad:
        raise CalibrationError(f"--unknowns: {bad[0]!r} is not one of {', '.join(by_key)}")
    chosen = {k: by_key[k] for k in (keys or [u.key for u in UNKNOWNS])}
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


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point dominates (both coordinates minimised; a point
    equal to an earlier one is not repeated), in order of the first coordinate."""
    front = []
    for i, (a, b) in enumerate(points):
        dominated = any((c <= a and d <= b and (c < a or d < b)) or ((c, d) == (a, b) and j < i)
                        for j, (c, d) in enumerate(points) if j != i)
        if not dominated:
            front.append(i)
    return sorted(front, key=lambda i: points[i])


@dataclass
class Evaluation:
    """What one set of values gives on the paper's experiments."""

    values: dict[str, float]
    score: float
    n_flights: int
    n_failed: int                       #: flights that did not exit
    n_within: int                       #: judged claims within tolerance
    n_judged: int
    distance: float = 0.0               #: [tolerances] sum of the judged claims' distances
    failed: dict[str, int] = field(default_factory=dict)    #: per experiment
    claims: dict[str, float | None] = field(default_factory=dict)   #: ours, per claim key
    within: dict[str, bool | None] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON summary."""
        return {"values": self.values, "score": round(self.score, 4),
                "n_flights": self.n_flights, "n_failed": self.n_failed,
                "distance": round(self.distance, 4),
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


def family_evaluation(params_file: str | None, families: Sequence[str], split: str,
                      count: int, jobs: int | None = None) -> dict[str, dict[str, int]]:
    """{family: {kind: flights}} of ``count`` corridors of each of ``families`` from the
    ``split`` range (train or validation; the test range is refused:
    :func:`hovercraft_sim.world.families.search_seeds`)."""
    from hovercraft_sim.runs.generalise import fly_split

    return fly_split(params_file, families, split, count, jobs=jobs)


def _family_failures(counts: dict[str, dict[str, int]]) -> dict[str, int]:
    return {f"family:{f}": sum(v for k, v in c.items() if k != "exited")
            for f, c in counts.items()}


def evaluate(values: dict[str, float], workdir: Path, *, base: dict[str, dict[str, Any]],
             seeds: Sequence[int] = (1, 2), quick: bool = False, jobs: int | None = None,
             progress: bool = False, tag: str = "trial", families: Sequence[str] = (),
             train_count: int = 0) -> Evaluation:
    """Fly section 4 with ``values`` (the reproduction's flights, then ``seeds`` more noise
    seeds of every paper start, then ``train_count`` training corridors of each of
    ``families``) and score it."""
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
    n_family = 0
    if families and train_count > 0:
        counts = family_evaluation(str(params), families, "train", train_count, jobs)
        failed.update({k: v for k, v in _family_failures(counts).items() if v})
        n_family = sum(sum(c.values()) for c in counts.values())
    n_failed = sum(failed.values())
    distance = 0.0
    claims: dict[str, float | None] = {}
    within: dict[str, bool | None] = {}
    n_within = n_judged = 0
    for row in rep.rows:
        claims[row["key"]] = row["ours"]
        within[row["key"]] = row["within"]
        d = claim_distance(row)
        if d is None:
            continue
        distance += d
        n_judged += 1
        n_within += bool(row["within"]) and row["valid"]
    return Evaluation(dict(values), FAIL_WEIGHT * n_failed + distance,
                      len(flights) + len(extra) + n_family, n_failed, n_within, n_judged,
                      distance, failed, claims, within)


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


def map_rates(values: dict[str, float], workdir: Path, *, base: dict[str, dict[str, Any]],
              worlds: Sequence[str], n: int = 200, jobs: int | None = None,
              tag: str = "map") -> dict[str, float]:
    """{world: share of exits} of a robustness map of each of ``worlds`` (at least ``n``
    flights, +-30 deg headings, one noise seed), as ``hovercraft robustness`` flies it."""
    from hovercraft_sim.runs.batch import WorldSpec
    from hovercraft_sim.runs.robustness import default_duration, fly_map

    params = str(write_params(workdir / f"{tag}.yaml", base, values))
    return {w: round(fly_map(WorldSpec(source=w), n=n, n_seeds=1, duration=default_duration(w),
                             params_file=params, jobs=jobs, progress=False).success_rate, 4)
            for w in worlds}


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
              jobs: int | None = None, progress: bool = True, pareto: bool = False,
              front_maps: Sequence[str] = (), front_map_n: int = 200,
              families: Sequence[str] = (), train_count: int = 0, val_count: int = 0,
              val_top: int = 5, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Search ``unknowns`` for ``trials`` trials (the current values first), write
    ``calibration.json``, ``calibration.md`` and ``calibrated.yaml`` into ``out``; return the
    report.

    ``pareto``: search the two objectives apart (failed flights, claims' distance), with
    Optuna's multi-objective TPE, instead of their weighted sum; the report gives the front
    (``front``, trial numbers), draws ``pareto.png``, and "best" is the front's member with
    the fewest failed flights (then the least distance): exits first, as the score weighs
    them.  The front's member nearest the paper's numbers (``closest``) is flown on the
    held-out corridors too.  ``front_maps``: worlds whose robustness map (``front_map_n``
    flights) is flown for the start and every member of the front, after the search.

    ``families``: every trial also flies ``train_count`` corridors of each family from the
    training range (scored as failed flights); after the search the ``val_top`` best trials
    (the front's members with ``pareto``) fly ``val_count`` corridors of each from the
    validation range, and "best" is the one with the fewest failures there (then the
    training score): ``validation`` in the report."""
    try:
        import optuna
    except ModuleNotFoundError as e:
        raise CalibrationError("optuna is not installed: pip install "
                               "'saccadic_hovercraft[calibrate]'") from e
    from hovercraft_sim.runs.robustness import make_worlds_module

    if trials < 1:
        raise CalibrationError(f"--trials: must be at least 1, got {trials}")
    if families:
        from hovercraft_sim.world.families import search_seeds

        if train_count < 1 or val_count < 1:
            raise CalibrationError(f"--families: needs --train-count and --val-count of at "
                                   f"least 1, got {train_count} and {val_count}")
        if val_top < 1:
            raise CalibrationError(f"--val-top: must be at least 1, got {val_top}")
        search_seeds("train", train_count)          # refuses a range past the split's
        search_seeds("validation", val_count)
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
                      tag=f"trial_{trial.number:03d}", families=families,
                      train_count=train_count)
        evaluations.append(ev)
        trial.set_user_attr("n_failed", ev.n_failed)
        trial.set_user_attr("n_within", ev.n_within)
        log(f"trial {trial.number}: score {ev.score:.2f}, {ev.n_failed} of {ev.n_flights} "
            f"flights fail, {ev.n_within}/{ev.n_judged} claims within  "
            + "  ".join(f"{k.split('.')[-1]}={v:.4g}" for k, v in values.items()))
        return (float(ev.n_failed), ev.distance) if pareto else ev.score

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True)
    study = optuna.create_study(directions=["minimize", "minimize"], sampler=sampler) \
        if pareto else optuna.create_study(direction="minimize", sampler=sampler)
    study.enqueue_trial({k: min(max(v, u.low), u.high)
                         for (k, v), u in zip(start.items(), unknowns, strict=True)})
    study.optimize(objective, n_trials=trials, show_progress_bar=False)
    front: list[int] = []
    if pareto:
        front = pareto_front([(ev.n_failed, ev.distance) for ev in evaluations])
        best_number = min(front, key=lambda i: (evaluations[i].n_failed,
                                                evaluations[i].distance))
        closest_number = min(front, key=lambda i: (evaluations[i].distance,
                                                   evaluations[i].n_failed))
    else:
        best_number = closest_number = study.best_trial.number
    validation: dict[str, dict[str, dict[str, int]]] = {}
    if families:
        pool = front if pareto else sorted(range(len(evaluations)),
                                           key=lambda i: evaluations[i].score)[:val_top]
        for i in pool:
            params = str(write_params(work / f"validation_{i:03d}.yaml", base,
                                      evaluations[i].values))
            validation[str(i)] = family_evaluation(params, families, "validation", val_count,
                                                   jobs)
            log(f"trial {i} on {val_count} validation corridors of each family: "
                f"{sum(_family_failures(validation[str(i)]).values())} failed flights")
        best_number = min(pool, key=lambda i: (
            sum(_family_failures(validation[str(i)]).values()), evaluations[i].n_failed,
            evaluations[i].score))
    best_ev = evaluations[best_number]
    first_ev = evaluations[0]
    log(f"best: trial {best_number}, score {best_ev.score:.2f}; flying the "
        f"held-out corridors ({', '.join(held)})")
    generalisation = {
        "start": held_out_exits(first_ev.values, work, base=base, worlds=held,
                                seeds=held_out_seeds, jobs=jobs, tag="held_out_start"),
        "best": held_out_exits(best_ev.values, work, base=base, worlds=held,
                               seeds=held_out_seeds, jobs=jobs, tag="held_out_best"),
    }
    if closest_number != best_number:
        generalisation["closest"] = held_out_exits(
            evaluations[closest_number].values, work, base=base, worlds=held,
            seeds=held_out_seeds, jobs=jobs, tag="held_out_closest")
    maps: dict[str, dict[str, float]] = {}
    for i in dict.fromkeys([0, *front] if pareto else [0, best_number]) if front_maps else ():
        log(f"maps of trial {i}: {', '.join(front_maps)}")
        maps[str(i)] = map_rates(evaluations[i].values, work, base=base, worlds=front_maps,
                                 n=front_map_n, jobs=jobs, tag=f"map_{i:03d}")
    write_params(out / "calibrated.yaml", base, best_ev.values)
    if pareto:
        draw_front(out / "pareto.png", evaluations, front, best_number, closest_number)
    report = {
        "unknowns": [{"key": u.key, "low": u.low, "high": u.high, "log": u.log,
                      "basis": u.basis} for u in unknowns],
        "trials": [ev.as_dict() for ev in evaluations],
        "start": first_ev.as_dict(), "best": best_ev.as_dict(),
        "best_trial": best_number, "seed": seed, "extra_seeds": list(seeds),
        "pareto": pareto, "front": front, "closest_trial": closest_number,
        "maps": maps, "map_worlds": list(front_maps), "map_n": front_map_n,
        "quick": quick, "held_out_worlds": held, "held_out_seeds": list(held_out_seeds),
        "families": list(families), "train_count": train_count, "val_count": val_count,
        "validation": validation,
        "generalisation": generalisation,
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
    (out / "calibration.json").write_text(json.dumps(report, indent=1, sort_keys=True))
    (out / "calibration.md").write_text(markdown(report))
    return report


def draw_front(path: Path, evaluations: Sequence[Evaluation], front: Sequence[int],
               best: int, closest: int) -> Path:
    """``pareto.png``: every trial's failed flights against its claims' distance, the front
    joined, the start, the chosen best and the closest member marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    ax.scatter([e.n_failed for e in evaluations], [e.distance for e in evaluations], s=12,
               color="0.6", label=f"trials ({len(evaluations)})")
    ax.plot([evaluations[i].n_failed for i in front], [evaluations[i].distance for i in front],
            "o-", color="C0", ms=5, label=f"front ({len(front)})")
    for i, mark, name in ((0, "s", "start (trial 0)"), (best, "*", f"best (trial {best})"),
                          (closest, "D", f"closest (trial {closest})")):
        ax.plot(evaluations[i].n_failed, evaluations[i].distance, mark, ms=10, mfc="none",
                color="C3" if i == best else "k", label=name)
    n = evaluations[0].n_flights
    ax.set_xlabel(f"flights that do not exit (of {n})")
    ax.set_ylabel("judged claims' distance from the paper [tolerances]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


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
    lines += ["", "| | score | failed flights | claims within | distance |",
              "|---|---|---|---|---|"]
    for name in ("start", "best"):
        ev = report[name]
        lines.append(f"| {name} | {ev['score']:.2f} | {ev['n_failed']}/{ev['n_flights']} | "
                     f"{ev['n_within']}/{ev['n_judged']} | {ev.get('distance', 0.0):.2f} |")
    maps, map_worlds = report.get("maps", {}), report.get("map_worlds", [])

    def rates(i: int) -> str:
        got = maps.get(str(i), {})
        return "".join(f" {100 * got[w]:.1f} % |" if w in got else " |" for w in map_worlds)

    if report.get("pareto"):
        keys = [u["key"] for u in report["unknowns"]]
        lines += ["", "The front (no trial has fewer failed flights and a smaller distance; "
                  "best: the fewest failed flights, then the least distance; `pareto.png`"
                  + (f"; maps of {report['map_n']} flights, +-30 deg" if map_worlds else "")
                  + "):", "", "| trial | failed | claims within | distance | "
                  + " | ".join(f"`{k.split('.')[-1]}`" for k in keys) + " |"
                  + "".join(f" map {w} |" for w in map_worlds),
                  "|" + "---|" * (4 + len(keys) + len(map_worlds))]
        for i in dict.fromkeys([0, *report["front"]]):
            ev = report["trials"][i]
            name = f"{i} (start)" if i == 0 else str(i)
            lines.append(f"| {name} | {ev['n_failed']} | {ev['n_within']}/{ev['n_judged']} | "
                         f"{ev['distance']:.2f} | "
                         + " | ".join(f"{ev['values'][k]:.4g}" for k in keys) + " |"
                         + rates(i))
    if report.get("validation"):
        fams = report["families"]
        lines += ["", f"Family corridors: {report['train_count']} of each family from the "
                  f"training range in every trial, {report['val_count']} from the validation "
                  "range for the candidates below; best: the fewest failed flights on "
                  "validation.  Exits on validation:", "",
                  "| trial | " + " | ".join(fams) + " |", "|---|" + "---|" * len(fams)]
        for i, counts in report["validation"].items():
            mark = " (best)" if int(i) == report["best_trial"] else ""
            lines.append(f"| {i}{mark} | " + " | ".join(_share(counts[f]) for f in fams)
                         + " |")
    seeds = ", ".join(str(s) for s in report["held_out_seeds"])
    gen = report["generalisation"]
    names = [n for n in ("start", "best", "closest") if n in gen]
    lines += ["", f"Held out of the search (every start, seeds {seeds}): flights that exit.", "",
              "| world | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for w in report["held_out_worlds"]:
        lines.append(f"| {w} | " + " | ".join(_share(gen[n][w]) for n in names) + " |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# Command line
