"""The reproduction's figures: one PNG per panel of section 4 that has data (degrees only
here, on the axes)."""


from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hovercraft_autopilot.facets import L15, R15
from hovercraft_sim.runs.reproduce.claims import typical_run
from hovercraft_sim.runs.reproduce.experiments import (
    DEG,
    EXP,
    EXPERIMENTS,
    FIG6A_N,
    Flight,
    single_index,
)

# ---------------------------------------------------------------------------------------------
# Figures


def _save(fig, path: Path) -> Path:
    from hovercraft_sim.data.plots import save_figure

    return save_figure(fig, path)


def _arena(ax, world) -> None:
    xmin, ymin, xmax, ymax = world.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.grid(alpha=0.3)


def _trajectories(out: Path, name: str, title: str, world, flights: list[Flight],
                  highlight: int | None = None, pose_every: float = 0.0) -> Path:
    from hovercraft_sim.data.plots import _pyplot, draw_trajectory, draw_walls

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    f0 = flights[0].series
    draw_walls(ax, f0.walls, f0.exits)
    for n, f in enumerate(flights):
        blue = highlight is not None and f.index == highlight
        colour = "C0" if blue else f"C{(n % 8) + 1}"
        draw_trajectory(ax, f.series, pose_every=pose_every if blue or len(flights) == 1 else 0,
                        color=colour, label=f"#{f.index}: {f.outcome}")
        if f.outcome != "exited":
            ax.plot(f.series.x[-1], f.series.y[-1], "kx", ms=8, mew=2)
    ok = sum(f.outcome == "exited" for f in flights)
    ax.set_title(f"{title}\n{ok} of {len(flights)} exit (x: collision; red ^: saccade)",
                 fontsize=9)
    _arena(ax, world)
    if len(flights) <= 10:
        ax.legend(fontsize=6, loc="best")
    return _save(fig, out / name)


