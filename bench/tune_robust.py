"""Tune config/robust.yaml's values with CMA-ES (optuna's CmaEsSampler) on robustness maps.

The robust autopilot goes beyond the paper (docs/model.md, "Beyond the paper").  Its values
are searched on a subset of corridors (TUNE_WORLDS) with small maps (+-30 deg headings, the
fleet engine); the other corridors are held out and measured only once the search is over
(docs/model.md gives both).  The objective is the mean exit rate over the tuning worlds
plus the worst world's (the worst world counts twice), less ``--timeouts`` times the
fraction of flights that timed out.  Every trial writes its parameter file to
``--out``; the best one is printed as the YAML to put in config/robust.yaml.
``--noise-offsets 100,200`` flies the maps under noise seeds shifted by each offset and
scores the pooled rates, so that the final measurement (noise seeds 0-2) stays out of the
search: a search on the measured maps themselves fits their noise.

    nice -n 10 timeout 1800 .venv/bin/python bench/tune_robust.py --trials 30 --n 120 \\
        --out /tmp/tune

``--measure``: no search; the final table of docs/model.md instead, every corridor's map
with the shipped defaults and with config/robust.yaml, all in one pool of the fleet engine:

    nice -n 10 .venv/bin/python bench/tune_robust.py --measure --n 500 --seeds 3 --jobs 2 \\
        --out /tmp/measure

``--families polyline,maze --train-count 20 --val-count 40``: every trial also flies 20
corridors of each family from the training range (hovercraft_sim.world.families; 3 starts
each) and scores their exit rates with the maps'; after the search the ``--val-top`` best
trials fly 40 corridors of each family from the validation range, and the one with the best
score there (the same formula over the families' validation rates) is printed as the best.
The test range is never flown here (``hovercraft generalise`` flies it).  On the blind
family a failure judged unobservable (the wall hit was textureless wherever the eye met it)
counts as a success: its target bounds the autopilot's own failures.

``--objective lcb`` scores each rate by its 95 % Wilson lower bound (the mean of the bounds
plus the worst one), so that a rate over few flights counts with its uncertainty;
``--storage sqlite:///DIR/study.db`` keeps the study in a file, and the same command
resumes it where it stopped (``--trials`` is the total).  The search of #24 (docs/model.md,
"How it generalises: corridor families"):

    nice -n 10 .venv/bin/python bench/tune_robust.py --trials 150 \\
        --families polyline,maze,baffles,tapered,blind --train-count 30 --val-count 60 \\
        --val-top 6 --worlds s_turn,baffles --n 80 --seeds 1 --noise-offsets 100 \\
        --objective lcb --timeouts 1.0 --sigma 0.1 --storage sqlite:////tmp/tune/study.db \\
        --out /tmp/tune
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import optuna

from hovercraft_sim.runs.batch import WorldSpec
from hovercraft_sim.runs.generalise import fly_split, wilson_interval
from hovercraft_sim.runs.robustness import fly_maps, plan_map
from hovercraft_sim.world.families import family_names, search_seeds
from hovercraft_sim.world.generator import default_duration

TUNE_WORLDS = ("s_turn", "lmaze_0.8", "narrow_0.7", "bend120_1.2", "baffles")
"""Corridors the search scores (paper and project corridors); the rest are held out."""

#: name: (node, parameter, low, high) of each continuous value searched
SPACE = {
    "brake_time": ("saccade_generator", "brake_time", 0.0, 1.2),
    "trigger_threshold": ("saccade_generator", "trigger_threshold", 0.45, 0.8),
    "min_isi": ("saccade_generator", "min_isi", 1.5, 3.0),
    "forward_scale": ("intersaccadic", "forward_scale", 0.25, 0.5),
    "u_f_max": ("intersaccadic", "u_f_max", 0.4, 0.8898),
    "omega_set_side": ("intersaccadic", "omega_set_side", 1.1, 1.7),
    "k_psi": ("heading_lock", "k_psi", 0.45, 0.9),
    "loop_limit": ("saccade_generator", "loop_limit", 3.2, 6.5),
    "side_weight_90": ("saccade_generator", "side_weight_90", 0.0, 3.0),
    "max_amplitude": ("saccade_generator", "max_amplitude", 1.4, 2.4),
    "max_incidence": ("saccade_generator", "max_incidence", 0.7, 1.5707),
    "silent_flow": ("saccade_generator", "silent_flow", 0.0, 0.218),
    "opening_ratio": ("saccade_generator", "opening_ratio", 1.2, 4.0),
    "opening_memory": ("saccade_generator", "opening_memory", 0.5, 8.0),
    "opening_floor": ("saccade_generator", "opening_floor", 0.01, 0.436),
    "silent_side_share": ("intersaccadic", "silent_side_share", 0.0, 1.0),
    "opening_amplitude": ("saccade_generator", "opening_amplitude", 0.0, 1.68),
    "saccade_end_error": ("saccade_generator", "saccade_end_error", 0.0349, 0.105),
    "loop_memory": ("saccade_generator", "loop_memory", 5.0, 120.0),
    "creep_ratio": ("saccade_generator", "creep_ratio", 0.7, 0.98),
    "creep_time": ("saccade_generator", "creep_time", 0.1, 2.0),
}
#: values every trial sets without searching them: none (the first searches fixed the cap
#: blind_u_f_max at 0.814, above every u_f_max they chose, where it does nothing; the shipped
#: file never set it, so the trials' files now are what ships)
FIXED: dict[str, tuple[str, str, float]] = {}
#: where the search starts: config/robust.yaml of c493a11 (the families' first search) with
#: the opening's amplitude floor at 1.2 rad and the loop breaker's memory at 40 s (flown by
#: hand on 100 training corridors of the polyline, maze and baffles families: docs/model.md,
#: "What fails on the families' training corridors") and the paper's 2 deg saccade end;
#: the creep trigger at robust.yaml's values (a grid on training, chosen on validation:
#: docs/model.md, "The hairpin's closed end")
START = {"brake_time": 0.136, "trigger_threshold": 0.673, "min_isi": 1.82,
         "forward_scale": 0.274, "u_f_max": 0.705, "omega_set_side": 1.19,
         "k_psi": 0.781, "loop_limit": 3.58, "side_weight_90": 0.381,
         "max_amplitude": 1.68, "max_incidence": 1.26, "silent_flow": 0.108,
         "opening_ratio": 2.21, "opening_memory": 3.32, "opening_floor": 0.0561,
         "silent_side_share": 0.327, "opening_amplitude": 1.2,
         "saccade_end_error": 0.0349, "loop_memory": 40.0, "creep_ratio": 0.9,
         "creep_time": 0.5}


def params_yaml(values: dict[str, float]) -> str:
    """A parameter file (config/*.yaml format) setting ``values`` (names of SPACE)."""
    nodes: dict[str, list[str]] = {}
    for name, v in values.items():
        node, key, _, _ = SPACE[name]
        nodes.setdefault(node, []).append(f"    {key}: {v:.6g}")
    for node, key, v in FIXED.values():
        nodes.setdefault(node, []).append(f"    {key}: {v:.6g}")
    return "".join(f"/**/{node}:\n  ros__parameters:\n" + "\n".join(lines) + "\n"
                   for node, lines in nodes.items())


