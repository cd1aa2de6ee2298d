"""Benchmark of the node graph, measured by a subscriber (not the publisher).

* lockstep: real-time factor of the S-turn flight (0.5 m, 0.35 m, 45 deg) through the
  whole graph (``hovercraft graph --mode lockstep``), as its monitor node measures it (the
  flight's simulated time / the wall time between the first and the last
  ``ground_truth/odom`` it received); median of ``--runs``; the same on a longer flight (a
  straight corridor, ``--long`` simulated seconds) for the steady state.  Each flight is
  flown side by side with the nodes as separate processes (the default, each on rclpy's
  events executor), as separate processes on rclpy's single-threaded executor
  (``HOVERCRAFT_EXECUTOR=single``) and composed in one process (``--composed``),
  alternating run by run, and each median's ratio to the first layout's printed
  (``--layouts`` chooses and orders them).
  No other subscriber runs meanwhile: one more process woken at every tick slows the graph;
* realtime: the rate of each ``eye/*`` topic (nominal 12 Hz) and the share of control
  periods that missed their deadline: tick k missed when the ``cmd_wrench`` stamped t_k had
  not arrived before the ``/clock`` of tick k+1 (the simulator then steps with an older
  command).

Usage: ``python bench/bench_graph.py [--runs 3] [--long 30] [--realtime 30] [--layouts
processes,single,composed]`` (``--realtime 0``: no realtime flight).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import rclpy
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Range

from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.messages import time_ns
from hovercraft_autopilot.nodes.process import EXECUTOR_ENV
from hovercraft_sim.commands.graph import reserve_domain, ros_environment

NS = "/hovercraft"
DEEP = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)


class Probe:
    """Arrival times (wall, monotonic [s]) of /clock, cmd_wrench and the eye topics."""

    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=domain)
        self.node = rclpy.create_node("bench_probe", context=self.context)
        self.clock: list[tuple[float, int]] = []
        self.cmd: list[tuple[float, int]] = []
        self.eye: dict[str, list[float]] = {n: [] for n in FACET_NAMES}
        self.node.create_subscription(Clock, "/clock", lambda m: self.clock.append(
            (time.monotonic(), time_ns(m.clock))), DEEP)
        self.node.create_subscription(WrenchStamped, f"{NS}/cmd_wrench", lambda m: self.cmd.append(
            (time.monotonic(), time_ns(m.header.stamp))), DEEP)
        for name in FACET_NAMES:
            self.node.create_subscription(Range, f"{NS}/eye/{name}",
                                          lambda m, n=name: self.eye[n].append(time.monotonic()),
                                          DEEP)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_while(self, proc: subprocess.Popen) -> None:
        """Spin until the graph process ends."""
        while proc.poll() is None:
            self.executor.spin_once(timeout_sec=0.01)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def real_time_factor(self) -> float:
        """Simulated seconds per wall second between the first and the last /clock."""
        (w0, s0), (w1, s1) = self.clock[0], self.clock[-1]
        return (s1 - s0) * 1e-9 / (w1 - w0)

    def eye_rates(self) -> dict[str, float]:
        """Measured rate [Hz] of each eye topic."""
        return {n: (len(t) - 1) / (t[-1] - t[0]) for n, t in self.eye.items() if len(t) > 1}

    def missed_share(self) -> tuple[int, int]:
        """(missed, ticks): ticks whose command arrived after the next tick's clock."""
        arrival = {}
        for at, stamp in self.cmd:
            arrival.setdefault(stamp, at)
        missed = 0
        for (_, stamp), (next_at, _) in zip(self.clock, self.clock[1:], strict=False):
            at = arrival.get(stamp)
            if at is None or at > next_at:
                missed += 1
        return missed, len(self.clock) - 1


@contextlib.contextmanager
def graph_run(args: list[str]) -> Iterator[Probe]:
    """Run ``hovercraft graph`` with ``args`` on a domain of its own, probed."""
    with reserve_domain(None) as domain:
        probe = Probe(domain)
        try:
            with tempfile.TemporaryDirectory() as tmp:
                env = ros_environment(domain, Path(tmp))
                cmd = [sys.executable, "-m", "hovercraft_sim.commands.graph", *args,
                       "--domain-id", str(domain)]
                proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)
                probe.spin_while(proc)
                probe.summary = proc.stdout.read() if proc.stdout else ""
            yield probe
        finally:
            probe.close()


