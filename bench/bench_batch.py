"""Real-time factor of the batch runner: a 60 s S-turn flight, full model at 2 kHz.

    python bench/bench_batch.py [--repeats 5] [--duration 60]

Runs in this process (one core).  The flight is flown for the whole duration whatever its
outcome (``stop_at_outcome=False``), so every run costs the same: 120,000 dynamics steps,
6,000 control ticks, 720 eye refreshes.  Reports the median (and min/max) wall time and the
real-time factor (simulated seconds per wall second) for: the closed loop alone, the closed
loop with its log kept, and the log written to a bag.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from hovercraft_sim.data.recording import write_flight_bag
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import load_world


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    world = load_world("s_turn")
    start = world.start_sets["fig6a"].poses[2]
    rows = []
    for label, keep_log, record in (("closed loop", False, False),
                                    ("closed loop + log", True, False),
                                    ("closed loop + log + bag", True, True)):
        times = []
        for i in range(args.repeats):
            t0 = time.perf_counter()
            result = fly(world, start, seed=i, duration=args.duration, keep_log=keep_log,
                         stop_at_outcome=False)
            if record:
                with tempfile.TemporaryDirectory() as d:
                    write_flight_bag(result, world, Path(d) / "bag")
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        rows.append((label, med, min(times), max(times), args.duration / med))
    print(f"S-turn, {args.duration:g} s simulated, 2 kHz dynamics, {args.repeats} runs each")
    print(f"{'configuration':26s} {'median s':>9s} {'min s':>7s} {'max s':>7s} {'RTF':>7s}")
    for label, med, lo, hi, rtf in rows:
        print(f"{label:26s} {med:9.3f} {lo:7.3f} {hi:7.3f} {rtf:7.0f}")


if __name__ == "__main__":
    main()
