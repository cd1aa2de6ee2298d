#!/usr/bin/env python3
"""What each reading of the paper is worth: the paper's start sets flown with the defaults,
then with one reading at a time put back to the letter of the paper (or to the previous
value), counting the flights that exit.  The table of docs/model.md ("Readings") comes from
this script.

    python bench/ablation.py --seeds 0,1 [--jobs 2] [--worlds bend45,s_turn]

``--robust``: the robust autopilot's rows instead (config/robust.yaml, which goes beyond the
paper; docs/model.md, "Beyond the paper"): the dense map (+-30 deg headings, the fleet engine)
of every corridor with robust.yaml, then with one of its mechanisms removed at a time
(ROBUST_ABLATIONS), as exit rates per corridor.

    python bench/ablation.py --robust --n 200 --map-seeds 1 [--jobs 2]
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from dataclasses import replace

from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_sim.data.config import load_params
from hovercraft_sim.runs.batch import run_tasks
from hovercraft_sim.runs.robustness import default_duration
from hovercraft_sim.sim.dynamics import ZETA_DEFAULT
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import load_world
from hovercraft_sim.world.generator import PAPER_WORLDS

#: the shipped forward cap, which robust.yaml lowers
U_F_MAX_DEFAULT = IntersaccadicParams().u_f_max

#: (key, what is put back, {dotted parameter: value}); "sim." prefixes the simulator's
ABLATIONS: tuple[tuple[str, str, dict[str, object]], ...] = (
    ("defaults", "every reading as shipped", {}),
    ("raw_sum_trigger", "Eq. 10's raw sum against 35 deg/s", {"saccade.trigger_quantity": "sum"}),
    ("trigger_while_turning", "a new saccade may interrupt a turn (ISI only)",
     {"saccade.trigger_while_turning": True}),
    ("no_amplitude_clamp", "amplitudes beyond +-90 deg", {"saccade.max_amplitude": math.pi}),
    ("lift_fan_follows_u_f", "lift fan by Table II's u_f law during saccades",
     {"sim.hovercraft.thrusters.lift_fan_saccade": 0.0}),
    ("zeta_constant", "zeta independent of the lift fan",
     {"sim.hovercraft.zeta_lift_exponent": 0.0}),
    ("k_psi_4", "Table I's K_psi = 4", {"heading_lock.k_psi": 4.0}),
    ("k_psi_timeline", "K_psi 0.578, the first calibration's, near 4.1's timeline",
     {"heading_lock.k_psi": 0.578}),
    ("forward_scale_1", "K_2 as printed (forward_scale 1)", {"intersaccadic.forward_scale": 1.0}),
    ("coriolis_2", "the printed Coriolis factor 2", {"sim.hovercraft.coriolis_factor": 2.0}),
    ("coriolis_1", "rigid-body Coriolis factor 1", {"sim.hovercraft.coriolis_factor": 1.0}),
    ("u_f_max_calibrated", "the calibration's forward cap (u_f_max 0.8898; the default is "
     "Eq. 1's full range)", {"intersaccadic.u_f_max": 0.8898}),
    ("zeta_half", f"zeta_42 halved ({ZETA_DEFAULT / 2:.4g} kg/s)",
     {"sim.hovercraft.zeta": ZETA_DEFAULT / 2}),
    ("zeta_double", f"zeta_42 doubled ({ZETA_DEFAULT * 2:.4g} kg/s)",
     {"sim.hovercraft.zeta": ZETA_DEFAULT * 2}),
    ("paper_literal", "all of the above at the letter (config/paper_literal.yaml)",
     {"saccade.trigger_quantity": "sum", "saccade.trigger_while_turning": True,
      "sim.hovercraft.thrusters.lift_fan_saccade": 0.0, "sim.hovercraft.zeta": 1.0,
      "sim.hovercraft.zeta_lift_exponent": 0.0, "heading_lock.k_psi": 4.0,
      "intersaccadic.forward_scale": 1.0, "sim.hovercraft.coriolis_factor": 2.0,
      "intersaccadic.u_f_max": 1.0}),
)


#: (key, what is removed, ((node.parameter, value), ...)) over config/robust.yaml
ROBUST_ABLATIONS: tuple[tuple[str, str, tuple[tuple[str, object], ...]], ...] = (
    ("robust", "config/robust.yaml as shipped", ()),
    ("no_opening", "no turn towards an ended wall (opening_ratio 0)",
     (("saccade_generator.opening_ratio", 0.0),)),
    ("no_silent_flow", "Eq. 15 with a silent +-30 deg facet at 0 (silent_flow 0)",
     (("saccade_generator.silent_flow", 0.0),)),
    ("no_opening_no_silent", "neither of those two (opening_ratio 0, silent_flow 0)",
     (("saccade_generator.opening_ratio", 0.0), ("saccade_generator.silent_flow", 0.0))),
    ("no_side_weight_90", "the side rule on the +-45 deg facets alone (side_weight_90 0)",
     (("saccade_generator.side_weight_90", 0.0),)),
    ("no_loop_limit", "no loop breaker (loop_limit 0)", (("saccade_generator.loop_limit", 0.0),)),
    ("no_brake", "no braking before a saccade (brake_time 0)",
     (("saccade_generator.brake_time", 0.0),)),
    ("u_f_max_default", "the forward command's cap at the default (u_f_max "
     f"{U_F_MAX_DEFAULT:.4g})", (("intersaccadic.u_f_max", U_F_MAX_DEFAULT),)),
    ("plus_blind_cap", "adding a cap while the eye reads nothing (blind_u_f_max 0.5)",
     (("intersaccadic.blind_u_f_max", 0.5),)),
    ("incidence_90", "the incidence unclamped (max_incidence 90 deg)",
     (("saccade_generator.max_incidence", math.pi / 2),)),
    ("amplitude_90", "amplitudes clamped at 90 deg (max_amplitude)",
     (("saccade_generator.max_amplitude", math.pi / 2),)),
    ("plus_one_facet", "adding trigger_one_facet",
     (("saccade_generator.trigger_one_facet", True),)),
)


def robust_rows(n: int, seeds: int, jobs: int | None, worlds: list[str]) -> None:
    """Print the robust autopilot's ablation table (exit rates of the dense maps)."""
    from pathlib import Path

    from hovercraft_sim.runs.batch import WorldSpec
    from hovercraft_sim.runs.robustness import fly_maps, plan_map

    robust = str(Path(__file__).resolve().parents[1] / "config" / "robust.yaml")
    plans = [plan_map(WorldSpec(w), n=n, n_seeds=seeds, heading_span=math.radians(30.0),
                      duration=default_duration(w), params_file=robust, set_params=sets)
             for _, _, sets in ROBUST_ABLATIONS for w in worlds]
    maps = fly_maps(plans, jobs=jobs, progress=False)
    print(f"| removed from robust.yaml | {' | '.join(worlds)} | mean | timeouts |")
    print("|---|" + "---|" * (len(worlds) + 2))
    for k, (key, desc, _) in enumerate(ROBUST_ABLATIONS):
        row = maps[k * len(worlds):(k + 1) * len(worlds)]
        mean = sum(m.success_rate for m in row) / len(row)
        timeouts = sum(m.totals()["timed_out"] for m in row)
        cells = " | ".join(f"{100 * m.success_rate:.1f}" for m in row)
        print(f"| {key} ({desc}) | {cells} | {100 * mean:.1f} | {timeouts} |", flush=True)


