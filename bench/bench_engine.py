"""The compiled engine against an earlier engine, side by side in one run.

    git archive <commit> | tar -x -C /tmp/before        # the engine to compare with
    python bench/bench_engine.py --before /tmp/before [--repeats 5] [--map 1000]
        [--jobs 2] [--scaling 10,100,1000,10000] [--world W] [--params FILE]
        [--parts compile,node,flight,map,scaling,memory,trial]

Every measurement runs in a child process of its own whose ``PYTHONPATH`` starts with the
source tree measured (``--before``, then this tree), one after the other, so the two
engines meet the same machine load within minutes:

* ``flight``: one 60 s S-turn flight (``fly()``, Fig. 6a's third start, flown for the whole
  minute whatever its outcome: 120,000 dynamics steps), ``--repeats`` times after one
  flight of warm-up (which loads or compiles the kernels); median wall time.
* ``map``: ``hovercraft robustness --world bend45 --n MAP --seeds 1`` as the command flies
  it (flights end at their outcome) on ``--jobs`` processes, by the fleet engine and by the
  scalar runner (flight by flight); wall time and the worker processes' CPU time, and the
  CPU time of the process that plans and gathers them.  ``--params FILE``: both trees fly
  the map with this parameter file, ``--world`` in this world (a name or a file): the
  trees' defaults and shipped worlds may differ, and then their maps are other flights;
  the goldens' reading and worlds (test/data/golden/params.yaml, worlds/bend45.yaml) are
  be13be1's, which every tree since flies bit for bit.
* ``scaling``: the fleet engine in one process, each fleet size flown 10 s whole; wall
  time and cost per flight-minute.
* ``memory``: one fleet of each size flown 2 s with a map's 10 s track, each in a fresh
  process: tracemalloc's peak (Python's allocations) and the growth of the process's peak
  resident memory (everything, the compiled kernels' arrays included), per flight.
* ``trial``: one ``hovercraft calibrate`` trial at the default parameters (its 187
  flights: the reproduction's section 4 and two more seeds of every paper start) on
  ``--jobs`` processes.
* ``compile`` (this tree only): a fresh process's first flight with an empty numba cache
  (compiling every kernel), then with the cache just written, and the import time.
* ``abab``: the engines' CPU cost on a loaded machine: ``--rounds`` rounds, each a child
  process of ``--before`` then one of this tree (the order alternating from round to
  round), each flying the 60 s S-turn flight ``--repeats`` times and a fleet of 200 crafts
  for 10 s, timed by the process's CPU clock (``time.process_time``), not the wall: the
  median over rounds of each child's fastest flight and fleet, and their ratio (this tree
  over ``--before``).  CPU time still grows with the machine's load (shared caches), but
  the two trees meet it alike, round after round.
* ``node``: what a node process pays for the autopilot (``Autopilot``, the nodes' cores'
  composition): the import, the first two ticks (loading the cached kernels) and the cost
  of a tick, median of three fresh processes of each tree.

The load average is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
WORLD = "bend45"


# -- child side --------------------------------------------------------------------------------


def _children_cpu() -> float:
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _own_cpu() -> float:
    import resource
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def child_flight(repeats: int) -> dict:
    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.world import load_world
    world = load_world("s_turn")
    start = world.start_sets["fig6a"].poses[2]
    t0 = time.perf_counter()
    fly(world, start, seed=0, duration=60.0, keep_log=False, stop_at_outcome=False)
    warm = time.perf_counter() - t0
    times = []
    for i in range(repeats):
        t0 = time.perf_counter()
        fly(world, start, seed=i, duration=60.0, keep_log=False, stop_at_outcome=False)
        times.append(time.perf_counter() - t0)
    return {"warm_up": warm, "times": times, "median": statistics.median(times)}


def child_abab(repeats: int) -> dict:
    """A 60 s S-turn flight ``repeats`` times and a 200-craft, 10 s fleet three times,
    each after a warm-up, timed by this process's CPU clock [s]: the fastest of each."""
    from hovercraft_sim.sim.fleet import fly_fleet
    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.world import load_world
    world = load_world("s_turn")
    start = world.start_sets["fig6a"].poses[2]
    fly(world, start, seed=0, duration=60.0, keep_log=False, stop_at_outcome=False)
    flights = []
    for i in range(repeats):
        t0 = time.process_time()
        fly(world, start, seed=i, duration=60.0, keep_log=False, stop_at_outcome=False)
        flights.append(time.process_time() - t0)
    starts = [world.start_sets["fig6a"].poses[i % 8] for i in range(200)]
    fly_fleet(world, starts[:10], list(range(10)), duration=1.0)
    fleets = []
    for _ in range(3):
        t0 = time.process_time()
        fly_fleet(world, starts, list(range(200)), duration=10.0, stop_at_outcome=False)
        fleets.append(time.process_time() - t0)
    return {"flight": min(flights), "fleet": min(fleets)}