def map_counts(params_file: str | None, worlds, n: int, seeds: int, jobs: int | None = None,
               offsets: tuple[int, ...] = (0,)) -> tuple[dict[str, int], dict[str, int], int]:
    """Exits and flights of each world's map (+-30 deg headings) under ``params_file``
    (``offsets`` as :func:`rates`), and the flights that timed out."""
    if not worlds:
        return {}, {}, 0
    planned = [plan_map(WorldSpec(w), n=n, n_seeds=seeds, heading_span=math.radians(30.0),
                        duration=default_duration(w), params_file=params_file) for w in worlds]
    plans = [(replace(m, runs=[]), [replace(j, seed=j.seed + off) for j in jobs_list])
             for off in offsets for m, jobs_list in planned]
    maps = fly_maps(plans, jobs=jobs, progress=False)
    exited: dict[str, int] = {}
    flown: dict[str, int] = {}
    for m in maps:
        exited[m.world] = exited.get(m.world, 0) + m.totals()["exited"]
        flown[m.world] = flown.get(m.world, 0) + len(m.runs)
    return exited, flown, sum(m.totals()["timed_out"] for m in maps)


def rates(params_file: str | None, worlds, n: int, seeds: int, jobs: int | None = None,
          offsets: tuple[int, ...] = (0,)) -> tuple[dict[str, float], float]:
    """Exit rate of each world's map (+-30 deg headings) under ``params_file``, and the
    fraction of all their flights that timed out.  ``offsets``: the maps are flown once for
    each, their noise seeds shifted by it (the same starts and headings), and each world's
    rate is over all of them."""
    exited, flown, timed_out = map_counts(params_file, worlds, n, seeds, jobs, offsets)
    return {w: exited[w] / flown[w] for w in flown}, timed_out / sum(flown.values())


