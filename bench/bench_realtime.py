"""Benchmark of realtime mode's control deadlines and start, measured by a subscriber.

Flies ``--flights`` realtime flights of ``--duration`` simulated seconds along a straight
corridor through the whole graph (``hovercraft graph --mode realtime``) in each of three
configurations, interleaved (recorded, unrecorded: ``--no-record``, composed:
``--composed``, then again), and reports for each configuration the three numbers of a
clean realtime start (docs/benchmarks.md, "A clean realtime start"):

* **first 2 s**: ticks of the first 2 simulated seconds without their command (tick k
  missed when the ``cmd_wrench`` stamped t_k had not arrived at this independent subscriber
  before the ``/clock`` of tick k+1: the simulator then steps with an older command);
* **idle**: times the arbiter's watchdog fell to idle during the flight (a change of
  ``thrust_arbiter/active`` to ``idle (...)`` before ``sim/outcome``);
* **missed**: the share of the flight's control periods that missed their deadline.

Criteria: 0 ticks without their command in the first 2 s, the watchdog never at idle,
at most 0.1 % missed deadlines, in every flight.  It also prints each flight's longest run
of consecutive misses, its real-time factor and the machine's load average before and
after it.  Times are the middleware's receive times in this process (``received_timestamp``),
not when a callback ran: the probe runs at normal priority beside the graph's realtime
nodes.

Each flight's line also lists the ticks of its first 2 s that missed (seconds after the
first tick) and the arbiter's sources when it fell to idle.

Usage: ``python bench/bench_realtime.py [--flights 20] [--duration 30] [--world bend45
--start 4.6,0.35,75] [-- extra graph flags]``; with ``--configs recorded`` only that
configuration.  The default world is a straight corridor 40 m long (a flight that lasts
``--duration``); a shipped world's flight ends at its outcome.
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

#: [s] of simulated time from the first tick in which no tick may miss its command
START_WINDOW = 2.0
#: the configurations and their flags
CONFIGS = {"recorded": [], "unrecorded": ["--no-record"], "composed": ["--composed"]}
#: the criteria of a clean realtime start: ticks missed in the first 2 s, idle falls, and
#: the share of missed deadlines [%]
CRITERIA = (0, 0, 0.1)


class ReceiveTimeProbe(bench_graph.Probe):
    """The bench's probe, timing each message by when this process's middleware received
    it (``received_timestamp``), not by when its callback ran: the probe runs at normal
    priority beside the graph's realtime nodes, and its callbacks can be late by tens of
    milliseconds under load, which would count as misses of the graph.  It also follows
    the arbiter's active sources and the outcome (latched)."""

    def __init__(self, domain: int) -> None:
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import String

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
        latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.active: list[str] = []          #: thrust_arbiter/active before the outcome
        self.outcome: str | None = None
        self.node.create_subscription(String, f"{bench_graph.NS}/thrust_arbiter/active",
                                      self._on_active, latched)
        self.node.create_subscription(String, f"{bench_graph.NS}/sim/outcome",
                                      self._on_outcome, latched)

    def _on_active(self, m: object) -> None:
        if self.outcome is None:
            self.active.append(m.data)  # type: ignore[attr-defined]

    def _on_outcome(self, m: object) -> None:
        self.outcome = m.data  # type: ignore[attr-defined]


bench_graph.Probe = ReceiveTimeProbe    # graph_run builds this probe


def missed_ticks(probe: object) -> list[int]:
    """The stamps [ns] of the ticks that missed their deadline, in order."""
    arrival: dict[int, float] = {}
    for at, stamp in probe.cmd:  # type: ignore[attr-defined]
        arrival.setdefault(stamp, at)
    return [stamp for (_, stamp), (next_at, _) in itertools.pairwise(probe.clock)  # type: ignore[attr-defined]
            if arrival.get(stamp) is None or arrival[stamp] > next_at]


def longest_burst(probe: object) -> int:
    """The longest run of consecutive missed periods."""
    missed = set(missed_ticks(probe))
    best = run = 0
    for _, stamp in probe.clock[:-1]:  # type: ignore[attr-defined]
        run = run + 1 if stamp in missed else 0
        best = max(best, run)
    return best


def idle_falls(active: list[str]) -> int:
    """Changes of the arbiter's active sources to idle (its watchdog: a required input not
    live), its shutdown and deactivation apart."""
    falls = 0
    before = ""
    for now in active:
        if now.startswith("idle") and not before.startswith("idle") and \
                now not in ("idle (shut down)", "idle (inactive)"):
            falls += 1
        before = now
    return falls


