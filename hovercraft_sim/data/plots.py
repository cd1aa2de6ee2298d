"""Figures of a flight, drawn from its bag: the same code for batch runs, graph runs,
replayed and hardware bags, and the reproduction of the paper's figures.

matplotlib is imported inside the functions (Agg backend), so importing this module is
cheap and a missing matplotlib gives an install hint only when a plot is asked for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hovercraft_autopilot.conventions import (
    CMD_WRENCH,
    HEADING_SETPOINT,
    NAMESPACE,
    ODOM,
    OUTCOME,
    WALLS,
    facet_topic,
    full_name,
)
from hovercraft_autopilot.facets import FACET_NAMES, L15, R15


@dataclass
class FlightSeries:
    """Time series of a flight as read back from a bag (SI units, time from the start)."""

    t: np.ndarray = field(default_factory=lambda: np.zeros(0))        #: odometry time [s]
    x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    psi: np.ndarray = field(default_factory=lambda: np.zeros(0))
    v_f: np.ndarray = field(default_factory=lambda: np.zeros(0))
    v_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t_sp: np.ndarray = field(default_factory=lambda: np.zeros(0))
    setpoint: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t_of: np.ndarray = field(default_factory=lambda: np.zeros(0))
    of: np.ndarray = field(default_factory=lambda: np.zeros((0, 8)))
    t_cmd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fx: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    walls: list[np.ndarray] = field(default_factory=list)
    #: walls the eye reads no flow from (``textured: false``), drawn apart
    textureless: list[np.ndarray] = field(default_factory=list)
    exits: list[np.ndarray] = field(default_factory=list)
    outcome: str = ""

    def saccade_times(self, min_step: float = math.radians(1.0)) -> np.ndarray:
        """Times [s] at which the heading set-point stepped by more than ``min_step``."""
        if len(self.setpoint) < 2:
            return np.zeros(0)
        steps = np.abs(np.angle(np.exp(1j * np.diff(self.setpoint))))
        return self.t_sp[1:][steps > min_step]


def read_series(bag_path: str | Path, namespace: str = NAMESPACE) -> FlightSeries:
    """Read the topics a plot needs from a bag directory or .mcap file."""
    from hovercraft_autopilot.messages import odom_yaw, stamp_seconds
    from hovercraft_sim.bag.reader import BagReader

    reader = BagReader(bag_path)
    name = {t: full_name(t, namespace) for t in (
        ODOM, HEADING_SETPOINT, CMD_WRENCH, WALLS, OUTCOME)}
    of_topics = {full_name(facet_topic(n), namespace): i for i, n in enumerate(FACET_NAMES)}
    wanted = [t for t in [*name.values(), *of_topics] if t in reader.topics]
    odom, sp, cmd = [], [], []
    of_rows: dict[float, list[float]] = {}
    s = FlightSeries()
    for topic, _log_ns, msg in reader.messages(wanted):
        if topic == name[ODOM]:
            t = stamp_seconds(msg.header.stamp)
            p, tw = msg.pose.pose.position, msg.twist.twist.linear
            odom.append((t, p.x, p.y, odom_yaw(msg), tw.x, tw.y))
        elif topic == name[HEADING_SETPOINT]:
            sp.append((stamp_seconds(msg.header.stamp), msg.vector.z))
        elif topic == name[CMD_WRENCH]:
            w = msg.wrench
            cmd.append((stamp_seconds(msg.header.stamp), w.force.x, w.force.y, w.torque.z))
        elif topic in of_topics:
            row = of_rows.setdefault(stamp_seconds(msg.header.stamp), [math.nan] * 8)
            row[of_topics[topic]] = msg.range
        elif topic == name[WALLS]:
            for m in msg.markers:
                pts = np.array([(q.x, q.y) for q in m.points])
                {"exits": s.exits, "textureless_walls": s.textureless}.get(
                    m.ns, s.walls).append(pts)
        elif topic == name[OUTCOME]:
            s.outcome = msg.data
    t0 = odom[0][0] if odom else 0.0
    if odom:
        a = np.asarray(odom)
        s.t = a[:, 0] - t0
        s.x, s.y, s.psi, s.v_f, s.v_s = a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5]
    if sp:
        a = np.asarray(sp)
        s.t_sp, s.setpoint = a[:, 0] - t0, a[:, 1]
    if cmd:
        a = np.asarray(cmd)
        s.t_cmd, s.fx, s.fy, s.tz = a[:, 0] - t0, a[:, 1], a[:, 2], a[:, 3]
    if of_rows:
        ts = sorted(of_rows)
        s.t_of = np.asarray(ts) - t0
        s.of = np.asarray([of_rows[t] for t in ts])
    return s


def series_from_log(log, world=None, outcome: str = "") -> FlightSeries:
    """The :class:`FlightSeries` of a batch flight, straight from its
    :class:`~hovercraft_sim.sim.flight.FlightLog` (no bag needed): the same fields a bag gives,
    at the control rate (OF rows at the eye's refresh), time from the start [s]; walls and
    exit gates from ``world`` when given."""
    t = np.asarray(log.t, dtype=float)
    of_tick = np.asarray(log.of_tick, dtype=int)
    s = FlightSeries(
        t=t, x=np.asarray(log.x, dtype=float), y=np.asarray(log.y, dtype=float),
        psi=np.asarray(log.psi, dtype=float), v_f=np.asarray(log.v_f, dtype=float),
        v_s=np.asarray(log.v_s, dtype=float), t_sp=t,
        setpoint=np.asarray(log.setpoint, dtype=float),
        t_of=t[of_tick] if len(of_tick) else np.zeros(0),
        of=np.asarray(log.of, dtype=float).reshape(-1, 8), t_cmd=t,
        fx=np.asarray(log.fx, dtype=float), fy=np.asarray(log.fy, dtype=float),
        tz=np.asarray(log.tz, dtype=float), outcome=outcome)
    if world is not None:
        lines = [np.asarray(w, dtype=float) for w in world.wall_polylines()]
        textured = getattr(world, "textured", None) or [True] * len(lines)
        s.walls = [w for w, f in zip(lines, textured, strict=True) if f]
        s.textureless = [w for w, f in zip(lines, textured, strict=True) if not f]
        s.exits = [np.array([[x1, y1], [x2, y2]]) for x1, y1, x2, y2 in world.exits]
    return s


def _pyplot():
    try:
        import matplotlib
    except ImportError as e:  # pragma: no cover - matplotlib is a dependency
        raise ImportError("plots need matplotlib: pip install matplotlib") from e
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, png: str | Path) -> Path:
    """Lay out, write (creating the directory) and close a figure; returns the PNG's path."""
    fig.tight_layout()
    out = Path(png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    _pyplot().close(fig)
    return out


def draw_walls(ax, walls: list[np.ndarray], exits: list[np.ndarray] | None = None,
               textureless: list[np.ndarray] | None = None) -> None:
    """Walls in black, textureless walls (the eye reads no flow from them) grey and dashed
    with a legend entry, exit gates in green, metres, equal axes."""
    for w in walls:
        ax.plot(w[:, 0], w[:, 1], "k-", lw=1.5)
    for k, w in enumerate(textureless or []):
        ax.plot(w[:, 0], w[:, 1], "--", color="0.55", lw=1.5,
                label="textureless wall" if k == 0 else None)
    for g in exits or []:
        ax.plot(g[:, 0], g[:, 1], "g--", lw=1.0)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_trajectory(ax, s: FlightSeries, pose_every: float = 2.8, color: str = "C0",
                    label: str | None = None) -> None:
    """Trajectory with the pose (an arrow) every ``pose_every`` seconds and saccade marks."""
    ax.plot(s.x, s.y, "-", color=color, lw=1.2, label=label)
    if len(s.t) and pose_every > 0:
        idx = np.searchsorted(s.t, np.arange(0.0, s.t[-1], pose_every))
        ax.quiver(s.x[idx], s.y[idx], np.cos(s.psi[idx]), np.sin(s.psi[idx]), color=color,
                  scale=25, width=0.004, headwidth=3)
    for ts in s.saccade_times():
        i = min(np.searchsorted(s.t, ts), len(s.t) - 1)
        ax.plot(s.x[i], s.y[i], "r^", ms=6)


def unwrapped_heading(psi: np.ndarray, setpoint: np.ndarray | None = None) -> np.ndarray:
    """The heading [rad] unwrapped (no jump of 2 pi where it crosses +-pi) and, when the
    unwrapped ``setpoint`` [rad] is given, shifted by whole turns to start within half a
    turn of it, so that both curves climb past 180 deg together."""
    out = np.unwrap(np.asarray(psi, dtype=float))
    if len(out) and setpoint is not None and len(setpoint):
        out = out + 2.0 * math.pi * round((float(setpoint[0]) - float(out[0])) / (2.0 * math.pi))
    return out


def plot_series(s: FlightSeries, png: str | Path, title: str = "") -> Path:
    """Fig. 3-style figure: trajectory over the walls, then the time series of
    V_f and V_s, psi and psi_set-point, omega_15 + omega_-15 with the trigger's threshold
    (1/TTC = 35 deg/s, i.e. 17.5 deg/s on the sum), and the three commands."""
    plt = _pyplot()
    fig = plt.figure(figsize=(13, 8))
    gs = fig.add_gridspec(4, 2, width_ratios=[1.0, 1.3])
    ax_t = fig.add_subplot(gs[:, 0])
    draw_walls(ax_t, s.walls, s.exits, s.textureless)
    draw_trajectory(ax_t, s)
    if s.textureless:
        ax_t.legend(fontsize=7, loc="best")
    ax_t.set_title(title or f"trajectory ({s.outcome or 'no outcome recorded'})")
    ax = [fig.add_subplot(gs[i, 1]) for i in range(4)]
    ax[0].plot(s.t, s.v_f, label="V_f")
    ax[0].plot(s.t, s.v_s, label="V_s")
    ax[0].set_ylabel("speed [m/s]")
    setpoint = np.unwrap(s.setpoint)
    ax[1].plot(s.t, np.degrees(unwrapped_heading(s.psi, setpoint)), label="psi")
    ax[1].plot(s.t_sp, np.degrees(setpoint), lw=0.8, label="psi set-point")
    ax[1].set_ylabel("heading [deg]")
    if len(s.t_of):
        ax[2].plot(s.t_of, np.degrees(s.of[:, L15] + s.of[:, R15]), label="omega_15 + omega_-15")
    # The default trigger compares Eq. 9's 1/TTC = sum / sin 30 deg with 35 deg/s, i.e. the sum
    # with 17.5 deg/s; 35 deg/s on the sum is Eq. 10's reading (config/paper_literal.yaml).
    ax[2].axhline(17.5, color="r", lw=0.8, ls="--", label="trigger: 1/TTC = 35 deg/s")
    ax[2].axhline(35.0, color="0.5", lw=0.6, ls=":", label="Eq. 10 raw sum 35 deg/s")
    ax[2].set_ylabel("OF [deg/s]")
    ax[3].plot(s.t_cmd, s.fx, label="F_x (u_f)")
    ax[3].plot(s.t_cmd, s.fy, label="F_y (u_s)")
    ax[3].plot(s.t_cmd, s.tz * 10, label="10 x T_z (u_psi)")
    ax[3].set_ylabel("command [N, N m]")
    ax[3].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    return save_figure(fig, png)


def plot_bag(bag_path: str | Path, png: str | Path) -> Path:
    """Read a bag and draw :func:`plot_series`."""
    return plot_series(read_series(bag_path), png, title=Path(bag_path).name)