def family_counts(params_file: str | None, families, split: str, count: int,
                  jobs: int | None = None) -> dict[str, dict[str, int]]:
    """{"family:<name>": {kind: flights}} of ``count`` corridors of each family from
    ``split`` (train or validation only: the test range is refused); a blind failure
    judged unobservable counts as the kind ``unobservable``."""
    counts = fly_split(params_file, families, split, count, jobs=jobs, unobservable=True)
    return {f"family:{f}": c for f, c in counts.items()}


def family_rates(params_file: str | None, families, split: str, count: int,
                 jobs: int | None = None) -> dict[str, float]:
    """{"family:<name>": exit rate} of ``count`` corridors of each family from ``split``
    (train or validation only: the test range is refused)."""
    return {k: c.get("exited", 0) / max(1, sum(c.values()))
            for k, c in family_counts(params_file, families, split, count, jobs).items()}


def successes(counts: dict[str, int]) -> int:
    """The flights a search counts as successes: the exits, and the blind family's
    unobservable failures (its target bounds the autopilot's own failures, #24)."""
    return counts.get("exited", 0) + counts.get("unobservable", 0)


def score_of(exited: dict[str, int], flown: dict[str, int], timed_out: float,
             objective: str, timeouts: float) -> float:
    """The search's score of the exits ``exited`` of ``flown`` flights of each corridor or
    family: ``mean`` (the mean exit rate plus the worst one's) or ``lcb`` (the same over
    each rate's 95 % Wilson lower bound, so that a family flown on few flights counts with
    its uncertainty), less ``timeouts`` times the fraction ``timed_out`` of flights that
    timed out."""
    if objective == "lcb":
        r = [wilson_interval(exited[k], flown[k])[0] for k in flown]
    else:
        r = [exited[k] / flown[k] for k in flown]
    return sum(r) / len(r) + min(r) - timeouts * timed_out


