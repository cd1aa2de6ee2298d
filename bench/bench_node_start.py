"""A graph's start: nodes forked from the spawner against nodes started as ``python -m``.

    python bench/bench_node_start.py --runs 5

Flies ``hovercraft graph --world bend45 --start 4.5,0.35,90 --mode lockstep --duration 3
--no-record`` ``--runs`` times with each ``HOVERCRAFT_NODE_START`` (fork, exec, alternating
run by run) and prints, per way, the medians of the command's wall time and of the CPU time
of the command and everything it started (user + system, from the waited children's
rusage), and the fork/exec ratios.  The flight is the same both ways (its summary line is
compared).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

COMMAND = [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", "bend45",
           "--start", "4.5,0.35,90", "--mode", "lockstep", "--duration", "3", "--no-record"]


def fly(way: str) -> tuple[float, float, str]:
    """(wall time [s], CPU time [s], the summary's flight lines) of one run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.monotonic()
    proc = subprocess.run(COMMAND, env={**os.environ, "HOVERCRAFT_NODE_START": way},
                          capture_output=True, text=True, timeout=300)
    wall = time.monotonic() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    flight = "\n".join(line for line in proc.stdout.splitlines()
                       if line.startswith(("outcome:", "saccades:", "minimum wall")))
    if not flight:
        raise SystemExit(f"bench_node_start: {way}: no summary:\n{proc.stdout}{proc.stderr}")
    return wall, cpu, flight


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per way (default 5)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs: {args.runs} is not a positive count")
    results: dict[str, list[tuple[float, float, str]]] = {"fork": [], "exec": []}
    for _ in range(args.runs):
        for way in results:
            results[way].append(fly(way))
    flights = {r[2] for rs in results.values() for r in rs}
    if len(flights) != 1:
        raise SystemExit(f"bench_node_start: the flights differ:\n{flights}")
    med = {way: (statistics.median(r[0] for r in rs), statistics.median(r[1] for r in rs))
           for way, rs in results.items()}
    for way, (wall, cpu) in med.items():
        print(f"{way}: wall {wall:.2f} s, CPU {cpu:.2f} s (medians of {args.runs})")
    print(f"fork/exec: wall {med['fork'][0] / med['exec'][0]:.2f}, "
          f"CPU {med['fork'][1] / med['exec'][1]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
