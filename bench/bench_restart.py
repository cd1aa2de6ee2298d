"""What a node's restart costs the realtime graph: warm (its standby released) against cold
(``python -m`` at the restart's time), in the kill flight of test/test_faults.py.

    python bench/bench_restart.py --flights 4
    python bench/busy_load.py --procs 2 --seconds 900 &  python bench/bench_restart.py --flights 4

Each flight: ``hovercraft graph --world bend45 --start 4.5,0.35,90 --mode realtime
--duration 5.5 --faults F``, the heading lock killed at 1.0 s and restarted at 1.5 s, the
intersaccadic node killed at 3.5 s and restarted at 4.0 s (seconds of flight), warm and cold
alternating.  Per flight: from each restart to the first command of the new process the
thrust arbiter received (its ``is back`` line: the command's stamp, seconds of flight), how
many times the arbiter judged an input silent besides the two kills (a node starved by the
restart's start-up), the control periods that missed their deadline (the simulator's count)
and the outcome; then the median and range of each, per kind.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
#: [s] of flight, as test_faults.py's kill flight (its duration ends on the first straight)
FAULTS = {"heading_lock": (1.0, 1.5), "intersaccadic": (3.5, 4.0)}
DURATION = 5.5
ORIGIN = 1.0                #: [s] the stamp of tick 0 (the simulator's clock_origin)
BACK = re.compile(r"\]: (\w+)/cmd is back \(silent since [\d.]+ s\): its first command, "
                  r"stamped (\d+\.\d+)")


def fly(kind: str, out: Path) -> dict[str, float | int | str]:
    """One kill flight with restarts of ``kind`` (warm or cold), its figures."""
    out.mkdir(parents=True)
    faults = out / "faults.yaml"
    faults.write_text(yaml.safe_dump({"nodes": {
        node: {"kill_at": kill, "restart_at": restart, "restart": kind}
        for node, (kill, restart) in FAULTS.items()}}))
    subprocess.run([sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", "bend45",
                    "--start", "4.5,0.35,90", "--mode", "realtime", "--duration", str(DURATION),
                    "--out", str(out / "run"), "--faults", str(faults)],
                   capture_output=True, text=True, timeout=300, cwd=ROOT, check=False)
    run = out / "run"
    restarts = {e["node"]: e["flight_time"] for e in json.loads((run / "faults.json").read_text())
                if e["action"] == "restart"}
    arbiter = (run / "logs" / "thrust_arbiter.log").read_text()
    first: dict[str, float] = {}
    for node, stamp in BACK.findall(arbiter):
        first.setdefault(node, float(stamp) - ORIGIN)
    simulator = (run / "logs" / "simulator.log").read_text()
    missed = re.search(r"realtime: (\d+) of \d+ control periods missed", simulator)
    ended = re.search(r"flight ended: (\w+) after", simulator)
    return {**{node: first.get(node, float("nan")) - restarts[node] for node in FAULTS},
            "silences": arbiter.count("has fallen silent") - len(FAULTS),
            "missed": int(missed.group(1)) if missed else -1,
            "outcome": ended.group(1) if ended else "none"}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--flights", type=int, default=4, help="flights of each kind")
    args = parser.parse_args(argv)
    rows: dict[str, list[dict]] = {"warm": [], "cold": []}
    with tempfile.TemporaryDirectory(prefix="bench_restart_") as tmp:
        for i in range(args.flights):
            for kind in rows:
                row = fly(kind, Path(tmp) / f"{kind}{i}")
                rows[kind].append(row)
                print(kind, i, {k: round(v, 3) if isinstance(v, float) else v
                                for k, v in row.items()}, flush=True)
    for kind, got in rows.items():
        parts = [kind]
        for node in FAULTS:
            values = [r[node] for r in got]
            parts.append(f"{node} restart -> first command median "
                         f"{statistics.median(values):.2f} s ({min(values):.2f}-"
                         f"{max(values):.2f})")
        parts.append(f"other silences {[r['silences'] for r in got]}")
        parts.append(f"missed deadlines {[r['missed'] for r in got]}")
        parts.append(f"outcomes {sorted({r['outcome'] for r in got})}")
        print("; ".join(parts))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
