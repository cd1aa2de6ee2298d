"""What a pool's start method costs: 8 flights of the 1 m maze (20 s each) on 2 workers.

    python bench/bench_pool.py [--repeats 5]

:func:`hovercraft_sim.runs.batch.pool_context` forks the pool's workers, unless the
process has loaded rclpy: then they come from a forkserver, whose workers import the
engine and load its kernels from numba's cache anew for every pool.  Each case runs in a
fresh process of its own (one without rclpy, one that imports it first), flies the same
8 flights ``--repeats`` times through :func:`~hovercraft_sim.runs.batch.fly_many` and
reports the median wall time of one call, and that the two gave the same flights.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

_CASE = """
import json, sys, time
if sys.argv[1] == "rclpy":
    import rclpy  # noqa: F401  (its presence makes the pool a forkserver)
from hovercraft_sim.runs import batch


def main() -> None:
    jobs = [batch.FlightJob(batch.WorldSpec("lmaze_1.0"), (4.8, 0.35, 1.309, 1.309), seed,
                            20.0) for seed in range(8)]
    times, kinds = [], None
    for _ in range(int(sys.argv[2])):
        t0 = time.perf_counter()
        flown = batch.fly_many(jobs, workers=2, progress=False)
        times.append(time.perf_counter() - t0)
        kinds = [(f.kind, f.result.duration) for f in flown]
    print(json.dumps({"method": batch.pool_context().get_start_method(), "times": times,
                      "flights": kinds}))


if __name__ == "__main__":
    main()
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    out = {}
    for case in ("plain", "rclpy"):
        proc = subprocess.run([sys.executable, "-c", _CASE, case, str(args.repeats)],
                              capture_output=True, text=True, check=True)
        out[case] = json.loads(proc.stdout.splitlines()[-1])
    for case, r in out.items():
        print(f"{case:6s} {r['method']:10s} median {statistics.median(r['times']):.3f} s "
              f"(min {min(r['times']):.3f}, max {max(r['times']):.3f}) for 8 flights")
    ratio = statistics.median(out["rclpy"]["times"]) / statistics.median(out["plain"]["times"])
    same = out["plain"]["flights"] == out["rclpy"]["flights"]
    print(f"forkserver / fork: {ratio:.2f}; the same flights: {same}")


if __name__ == "__main__":
    main()
