"""Soak of the realtime node graph: memory, open files and CPU of every node process.

Flies ``hovercraft graph --mode realtime`` for ``--minutes`` (default 30) of wall time,
flight after flight, the worlds of ``--worlds`` in turn (default: a straight corridor long
enough for a ``--flight`` of 10 minutes, then bend45 and the S-turn), each flight until its
outcome or ``--flight`` seconds.  Every ``--every`` seconds it samples each node process of
the flight (``pids.json``; the command's own process, which holds the monitor, too) from
/proc: resident memory (VmRSS), open file descriptors and CPU time (utime + stime).

For each flight and process it prints the values at the start (the first sample after
``--warmup`` seconds: imports, the kernels and discovery are done) and at the end (the last
sample before the flight's outcome), the CPU share of the first and last ``--window``
seconds, and flags growth:

* RSS: more than ``--rss-growth`` MB *and* 5 % above the start;
* open files: any more than at the start;
* CPU: the last window's share above 1.5 times the first's plus 2 percentage points.

Exit status 0 when nothing grew, 1 when something did (or a flight failed to start).

Usage: ``python bench/soak.py [--minutes 30] [--flight 600] [--worlds soak,bend45,s_turn]
[--no-record] [--out DIR]``.  Linux only (/proc).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

#: the generated long corridor's name in --worlds
SOAK = "soak"
#: the start of each world [x, y, psi_deg]
STARTS = {SOAK: "4.5,0.35,90", "bend45": "4.5,0.35,90", "s_turn": "0.5,0.35,45"}
PAGE = os.sysconf("SC_PAGE_SIZE")
TICKS = os.sysconf("SC_CLK_TCK")


def soak_world(path: Path, seconds: float) -> Path:
    """A straight corridor 1 m wide, long enough for ``seconds`` at 0.6 m/s (no exit
    reached in the flight)."""
    length = round(0.6 * seconds + 20.0)
    doc = {"name": "soak_straight", "description": "straight corridor for the soak",
           "bounds": [0.0, -1.0, 10.0, length + 1.0],
           "walls": [{"points": [[4.0, length], [4.0, 0.0], [5.0, 0.0], [5.0, length]]}],
           "exits": [[[4.0, length - 0.5], [5.0, length - 0.5]]], "corridor_axis_deg": 90.0}
    path.write_text(yaml.safe_dump(doc))
    return path


@dataclass
class Sample:
    """One look at a process: wall time [s], RSS [MB], open files, CPU time [s]."""

    at: float
    rss: float
    fds: int
    cpu: float


def sample(pid: int) -> Sample | None:
    """The process's numbers from /proc, None when it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        rss_pages = int(Path(f"/proc/{pid}/statm").read_text().split()[1])
        fds = len(os.listdir(f"/proc/{pid}/fd"))
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    fields = stat.rsplit(")", 1)[1].split()
    cpu = (int(fields[11]) + int(fields[12])) / TICKS      # utime, stime
    return Sample(time.monotonic(), rss_pages * PAGE / 1e6, fds, cpu)


@dataclass
class Track:
    """The samples of one process over one flight."""

    name: str
    pid: int
    samples: list[Sample] = field(default_factory=list)

    def window_share(self, first: bool, seconds: float) -> float:
        """CPU share [%] over the first (or last) ``seconds`` of the samples."""
        s = self.samples
        if len(s) < 2:
            return float("nan")
        if first:
            a = s[0]
            b = next((x for x in s if x.at - a.at >= seconds), s[-1])
        else:
            b = s[-1]
            a = next((x for x in reversed(s) if b.at - x.at >= seconds), s[0])
        return 100.0 * (b.cpu - a.cpu) / (b.at - a.at) if b.at > a.at else float("nan")


def growth(t: Track, args: argparse.Namespace) -> list[str]:
    """What grew over the flight (see the module docstring)."""
    if len(t.samples) < 2:
        return []
    a, b = t.samples[0], t.samples[-1]
    out = []
    if b.rss - a.rss > args.rss_growth and b.rss > 1.05 * a.rss:
        out.append(f"RSS +{b.rss - a.rss:.1f} MB")
    if b.fds > a.fds:
        out.append(f"open files +{b.fds - a.fds}")
    first, last = t.window_share(True, args.window), t.window_share(False, args.window)
    if last > 1.5 * first + 2.0:
        out.append(f"CPU {first:.1f} -> {last:.1f} %")
    return out


