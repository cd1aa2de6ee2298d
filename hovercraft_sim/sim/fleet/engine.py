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
per remembered control tick, and
with ``trace`` or ``keep_log`` the logs' rows (176 bytes per tick, 272 per eye refresh).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.facets import FACET_AZIMUTHS
from hovercraft_sim.sim.fleet.loop import fly_vector_batch
from hovercraft_sim.sim.results import FleetFlight
from hovercraft_sim.sim.simulator import SimParams
from hovercraft_sim.sim.stepped import fly_stepped
from hovercraft_sim.world.vector import VectorWorld

AZIMUTHS = np.asarray(FACET_AZIMUTHS)
DEFAULT_BATCH = 2000    #: crafts flown at once by default
#: a sweep's chunk of fewer flights is flown flight by flight by the scalar runner; the
#: compiled flight loop is faster than the scalar runner for a fleet of any size (a fleet of
#: one is how ``fly()`` flies), so every group goes to the fleet
MIN_FLEET = 1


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
    few hundred flights per batch).  Results in input order."""
    if len(starts) != len(seeds):
        raise ValueError(f"fly_fleet: {len(starts)} starts but {len(seeds)} seeds")
    out: list[FleetFlight] = []
    for k in range(0, len(starts), max(1, batch)):
        out += _fly_batch(world, starts[k:k + batch], seeds[k:k + batch], duration,
                          sim_params or SimParams(), autopilot_params or AutopilotParams(),
                          stop_at_outcome, keep_tail, progress, trace, position, keep_log)
    return out


def _fly_batch(world, starts, seeds, duration: float, sp: SimParams, ap: AutopilotParams,
               stop_at_outcome: bool, keep_tail: int, progress: str | None, trace: bool,
               position: int, keep_log: bool) -> list[FleetFlight]:
    n = len(starts)
    if n == 0:
        return []
    if isinstance(world, VectorWorld):      # the compiled flight loop
        return fly_vector_batch(world, starts, seeds, duration, sp, ap, stop_at_outcome,
                                keep_tail, progress, trace, position, keep_log)
    return [_fly_stepped(world, start, seed, duration, sp, ap, stop_at_outcome, keep_tail,
                         trace, keep_log) for start, seed in zip(starts, seeds, strict=True)]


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


def _fly_stepped(world, start, seed: int, duration: float, sp: SimParams,
                 ap: AutopilotParams, stop_at_outcome: bool, keep_tail: int, trace: bool,
                 keep_log: bool) -> FleetFlight:
    """One flight of a world the compiled loop cannot fly (a map's occupancy grid), by the
    scalar classes stepped tick by tick (:func:`~hovercraft_sim.sim.flight.fly_stepped`),
    with the end of its track as the fleet keeps it."""
    track = _Track(trace)
    result, sim = fly_stepped(world, start, seed=seed, duration=duration, sim_params=sp,
                              autopilot_params=ap, keep_log=keep_log,
                              stop_at_outcome=stop_at_outcome, observers=[track])
    checked = sim.outcome_k if sim.outcome_k is not None else sim.k   # poses checked
    poses = np.asarray(track.after[:checked], dtype=float).reshape(-1, 3)
    end = tuple(float(v) for v in poses[-1]) if checked else None
    keep = poses[-keep_tail:] if keep_tail > 0 else poses[:0]
    recent = float(np.sum(np.hypot(np.diff(keep[:, 0]), np.diff(keep[:, 1])))) \
        if len(keep) >= 2 else 0.0
    speed = (math.hypot(poses[-1, 0] - poses[-2, 0], poses[-1, 1] - poses[-2, 1])
             / (1.0 / sp.control_rate) if checked >= 2 else math.nan)
    return FleetFlight(result, end, recent, speed,
                       np.asarray(track.trace, dtype=float).reshape(-1, 6) if trace else None)




__all__ = ["FleetFlight", "fly_fleet"]