def measure(n: int, seeds: int, jobs: int | None, out: Path) -> None:
    """Print the measured table (default and robust.yaml, every corridor) and keep each map's
    counts in ``out``/<variant>_<world>.json."""
    from hovercraft_sim.world.generator import NEW_WORLDS, PAPER_WORLDS

    robust = str(Path(__file__).resolve().parents[1] / "config" / "robust.yaml")
    worlds = [*PAPER_WORLDS, *NEW_WORLDS]
    plans = [plan_map(WorldSpec(w), n=n, n_seeds=seeds, heading_span=math.radians(30.0),
                      duration=default_duration(w), params_file=f)
             for f in (None, robust) for w in worlds]
    maps = fly_maps(plans, jobs=jobs, progress=False)
    default, tuned = maps[:len(worlds)], maps[len(worlds):]
    print("| corridor | set | target | flights | default | robust | robust's failures | tuned on |")
    print("|---|---|---|---|---|---|---|---|")
    for w, d, r in zip(worlds, default, tuned, strict=True):
        for tag, m in (("default", d), ("robust", r)):
            (out / f"{tag}_{w}.json").write_text(json.dumps(m.as_dict()))
        fails = ", ".join(f"{k} {v}" for k, v in r.totals().items() if v and k != "exited")
        own = w in NEW_WORLDS
        print(f"| {w} | {'own' if own else 'paper'} | {97 if own else 99} % | {len(r.runs)} | "
              f"{100 * d.success_rate:.1f} % | {100 * r.success_rate:.1f} % | {fails or '-'} | "
              f"{'yes' if w in TUNE_WORLDS else 'held out'} |", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--n", type=int, default=120, help="flights per map")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--measure", action="store_true",
                    help="no search: measure every corridor with and without robust.yaml")
    ap.add_argument("--seed", type=int, default=0, help="sampler seed")
    ap.add_argument("--worlds", default=",".join(TUNE_WORLDS), help="the corridors scored")
    ap.add_argument("--sigma", type=float, default=0.15, help="CMA-ES's first step, as a "
                    "fraction of each range")
    ap.add_argument("--timeouts", type=float, default=0.0, help="weight of the fraction "
                    "of timed-out flights subtracted from the score (the targets allow none)")
    ap.add_argument("--start", default="", help="a trials.jsonl line's values (JSON) to start "
                    "from instead of START")
    ap.add_argument("--noise-offsets", default="0", help="comma-separated shifts of the maps' "
                    "noise seeds; the maps are flown under each (e.g. 100,200: noise seeds "
                    "other than the final measurement's 0-2)")
    ap.add_argument("--families", default="", help="comma-separated corridor families also "
                    "scored (training range in the search, validation range to choose)")
    ap.add_argument("--train-count", type=int, default=20,
                    help="training corridors of each family per trial")
    ap.add_argument("--val-count", type=int, default=40,
                    help="validation corridors of each family per candidate")
    ap.add_argument("--val-top", type=int, default=5,
                    help="best trials flown on the validation corridors")
    ap.add_argument("--objective", choices=("mean", "lcb"), default="mean",
                    help="score the rates (mean: the mean plus the worst) or their 95 %% "
                    "Wilson lower bounds the same way (lcb)")
    ap.add_argument("--storage", default="", help="an optuna storage (e.g. "
                    "sqlite:///OUT/study.db): the study is resumed from it if it exists, so "
                    "a search cut short goes on where it stopped")
    args = ap.parse_args(argv)
    families = family_names(args.families) if args.families else ()
    if families:
        search_seeds("train", args.train_count)      # refuses a range past the split's
        search_seeds("validation", args.val_count)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.measure:
        measure(args.n, args.seeds, args.jobs, out)
        return 0
    log = out / "trials.jsonl"
    offsets = tuple(int(s) for s in args.noise_offsets.split(","))

    def objective(trial: optuna.Trial) -> float:
        values = {k: trial.suggest_float(k, lo, hi) for k, (_, _, lo, hi) in SPACE.items()}
        f = out / f"trial_{trial.number:03d}.yaml"
        f.write_text(params_yaml(values))
        worlds = [w for w in args.worlds.split(",") if w]
        exited, flown, n_timed_out = map_counts(str(f), worlds, args.n, args.seeds,
                                                args.jobs, offsets)
        if families:
            for k, c in family_counts(str(f), families, "train", args.train_count,
                                      args.jobs).items():
                exited[k], flown[k] = successes(c), sum(c.values())
                n_timed_out += c.get("timed_out", 0)
        r = {k: exited[k] / flown[k] for k in flown}
        timed_out = n_timed_out / sum(flown.values())
        score = score_of(exited, flown, timed_out, args.objective, args.timeouts)
        with log.open("a") as fh:
            fh.write(json.dumps({"trial": trial.number, "values": values, "rates": r,
                                 "timed_out": timed_out, "score": score}) + "\n")
        print(trial.number, round(score, 4), {k: round(v, 3) for k, v in r.items()},
              flush=True)
        return score

    # CMA-ES from START, steps of 0.15 of each range (optuna scales every range to [0, 1])
    start = json.loads(args.start) if args.start else START
    sampler = optuna.samplers.CmaEsSampler(x0=start, sigma0=args.sigma, seed=args.seed,
                                           n_startup_trials=0)
    if args.storage:
        study = optuna.create_study(direction="maximize", sampler=sampler,
                                    storage=args.storage, study_name="tune_robust",
                                    load_if_exists=True)
    else:
        study = optuna.create_study(direction="maximize", sampler=sampler)
    if not study.trials:
        study.enqueue_trial(start)
    done_before = len([t for t in study.trials if t.value is not None])
    study.optimize(objective, n_trials=max(0, args.trials - done_before))
    best = study.best_trial
    if families:
        done = [t for t in study.trials if t.value is not None]
        pool = sorted(done, key=lambda t: -t.value)[:args.val_top]
        scored = []
        for t in pool:
            c = family_counts(str(out / f"trial_{t.number:03d}.yaml"), families,
                              "validation", args.val_count, args.jobs)
            exited = {k: successes(v) for k, v in c.items()}
            flown = {k: sum(v.values()) for k, v in c.items()}
            timed_out = sum(v.get("timed_out", 0) for v in c.values()) / sum(flown.values())
            score = score_of(exited, flown, timed_out, args.objective, args.timeouts)
            scored.append((score, t))
            with log.open("a") as fh:
                fh.write(json.dumps({"validation_of": t.number, "counts": c,
                                     "score": score}) + "\n")
            print("validation", t.number, round(score, 4), flush=True)
        best = max(scored, key=lambda st: st[0])[1]
    print("best", best.number, best.value)
    print(params_yaml(best.params))
    return 0


def _main() -> int:
    """:func:`main` with a bad flag as one line on stderr and exit status 2."""
    import sys

    from hovercraft_autopilot.errors import HovercraftError

    try:
        return main()
    except HovercraftError as e:
        print(f"tune_robust: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(_main())
