"""The fleet engine against the scalar runner: flights per second, aggregate real-time
factor, how the cost grows with the fleet, memory per flight.

    python bench/bench_fleet.py [--flights 1000] [--duration 60] [--jobs 2]
        [--scaling 10,100,1000,10000] [--scaling-duration 10] [--map 1000] [--skip-scalar]

1. Fixed work: ``--flights`` starts of a robustness map of bend45 (positions across its
   entrance x headings, noise seed 0), each flown for the whole ``--duration`` whatever
   its outcome (``stop_at_outcome=False``: 120,000 dynamics steps a minute), on ``--jobs``
   processes: by the scalar runner (flight by flight on a process pool) and by the fleet
   engine (the flights cut into one chunk per process).  Both give the same outcomes; the
   script checks it.
2. A real map: ``hovercraft robustness --world bend45 --n MAP --seeds 1`` as the command
   flies it (flights end at their outcome), with both engines.
3. Scaling: the fleet engine in one process for each fleet size, ``--scaling-duration``
   seconds per flight: wall time, cost per flight-minute, real-time factor.
4. Memory: tracemalloc's peak during a fleet of each size (flown for 2 s, with the
   10 s track a map keeps), divided by the flights.

The machine is shared: the load average is printed before and after, and parts 1 and 2
report the CPU time of the worker processes beside the wall time (their ratio is what
other jobs on the machine disturb least).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import time
import tracemalloc
from concurrent.futures import ProcessPoolExecutor

from hovercraft_sim.runs.batch import WorldSpec
from hovercraft_sim.runs.robustness import fly_maps, plan_map
from hovercraft_sim.sim.fleet import fly_fleet
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import StartPose, load_world

WORLD = "bend45"


def starts_of(n: int) -> list[StartPose]:
    """The first ``n`` starts of a robustness map of bend45 (cycled if needed)."""
    _, jobs = plan_map(WorldSpec(source=WORLD), n=n, n_seeds=1, duration=60.0)
    return [StartPose(*jobs[k % len(jobs)].start) for k in range(n)]


def children_cpu() -> float:
    """CPU seconds [s] used so far by this process's finished children."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _scalar(args: tuple[StartPose, int, float]) -> str:
    start, seed, duration = args
    return fly(load_world(WORLD), start, seed=seed, duration=duration, keep_log=False,
               stop_at_outcome=False).outcome


def _fleet(args: tuple[list[StartPose], list[int], float]) -> list[str]:
    starts, seeds, duration = args
    return [f.result.outcome for f in fly_fleet(load_world(WORLD), starts, seeds,
                                                duration=duration, stop_at_outcome=False)]


def fixed_work(n: int, duration: float, jobs: int, skip_scalar: bool) -> None:
    starts = starts_of(n)
    seeds = [0] * n
    print(f"\n1. {n} flights of {duration:g} s (whole duration), {jobs} processes")
    print(f"{'engine':8s} {'wall s':>9s} {'flights/s':>10s} {'RTF':>9s} {'CPU s':>9s} "
          f"{'flights/CPU s':>14s}")
    c0 = children_cpu()
    t0 = time.perf_counter()
    per = math.ceil(n / jobs)
    chunks = [(starts[k:k + per], seeds[k:k + per], duration) for k in range(0, n, per)]
    with ProcessPoolExecutor(jobs) as pool:
        fleet = [o for part in pool.map(_fleet, chunks) for o in part]
    tf = time.perf_counter() - t0
    cf = children_cpu() - c0
    print(f"{'fleet':8s} {tf:9.1f} {n / tf:10.1f} {n * duration / tf:9.0f} {cf:9.1f} "
          f"{n / cf:14.2f}")
    if skip_scalar:
        return
    c0 = children_cpu()
    t0 = time.perf_counter()
    with ProcessPoolExecutor(jobs) as pool:
        scalar = list(pool.map(_scalar, [(s, 0, duration) for s in starts], chunksize=8))
    ts = time.perf_counter() - t0
    cs = children_cpu() - c0
    print(f"{'scalar':8s} {ts:9.1f} {n / ts:10.1f} {n * duration / ts:9.0f} {cs:9.1f} "
          f"{n / cs:14.2f}")
    print(f"fleet / scalar speed: {ts / tf:.1f} x in wall time, {cs / cf:.1f} x in CPU time; "
          f"same outcomes: {fleet == scalar}; load average now {os.getloadavg()[0]:.1f}")


