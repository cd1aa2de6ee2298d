"""Sensitivity of config/robust.yaml's values: each value scaled by +-5 % and +-20 %, the exit
rate on every corridor family's validation corridors (never the test range), a table and a
tornado figure (docs/model.md, "Which values matter").

Every variant is robust.yaml with one number scaled (the others as written in the file), so
the table answers "does this value matter, and does its third digit": a rate that moves
within the sample's interval at +-5 % says the value survives rounding.  All variants fly in
one pool of the batch engine (the fleet, every core):

    nice -n 10 .venv/bin/python bench/sensitivity.py --count 20 --jobs 2 \\
        --out /tmp/sensitivity --png docs/img/sensitivity_tornado.png

``--values creep_ratio,creep_time``: scale only those values (the others as written).

``--compare A.yaml B.yaml ...``: no scaling; those files side by side on the same
validation corridors (the ablation and rounding table of docs/model.md), with each
family's timeouts and the blind family's failures by the autopilot's fault:

    nice -n 10 .venv/bin/python bench/sensitivity.py --compare config/robust.yaml \\
        robust_no_share.yaml --count 60 --jobs 2 --out /tmp/compare
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from hovercraft_autopilot.errors import HovercraftError
from hovercraft_autopilot.param_files import read_sections
from hovercraft_sim.runs.generalise import fly_tasks, plan_tasks, wilson_interval
from hovercraft_sim.world import families as fam

ROOT = Path(__file__).resolve().parents[1]
FACTORS = (0.8, 0.95, 1.05, 1.2)
FAMILIES = ("polyline", "maze", "baffles", "tapered", "blind")


def numeric_values(path: Path) -> dict[str, float]:
    """{name: value} of every number ``path`` sets (bools and text left out); the names are
    unique across the file's nodes in robust.yaml (checked)."""
    out: dict[str, float] = {}
    for node, values in read_sections(path).items():
        for name, v in values.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if name in out:
                raise HovercraftError(f"{path}: {name} is set in two nodes ({node} and another)")
            out[name] = float(v)
    return out


def scaled_file(text: str, name: str, value: float) -> str:
    """``text`` (a parameter file) with the number of ``name`` replaced by ``value``."""
    pattern = re.compile(rf"^(\s+{re.escape(name)}:\s*)([-+0-9.eE]+)", re.MULTILINE)
    new, n = pattern.subn(lambda m: f"{m.group(1)}{value:.6g}", text)
    if n != 1:
        raise HovercraftError(f"{name}: found {n} times in the parameter file (expected 1)")
    return new


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=str(ROOT / "config" / "robust.yaml"))
    ap.add_argument("--count", type=int, default=20,
                    help="validation corridors of each family (3 starts each)")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    ap.add_argument("--out", required=True, help="directory of the variants' files and JSON")
    ap.add_argument("--png", default="", help="the tornado figure")
    ap.add_argument("--compare", nargs="+", default=[], metavar="FILE",
                    help="no scaling: fly these parameter files side by side")
    ap.add_argument("--values", default="", help="comma-separated names: scale only these "
                    "values of the file (default: every number it sets)")
    args = ap.parse_args(argv)
    if args.count < 1:
        raise HovercraftError(f"--count: expected at least 1, got {args.count}")
    families = fam.family_names(args.families)
    seeds = fam.search_seeds("validation", args.count)
    if args.compare:
        print(compare(args.compare, families, seeds, args.jobs))
        return 0
    base = Path(args.params)
    text = base.read_text()
    values = numeric_values(base)
    if args.values:
        names = [v for v in args.values.split(",") if v]
        unknown = [v for v in names if v not in values]
        if unknown:
            raise HovercraftError(f"--values: {unknown[0]!r} is not a number {base} sets "
                                  f"(it sets {', '.join(values)})")
        values = {v: values[v] for v in names}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    variants: list[tuple[str, str | None]] = [("base", str(base))]
    from hovercraft_sim.data.config import load_params

    for name, v in values.items():
        for f in FACTORS:
            p = out / f"{name}_{f:g}.yaml"
            p.write_text(scaled_file(text, name, v * f))
            try:                # a value scaled past its declared range is not flown
                load_params(str(p))
            except HovercraftError as e:
                print(f"sensitivity: {name} x {f:g} not flown: {e}", file=sys.stderr)
                continue
            variants.append((f"{name}@{f:g}", str(p)))
    runs = fly_tasks(plan_tasks(families, seeds, variants, search=True), jobs=args.jobs,
                     progress=False, desc="sensitivity")
    exited: dict[tuple[str, str], int] = {}
    flown: dict[tuple[str, str], int] = {}
    for r in runs:
        key = (r.label, r.family)
        flown[key] = flown.get(key, 0) + 1
        exited[key] = exited.get(key, 0) + (r.kind == "exited")
    rate = {f"{k[0]}|{k[1]}": exited[k] / flown[k] for k in flown}
    n = flown[("base", families[0])]
    (out / "sensitivity.json").write_text(json.dumps(
        {"params": str(base), "count": args.count, "flights_per_family": n,
         "values": values, "factors": FACTORS, "families": families, "rate": rate},
        indent=1))
    print(markdown(values, families, rate, n))
    if args.png:
        tornado(values, families, rate, Path(args.png))
    return 0


