"""Benchmark of realtime mode's control deadlines and start, measured by a subscriber.

Flies ``--flights`` realtime flights of ``--duration`` simulated seconds along a straight
corridor through the whole graph (``hovercraft graph --mode realtime``) in each of three
configurations, interleaved (recorded, unrecorded: ``--no-record``, composed:
``--composed``, then again), and reports for each configuration the three numbers of a
clean realtime start (docs/benchmarks.md, "A clean realtime start"):

* **first 2 s**: ticks of the first 2 simulated seconds without their command (tick k
  missed when the ``cmd_wrench`` stamped t_k was sent after the ``imu`` reading of tick k+1,
  the first message the simulator sends once it has stepped tick k: it then stepped with an
  older command);
* **idle**: times the arbiter's watchdog fell to idle during the flight (a change of
  ``thrust_arbiter/active`` to ``idle (...)`` before ``sim/outcome``);
* **missed**: the share of the flight's control periods that missed their deadline.

Criteria: 0 ticks without their command in the first 2 s, the watchdog never at idle,
at most 0.1 % missed deadlines, in every flight.  It also prints each flight's longest run
of consecutive misses, its real-time factor and the machine's load average before and
after it.  Times are the send times the messages carry (``source_timestamp``, the host's
one clock), not when this process received them: the probe is a participant of its own
that discovers the graph's endpoints while the graph starts, and one that matched a writer
after its first messages receives them later, together (a composed graph's 300-odd
endpoints took the probe 0.2-1.2 s after tick 0 on a loaded machine: its receive times of
the first ticks were one burst, and it judged ticks missed that the simulator had stepped
with their command).  A flight whose first tick (``trajectory.csv``, the graph's monitor,
which the release waits for) the probe did not receive is flagged ``probe matched late``,
and its first 2 s are judged from the ticks the probe has; each line also prints the
graph's own counts (``/diagnostics``), the simulator's view of every tick.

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
import re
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


class SendTimeProbe(bench_graph.Probe):
    """The bench's probe, timing each message by when its writer sent it
    (``source_timestamp``), neither by when its callback ran (the probe runs at normal
    priority beside the graph's realtime nodes, its callbacks tens of milliseconds late under
    load) nor by when it arrived here (late, together, for what was sent before the probe's
    reader matched its writer).  ``clock`` holds (send time [s], stamp [ns]) of each tick's
    ``imu`` reading (the first message the simulator sends at every tick, once it has
    stepped the one before); ``cmd`` of each ``cmd_wrench``.  It also follows the arbiter's
    active sources and the outcome (latched)."""

    def __init__(self, domain: int) -> None:
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Imu
        from std_msgs.msg import String

        from hovercraft_autopilot.messages import time_ns

        super().__init__(domain)
        for sub in list(self.node.subscriptions):      # what this probe does not time
            self.node.destroy_subscription(sub)
        self.node.create_subscription(Imu, f"{bench_graph.NS}/imu", lambda m, i: self.clock.append(
            (i["source_timestamp"] * 1e-9, time_ns(m.header.stamp))), bench_graph.DEEP)
        self.node.create_subscription(
            WrenchStamped, f"{bench_graph.NS}/cmd_wrench", lambda m, i: self.cmd.append(
                (i["source_timestamp"] * 1e-9, time_ns(m.header.stamp))), bench_graph.DEEP)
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


bench_graph.Probe = SendTimeProbe    # graph_run builds this probe


def first_sent(timed: list[tuple[float, int]]) -> dict[int, float]:
    """stamp [ns] -> the first send time [s] of a message so stamped (tick 0 may be sent
    again while it is unanswered)."""
    out: dict[int, float] = {}
    for at, stamp in timed:
        out[stamp] = min(at, out.get(stamp, at))
    return out


def tick_times(probe: object) -> list[tuple[int, float]]:
    """(stamp [ns], send time [s]) of each tick the probe heard, in stamp order."""
    return sorted(first_sent(probe.clock).items())  # type: ignore[attr-defined]


def missed_ticks(probe: object) -> list[int]:
    """The stamps [ns] of the ticks that missed their deadline, in order: the command sent
    after the next tick's first message, or never."""
    sent = first_sent(probe.cmd)  # type: ignore[attr-defined]
    return [stamp for (stamp, _), (_, next_at) in itertools.pairwise(tick_times(probe))
            if sent.get(stamp) is None or sent[stamp] > next_at]