def lockstep_rtf(args: list[str], env: dict[str, str] | None = None) -> tuple[float, str]:
    """(real-time factor, outcome line) of one lockstep ``hovercraft graph`` run; ``env``:
    variables added to this process's environment."""
    proc = subprocess.run([sys.executable, "-m", "hovercraft_sim.commands.graph", *args, "--mode",
                           "lockstep"], capture_output=True, text=True, timeout=900,
                          env={**os.environ, **(env or {})})
    found = re.search(r"real-time factor ([0-9.]+)", proc.stderr)
    if found is None:
        raise RuntimeError(f"no real-time factor in the output:\n{proc.stderr}")
    outcome = next((line for line in proc.stdout.splitlines() if line.startswith("outcome")), "")
    return float(found.group(1)), outcome


def straight_world(path: Path) -> Path:
    """A straight corridor 1 m wide and 40 m long (a flight that lasts)."""
    doc = {"name": "straight_1", "description": "straight corridor (benchmark)",
           "bounds": [0.0, -1.0, 10.0, 41.0],
           "walls": [{"points": [[4.0, 40.0], [4.0, 0.0], [5.0, 0.0], [5.0, 40.0]]}],
           "exits": [[[4.0, 39.5], [5.0, 39.5]]], "corridor_axis_deg": 90.0}
    path.write_text(yaml.safe_dump(doc))
    return path


#: how the nodes run: name -> (extra flags of ``hovercraft graph``, extra environment)
LAYOUTS = {"processes": ([], {}), "single": ([], {EXECUTOR_ENV: "single"}),
           "composed": (["--composed"], {})}


def compare(label: str, args: list[str], runs: int,
            layouts: tuple[str, ...] = tuple(LAYOUTS)) -> dict[str, float]:
    """Fly ``args`` ``runs`` times in each of ``layouts``, alternating; print each run, the
    medians and each one's ratio to the first layout's; returns {layout: median real-time
    factor}."""
    rtfs: dict[str, list[float]] = {name: [] for name in layouts}
    for i in range(runs):
        for name in layouts:
            extra, env = LAYOUTS[name]
            rtf, flight = lockstep_rtf([*args, *extra], env)
            rtfs[name].append(rtf)
            print(f"{label} lockstep, {name}, run {i + 1}: RTF {rtf:.2f} ({flight})",
                  flush=True)
    medians = {name: statistics.median(values) for name, values in rtfs.items()}
    first = layouts[0]
    print(f"{label} lockstep real-time factor, median of {runs}: " + ", ".join(
        f"{name} {m:.2f} ({', '.join(f'{v:.2f}' for v in rtfs[name])})"
        for name, m in medians.items()) + "; " + ", ".join(
        f"{name} / {first}: {medians[name] / medians[first]:.2f}" for name in layouts[1:]),
        flush=True)
    return medians


def layouts_argument(text: str) -> tuple[str, ...]:
    """``--layouts``: names of :data:`LAYOUTS`, comma-separated."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in LAYOUTS]
    if not names or unknown:
        raise argparse.ArgumentTypeError(f"{text!r}: give some of {', '.join(LAYOUTS)}")
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--long", type=float, default=30.0, help="long lockstep flight [s]")
    parser.add_argument("--realtime", type=float, default=30.0,
                        help="realtime flight [s] (0: none)")
    parser.add_argument("--layouts", type=layouts_argument, default=tuple(LAYOUTS),
                        help="how the nodes run, the ratios' reference first "
                             f"(default {','.join(LAYOUTS)})")
    args = parser.parse_args(argv)
    s_turn = ["--world", "s_turn", "--start", "0.5,0.35,45"]
    with tempfile.TemporaryDirectory() as tmp:
        compare("S-turn (recorded)", [*s_turn, "--out", tmp], args.runs, args.layouts)
        compare("S-turn (not recorded)", [*s_turn, "--no-record"], args.runs, args.layouts)
    with tempfile.TemporaryDirectory() as tmp:
        world = straight_world(Path(tmp) / "straight.yaml")
        straight = ["--world", str(world), "--start", "4.5,0.35,90"]
        compare(f"straight corridor {args.long:g} s (not recorded)",
                [*straight, "--duration", str(args.long), "--no-record"], args.runs,
                args.layouts)
        if args.realtime <= 0:
            return 0
        with graph_run([*straight, "--mode", "realtime", "--duration", str(args.realtime),
                        "--no-record"]) as p:
            rates = p.eye_rates()
            missed, ticks = p.missed_share()
            print(f"realtime {args.realtime:g} s: RTF {p.real_time_factor():.3f}; eye rates [Hz]: "
                  + ", ".join(f"{n} {r:.2f}" for n, r in rates.items()))
            print(f"realtime: {missed} of {ticks} control periods missed their deadline "
                  f"({100.0 * missed / ticks:.2f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