def start_missed(probe: object) -> list[float]:
    """The ticks of the first :data:`START_WINDOW` simulated seconds that missed, as
    seconds after the first tick."""
    if not probe.clock:  # type: ignore[attr-defined]
        return []
    first = probe.clock[0][1]  # type: ignore[attr-defined]
    return [(s - first) * 1e-9 for s in missed_ticks(probe)
            if s - first < START_WINDOW * 1e9]


def start_misses(probe: object) -> int:
    """Ticks of the first :data:`START_WINDOW` simulated seconds that missed."""
    return len(start_missed(probe))


def idle_states(active: list[str]) -> list[str]:
    """The arbiter's sources at each fall to idle (:func:`idle_falls`)."""
    out = []
    before = ""
    for now in active:
        if now.startswith("idle") and not before.startswith("idle") and \
                now not in ("idle (shut down)", "idle (inactive)"):
            out.append(now)
        before = now
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--flights", type=int, default=20, help="flights per configuration")
    parser.add_argument("--duration", type=float, default=30.0, help="simulated s per flight")
    parser.add_argument("--configs", nargs="+", choices=sorted(CONFIGS), default=list(CONFIGS),
                        help="configurations to fly (default: all three, interleaved)")
    parser.add_argument("--world", default=None,
                        help="world to fly (default: the 40 m straight corridor)")
    parser.add_argument("--start", default="4.5,0.35,90", help="x,y,psi_deg of the start")
    parser.add_argument("extra", nargs="*", help="more flags for hovercraft graph")
    args = parser.parse_args(argv)
    if args.flights < 1:
        parser.error(f"--flights: {args.flights!r} is not positive")
    results: dict[str, list[tuple[int, int, float]]] = {c: [] for c in args.configs}
    with tempfile.TemporaryDirectory() as tmp:
        world = args.world or straight_world(Path(tmp) / "straight.yaml")
        print(f"world {world}, start {args.start}; load average {os.getloadavg()[0]:.2f}",
              flush=True)
        for i, config in itertools.product(range(args.flights), args.configs):
            load_before = os.getloadavg()[0]
            flags = ["--world", str(world), "--start", args.start, "--mode", "realtime",
                     "--duration", str(args.duration), "--out", str(Path(tmp) / f"{config}{i}"),
                     *CONFIGS[config], *args.extra]
            with graph_run(flags) as p:
                missed, ticks = len(missed_ticks(p)), max(len(p.clock) - 1, 0)
                share = 100.0 * missed / max(ticks, 1)
                row = (start_misses(p), idle_falls(p.active), share)
                results[config].append(row)
                own = [line for line in p.summary.splitlines()
                       if "deadline" in line or "watchdog" in line]
                print(f"{config} flight {i + 1}: first {START_WINDOW:g} s: {row[0]} ticks "
                      f"without their command; watchdog idle {row[1]} times; {missed} of "
                      f"{ticks} periods missed ({share:.2f} %), longest burst "
                      f"{longest_burst(p)}, RTF {p.real_time_factor():.3f}, load average "
                      f"{load_before:.2f} -> {os.getloadavg()[0]:.2f}"
                      + (f"; graph: {'; '.join(own)}" if own else ""), flush=True)
                early, idle = start_missed(p), idle_states(p.active)
                if early or idle:
                    print(f"  missed in the first {START_WINDOW:g} s at "
                          f"{', '.join(f'{t:.2f}' for t in early) or '-'} s; idle: "
                          f"{'; '.join(idle) or '-'}", flush=True)
    print(f"\n{'configuration':<12} {'flights':>7} {'first 2 s (max)':>16} "
          f"{'idle (max)':>11} {'missed % (median, worst)':>25}  clean")
    for config, rows in results.items():
        first, idle, shares = (max(r[0] for r in rows), max(r[1] for r in rows),
                               [r[2] for r in rows])
        clean = sum(r[0] <= CRITERIA[0] and r[1] <= CRITERIA[1] and r[2] <= CRITERIA[2]
                    for r in rows)
        print(f"{config:<12} {len(rows):>7} {first:>16} {idle:>11} "
              f"{statistics.median(shares):>12.2f}, {max(shares):>9.2f}  {clean}/{len(rows)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
