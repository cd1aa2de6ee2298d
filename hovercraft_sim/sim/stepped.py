"""One closed-loop flight stepped tick by tick from Python: the simulator and the
autopilot as the nodes run them (:class:`~hovercraft_sim.sim.simulator.Simulator`,
:class:`~hovercraft_autopilot.autopilot.Autopilot`), with observers of every tick.

:func:`fly_stepped` is ``fly()``'s path for observers and for worlds the compiled flight
loop cannot fly (a map's occupancy grid), and the reference the compiled loop is checked
against (test/test_fleet.py, test/test_golden.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from hovercraft_autopilot.autopilot import Autopilot, AutopilotParams, TickOutput
from hovercraft_autopilot.timing import eye_period, ns_to_seconds
from hovercraft_sim.sim.dynamics import State
from hovercraft_sim.sim.results import FlightLog, FlightResult
from hovercraft_sim.sim.simulator import SensorFrame, SimParams, Simulator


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


def fly_stepped(world, start, *, seed: int = 0, duration: float = 60.0,
                sim_params: SimParams | None = None,
                autopilot_params: AutopilotParams | None = None, keep_log: bool = True,
                stop_at_outcome: bool = True, observers: Sequence[FlightObserver] = ()
                ) -> tuple[FlightResult, Simulator]:
    """:func:`fly` with the simulator and the autopilot (the nodes' classes) stepped tick
    by tick from Python, in any world; returns the result and the simulator at the end
    (:attr:`Simulator.outcome_k`: the tick the outcome came at).  Nine parameters, as
    :func:`fly`'s: all but the world and the start keyword-only."""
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
        voltage = sim.battery_voltage()
        if voltage is not None:
            pilot.battery(voltage)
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