def _set(obj, path: str, value):
    head, _, rest = path.partition(".")
    if rest:
        return replace(obj, **{head: _set(getattr(obj, head), rest, value)})
    return replace(obj, **{head: value})


def params_with(changes: dict[str, object]):
    """(SimParams, AutopilotParams): the defaults with ``changes`` applied."""
    sim, ap = load_params(None)
    for key, value in changes.items():
        if key.startswith("sim."):
            sim = _set(sim, key[4:], value)
        else:
            ap = _set(ap, key, value)
    # As load_params: the autopilot's thruster constants are the simulator's.
    return sim, replace(ap, thrusters=sim.hovercraft.thrusters)


def _fly(job) -> tuple[str, str, str]:
    key, world_name, index, seed = job
    changes = next(c for k, _, c in ABLATIONS if k == key)
    sim, ap = params_with(changes)
    world = load_world(world_name)
    pose = [p for s in world.start_sets.values() for p in s.poses][index]
    r = fly(world, pose, seed=seed, duration=default_duration(world_name), sim_params=sim,
            autopilot_params=ap, keep_log=False)
    return key, world_name, r.outcome


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--worlds", default=",".join(PAPER_WORLDS))
    ap.add_argument("--only", default="", help="comma-separated ablation keys (default: all)")
    ap.add_argument("--robust", action="store_true",
                    help="the robust autopilot's rows (dense maps) instead")
    ap.add_argument("--n", type=int, default=200, help="--robust: flights per map")
    ap.add_argument("--map-seeds", type=int, default=1, help="--robust: noise seeds per pose")
    args = ap.parse_args()
    if args.robust:
        from hovercraft_sim.world.generator import NEW_WORLDS
        worlds = (args.worlds.split(",") if args.worlds != ",".join(PAPER_WORLDS)
                  else [*PAPER_WORLDS, *NEW_WORLDS])
        robust_rows(args.n, args.map_seeds, args.jobs, worlds)
        return
    seeds = [int(s) for s in args.seeds.split(",")]
    worlds = args.worlds.split(",")
    keys = [k for k, _, _ in ABLATIONS if not args.only or k in args.only.split(",")]
    jobs = [(k, w, i, s) for k in keys for w in worlds
            for i in range(sum(len(ss.poses) for ss in load_world(w).start_sets.values()))
            for s in seeds]
    # Parameter objects, not files, so not batch.fly_many's jobs; its pool all the same.
    results = run_tasks(_fly, jobs, [1] * len(jobs), workers=args.jobs, desc="ablations")
    print(f"| removed reading | {' | '.join(worlds)} | total |")
    print("|---|" + "---|" * (len(worlds) + 1))
    for key in keys:
        desc = next(d for k, d, _ in ABLATIONS if k == key)
        cells, tot, n = [], 0, 0
        for w in worlds:
            c = Counter(o for k, ww, o in results if k == key and ww == w)
            cells.append(f"{c['exited']}/{sum(c.values())}")
            tot += c["exited"]
            n += sum(c.values())
        print(f"| {key} ({desc}) | {' | '.join(cells)} | {tot}/{n} |")


if __name__ == "__main__":
    main()