def child_map(n: int, jobs: int, engine: str, world: str = WORLD, params: str = "") -> dict:
    from hovercraft_sim.runs.batch import WorldSpec
    from hovercraft_sim.runs.robustness import fly_maps, plan_map
    plan = plan_map(WorldSpec(source=world), n=n, n_seeds=1, duration=60.0,
                    params_file=params or None)
    c0 = _children_cpu()
    s0 = _own_cpu()
    t0 = time.perf_counter()
    (m,) = fly_maps([plan], jobs=jobs, progress=False, engine=engine)
    wall = time.perf_counter() - t0
    return {"wall": wall, "cpu": _children_cpu() - c0, "own_cpu": _own_cpu() - s0,
            "flights": len(m.runs),
            "simulated": sum(r.duration for r in m.runs), "exited": m.totals()["exited"],
            "runs": [json.dumps(r.as_dict(), sort_keys=True) for r in m.runs]}


def _starts(n: int):
    from hovercraft_sim.runs.batch import WorldSpec
    from hovercraft_sim.runs.robustness import plan_map
    from hovercraft_sim.world import StartPose
    _, jobs = plan_map(WorldSpec(source=WORLD), n=n, n_seeds=1, duration=60.0)
    return [StartPose(*jobs[k % len(jobs)].start) for k in range(n)]


def child_scaling(sizes: list[int]) -> dict:
    from hovercraft_sim.sim.fleet import fly_fleet
    from hovercraft_sim.world import load_world
    world = load_world(WORLD)
    pool = _starts(max(*sizes, 30))
    fly_fleet(world, pool[:30], list(range(30)), duration=0.5)     # warm-up
    out = {}
    for n in sizes:
        t0 = time.perf_counter()
        fly_fleet(world, pool[:n], list(range(n)), duration=10.0, stop_at_outcome=False)
        out[str(n)] = time.perf_counter() - t0
    return out


def child_memory(n: int) -> dict:
    import resource
    import tracemalloc

    from hovercraft_sim.sim.fleet import fly_fleet
    from hovercraft_sim.world import load_world
    world = load_world(WORLD)
    pool = _starts(max(n, 30))
    fly_fleet(world, pool[:30], list(range(30)), duration=0.5)     # warm-up
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    fly_fleet(world, pool[:n], list(range(n)), duration=2.0, keep_tail=1001)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"tracemalloc_peak": peak, "rss_growth": (rss1 - rss0) * 1024}


def child_trial(jobs: int) -> dict:
    from hovercraft_sim.runs.calibration import UNKNOWNS, defaults_of, evaluate, read_base
    base = read_base(None)
    values = defaults_of(UNKNOWNS, base)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        ev = evaluate(values, Path(d), base=base, seeds=(1, 2), jobs=jobs)
        wall = time.perf_counter() - t0
    return {"wall": wall, "flights": ev.n_flights, "failed": ev.n_failed, "score": ev.score}


def child_compile() -> dict:
    t0 = time.perf_counter()
    from hovercraft_sim.sim.fleet import fly_fleet
    from hovercraft_sim.sim.flight import fly
    from hovercraft_sim.world import load_world
    imported = time.perf_counter() - t0
    world = load_world("s_turn")
    start = world.start_sets["fig6a"].poses[2]
    t0 = time.perf_counter()
    fly(world, start, duration=0.1, keep_log=False)
    first_fly = time.perf_counter() - t0
    t0 = time.perf_counter()
    fly_fleet(world, [start] * 30, list(range(30)), duration=0.1)
    first_fleet = time.perf_counter() - t0
    return {"import": imported, "first_fly": first_fly, "first_fleet": first_fleet}


