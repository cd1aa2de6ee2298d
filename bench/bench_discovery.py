"""How long ROS discovery takes for a graph's processes on this host (Fast DDS, LOCALHOST).

    python bench/bench_discovery.py --part start --runs 3
    python bench/bench_discovery.py --part join --runs 3

``start``: six rclpy processes, each with one publisher, started 0.3 s apart while a watcher
runs; per run, how long after the last start the watcher has seen every publisher, with the
graph's Fast DDS profile (:data:`~hovercraft_sim.commands.graph.processes.DISCOVERY_PROFILE`)
and without it (the middleware's defaults), alternating.

``join``: five such processes run; a sixth joins and waits until it sees all five: started
as ``python -m`` against forked from the graph's spawner, alternating (the profile on).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

PUBLISHER = textwrap.dedent("""
    import sys, rclpy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node("pub" + sys.argv[1])
    node.create_publisher(String, "/bench_x" + sys.argv[1], 10)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    while True:
        executor.spin_once(timeout_sec=0.1)
""")
JOINER = textwrap.dedent("""
    import time

    def main():
        import rclpy
        rclpy.init()
        node = rclpy.create_node("joiner")
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        start = time.monotonic()
        while not all(node.count_publishers(f"/bench_x{i}") >= 1 for i in range(5)):
            executor.spin_once(timeout_sec=0.01)
        print(f"{time.monotonic() - start:.3f}", flush=True)
        return 0

    if __name__ == "__main__":
        raise SystemExit(main())
""")


def environment(work: Path, domain: int, profile: bool) -> dict[str, str]:
    from hovercraft_sim.commands.graph.processes import PROFILE_VARIABLES, ros_environment

    env = ros_environment(domain, work)
    if not profile:
        for name in PROFILE_VARIABLES:
            env.pop(name, None)
    env["PYTHONPATH"] = os.pathsep.join([str(work), *filter(None, [env.get("PYTHONPATH")])])
    return env


def start_run(work: Path, domain: int, profile: bool) -> float:
    """Seconds from the last of six starts until the watcher sees every publisher."""
    env = environment(work, domain, profile)
    watcher = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent("""
            import sys, time, rclpy
            rclpy.init()
            node = rclpy.create_node("watcher")
            ex = rclpy.executors.SingleThreadedExecutor(); ex.add_node(node)
            print("up", flush=True)
            sys.stdin.readline()
            while not all(node.count_publishers(f"/bench_x{i}") >= 1 for i in range(6)):
                ex.spin_once(timeout_sec=0.01)
            print(f"{time.monotonic():.6f}", flush=True)
        """)], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert watcher.stdout.readline().strip() == "up"
    watcher.stdin.write("go\n")
    watcher.stdin.flush()
    publishers = []
    try:
        for i in range(6):
            publishers.append(subprocess.Popen([sys.executable, "-c", PUBLISHER, str(i)],
                                               env=env))
            last = time.monotonic()
            if i < 5:
                time.sleep(0.3)
        seen = float(watcher.stdout.readline())
    finally:
        for p in [*publishers, watcher]:
            p.kill()
            p.wait()
    return seen - last


def join_runs(work: Path, domain: int, runs: int) -> dict[str, list[float]]:
    from hovercraft_sim.commands.graph.processes import _child_setup
    from hovercraft_sim.commands.graph.spawner import Spawner

    (work / "bench_joiner.py").write_text(JOINER)
    env = environment(work, domain, True)
    publishers = [subprocess.Popen([sys.executable, "-c", PUBLISHER, str(i)], env=env)
                  for i in range(5)]
    spawner = Spawner(env, work, _child_setup(0))
    out: dict[str, list[float]] = {"python -m": [], "forked": []}
    try:
        time.sleep(4.0)                 # the five have discovered each other
        for k in range(runs):
            for way in out:
                log = work / f"join_{k}_{way[0]}.log"
                log.write_bytes(b"")
                if way == "forked":
                    spawner.spawn("bench_joiner", [], log, spawner.group, 0).wait(120)
                else:
                    with open(log, "wb") as f:
                        subprocess.run([sys.executable, "-m", "bench_joiner"], env=env,
                                       stdout=f, timeout=120, check=True)
                out[way].append(float(log.read_text().split()[-1]))
    finally:
        for p in publishers:
            p.kill()
            p.wait()
        spawner.close()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("start", "join"), default="start")
    parser.add_argument("--runs", type=int, default=3, help="runs per way (default 3)")
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS domain (default: a free one reserved for the run)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs: {args.runs} is not a positive count")
    from hovercraft_sim.commands.graph.processes import reserve_domain

    with tempfile.TemporaryDirectory(prefix="bench-discovery-") as tmp, \
            reserve_domain(args.domain_id) as domain:
        work = Path(tmp)
        if args.part == "start":
            res: dict[str, list[float]] = {"graph profile": [], "middleware default": []}
            for _ in range(args.runs):
                for way in res:
                    res[way].append(start_run(work, domain, way == "graph profile"))
        else:
            res = join_runs(work, domain, args.runs)
    for way, values in res.items():
        print(f"{way}: " + ", ".join(f"{v:.2f}" for v in values)
              + f" s (median {statistics.median(values):.2f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
