"""One closed-loop flight, in-process: the simulator and the autopilot, tick by tick.

This is the batch runner's engine.  The autopilot is
:class:`hovercraft_autopilot.autopilot.Autopilot`, the same cores in the same order as the
node graph, and the simulator is :class:`hovercraft_sim.sim.simulator.Simulator`, the same as the
``simulator`` node's, so a flight here is the flight of the graph in lockstep.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from hovercraft_autopilot.autopilot import Autopilot, AutopilotParams, TickOutput
from hovercraft_autopilot.saccade import SaccadeEvent
from hovercraft_autopilot.timing import eye_period, ns_to_seconds
from hovercraft_sim.sim.dynamics import State
from hovercraft_sim.sim.simulator import SensorFrame, SimParams, Simulator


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


class FlightObserver(Protocol):
    """What a caller of :func:`fly` keeps of a flight, tick by tick.

    ``after_step`` is called once per control tick, after the simulator has integrated it:
    ``frame`` is what was sensed at the tick (its ``state`` the pose before the step),
    ``out`` what the autopilot commanded, ``state`` the ground truth after the step (the
    pose the contact check was made on).  An observer must not change any of them."""

    def after_step(self, frame: SensorFrame, out: TickOutput, state: State) -> None:
        """Keep what this observer wants of one tick."""


#: The log's per-tick columns: name -> value of (frame, autopilot output), in this order.
TICK_COLUMNS: dict[str, Callable[[SensorFrame, TickOutput], Any]] = {
    "stamp_ns": lambda f, o: f.stamp_ns,
    "t": lambda f, o: f.t,                      # minus the clock origin, by FlightLogger
    "x": lambda f, o: f.state.x,
    "y": lambda f, o: f.state.y,
    "psi": lambda f, o: f.state.psi,
    "v_f": lambda f, o: f.state.v_f,
    "v_s": lambda f, o: f.state.v_s,
    "r": lambda f, o: f.state.r,
    "gyro": lambda f, o: f.yaw_rate,
    "compass": lambda f, o: f.heading,
    "setpoint": lambda f, o: o.setpoint,
    "lock": lambda f, o: o.saccade_lock,
    "u_f": lambda f, o: o.u_f,
    "u_s": lambda f, o: o.u_s,
    "u_psi": lambda f, o: o.u_psi,
    "fx": lambda f, o: o.command.fx,
    "fy": lambda f, o: o.command.fy,
    "tz": lambda f, o: o.command.tz,
    "lift_fan": lambda f, o: o.lift_fan,
    "hl_tz": lambda f, o: o.heading_lock_tz,
    "active": lambda f, o: o.arbitration.describe(),
}
#: The log's columns of each eye refresh: name -> value of (frame, autopilot output).
OF_COLUMNS: dict[str, Callable[[SensorFrame, TickOutput], Any]] = {
    "of_tick": lambda f, o: f.k,
    "of": lambda f, o: f.of,
    "of_status": lambda f, o: f.of_status,
    "true_of": lambda f, o: f.true_of,
    "distances": lambda f, o: f.distances,
    "isi_u_f": lambda f, o: o.intersaccadic.u_f if o.intersaccadic else 0.0,
    "isi_u_s": lambda f, o: o.intersaccadic.u_s if o.intersaccadic else 0.0,
}


class FlightLogger:
    """The observer behind :class:`FlightLog`: every column of :data:`TICK_COLUMNS` at each
    tick and of :data:`OF_COLUMNS` at each eye refresh; ``t`` counted from ``t0`` [s]."""

    def __init__(self, t0: float) -> None:
        self.t0 = t0
        self._ticks: list[tuple] = []
        self._refreshes: list[tuple] = []

    def after_step(self, frame: SensorFrame, out: TickOutput, state: State) -> None:
        """Append the tick's row (and the refresh's, if the eye refreshed)."""
        self._ticks.append(tuple(get(frame, out) for get in TICK_COLUMNS.values()))
        if frame.of is not None:
            self._refreshes.append(tuple(get(frame, out) for get in OF_COLUMNS.values()))

    def log(self) -> FlightLog:
        """The columns as arrays (``active`` as a list of strings)."""
        ticks = list(zip(*self._ticks, strict=True)) or [()] * len(TICK_COLUMNS)
        refreshes = list(zip(*self._refreshes, strict=True)) or [()] * len(OF_COLUMNS)
        arrays: dict[str, Any] = {
            name: list(column) if name == "active" else np.asarray(column)
            for name, column in zip(TICK_COLUMNS, ticks, strict=True)}
        arrays["t"] = arrays["t"] - self.t0
        arrays.update({name: np.asarray(column)
                       for name, column in zip(OF_COLUMNS, refreshes, strict=True)})
        if not self._refreshes:
            for name in ("of", "of_status", "true_of", "distances"):
                arrays[name] = np.zeros((0, 8))
        return FlightLog(**arrays)


def fly(world, start, *, seed: int = 0, duration: float = 60.0,
        sim_params: SimParams | None = None, autopilot_params: AutopilotParams | None = None,
        keep_log: bool = True, stop_at_outcome: bool = True,
        observers: Sequence[FlightObserver] = ()) -> FlightResult:
    """Fly ``start`` (a StartPose) in ``world`` until it exits, collides, leaves the world or
    ``duration`` [s] runs out.  ``keep_log`` keeps the :class:`FlightLog` (a
    :class:`FlightLogger` among the observers); each of ``observers`` sees every tick (see
    :class:`FlightObserver`).  ``stop_at_outcome=False`` flies the whole duration whatever
    happens (walls do not stop the craft): for benchmarks of the computing cost only.

    Without observers, a flight in a vector world is a fleet of one, flown by the compiled
    flight loop (:mod:`hovercraft_sim.sim.fleet.loop`); otherwise (observers, a map's
    occupancy grid) the simulator and the autopilot are stepped here tick by tick, through
    the same kernels."""
    if not observers:
        from hovercraft_sim.sim.fleet.loop import fly_vector_batch
        from hovercraft_sim.world.vector import VectorWorld
        if isinstance(world, VectorWorld):
            (flight,) = fly_vector_batch(world, [start], [seed], duration,
                                         sim_params or SimParams(),
                                         autopilot_params or AutopilotParams(),
                                         stop_at_outcome, 0, None, False, 0, keep_log)
            return flight.result
    return fly_stepped(world, start, seed=seed, duration=duration, sim_params=sim_params,
                       autopilot_params=autopilot_params, keep_log=keep_log,
                       stop_at_outcome=stop_at_outcome, observers=observers)[0]


def fly_stepped(world, start, *, seed: int = 0, duration: float = 60.0,
                sim_params: SimParams | None = None,
                autopilot_params: AutopilotParams | None = None, keep_log: bool = True,
                stop_at_outcome: bool = True, observers: Sequence[FlightObserver] = ()
                ) -> tuple[FlightResult, Simulator]:
    """:func:`fly` with the simulator and the autopilot (the nodes' classes) stepped tick
    by tick from Python, in any world; returns the result and the simulator at the end
    (:attr:`Simulator.outcome_k`: the tick the outcome came at)."""
    sim = Simulator(world, start, sim_params, seed)
    sp = sim.params
    t0 = ns_to_seconds(sim.stamp_ns(0))
    pilot = Autopilot(start.psi_set, autopilot_params, 1.0 / sp.control_rate, t0=t0,
                      of_period=eye_period(sp.eye.refresh_rate))
    n_ticks = round(duration * sp.control_rate)
    logger = FlightLogger(t0) if keep_log else None
    watching = ([logger] if logger is not None else []) + list(observers)
    path = 0.0
    outcome = "timed_out"
    for _ in range(n_ticks):
        frame = sim.sense()
        out = pilot.tick(frame.t, frame.yaw_rate, frame.heading, frame.of)
        s = frame.state
        x_prev, y_prev = s.x, s.y
        ended = sim.step(out.command, out.lift_fan)
        ns = sim.craft.state
        path += math.hypot(ns.x - x_prev, ns.y - y_prev)
        for observer in watching:
            observer.after_step(frame, out, ns)
        if ended is not None and stop_at_outcome:
            outcome = ended
            break
    if sim.outcome is not None:
        outcome = sim.outcome
    elapsed = sim.k / sp.control_rate
    return FlightResult(
        world=world.name,
        start=(start.x, start.y, start.psi, start.psi_set),
        seed=seed,
        outcome=outcome,
        duration=elapsed,
        mean_speed=path / elapsed if elapsed > 0 else 0.0,
        min_wall_distance=sim.min_wall_distance,
        saccades=list(pilot.saccades.events),
        log=logger.log() if logger is not None else None,
    ), sim