def _time_panel(out: Path, name: str, title: str, curves: list[tuple], ylabel: str,
                hlines: Sequence[tuple[float, str]] = (), vlines: Sequence[float] = (),
                paper_points: Sequence[tuple[float, float]] = ()) -> Path:
    from hovercraft_sim.data.plots import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 3.2))
    for t, y, label, style in curves:
        ax.plot(t, y, style, label=label, lw=1.2)
    for y, label in hlines:
        ax.axhline(y, color="k", ls="--", lw=0.8, label=label)
    for i, t in enumerate(vlines):
        ax.axvline(t, color="r", ls=":", lw=0.8, label="our saccades" if i == 0 else None)
    if paper_points:
        pts = np.asarray(paper_points)
        ax.plot(pts[:, 0], pts[:, 1], "ks", mfc="none", ms=7, label="paper (text of sec. 4)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return _save(fig, out / name)


def draw_figures(out: Path, groups: dict[str, list[Flight]], quick: bool) -> list[Path]:
    """Every figure panel with data, as PNGs in ``out``."""
    from hovercraft_sim.data.plots import _pyplot, draw_trajectory, draw_walls

    plt = _pyplot()
    paths: list[Path] = []
    worlds = {e.key: e.spec().load() for e in EXPERIMENTS if e.key in groups}

    def one(key: str) -> Flight:
        i = single_index(EXP[key], worlds[key])
        return next(f for f in groups[key] if f.index == i)

    # Fig. 3
    fl = groups["fig3"]
    f3 = one("fig3")
    paths.append(_trajectories(out, "fig3a.png", "Fig. 3a: bend45, x0 = 4.2 ... 4.8 m, "
                               "psi0 = 75 deg", worlds["fig3"], fl, f3.index))
    paths.append(_trajectories(out, "fig3b.png", "Fig. 3b: x0 = 4.60 m, pose every 2.8 s",
                               worlds["fig3"], [f3], f3.index, pose_every=2.8))
    s, ex = f3.series, f3.extras
    times = [e["t"] for e in f3.saccades]
    paths.append(_time_panel(
        out, "fig3c.png", "Fig. 3c: distances D_90 (left) and D_-90 (right) to the lateral "
        "walls\n(ground truth along the +-90 deg facets; both drawn: see docs)",
        [(ex["t_of"], ex["d_left"], "D_90 (left facet)", "-"),
         (ex["t_of"], ex["d_right"], "D_-90 (right facet)", "-")], "distance [m]",
        [(0.31, "Eq. 7: 0.31 m")], times))
    paths.append(_time_panel(
        out, "fig3d.png", "Fig. 3d: forward and side speeds",
        [(s.t, s.v_f, "V_f", "C0-"), (s.t, s.v_s, "V_s", "C3-")], "speed [m/s]",
        [(0.48, "Eq. 6: 0.48 m/s")], times))
    paths.append(_time_panel(
        out, "fig3e.png", "Fig. 3e: heading psi (thick) and set-point (thin)",
        [(s.t, np.degrees(np.unwrap(s.psi)), "psi", "C0-"),
         (s.t_sp, np.degrees(np.unwrap(s.setpoint)), "psi set-point", "k-")],
        "heading [deg]", (), times,
        paper_points=[(6.6, 90.0), (6.6, 119.0), (9.2, 119.0), (10.0, 149.0),
                      (12.6, 149.0)]))
    paths.append(_time_panel(
        out, "fig3f.png", "Fig. 3f: omega_15 + omega_-15 (LMS readings)",
        [(s.t_of, np.degrees(s.of[:, L15] + s.of[:, R15]), "omega_15 + omega_-15", "C0-")],
        "OF [deg/s]", [(17.5, "trigger: 1/TTC = 35 deg/s"), (35.0, "Eq. 10 raw sum 35 deg/s")],
        times,
        paper_points=[(6.6, 35.0), (10.0, 35.0)]))
    paths.append(_time_panel(
        out, "fig3g.png", "Fig. 3g: control signals",
        [(s.t, ex["u_s"], "u_s", "C3-"), (s.t, ex["u_f"], "u_f", "C0-"),
         (s.t, ex["u_psi"], "u_psi", "C2-")], "control signal [-]", (), times))
    # Fig. 4
    for key, panel, width in (("fig4a", "4a", "0.8"), ("fig4b", "4b", "1.2"),
                              ("fig4c", "4c", "1.0")):
        hl = one(key).index if EXP[key].single else None
        paths.append(_trajectories(out, f"fig{panel}.png", f"Fig. {panel}: {width} m wide "
                                   "maze, four L-junctions", worlds[key], groups[key], hl))
    f4 = one("fig4c")
    paths.append(_trajectories(out, "fig4d.png", "Fig. 4d: 1.0 m maze, x0 = 4.80 m, pose "
                               "every 2.8 s", worlds["fig4c"], [f4], f4.index, pose_every=2.8))
    # Fig. 5
    f5 = one("fig5")
    paths.append(_trajectories(out, "fig5a.png", "Fig. 5a: tapered corridor, y0 = 0.50 ... "
                               "2.25 m, psi0 = 15 deg", worlds["fig5"], groups["fig5"],
                               f5.index))
    paths.append(_trajectories(out, "fig5b.png", "Fig. 5b: y0 = 1.75 m, pose every 2.8 s",
                               worlds["fig5"], [f5], f5.index, pose_every=2.8))
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    s5, e5 = f5.series, f5.extras
    ax.plot(s5.t, np.hypot(s5.v_f, s5.v_s), "C0-", label="ground speed |V|")
    ax.plot(s5.t, s5.v_f, "C1-", lw=0.8, label="V_f")
    for i, t in enumerate(e["t"] for e in f5.saccades):
        ax.axvline(t, color="r", ls=":", lw=0.8, label="saccade" if i == 0 else None)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("speed [m/s]")
    ax2 = ax.twinx()
    width = e5["d_left"] + e5["d_right"]
    ax2.plot(e5["t_of"], np.where(np.isfinite(width), width, np.nan), "k-", lw=0.6, alpha=0.5)
    ax2.set_ylabel("D_90 + D_-90 (local width seen) [m]", fontsize=8)
    ax.set_title("Fig. 5c: speed profile along the tapered corridor (grey: local width)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    paths.append(_save(fig, out / "fig5c.png"))
    # Fig. 6
    fl6 = groups["fig6"]
    first8 = [f for f in fl6 if f.index < FIG6A_N]
    paths.append(_trajectories(out, "fig6a.png", "Fig. 6a: S-turn, 8 starts of the paper",
                               worlds["fig6"], first8))
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    draw_walls(ax, first8[0].series.walls, first8[0].series.exits)
    for f in first8:
        ax.plot(f.series.x, f.series.y, "-", color="0.75", lw=0.8)
        for e in f.saccades:
            i = min(int(np.searchsorted(f.series.t, e["t"])), len(f.series.t) - 1)
            ax.plot(f.series.x[i], f.series.y[i], "^" if e["side"] > 0 else "v",
                    color="C3" if e["side"] > 0 else "C0", ms=7)
    ax.plot([], [], "^", color="C3", label="saccade to the left")
    ax.plot([], [], "v", color="C0", label="saccade to the right")
    ax.legend(fontsize=7)
    ax.set_title("Fig. 6b: where the saccades fired (Fig. 6a's flights)", fontsize=9)
    _arena(ax, worlds["fig6"])
    paths.append(_save(fig, out / "fig6b.png"))
    counts = np.array([len(f.saccades) for f in fl6])
    values, freq = np.unique(counts, return_counts=True)
    mode = float(values[np.argmax(freq)])
    typ = typical_run(fl6, mode)
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    draw_walls(ax, typ.series.walls, typ.series.exits)
    draw_trajectory(ax, typ.series, pose_every=0.4, color="C0")
    ax.set_title(f"Fig. 6c: typical run (#{typ.index}, {typ.outcome}, {len(typ.saccades)} "
                 "saccades), pose every 400 ms", fontsize=9)
    _arena(ax, worlds["fig6"])
    paths.append(_save(fig, out / "fig6c.png"))
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    hi = max(int(counts.max()), 6)
    rel = np.array([(counts == k).mean() for k in range(hi + 1)])
    ax.bar(np.arange(hi + 1), rel, color="C0")
    ax.axvline(4, color="k", ls="--", lw=0.8, label="paper: mostly 4")
    ax.set_xlabel("saccades per trajectory")
    ax.set_ylabel("relative frequency")
    ax.set_title(f"Fig. 6e: saccades per trajectory (n = {len(fl6)}, "
                 f"{sum(f.outcome == 'exited' for f in fl6)} crossed)", fontsize=9)
    ax.legend(fontsize=7)
    paths.append(_save(fig, out / "fig6e.png"))
    amps = np.round(np.array([e["amplitude"] / DEG for f in fl6 for e in f.saccades]))
    labels, shares, paper_class = amplitude_classes(amps)
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    ax.bar(range(len(labels)), shares,
           color=["C0" if p else "0.7" for p in paper_class])
    ax.set_xticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlabel("saccade amplitude [deg] (grey: outside the paper's classes)")
    ax.set_ylabel("relative frequency")
    ax.set_title(f"Fig. 6f: saccade amplitudes ({len(amps)} saccades, n = {len(fl6)})",
                 fontsize=9)
    paths.append(_save(fig, out / "fig6f.png"))
    paths.append(_time_panel(
        out, "fig6g.png", f"Fig. 6g: body yaw angle of the typical run (#{typ.index})",
        [(typ.series.t, np.degrees(np.unwrap(typ.series.psi)), "psi", "C0-")], "psi [deg]",
        [(90.0, "corridor Y axis (90 deg)")], [e["t"] for e in typ.saccades]))
    # U-turn
    paths.append(_trajectories(out, "u_turn.png", "U-turn (the title's claim): x0 = 4.3, 4.5, "
                               "4.7 m x psi0 = 75, 90, 105 deg", worlds["u_turn"],
                               groups["u_turn"]))
    return paths


AMPLITUDE_CLASSES: tuple[tuple[str, float, float, bool], ...] = (
    ("< -90", -math.inf, -91.0, False), ("-90", -90.0, -90.0, True),
    ("-89..-60", -89.0, -60.0, True), ("-59..-30", -59.0, -30.0, True),
    ("-29..29", -29.0, 29.0, False), ("30..59", 30.0, 59.0, True),
    ("60..89", 60.0, 89.0, True), ("90", 90.0, 90.0, True), ("> 90", 91.0, math.inf, False))
"""Fig. 6f's classes of amplitudes rounded to whole degrees (in the paper: True), and the
classes the paper has none of, so that no saccade goes uncounted."""


def amplitude_classes(amps_deg: np.ndarray) -> tuple[list[str], list[float], list[bool]]:
    """(labels, relative frequencies, is-a-paper-class) of rounded amplitudes [deg]."""
    n = max(len(amps_deg), 1)
    labels, shares, paper = [], [], []
    for label, lo, hi, in_paper in AMPLITUDE_CLASSES:
        labels.append(label)
        shares.append(float(np.sum((amps_deg >= lo) & (amps_deg <= hi))) / n)
        paper.append(in_paper)
    return labels, shares, paper


