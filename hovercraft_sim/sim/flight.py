"""One closed-loop flight, in-process: the simulator and the autopilot, tick by tick.

This is the batch runner's engine.  In a vector world without observers, :func:`fly` is a
fleet of one of the compiled flight loop (:mod:`hovercraft_sim.sim.fleet.loop`); otherwise
:func:`~hovercraft_sim.sim.stepped.fly_stepped` steps
:class:`hovercraft_autopilot.autopilot.Autopilot` (the same cores in the same order as the
node graph) and :class:`hovercraft_sim.sim.simulator.Simulator` (the ``simulator`` node's)
from Python.  Both run the same kernels, so a flight here is the flight of the graph in
lockstep.  The log and result types are :mod:`hovercraft_sim.sim.results`'.
"""

from __future__ import annotations

from collections.abc import Sequence

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.saccade import SaccadeEvent
from hovercraft_sim.sim.fleet.loop import FlightOptions, fly_vector_batch
from hovercraft_sim.sim.results import FlightLog, FlightResult
from hovercraft_sim.sim.simulator import SimParams
from hovercraft_sim.sim.stepped import (
    OF_COLUMNS,
    TICK_COLUMNS,
    FlightLogger,
    FlightObserver,
    fly_stepped,
)
from hovercraft_sim.world.vector import VectorWorld

__all__ = ["OF_COLUMNS", "TICK_COLUMNS", "FlightLog", "FlightLogger", "FlightObserver",
           "FlightResult", "SaccadeEvent", "fly", "fly_stepped"]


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
    the same kernels.

    Nine parameters: all but the world and the start are keyword-only, each named where
    it is given (the commands, the runs and the tests name each)."""
    if not observers and isinstance(world, VectorWorld):
        (flight,) = fly_vector_batch(
            world, [start], [seed], sp=sim_params or SimParams(),
            autopilot=autopilot_params or AutopilotParams(),
            options=FlightOptions(duration=duration, stop_at_outcome=stop_at_outcome,
                                  keep_log=keep_log))
        return flight.result
    return fly_stepped(world, start, seed=seed, duration=duration, sim_params=sim_params,
                       autopilot_params=autopilot_params, keep_log=keep_log,
                       stop_at_outcome=stop_at_outcome, observers=observers)[0]
