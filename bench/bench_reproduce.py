"""Wall time of ``hovercraft reproduce`` (quick and full) and of 500-run robustness maps.

    python bench/bench_reproduce.py [--skip-full] [--worlds bend45,lmaze_1.0] [--jobs N]

Each command runs in a fresh process (``python -m hovercraft_sim.commands.cli``) on all cores, its
output in a temporary directory; the script prints the wall time of each, the phases the
reproduction reports in results.json, the number of flights, and the machine's load
average before and after (the machine is shared: a load above the core count means the
figures are upper bounds).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(argv: list[str]) -> float:
    """Wall time [s] of ``hovercraft <argv>`` in a fresh process (exit status 0 or 1)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "hovercraft_sim.commands.cli", *argv], env=env,
                          capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    if proc.returncode not in (0, 1):
        raise SystemExit(f"hovercraft {' '.join(argv)} failed ({proc.returncode}):\n"
                         f"{proc.stderr}")
    return elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--skip-full", action="store_true", help="only --quick and the maps")
    ap.add_argument("--worlds", default="bend45,lmaze_1.0",
                    help="worlds of the 500-run maps (comma-separated)")
    ap.add_argument("--jobs", type=int, default=None, help="workers (default: cores)")
    args = ap.parse_args()
    jobs = ["--jobs", str(args.jobs)] if args.jobs else []
    print(f"{os.cpu_count()} cores; load average before: {os.getloadavg()[0]:.2f}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        commands = [("reproduce --quick", ["--quick"])]
        if not args.skip_full:
            commands.append(("reproduce (full)", []))
        for label, extra in commands:
            out = Path(tmp) / label.replace(" ", "_")
            wall = run(["reproduce", "--out", str(out), "--quiet", *extra, *jobs])
            report = json.loads((out / "results.json").read_text())
            phases = ", ".join(f"{k} {v:.0f} s" for k, v in report["timing"].items())
            rows.append((label, wall, report["n_flights"], phases))
        for world in args.worlds.split(","):
            out = Path(tmp) / f"map_{world}"
            wall = run(["robustness", "--world", world, "--n", "500", "--out", str(out),
                        "--quiet", *jobs])
            d = json.loads((out / f"robustness_{world}.json").read_text())
            rows.append((f"robustness --world {world} --n 500", wall, d["n_runs"],
                         f"success {100 * d['success_rate']:.0f} %"))
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"{'command':40s} {'wall s':>8s} {'flights':>8s}  details")
    for label, wall, n, detail in rows:
        print(f"{label:40s} {wall:8.1f} {n:8d}  {detail}")


if __name__ == "__main__":
    main()
