"""How the outcome of the paper's start sets depends on the surge/sway friction zeta.

    python bench/sweep_friction.py [--zeta 0.1224,0.2,0.3,0.45,0.6,0.9] [--worlds ...]

Flies every start of the start sets of the given worlds (seed = index in the set) for each
zeta, every other parameter at its default, on all cores, and prints the number of flights
that exit per world, and the steady state in a straight 1 m corridor (Eqs. 6-7).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from hovercraft_sim.runs.batch import run_tasks
from hovercraft_sim.sim.dynamics import HovercraftParams
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.sim.simulator import SimParams
from hovercraft_sim.world import StartPose, load_world, world_from_dict

WORLDS = ("s_turn", "lmaze_1.0", "bend45", "u_turn", "tapered")


def _one(job: tuple[float, str, int]) -> tuple[float, str, bool]:
    zeta, name, i = job
    world = load_world(name)
    pose = next(iter(world.start_sets.values())).poses[i]
    sim = SimParams(hovercraft=HovercraftParams(zeta=zeta))
    r = fly(world, pose, seed=i, duration=90.0, sim_params=sim, keep_log=False)
    return zeta, name, r.outcome == "exited"


def steady_state(zeta: float) -> tuple[float, float]:
    """Mean V_f [m/s] and distance to the nearer wall [m] over 20-40 s in a 1 m corridor."""
    w = world_from_dict({"name": "straight", "bounds": [0, -1, 10, 41],
                         "walls": [{"points": [[4, 40], [4, 0], [5, 0], [5, 40]]}],
                         "exits": [[[4, 39.5], [5, 39.5]]]})
    r = fly(w, StartPose(4.6, 0.35, math.radians(75), math.radians(90)), seed=1,
            duration=40.0, sim_params=SimParams(hovercraft=HovercraftParams(zeta=zeta)))
    m = r.log.t > 20.0
    d = np.minimum(r.log.x[m] - 4.0, 5.0 - r.log.x[m])
    return float(np.mean(r.log.v_f[m])), float(np.mean(d))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--zeta", default="0.1224,0.2,0.3,0.45,0.6,0.9")
    ap.add_argument("--worlds", default=",".join(WORLDS))
    args = ap.parse_args()
    zetas = [float(z) for z in args.zeta.split(",")]
    worlds = args.worlds.split(",")
    sizes = {n: len(next(iter(load_world(n).start_sets.values())).poses) for n in worlds}
    jobs = [(z, n, i) for z in zetas for n in worlds for i in range(sizes[n])]
    ok: dict[tuple[float, str], int] = {}
    for z, n, good in run_tasks(_one, jobs, [1] * len(jobs), desc="friction sweep"):
        ok[(z, n)] = ok.get((z, n), 0) + good
    print("zeta [kg/s] | " + " | ".join(worlds) + " | total | V_f [m/s] | D [m]")
    for z in zetas:
        v, d = steady_state(z)
        cells = [f"{ok.get((z, n), 0)}/{sizes[n]}" for n in worlds]
        total = sum(ok.get((z, n), 0) for n in worlds)
        print(f"{z:g} | " + " | ".join(cells) + f" | {total}/{sum(sizes.values())} | "
              f"{v:.3f} | {d:.3f}")


if __name__ == "__main__":
    main()
