"""Benchmark of realtime mode's control deadlines, measured by a subscriber.

Flies ``--runs`` consecutive realtime flights of ``--duration`` simulated seconds along a
straight corridor through the whole graph (``hovercraft graph --mode realtime``) with the
recorder on, and counts for each the control periods that missed their deadline: tick k
missed when the ``cmd_wrench`` stamped t_k had not arrived at an independent subscriber
before the ``/clock`` of tick k+1 (the simulator then steps with an older command).  It
also prints the longest run of consecutive misses, the machine's load average before and
after each run, and the lines of the graph's own summary about deadlines and the
watchdog.

Usage: ``python bench/bench_realtime.py [--runs 5] [--duration 60] [-- extra graph flags]``.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_graph
from bench_graph import graph_run, straight_world


class ReceiveTimeProbe(bench_graph.Probe):
    """The bench's probe, timing each message by when this process's middleware received
    it (``received_timestamp``), not by when its callback ran: the probe runs at normal
    priority beside the graph's realtime nodes, and its callbacks can be late by tens of
    milliseconds under load, which would count as misses of the graph."""

    def __init__(self, domain: int) -> None:
        from geometry_msgs.msg import WrenchStamped
        from rosgraph_msgs.msg import Clock

        from hovercraft_autopilot.messages import time_ns

        super().__init__(domain)
        for sub in list(self.node.subscriptions):
            if sub.topic_name in ("/clock", f"{bench_graph.NS}/cmd_wrench"):
                self.node.destroy_subscription(sub)
        self.node.create_subscription(Clock, "/clock", lambda m, i: self.clock.append(
            (i["received_timestamp"] * 1e-9, time_ns(m.clock))), bench_graph.DEEP)
        self.node.create_subscription(
            WrenchStamped, f"{bench_graph.NS}/cmd_wrench", lambda m, i: self.cmd.append(
                (i["received_timestamp"] * 1e-9, time_ns(m.header.stamp))), bench_graph.DEEP)


bench_graph.Probe = ReceiveTimeProbe    # graph_run builds this probe


def longest_burst(probe: object) -> int:
    """The longest run of consecutive missed periods."""
    arrival: dict[int, float] = {}
    for at, stamp in probe.cmd:  # type: ignore[attr-defined]
        arrival.setdefault(stamp, at)
    best = run = 0
    clock = probe.clock  # type: ignore[attr-defined]
    for (_, stamp), (next_at, _) in itertools.pairwise(clock):
        at = arrival.get(stamp)
        run = run + 1 if at is None or at > next_at else 0
        best = max(best, run)
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--duration", type=float, default=60.0, help="simulated s per run")
    parser.add_argument("extra", nargs="*", help="more flags for hovercraft graph")
    args = parser.parse_args(argv)
    shares = []
    with tempfile.TemporaryDirectory() as tmp:
        world = straight_world(Path(tmp) / "straight.yaml")
        for i in range(args.runs):
            load_before = os.getloadavg()[0]
            flags = ["--world", str(world), "--start", "4.5,0.35,90", "--mode", "realtime",
                     "--duration", str(args.duration), "--out", str(Path(tmp) / f"run{i}"),
                     *args.extra]
            with graph_run(flags) as p:
                missed, ticks = p.missed_share()
                share = 100.0 * missed / max(ticks, 1)
                shares.append(share)
                own = [line for line in p.summary.splitlines()
                       if "deadline" in line or "watchdog" in line]
                print(f"run {i + 1}: {missed} of {ticks} periods missed ({share:.2f} %), "
                      f"longest burst {longest_burst(p)}, RTF {p.real_time_factor():.3f}, "
                      f"load average {load_before:.2f} -> {os.getloadavg()[0]:.2f}"
                      + (f"; graph: {'; '.join(own)}" if own else ""), flush=True)
    print(f"missed deadlines over {args.runs} runs: median {statistics.median(shares):.2f} %, "
          f"worst {max(shares):.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