def fly(world: str, world_arg: str, seconds: float, out: Path,
        args: argparse.Namespace) -> tuple[list[Track], str]:
    """One realtime flight of at most ``seconds``, sampled: its tracks and its outcome."""
    cmd = [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", world_arg,
           "--start", STARTS.get(world, STARTS["bend45"]), "--mode", "realtime",
           "--duration", f"{seconds:.1f}", "--out", str(out), "--isolate",
           "--wall-timeout", f"{seconds + 120:.0f}"]
    if args.no_record:
        cmd.append("--no-record")
    log = open(out.parent / f"{out.name}.log", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True)
    started = time.monotonic()
    tracks: dict[int, Track] = {proc.pid: Track("hovercraft graph", proc.pid)}
    path = out.parent / f"{out.name}.log"
    while proc.poll() is None:
        time.sleep(min(args.every, 1.0))
        if "outcome:" in path.read_text():
            continue        # the flight is over: the rest is the summary and the stop
        pids = out / "pids.json"
        if pids.exists():
            try:
                for name, pid in json.loads(pids.read_text()).items():
                    tracks.setdefault(pid, Track(name, pid))
            except json.JSONDecodeError:
                pass            # being written
        now = time.monotonic()
        if now - started < args.warmup:
            continue
        for t in tracks.values():
            if t.samples and now - t.samples[-1].at < args.every - 0.5:
                continue
            s = sample(t.pid)
            if s is not None:
                t.samples.append(s)
    log.close()
    text = path.read_text()
    outcome = next((line for line in text.splitlines() if line.startswith("outcome:")),
                   f"no outcome (exit {proc.returncode})")
    return list(tracks.values()), outcome


def report(flight: int, world: str, outcome: str, tracks: list[Track],
           args: argparse.Namespace) -> int:
    """Print one flight's table; returns the number of processes that grew."""
    print(f"\nflight {flight}: {world}: {outcome}")
    print(f"{'process':24} {'RSS MB start':>12} {'end':>7} {'files':>6} {'end':>4} "
          f"{'CPU % first':>11} {'last':>6} {'s':>6}  growth")
    grew = 0
    for t in sorted(tracks, key=lambda t: t.name):
        if len(t.samples) < 2:
            print(f"{t.name:24} (fewer than two samples)")
            continue
        a, b = t.samples[0], t.samples[-1]
        g = growth(t, args)
        grew += bool(g)
        print(f"{t.name:24} {a.rss:12.1f} {b.rss:7.1f} {a.fds:6d} {b.fds:4d} "
              f"{t.window_share(True, args.window):11.1f} "
              f"{t.window_share(False, args.window):6.1f} {b.at - a.at:6.0f}  "
              f"{', '.join(g) or '-'}", flush=True)
    return grew


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--minutes", type=float, default=30.0, help="wall time of the soak")
    p.add_argument("--flight", type=float, default=600.0,
                   help="longest flight [s] (the long corridor's length follows it)")
    p.add_argument("--worlds", default=f"{SOAK},bend45,s_turn",
                   help=f"worlds flown in turn ({SOAK}: the generated long corridor)")
    p.add_argument("--every", type=float, default=5.0, help="seconds between two samples")
    p.add_argument("--warmup", type=float, default=20.0,
                   help="seconds of each flight before the first sample")
    p.add_argument("--window", type=float, default=30.0, help="CPU share window [s]")
    p.add_argument("--rss-growth", type=float, default=5.0, help="RSS growth flagged [MB]")
    p.add_argument("--no-record", action="store_true", help="fly without the recorder")
    p.add_argument("--out", help="keep the flights' outputs here (default: a temp dir)")
    args = p.parse_args(argv)
    if not sys.platform.startswith("linux"):
        print("soak: needs Linux (/proc)", file=sys.stderr)
        return 2
    worlds = [w.strip() for w in args.worlds.split(",") if w.strip()]
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="hovercraft-soak-"))
    root.mkdir(parents=True, exist_ok=True)
    long_world = soak_world(root / "soak_straight.yaml", args.flight)
    end = time.monotonic() + 60.0 * args.minutes
    print(f"soak: {args.minutes:g} min of realtime flights over {', '.join(worlds)} "
          f"(outputs in {root}); load average {os.getloadavg()[0]:.2f}", flush=True)
    grew, flight, k = 0, 0, 0
    while True:
        left = end - time.monotonic()
        if left < args.warmup + 15.0 + 30.0:      # start-up, and a flight worth sampling
            break
        world = worlds[k % len(worlds)]
        k += 1
        flight += 1
        seconds = min(args.flight, left - 15.0)      # the start-up takes ~10-15 s
        tracks, outcome = fly(world, str(long_world) if world == SOAK else world, seconds,
                              root / f"flight_{flight:03d}", args)
        grew += report(flight, world, outcome, tracks, args)
    print(f"\nsoak: {flight} flights; load average {os.getloadavg()[0]:.2f}; "
          f"{grew} process(es) grew" if grew else
          f"\nsoak: {flight} flights; load average {os.getloadavg()[0]:.2f}; nothing grew")
    return 1 if grew else 0


if __name__ == "__main__":
    raise SystemExit(main())
