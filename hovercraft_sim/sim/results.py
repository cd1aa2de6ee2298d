"""What a flight gives: its log, its result and, for a fleet's flight, the end of its track.

Plain data, shared by :mod:`hovercraft_sim.sim.flight` (``fly()``), the compiled flight loop
(:mod:`hovercraft_sim.sim.fleet.loop`) and the fleet engine, which all build them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hovercraft_autopilot.saccade import SaccadeEvent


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


@dataclass
class FleetFlight:
    """One flight of a fleet: the scalar runner's result (with its log if asked for) and
    the end of its track, as :class:`hovercraft_sim.sim.classify.FlightTail` remembers it."""

    result: FlightResult
    end_pose: tuple[float, float, float] | None   #: last pose checked for contact [m, m, rad]
    recent_path: float       #: [m] path over the last ``keep_tail`` poses checked (0 if none)
    end_speed: float         #: [m/s] ground speed over the last control period (nan if none)
    #: with ``trace``: (ticks flown, 6) state sensed at each tick, x, y, psi, v_f, v_s, r
    #: [m, m, rad, m/s, m/s, rad/s] (the columns of the scalar runner's log)
    trace: np.ndarray | None = None
