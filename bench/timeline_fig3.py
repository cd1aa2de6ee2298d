"""Fig. 3's timeline (bend45, start x0 = 4.60 m) against the forward gain and the friction.

    python bench/timeline_fig3.py

For each forward-loop factor s (IntersaccadicParams.forward_scale: K_2 = 0.14 s) and friction
zeta, prints the outcome and
every saccade as 'time since start: amplitude' (paper: 6.6 s: +29, 10 s: +30, final
set-point 149 deg), and how many of the 7 Fig. 3a starts exit.
"""

from __future__ import annotations

import math

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_sim.runs.batch import run_tasks
from hovercraft_sim.sim.dynamics import HovercraftParams
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.sim.simulator import SimParams
from hovercraft_sim.world import load_world

GAINS = (0.1, 0.2, 0.3, 0.5, 1.0)
ZETAS = (0.1224, 0.3, 0.6, 1.2)


def job(args: tuple[float, float]) -> str:
    s, zeta = args
    world = load_world("bend45")
    ap = AutopilotParams(intersaccadic=IntersaccadicParams(forward_scale=s))
    sp = SimParams(hovercraft=HovercraftParams(zeta=zeta))
    runs = [fly(world, p, seed=1, duration=60, autopilot_params=ap, sim_params=sp,
                keep_log=False) for p in world.start_sets["fig3a"].poses]
    r = runs[4]                                   # x0 = 4.60 m, Fig. 3b
    events = " ".join(f"{e.t - 1.0:.1f} s: {math.degrees(e.amplitude):+.0f}" for e in r.saccades)
    final = math.degrees(r.saccades[-1].setpoint_after) if r.saccades else 90.0
    exits = sum(x.outcome == "exited" for x in runs)
    return (f"s={s:<4} zeta={zeta:<6} | {r.outcome:9s} | {events or 'no saccade':28s} | "
            f"final {final:3.0f} deg | Fig. 3a exits {exits}/7")


def main() -> None:
    tasks = [(s, z) for z in ZETAS for s in GAINS]
    for line in run_tasks(job, tasks, [7] * len(tasks), desc="Fig. 3a runs"):
        print(line)


if __name__ == "__main__":
    main()