def child_node(ticks: int) -> dict:
    """What a node process pays for the autopilot: the import, the first two ticks (the
    cached kernels loaded), then the cost of a tick."""
    t0 = time.perf_counter()
    from hovercraft_autopilot.autopilot import Autopilot
    imported = time.perf_counter() - t0
    flows = [0.1, 0.2, 0.3, 0.4, 0.4, 0.3, 0.2, 0.1]
    pilot = Autopilot(0.0)
    t0 = time.perf_counter()
    pilot.tick(1.0, 0.0, 0.0, flows)
    pilot.tick(1.01, 0.0, 0.0, None)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    for k in range(ticks):
        pilot.tick(1.02 + 0.01 * k, 0.0, 0.0, flows if k % 8 == 0 else None)
    return {"import": imported, "first_ticks": first,
            "tick_us": 1e6 * (time.perf_counter() - t0) / ticks}


# -- parent side -------------------------------------------------------------------------------


def run_child(tree: Path, part: str, *args: str, env: dict | None = None) -> dict:
    """Run this script's ``part`` in a fresh process importing the package from ``tree``."""
    e = dict(os.environ, PYTHONPATH=str(tree), **(env or {}))
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", part,
                          *args], env=e, cwd=tree, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{part} in {tree} failed:\n{out.stderr[-3000:]}")
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["process_wall"] = time.perf_counter() - t0
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", type=Path, help="source tree of the engine to compare with")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--map", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=8, help="abab: rounds of the two trees")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--scaling", default="10,100,1000,10000")
    ap.add_argument("--parts", default="compile,node,flight,map,scaling,memory,trial")
    ap.add_argument("--world", default=WORLD,
                    help="the map's world: a shipped world's name or a world file (default "
                         "bend45; test/data/golden/worlds/bend45.yaml is the goldens' bend45, "
                         "which be13be1 shipped)")
    ap.add_argument("--params", type=Path,
                    help="parameter file both trees fly the map with (default: each tree's "
                         "defaults; test/data/golden/params.yaml gives both the same flights)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("args", nargs="*", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        fn = {"flight": lambda: child_flight(int(a.args[0])),
              "abab": lambda: child_abab(int(a.args[0])),
              "map": lambda: child_map(int(a.args[0]), int(a.args[1]), a.args[2],
                                       *a.args[3:]),
              "scaling": lambda: child_scaling([int(v) for v in a.args[0].split(",")]),
              "memory": lambda: child_memory(int(a.args[0])),
              "trial": lambda: child_trial(int(a.args[0])),
              "compile": child_compile,
              "node": lambda: child_node(int(a.args[0]))}[a.child]
        print(json.dumps(fn()))
        return
    trees = ([("before", a.before.resolve())] if a.before else []) + [("after", HERE)]
    parts = a.parts.split(",")
    sizes = a.scaling
    print(f"load average before: {os.getloadavg()[0]:.1f} (cores: {os.cpu_count()})")
    if "compile" in parts:
        with tempfile.TemporaryDirectory() as cache:
            cold = run_child(HERE, "compile", env={"NUMBA_CACHE_DIR": cache})
            warm = run_child(HERE, "compile", env={"NUMBA_CACHE_DIR": cache})
        print("\ncompile (this tree): import, first fly() of 0.1 s, first fly_fleet of 30 "
              "crafts [s]; whole process [s]")
        for label, r in (("empty cache", cold), ("cached", warm)):
            print(f"  {label:12s} import {r['import']:.2f}  first fly {r['first_fly']:.2f}  "
                  f"first fleet {r['first_fleet']:.2f}  process {r['process_wall']:.2f}")
    if "node" in parts:
        print("\na node process's autopilot: import, first two ticks, then per tick "
              "(median of 3 fresh processes)")
        for k, t in trees:
            rs = [run_child(t, "node", "5000") for _ in range(3)]
            med = {key: statistics.median(r[key] for r in rs)
                   for key in ("import", "first_ticks", "tick_us", "process_wall")}
            print(f"  {k:7s} import {med['import']:.3f} s  first two ticks "
                  f"{med['first_ticks']:.3f} s  tick {med['tick_us']:.1f} us  process "
                  f"{med['process_wall']:.2f} s")
    if "abab" in parts:
        if not a.before:
            raise SystemExit("abab needs --before")
        rows: dict[str, list[dict]] = {"before": [], "after": []}
        for i in range(a.rounds):
            order = trees if i % 2 == 0 else trees[::-1]
            for k, t in order:
                rows[k].append(run_child(t, "abab", str(a.repeats)))
        print(f"\nCPU time, {a.rounds} rounds alternating the trees: the fastest 60 s S-turn "
              f"flight of {a.repeats} and 200-craft 10 s fleet of 3 per child; median over "
              f"rounds [s]")
        med = {k: {q: statistics.median(r[q] for r in v) for q in ("flight", "fleet")}
               for k, v in rows.items()}
        for k in ("before", "after"):
            print(f"  {k:7s} flight {med[k]['flight']:.4f}  fleet {med[k]['fleet']:.3f}")
        print(f"  after / before: flight {med['after']['flight'] / med['before']['flight']:.3f}"
              f"  fleet {med['after']['fleet'] / med['before']['fleet']:.3f}")
    if "flight" in parts:
        print(f"\none 60 s S-turn flight, fly(), whole minute, median of {a.repeats} [s]")
        res = {k: run_child(t, "flight", str(a.repeats)) for k, t in trees}
        for k, r in res.items():
            print(f"  {k:7s} median {r['median']:.4f} s  (warm-up {r['warm_up']:.3f} s; "
                  f"runs {', '.join(f'{v:.4f}' for v in r['times'])})  "
                  f"real-time factor {60.0 / r['median']:.0f}")
        if "before" in res:
            print(f"  speed-up {res['before']['median'] / res['after']['median']:.1f} x")
    if "map" in parts:
        world = str(Path(a.world).resolve()) if Path(a.world).suffix else a.world
        params = [str(a.params.resolve())] if a.params else []
        print(f"\nrobustness map of {world}, --n {a.map} --seeds 1, {a.jobs} processes, "
              f"parameters: {params[0] if params else 'each tree defaults'}")
        res = {}
        for k, t in trees:
            for engine in ("fleet", "scalar"):
                r = res[(k, engine)] = run_child(t, "map", str(a.map), str(a.jobs), engine,
                                                 world, *params)
                print(f"  {k:7s} {engine:7s} {r['flights']} flights, {r['simulated']:.0f} s "
                      f"simulated: wall {r['wall']:.2f} s, CPU {r['cpu']:.2f} s (workers) "
                      f"+ {r['own_cpu']:.2f} s (the map's process), "
                      f"{r['exited']} exited, real-time factor {r['simulated'] / r['wall']:.0f}")
        runs = {key: r["runs"] for key, r in res.items()}
        print(f"  every map the same runs: {len({tuple(v) for v in runs.values()}) == 1}")
        if ("before", "scalar") in res:
            ref = res[("before", "scalar")]
            for key, r in res.items():
                if key == ("before", "scalar"):
                    continue
                cpu = ref["cpu"] + ref["own_cpu"]
                print(f"  before's scalar runner / {key[0]} {key[1]}: "
                      f"{ref['wall'] / r['wall']:.1f} x wall, {ref['cpu'] / r['cpu']:.1f} x "
                      f"workers' CPU, {cpu / (r['cpu'] + r['own_cpu']):.1f} x all CPU")
    if "scaling" in parts:
        print("\nscaling: fleet engine, one process, 10 s flights (whole duration)")
        res = {k: run_child(t, "scaling", sizes) for k, t in trees}
        print(f"  {'flights':>8s} " + " ".join(f"{k + ' wall s':>13s} {k + ' ms/fl-min':>16s}"
                                              for k in res))
        for n in sizes.split(","):
            cells = " ".join(f"{r[n]:13.2f} {1000 * r[n] / int(n) / (10 / 60):16.2f}"
                             for r in res.values())
            ratio = (f"  ratio {res['before'][n] / res['after'][n]:.1f} x"
                     if "before" in res else "")
            print(f"  {int(n):8d} {cells}{ratio}")
    if "memory" in parts:
        print("\nmemory: one fleet flown 2 s with a map's 10 s track, fresh process per size")
        for n in sizes.split(","):
            for k, t in trees:
                r = run_child(t, "memory", n)
                print(f"  {k:7s} {int(n):6d} flights: tracemalloc peak "
                      f"{r['tracemalloc_peak'] / int(n) / 1e3:6.1f} kB/flight, peak RSS growth "
                      f"{r['rss_growth'] / int(n) / 1e3:6.1f} kB/flight")
    if "trial" in parts:
        print(f"\none calibration trial (defaults), {a.jobs} processes")
        res = {k: run_child(t, "trial", str(a.jobs)) for k, t in trees}
        for k, r in res.items():
            print(f"  {k:7s} {r['flights']} flights, {r['failed']} failed, score "
                  f"{r['score']:.4f}: {r['wall']:.1f} s; 500 trials: "
                  f"{500 * r['wall'] / 3600:.2f} h")
        if "before" in res:
            print(f"  speed-up {res['before']['wall'] / res['after']['wall']:.1f} x")
    print(f"\nload average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
