"""The S-turn against Fig. 6: our walls with the paper's start set and our flights (Figs. 6a
and 6c), and the saccade-count histogram (Fig. 6e, "most of the simulated trajectories
involved four saccades", n = 30) against the geometry the paper does not give (the tunnel's
width, the first baffle's position).

Flies Fig. 6a's 8 starts x seeds 0-4 (40 flights) in each geometry with the fleet engine
and the default parameters (``--params`` for another file), and writes
``s_turn_fig6.png`` (walls, starts, trajectories; one typical flight with its pose every
400 ms as in Fig. 6c), ``s_turn_counts.png`` (the histograms) and ``s_turn_counts.md``
(the table docs/worlds.md quotes) into ``--out``.

    nice -n 10 timeout 900 .venv/bin/python bench/s_turn_geometry.py --out docs/img
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from collections import Counter
from pathlib import Path

import numpy as np

from hovercraft_sim.data.config import load_params
from hovercraft_sim.sim.fleet import fly_fleet
from hovercraft_sim.sim.simulator import SimParams
from hovercraft_sim.world import world_from_dict
from hovercraft_sim.world.generator import build_world, default_duration

WIDTHS = (1.8, 2.0, 2.2, 2.4)           #: [m] tunnel widths flown (2.0: the shipped one)
BAFFLES = (1.75, 2.0, 2.25)             #: [m] first baffle's y flown (2.0: the shipped one)
SEEDS = range(5)
CLOCK_ORIGIN = SimParams().clock_origin     #: [s] stamp of tick 0 (saccade times use it)
CONTROL_RATE = SimParams().control_rate     #: [Hz] one trace row per control tick


def fly_geometry(width: float, baffle: float, params: str | None):
    """The 40 flights (8 starts x 5 seeds) of one S-turn geometry: (world, starts, flights)."""
    world = world_from_dict(build_world("s_turn", tunnel_width=width, first_baffle_y=baffle))
    poses = list(world.start_sets["fig6a"].poses)
    starts = [p for p in poses for _ in SEEDS]
    seeds = [s for _ in poses for s in SEEDS]
    sim, ap = load_params(params)
    flights = fly_fleet(world, starts, seeds, duration=default_duration("s_turn"), trace=True,
                        sim_params=sim, autopilot_params=ap)
    return world, starts, flights


def draw_fig6(world, starts, flights, png: Path) -> None:
    """Walls, Fig. 6a's starts and every trajectory (a), and one typical flight (c)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 6.2))
    mode = Counter(len(f.result.saccades) for f in flights
                   if f.result.outcome == "exited").most_common(1)
    typical = next((i for i, f in enumerate(flights)
                    if f.result.outcome == "exited" and mode and len(f.result.saccades)
                    == mode[0][0] and starts[i].x < 1.0), 0)
    for ax in axes:
        for line in world.wall_polylines():
            ax.plot(line[:, 0], line[:, 1], "k-", lw=2)
        for g in np.asarray(world.exits).reshape(-1, 2, 2):
            ax.plot(g[:, 0], g[:, 1], "g--", lw=1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    ax = axes[0]
    for s, f in zip(starts, flights, strict=True):
        tr = f.trace
        colour = "tab:blue" if s.x < 1.0 else "tab:orange"
        ax.plot(tr[:, 0], tr[:, 1], "-", color=colour, lw=0.6,
                alpha=0.9 if f.result.outcome == "exited" else 0.4)
    for s in {(p.x, p.y, p.psi) for p in starts}:
        ax.annotate("", xy=(s[0] + 0.25 * math.cos(s[2]), s[1] + 0.25 * math.sin(s[2])),
                    xytext=(s[0], s[1]), arrowprops={"arrowstyle": "->", "color": "red"})
    ax.set_title("(a) 8 starts x 5 seeds\n(blue: x0 = 0.5 m, orange: 1.5 m)", fontsize=9)
    ax = axes[1]
    f = flights[typical]
    tr = f.trace
    ax.plot(tr[:, 0], tr[:, 1], "-", color="0.6", lw=0.8)
    step = 40  # 400 ms at 100 Hz
    for x, y, psi in tr[::step, :3]:
        ax.plot(x, y, "ko", ms=2.5)
        ax.plot([x, x + 0.12 * math.cos(psi)], [y, y + 0.12 * math.sin(psi)], "b-", lw=0.8)
    for e in f.result.saccades:
        k = min(len(tr) - 1, round((e.t - CLOCK_ORIGIN) * CONTROL_RATE))
        ax.plot(tr[k, 0], tr[k, 1], "r*", ms=8)
    ax.set_title(f"(c) ({starts[typical].x:g}, {starts[typical].y:g}) m, "
                 f"{math.degrees(starts[typical].psi):.0f} deg, seed {typical % len(SEEDS)}:\n"
                 f"{len(f.result.saccades)} saccades (red), pose every 400 ms", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="directory of the figures and the table")
    ap.add_argument("--params", default=None, help="parameter file (default: the defaults)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = {}
    for width, baffle in itertools.product(WIDTHS, BAFFLES):
        world, starts, flights = fly_geometry(width, baffle, args.params)
        counts = [len(f.result.saccades) for f in flights if f.result.outcome == "exited"]
        by_start = {}
        for s, f in zip(starts, flights, strict=True):
            if f.result.outcome == "exited":
                by_start.setdefault(round(s.x, 2), []).append(len(f.result.saccades))
        rows[(width, baffle)] = {"exited": len(counts), "n": len(flights),
                                 "hist": dict(sorted(Counter(counts).items())),
                                 "by_x0": {k: dict(sorted(Counter(v).items()))
                                           for k, v in by_start.items()}}
        if (width, baffle) == (2.0, 2.0):
            draw_fig6(world, starts, flights, out / "s_turn_fig6.png")
        print(width, baffle, rows[(width, baffle)], flush=True)
    draw_counts(rows, out / "s_turn_counts.png")
    (out / "s_turn_counts.md").write_text(table(rows))
    (out / "s_turn_counts.json").write_text(json.dumps(
        {f"{w:g}/{b:g}": r for (w, b), r in rows.items()}, indent=1))
    return 0


def table(rows) -> str:
    """The Markdown table: per geometry, exits, the mode, and the count histogram."""
    counts = sorted({c for r in rows.values() for c in r["hist"]})
    lines = ["| tunnel width [m] | first baffle y [m] | exited | mode | "
             + " | ".join(f"{c}" for c in counts) + " | mode x0 = 0.5 / 1.5 m |",
             "|---|---|---|---|" + "---|" * len(counts) + "---|"]
    for (w, b), r in rows.items():
        h = r["hist"]
        mode = max(h, key=h.get) if h else "-"
        by = r["by_x0"]
        modes = " / ".join(str(max(by[x], key=by[x].get)) if by.get(x) else "-"
                           for x in (0.5, 1.5))
        lines.append(f"| {w:g} | {b:g} | {r['exited']}/{r['n']} | {mode} | "
                     + " | ".join(str(h.get(c, 0)) for c in counts) + f" | {modes} |")
    return "\n".join(lines) + "\n"


def draw_counts(rows, png: Path) -> None:
    """Relative frequency of saccades per exiting flight, one panel per tunnel width, one
    bar group per baffle position (Fig. 6e: mode 4)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = list(range(0, max(c for r in rows.values() for c in r["hist"]) + 1))
    fig, axes = plt.subplots(1, len(WIDTHS), figsize=(13, 3.4), sharey=True)
    for ax, w in zip(axes, WIDTHS, strict=True):
        for k, b in enumerate(BAFFLES):
            r = rows[(w, b)]
            total = max(1, r["exited"])
            ax.bar(np.array(counts) + (k - 1) * 0.27,
                   [r["hist"].get(c, 0) / total for c in counts], width=0.27,
                   label=f"baffle y = {b:g} m")
        ax.axvline(4, color="k", ls=":", lw=1)
        ax.set_title(f"tunnel {w:g} m" + (" (shipped)" if w == 2.0 else ""), fontsize=9)
        ax.set_xlabel("saccades per flight")
    axes[0].set_ylabel("relative frequency (exited flights)")
    axes[0].legend(fontsize=7)
    fig.suptitle("S-turn saccade counts against the geometry (Fig. 6e: mostly 4, dotted)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
