"""One closed-loop flight, in-process: the simulator and the autopilot, tick by tick.

This is the batch runner's engine.  The autopilot is
:class:`hovercraft_autopilot.autopilot.Autopilot`, the same cores in the same order as the
node graph, and the simulator is :class:`hovercraft_sim.simulator.Simulator`, the same as the
``simulator`` node's, so a flight here is the flight of the graph in lockstep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hovercraft_autopilot.autopilot import Autopilot, AutopilotParams
from hovercraft_autopilot.saccade import SaccadeEvent
from hovercraft_autopilot.timing import ns_to_seconds
from hovercraft_sim.simulator import SimParams, Simulator

OUTCOMES = ("exited", "collided", "left_world", "timed_out")


@dataclass
class FlightLog:
    """Time series of a flight, one row per control tick (OF rows: one per refresh)."""

    stamp_ns: np.ndarray
    t: np.ndarray              #: time since the start [s]
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    v_f: np.ndarray
    v_s: np.ndarray
    r: np.ndarray
    gyro: np.ndarray
    compass: np.ndarray
    setpoint: np.ndarray
    lock: np.ndarray
    u_f: np.ndarray            #: arbitrated command, as control signals [-]
    u_s: np.ndarray
    u_psi: np.ndarray
    fx: np.ndarray             #: arbitrated command [N, N, N m]
    fy: np.ndarray
    tz: np.ndarray
    lift_fan: np.ndarray
    hl_tz: np.ndarray          #: heading lock's own yaw torque command [N m]
    active: list[str]          #: the arbiter's winning sources (thrust_arbiter/active)
    of_tick: np.ndarray        #: tick index of each OF refresh
    of: np.ndarray             #: (n_of, 8) LMS readings [rad/s]
    of_status: np.ndarray
    true_of: np.ndarray        #: (n_of, 8) Eq. 2 [rad/s]
    distances: np.ndarray      #: (n_of, 8) D_phi [m]
    isi_u_f: np.ndarray        #: (n_of,) intersaccadic outputs at each OF refresh
    isi_u_s: np.ndarray


@dataclass
class FlightResult:
    """Outcome and summary numbers of one flight, with its log."""

    world: str
    start: tuple[float, float, float, float]   #: x0, y0, psi0, psi_set0 [m, m, rad, rad]
    seed: int
    outcome: str
    duration: float                             #: [s]
    mean_speed: float                           #: [m/s] path length / duration
    min_wall_distance: float                    #: [m] centre to nearest wall
    saccades: list[SaccadeEvent] = field(default_factory=list)
    log: FlightLog | None = None

    def summary(self) -> str:
        """A few human-readable lines (degrees at this edge)."""
        amps = ", ".join(f"{math.degrees(e.amplitude):+.0f}" for e in self.saccades) or "none"
        x0, y0, psi0, _ = self.start
        return (f"world {self.world}  start ({x0:.2f} m, {y0:.2f} m, {math.degrees(psi0):.0f} deg)"
                f"  seed {self.seed}\n"
                f"outcome: {self.outcome} after {self.duration:.2f} s\n"
                f"mean speed: {self.mean_speed:.3f} m/s\n"
                f"saccades: {len(self.saccades)} (amplitudes deg: {amps})\n"
                f"minimum wall distance: {self.min_wall_distance:.3f} m")

    def as_dict(self) -> dict:
        """JSON-friendly summary (SI units)."""
        return {
            "world": self.world, "start": list(self.start), "seed": self.seed,
            "outcome": self.outcome, "duration": self.duration, "mean_speed": self.mean_speed,
            "min_wall_distance": self.min_wall_distance,
            "saccades": [{"t": e.t, "side": e.side, "incidence": e.incidence,
                          "amplitude": e.amplitude, "setpoint_after": e.setpoint_after}
                         for e in self.saccades],
        }


def fly(world, start, *, seed: int = 0, duration: float = 60.0,
        sim_params: SimParams | None = None, autopilot_params: AutopilotParams | None = None,
        keep_log: bool = True, stop_at_outcome: bool = True) -> FlightResult:
    """Fly ``start`` (a StartPose) in ``world`` until it exits, collides, leaves the world or
    ``duration`` [s] runs out.  ``stop_at_outcome=False`` flies the whole duration whatever
    happens (walls do not stop the craft): for benchmarks of the computing cost only."""
    sim = Simulator(world, start, sim_params, seed)
    sp = sim.params
    t0 = ns_to_seconds(sim.stamp_ns(0))
    pilot = Autopilot(start.psi_set, autopilot_params, 1.0 / sp.control_rate, t0=t0)
    n_ticks = round(duration * sp.control_rate)
    cols: dict[str, list] = {k: [] for k in (
        "stamp_ns", "t", "x", "y", "psi", "v_f", "v_s", "r", "gyro", "compass", "setpoint",
        "lock", "u_f", "u_s", "u_psi", "fx", "fy", "tz", "lift_fan", "hl_tz", "active")}
    of_cols: dict[str, list] = {k: [] for k in (
        "of_tick", "of", "of_status", "true_of", "distances", "isi_u_f", "isi_u_s")}
    path = 0.0
    outcome = "timed_out"
    for _ in range(n_ticks):
        frame = sim.sense()
        out = pilot.tick(frame.t, frame.yaw_rate, frame.heading, frame.of)
        s = frame.state
        if keep_log:
            for key, val in (("stamp_ns", frame.stamp_ns), ("t", frame.t - t0), ("x", s.x),
                             ("y", s.y), ("psi", s.psi), ("v_f", s.v_f), ("v_s", s.v_s),
                             ("r", s.r), ("gyro", frame.yaw_rate), ("compass", frame.heading),
                             ("setpoint", out.setpoint), ("lock", out.saccade_lock),
                             ("u_f", out.u_f), ("u_s", out.u_s), ("u_psi", out.u_psi),
                             ("fx", out.command.fx), ("fy", out.command.fy),
                             ("tz", out.command.tz), ("lift_fan", out.lift_fan),
                             ("hl_tz", out.heading_lock_tz),
                             ("active", out.arbitration.describe())):
                cols[key].append(val)
            if frame.of is not None:
                isi = out.intersaccadic
                for key, val in (("of_tick", frame.k), ("of", frame.of),
                                 ("of_status", frame.of_status), ("true_of", frame.true_of),
                                 ("distances", frame.distances),
                                 ("isi_u_f", isi.u_f if isi else 0.0),
                                 ("isi_u_s", isi.u_s if isi else 0.0)):
                    of_cols[key].append(val)
        x_prev, y_prev = s.x, s.y
        ended = sim.step(out.command, out.lift_fan)
        ns = sim.craft.state
        path += math.hypot(ns.x - x_prev, ns.y - y_prev)
        if ended is not None and stop_at_outcome:
            outcome = ended
            break
    if sim.outcome is not None:
        outcome = sim.outcome
    elapsed = sim.k / sp.control_rate
    log = None
    if keep_log:
        arrays: dict = {k: np.asarray(v) for k, v in cols.items() if k != "active"}
        arrays["active"] = cols["active"]
        arrays.update({k: np.asarray(v) for k, v in of_cols.items()})
        if not of_cols["of"]:
            for k in ("of", "of_status", "true_of", "distances"):
                arrays[k] = np.zeros((0, 8))
        log = FlightLog(**arrays)
    return FlightResult(
        world=world.name,
        start=(start.x, start.y, start.psi, start.psi_set),
        seed=seed,
        outcome=outcome,
        duration=elapsed,
        mean_speed=path / elapsed if elapsed > 0 else 0.0,
        min_wall_distance=sim.min_wall_distance,
        saccades=list(pilot.saccades.events),
        log=log,
    )
