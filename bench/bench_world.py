#!/usr/bin/env python3
"""World queries of the simulator's inner loop: ray casts of the 8 facets (12 Hz), hull
collision and wall distance (100 Hz), on vector worlds and on the paper's 6000 x 6000 matrix
at 1 mm.  Prints the best of 5 repeats per query, in microseconds.

    python bench/bench_world.py
"""

from __future__ import annotations

import math
import tempfile
import timeit
from functools import partial
from pathlib import Path

import numpy as np

from hovercraft_sim.world import load_world, save_map

PHIS = np.radians([15, -15, 30, -30, 45, -45, 90, -90])


def best_us(fn, number: int) -> float:
    """Best of 5 repeats of ``number`` calls, per call [us]."""
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def main() -> None:
    print("| world | raycast(8) [us] | hull_collides [us] | wall_distance [us] |")
    print("|---|---|---|---|")
    for name in ("lmaze_1.0", "tapered", "s_turn"):
        world = load_world(name)
        pose = world.start_sets[next(iter(world.start_sets))].poses[0]
        x, y, psi = pose.x, pose.y + 0.3, pose.psi_set
        ray = partial(world.raycast, x, y, psi + PHIS)
        hull = partial(world.hull_collides, x, y, psi)
        wall = partial(world.wall_distance, x, y)
        print(f"| {name} | {best_us(ray, 2000):.1f} | {best_us(hull, 2000):.1f} | "
              f"{best_us(wall, 2000):.1f} |")
    with tempfile.TemporaryDirectory() as tmp:
        grid = load_world(save_map(load_world("lmaze_1.0"), Path(tmp) / "paper.yaml", 0.001))
        x, y, psi = 4.6, 1.5, math.radians(88)
        print(f"| lmaze_1.0 as a 6000 x 6000 grid at 1 mm | "
              f"{best_us(lambda: grid.raycast(x, y, psi + PHIS), 20):.1f} | "
              f"{best_us(lambda: grid.hull_collides(x, y, psi), 200):.1f} | "
              f"{best_us(lambda: grid.wall_distance(x, y), 200):.1f} |")


if __name__ == "__main__":
    main()