def compare(files: list[str], families, seeds: list[int], jobs: int | None) -> str:
    """The markdown table of ``files`` on ``seeds`` of every family: exit rate (its 95 %
    Wilson interval) (timeouts), and the blind family's failures by the autopilot's
    fault."""
    for f in files:
        if not Path(f).is_file():
            raise HovercraftError(f"--compare: {f} is not a file")
    params = [(Path(f).name, f) for f in files]
    runs = fly_tasks(plan_tasks(families, seeds, params, search=True), jobs=jobs,
                     progress=False, desc="compare")
    head = ("| parameters | " + " | ".join(families)
            + (" | blind: autopilot's |" if "blind" in families else " |") + "\n"
            + "|---|" + "---|" * (len(families) + ("blind" in families)) + "\n")
    rows = []
    for label, _ in params:
        mine = [r for r in runs if r.label == label]
        cells = []
        for f in families:
            kinds = [r.kind for r in mine if r.family == f]
            lo, hi = wilson_interval(kinds.count("exited"), len(kinds))
            cells.append(f"{100 * kinds.count('exited') / len(kinds):.1f} % "
                         f"({100 * lo:.1f}-{100 * hi:.1f} %) ({kinds.count('timed_out')})")
        if "blind" in families:
            cells.append(str(sum(r.unobservable is False for r in mine)))
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    n = sum(r.label == params[0][0] and r.family == families[0] for r in runs)
    return head + "\n".join(rows) + f"\n\n{n} flights per family and file.\n"


def _mean(rate: dict[str, float], label: str, families) -> float:
    """The mean rate of a variant over ``families`` (NaN: a variant not flown, its value
    scaled past the parameter's range)."""
    if any(f"{label}|{f}" not in rate for f in families):
        return float("nan")
    return sum(rate[f"{label}|{f}"] for f in families) / len(families)


def markdown(values: dict[str, float], families, rate: dict[str, float], n: int) -> str:
    """The table: per value and factor, each family's exit rate [%] and the mean's change."""
    lo, hi = wilson_interval(round(rate[f"base|{families[0]}"] * n), n)
    base_mean = _mean(rate, "base", families)
    head = ("| value | file | factor | " + " | ".join(families) + " | mean | change |\n"
            "|---|---|---|" + "---|" * (len(families) + 2) + "\n")
    rows = ["| (as written) | | 1 | " + " | ".join(
        f"{100 * rate[f'base|{f}']:.1f}" for f in families) + f" | {100 * base_mean:.1f} | - |"]
    for name, v in values.items():
        for f in FACTORS:
            label = f"{name}@{f:g}"
            m = _mean(rate, label, families)
            if m != m:      # not flown: past the parameter's range
                rows.append(f"| {name} | {v:.3g} | {f:g} | "
                            + " | ".join("-" for _ in families) + " | - | past its range |")
                continue
            rows.append(f"| {name} | {v:.3g} | {f:g} | " + " | ".join(
                f"{100 * rate[f'{label}|{g}']:.1f}" for g in families)
                + f" | {100 * m:.1f} | {100 * (m - base_mean):+.1f} |")
    note = (f"\n{n} flights per family and variant; the base's {families[0]} interval: "
            f"{100 * lo:.1f}-{100 * hi:.1f} %.\n")
    return head + "\n".join(rows) + note


def tornado(values: dict[str, float], families, rate: dict[str, float], png: Path) -> Path:
    """Bars of the mean rate's change at +20 % / -20 % (wide, above / below each value's
    line) and +5 % / -5 % (narrow, inside them), the values that matter most on top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    base = _mean(rate, "base", families)

    def change(name: str, f: float) -> float:
        m = _mean(rate, f"{name}@{f:g}", families)
        return 0.0 if m != m else 100 * (m - base)     # not flown: no bar

    names = sorted(values, key=lambda k: max(abs(change(k, 0.8)), abs(change(k, 1.2))))
    fig, ax = plt.subplots(figsize=(7, 0.35 * len(names) + 1.2))
    y = np.arange(len(names))
    for dy, wide, narrow, color in ((0.2, 1.2, 1.05, "#44c"), (-0.2, 0.8, 0.95, "#c44")):
        ax.barh(y + dy, [change(k, wide) for k in names], height=0.38, color=color,
                alpha=0.4, label=f"{100 * (wide - 1):+.0f} %")
        ax.barh(y + dy, [change(k, narrow) for k in names], height=0.18, color=color,
                label=f"{100 * (narrow - 1):+.0f} %")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, names)
    ax.set_xlabel(f"change of the mean exit rate over {', '.join(families)} [points]")
    ax.set_title(f"robust.yaml's values scaled one at a time (base {100 * base:.1f} %)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def _main() -> int:
    """:func:`main` with a bad flag or file as one line on stderr and exit status 2."""
    try:
        return main()
    except HovercraftError as e:
        print(f"sensitivity: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(_main())
