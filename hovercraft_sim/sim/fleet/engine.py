"""The fleet engine: N flights of one world and one parameter set.

:func:`fly_fleet` is :func:`hovercraft_sim.sim.flight.fly` for many starts and noise seeds at
once.  In a vector world every batch of crafts is flown by the compiled flight loop
(:mod:`.loop`: each craft's simulator and autopilot state as rows of arrays, the model's
kernels called for each craft, a flight that has ended skipped); any other world (a map's
occupancy grid) is flown craft by craft by the scalar classes stepped from Python.  Each
craft draws its eye and sensor noise from the generators
:class:`hovercraft_sim.sim.simulator.Simulator` gives its seed, in the same order, so a
flight here is the scalar runner's flight (test/test_fleet.py, test/test_golden.py).

Large fleets are flown in batches (``batch`` crafts at a time, each with its own progress
bar), which bounds the memory: about 1.6 kB per craft for the states and books plus the
noise and saccade rows of a span of the loop (5 s: about 15 kB), with ``keep_tail`` 8 bytes
per remembered control tick, with disturbances on (``SimParams.disturbances``) 5.4 kB per
craft for their state (its rings of past states and readings) and, when they draw noise,
up to 36 kB a span for the draws, and with ``trace`` or ``keep_log`` the logs' rows
(:data:`~hovercraft_sim.sim.fleet.loop.TICK_LOG` per tick,
:data:`~hovercraft_sim.sim.fleet.loop.OF_LOG` per eye refresh).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_sim.sim.classify import path_length, track_end
from hovercraft_sim.sim.fleet.loop import FlightOptions, fly_vector_batch
from hovercraft_sim.sim.results import FleetFlight
from hovercraft_sim.sim.simulator import SimParams
from hovercraft_sim.sim.stepped import fly_stepped
from hovercraft_sim.world.vector import VectorWorld

DEFAULT_BATCH = 2000    #: crafts flown at once by default


def fly_fleet(world, starts: Sequence, seeds: Sequence[int], *, duration: float = 60.0,
              sim_params: SimParams | None = None,
              autopilot_params: AutopilotParams | None = None,
              stop_at_outcome: bool = True, keep_tail: int = 0, batch: int = DEFAULT_BATCH,
              progress: str | None = None, trace: bool = False,
              position: int = 0, keep_log: bool = False) -> list[FleetFlight]:
    """Fly ``starts[i]`` (StartPose) with noise seed ``seeds[i]`` in ``world``, every flight
    as :func:`hovercraft_sim.sim.flight.fly` would (``duration`` [s], ``stop_at_outcome``:
    see there), in batches of ``batch`` crafts.  ``keep_tail``: how many of the last poses
    checked for contact to remember for :attr:`FleetFlight.recent_path`.  ``progress``: a
    description for a tqdm bar per batch on stderr (None: no bar), on line ``position``.
    ``trace``: keep each
    flight's state at every tick (:attr:`FleetFlight.trace`; 48 bytes per tick and flight,
    for tests and small fleets).  ``keep_log``: each result gets the scalar runner's
    :class:`~hovercraft_sim.sim.flight.FlightLog` (about 160 bytes per tick and flight: fly a
    few hundred flights per batch).  Results in input order.

    More than eight parameters: the options are keyword-only, each named where it is
    given (as :func:`~hovercraft_sim.sim.flight.fly`'s), and travel on as one
    :class:`~hovercraft_sim.sim.fleet.loop.FlightOptions`."""
    if len(starts) != len(seeds):
        raise ValueError(f"fly_fleet: {len(starts)} starts but {len(seeds)} seeds")
    options = FlightOptions(duration=duration, stop_at_outcome=stop_at_outcome,
                            keep_tail=keep_tail, progress=progress, trace=trace,
                            position=position, keep_log=keep_log)
    out: list[FleetFlight] = []
    for k in range(0, len(starts), max(1, batch)):
        out += _fly_batch(world, starts[k:k + batch], seeds[k:k + batch],
                          sim_params or SimParams(), autopilot_params or AutopilotParams(),
                          options)
    return out


def _fly_batch(world, starts, seeds, sp: SimParams, ap: AutopilotParams,
               options: FlightOptions) -> list[FleetFlight]:
    if len(starts) == 0:
        return []
    if isinstance(world, VectorWorld):      # the compiled flight loop
        return fly_vector_batch(world, starts, seeds, sp, ap, options)
    return [_fly_stepped(world, start, seed, sp, ap, options)
            for start, seed in zip(starts, seeds, strict=True)]


class _Track:
    """The poses a stepped flight passes through: after each step, and (``trace``) the
    state sensed at each tick."""

    def __init__(self, trace: bool) -> None:
        self.after: list[tuple[float, float, float]] = []
        self.trace: list[tuple[float, ...]] | None = [] if trace else None

    def after_step(self, frame, out, state) -> None:
        self.after.append((state.x, state.y, state.psi))
        if self.trace is not None:
            s = frame.state
            self.trace.append((s.x, s.y, s.psi, s.v_f, s.v_s, s.r))


def _fly_stepped(world, start, seed: int, sp: SimParams, ap: AutopilotParams,
                 options: FlightOptions) -> FleetFlight:
    """One flight of a world the compiled loop cannot fly (a map's occupancy grid), by the
    scalar classes stepped tick by tick (:func:`~hovercraft_sim.sim.flight.fly_stepped`),
    with the end of its track as the fleet keeps it."""
    track = _Track(options.trace)
    result, sim = fly_stepped(world, start, seed=seed, duration=options.duration,
                              sim_params=sp, autopilot_params=ap, keep_log=options.keep_log,
                              stop_at_outcome=options.stop_at_outcome, observers=[track])
    checked = sim.outcome_k if sim.outcome_k is not None else sim.k   # poses checked
    poses = track.after[:checked]
    end, speed = track_end(poses[-2:], 1.0 / sp.control_rate)
    recent = path_length(poses[-options.keep_tail:]) if options.keep_tail > 0 else 0.0
    trace = np.asarray(track.trace, dtype=float).reshape(-1, 6) if options.trace else None
    return FleetFlight(result, end, recent, speed, trace)


__all__ = ["FleetFlight", "fly_fleet"]
