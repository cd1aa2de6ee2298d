#!/usr/bin/env python3
"""What the realistic craft costs an autopilot, and what its answers give back: the tables
of docs/model.md, "A craft that is not ideal", come from this script.

    python bench/ablate_realistic.py --part disturbances [--count 20] [--answers]
    python bench/ablate_realistic.py --part answers [--count 20]

Both fly robust.yaml on ``--count`` test corridors of polyline, maze, baffles and tapered
(3 starts each: ``--count 20`` gives the 240 flights of test_tolerance.py's 97 % test).

* ``disturbances``: the ideal craft, config/realistic_craft.yaml, then the preset with one
  group of its disturbances left out at a time; ``--answers``: with config/fail_safe.yaml
  layered between the autopilot and the craft.
* ``answers``: the realistic craft with robust.yaml alone, with config/fail_safe.yaml, and
  with fail_safe.yaml less one of its mechanisms at a time; and the ideal craft with
  fail_safe.yaml.

Exit rates with their 95 % Wilson intervals and the failures by kind, one line a variant.
The variants' files are written into ``--out`` (default: a temporary directory).
"""

from __future__ import annotations

import argparse
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

import yaml

from hovercraft_sim.runs import generalise as gen
from hovercraft_sim.runs.generalise import wilson_interval

ROOT = Path(__file__).resolve().parents[1]
ROBUST = str(ROOT / "config" / "robust.yaml")
REALISTIC = ROOT / "config" / "realistic_craft.yaml"
FAIL_SAFE = str(ROOT / "config" / "fail_safe.yaml")
FAMILIES = ["polyline", "maze", "baffles", "tapered"]
#: the preset's disturbances, in the groups left out one at a time
GROUPS = {"mass_inertia_friction": ["mass_scale", "inertia_scale", "friction_scale"],
          "thrust_gains": ["thrust_gain_left", "thrust_gain_right", "thrust_gain_lateral"],
          "thruster_lag": ["thruster_lag"],
          "battery": ["battery_start", "battery_end", "battery_duration"],
          "eye_drop": ["eye_drop_rate"], "eye_latency": ["eye_latency"],
          "eye_azimuth": ["eye_azimuth_error"], "gyro_bias": ["gyro_bias"],
          "gyro_walk_noise": ["gyro_random_walk", "gyro_noise"],
          "compass_noise": ["compass_noise"],
          "compass_bias": ["compass_bias", "compass_bias_distance"],
          "wind": ["wind_force", "wind_direction"],
          "gusts": ["gust_force", "gust_time_constant"]}
#: fail_safe.yaml's sections less one mechanism each
ANSWERS = {
    "minus_fused_heading": {"heading_lock": {"gyro_bias_bandwidth": 0.3}},
    "minus_estimator_and_fused_heading": {"heading_lock": {}},
    "minus_stuck_refreshes": {"intersaccadic": {}},
    "minus_battery_cutoff": {"thrust_arbiter": {}},
}


def write(out: Path, name: str, doc: dict[str, Any]) -> str:
    path = out / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return str(path)


def disturbance_variants(out: Path, answers: bool) -> list[tuple[str, tuple[str, ...]]]:
    """(label, files) of the ideal craft, the preset and the preset less each group."""
    over = (FAIL_SAFE,) if answers else ()
    values = yaml.safe_load(REALISTIC.read_text())["/**/simulator"]["ros__parameters"][
        "disturbances"]
    variants = [("ideal", (ROBUST, *over)), ("realistic", (ROBUST, *over, str(REALISTIC)))]
    for group, names in GROUPS.items():
        kept = {k: v for k, v in values.items() if k not in names}
        path = write(out, f"minus_{group}",
                     {"/**/simulator": {"ros__parameters": {"disturbances": kept}}})
        variants.append((f"minus_{group}", (ROBUST, *over, path)))
    return variants


def answer_variants(out: Path) -> list[tuple[str, tuple[str, ...]]]:
    """(label, files) of robust.yaml alone, with fail_safe.yaml and with it less each
    mechanism, on the realistic craft; and with fail_safe.yaml on the ideal craft."""
    full = {node: params["ros__parameters"] for node, params in
            yaml.safe_load(Path(FAIL_SAFE).read_text()).items()}
    variants = [("none", (ROBUST, str(REALISTIC))),
                ("fail_safe", (ROBUST, FAIL_SAFE, str(REALISTIC)))]
    for label, changed in ANSWERS.items():
        doc = {}
        for section, params in full.items():
            node = section.split("/")[-1]
            kept = changed.get(node, params)
            if kept:
                doc[section] = {"ros__parameters": kept}
        variants.append((label, (ROBUST, write(out, label, doc), str(REALISTIC))))
    variants.append(("fail_safe_ideal_craft", (ROBUST, FAIL_SAFE)))
    return variants


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=["disturbances", "answers"], required=True)
    ap.add_argument("--count", type=int, default=20, help="test corridors a family")
    ap.add_argument("--answers", action="store_true",
                    help="disturbances: with config/fail_safe.yaml")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="ablate_realistic_"))
    out.mkdir(parents=True, exist_ok=True)
    variants = (disturbance_variants(out, args.answers) if args.part == "disturbances"
                else answer_variants(out))
    report = gen.generalise(FAMILIES, variants, count=args.count, jobs=args.jobs,
                            progress=False)
    totals: dict[str, tuple[int, int, Counter]] = {}
    for row in report["rows"]:
        k, n, kinds = totals.get(row["params"], (0, 0, Counter()))
        kinds.update({kind: v for kind, v in row["kinds"].items() if kind != "exited"})
        totals[row["params"]] = (k + row["exited"], n + row["flights"], kinds)
    for label, (k, n, kinds) in totals.items():
        lo, hi = wilson_interval(k, n)
        print(f"{label:36s} {k:4d}/{n:4d} {100 * k / n:5.1f} % ({100 * lo:.1f}-{100 * hi:.1f} %)"
              f"  {dict(kinds)}")


if __name__ == "__main__":
    main()