def longest_burst(probe: object) -> int:
    """The longest run of consecutive missed periods."""
    missed = set(missed_ticks(probe))
    best = run = 0
    for stamp, _ in tick_times(probe)[:-1]:
        run = run + 1 if stamp in missed else 0
        best = max(best, run)
    return best


def graph_share(summary: str) -> float:
    """The graph's own share [%] of missed control periods (its realtime summary line: the
    simulator's count on ``/diagnostics``), NaN when the line is missing."""
    found = re.search(r"realtime: (\d+) of (\d+) control periods missed", summary)
    if found is None or int(found.group(2)) == 0:
        return float("nan")
    return 100.0 * int(found.group(1)) / int(found.group(2))


def graph_first_tick(out: Path) -> int | None:
    """The stamp [ns] of the flight's first tick, from the graph's ``trajectory.csv`` (its
    monitor misses none: the release waits for its subscription)."""
    try:
        return int((out / "trajectory.csv").read_text().splitlines()[1].split(",")[0])
    except (OSError, IndexError, ValueError):
        return None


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


def start_missed(probe: object, first: int) -> list[float]:
    """The ticks of the first :data:`START_WINDOW` simulated seconds from the tick stamped
    ``first`` [ns] that missed, as seconds after it."""
    return [(s - first) * 1e-9 for s in missed_ticks(probe)
            if s - first < START_WINDOW * 1e9]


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
    results: dict[str, list[tuple[int, int, float, bool, float]]] = {
        c: [] for c in args.configs}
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
                heard = tick_times(p)
                missed, ticks = len(missed_ticks(p)), max(len(heard) - 1, 0)
                share = 100.0 * missed / max(ticks, 1)
                first = graph_first_tick(Path(tmp) / f"{config}{i}")
                late = not heard or first is None or heard[0][0] > first
                if first is None:
                    first = heard[0][0] if heard else 0
                early = start_missed(p, first)
                row = (len(early), idle_falls(p.active), share, late, graph_share(p.summary))
                results[config].append(row)
                own = [line for line in p.summary.splitlines()
                       if "deadline" in line or "watchdog" in line]
                print(f"{config} flight {i + 1}: first {START_WINDOW:g} s: {row[0]} ticks "
                      f"without their command; watchdog idle {row[1]} times; {missed} of "
                      f"{ticks} periods missed ({share:.2f} %), longest burst "
                      f"{longest_burst(p)}, RTF {p.real_time_factor():.3f}, load average "
                      f"{load_before:.2f} -> {os.getloadavg()[0]:.2f}"
                      + (f"; graph: {'; '.join(own)}" if own else ""), flush=True)
                if late:
                    print(f"  probe matched late: its first tick "
                          f"{(heard[0][0] - first) * 1e-9 if heard else float('nan'):.2f} s "
                          "after the flight's, the ticks before it unjudged", flush=True)
                idle = idle_states(p.active)
                if early or idle:
                    print(f"  missed in the first {START_WINDOW:g} s at "
                          f"{', '.join(f'{t:.2f}' for t in early) or '-'} s; idle: "
                          f"{'; '.join(idle) or '-'}", flush=True)
    print(f"\n{'configuration':<12} {'flights':>7} {'first 2 s (max)':>16} "
          f"{'idle (max)':>11} {'missed % (median, worst)':>25}  clean  probe late  "
          "graph's own missed % (median, worst)")
    for config, rows in results.items():
        first, idle, shares = (max(r[0] for r in rows), max(r[1] for r in rows),
                               [r[2] for r in rows])
        clean = sum(r[0] <= CRITERIA[0] and r[1] <= CRITERIA[1] and r[2] <= CRITERIA[2]
                    for r in rows)
        print(f"{config:<12} {len(rows):>7} {first:>16} {idle:>11} "
              f"{statistics.median(shares):>12.2f}, {max(shares):>9.2f}  {clean}/{len(rows)}"
              f"  {sum(r[3] for r in rows):>10}  {statistics.median(r[4] for r in rows):.2f}, "
              f"{max(r[4] for r in rows):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