def real_map(n: int, jobs: int, skip_scalar: bool) -> None:
    print(f"\n2. robustness map of {WORLD}, --n {n} --seeds 1, {jobs} processes")
    times = {}
    for engine in ("fleet", "scalar") if not skip_scalar else ("fleet",):
        plan = plan_map(WorldSpec(source=WORLD), n=n, n_seeds=1, duration=60.0)
        c0 = children_cpu()
        t0 = time.perf_counter()
        (m,) = fly_maps([plan], jobs=jobs, progress=False, engine=engine)
        times[engine] = (time.perf_counter() - t0, m, children_cpu() - c0)
        wall, _, cpu = times[engine]
        sim_s = sum(r.duration for r in m.runs)
        print(f"{engine:8s} {len(m.runs)} flights, {sim_s:.0f} s simulated: "
              f"{wall:.1f} s wall, {len(m.runs) / wall:.1f} flights/s, "
              f"RTF {sim_s / wall:.0f}, CPU {cpu:.1f} s, {m.totals()['exited']} exit")
    if "scalar" in times:
        same = [r.as_dict() for r in times["fleet"][1].runs] == \
            [r.as_dict() for r in times["scalar"][1].runs]
        print(f"fleet / scalar speed: {times['scalar'][0] / times['fleet'][0]:.1f} x in wall "
              f"time, {times['scalar'][2] / times['fleet'][2]:.1f} x in CPU time; "
              f"same runs: {same}; load average now {os.getloadavg()[0]:.1f}")


def scaling(sizes: list[int], duration: float) -> None:
    print(f"\n3. fleet engine, one process, {duration:g} s per flight (whole duration)")
    print(f"{'flights':>8s} {'wall s':>9s} {'ms per flight-minute':>21s} {'RTF':>9s}")
    world = load_world(WORLD)
    pool = starts_of(max(sizes))
    for n in sizes:
        t0 = time.perf_counter()
        fly_fleet(world, pool[:n], list(range(n)), duration=duration, stop_at_outcome=False)
        el = time.perf_counter() - t0
        print(f"{n:8d} {el:9.2f} {1000 * el / n / (duration / 60.0):21.2f} "
              f"{n * duration / el:9.0f}")


def memory(sizes: list[int]) -> None:
    print("\n4. memory: tracemalloc peak during a fleet flown 2 s with a map's 10 s track")
    world = load_world(WORLD)
    pool = starts_of(max(sizes))
    for n in sizes:
        tracemalloc.start()
        fly_fleet(world, pool[:n], list(range(n)), duration=2.0, keep_tail=1001)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"{n:8d} flights: peak {peak / 1e6:8.1f} MB, {peak / n / 1e3:6.1f} kB per flight")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--flights", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--map", type=int, default=1000)
    ap.add_argument("--scaling", default="10,100,1000,10000")
    ap.add_argument("--scaling-duration", type=float, default=10.0)
    ap.add_argument("--skip-scalar", action="store_true")
    ap.add_argument("--only", default="1234", help="which parts to run (digits)")
    args = ap.parse_args()
    sizes = [int(v) for v in args.scaling.split(",")]
    print(f"load average before: {os.getloadavg()[0]:.1f} (cores: {os.cpu_count()})")
    if "1" in args.only:
        fixed_work(args.flights, args.duration, args.jobs, args.skip_scalar)
    if "2" in args.only:
        real_map(args.map, args.jobs, args.skip_scalar)
    if "3" in args.only:
        scaling(sizes, args.scaling_duration)
    if "4" in args.only:
        memory(sizes)
    print(f"\nload average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
