"""The fleet engine: N flights of one world and one parameter set, in lockstep as arrays.

:func:`fly_fleet` is :func:`hovercraft_sim.sim.flight.fly` for many starts and noise seeds at
once.  Every craft has the simulator's state and sensors (:mod:`.dynamics`, the eye of
:func:`hovercraft_sim.sim.eye.lms_readings`, :mod:`.world`) and the autopilot's
(:mod:`.autopilot`) as one entry of each array; a control tick advances all of them, and a
flight that has ended drops out of the arrays.  Each craft draws its eye and sensor noise
from the generators :class:`hovercraft_sim.sim.simulator.Simulator` would give its seed, in the
same order, so a flight here is the scalar runner's flight (test/test_fleet.py).

Large fleets are flown in batches (``batch`` crafts at a time, each with its own progress
bar), which bounds the memory: about 2 kB per craft plus, with ``keep_tail``, 8 bytes per
remembered control tick.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.facets import FACET_AZIMUTHS
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.timing import eye_period, ns_to_seconds
from hovercraft_sim.sim.eye import lms_readings, theoretical_of
from hovercraft_sim.sim.fleet.autopilot import FleetAutopilot
from hovercraft_sim.sim.fleet.dynamics import FleetState, advance
from hovercraft_sim.sim.fleet.world import fleet_world
from hovercraft_sim.sim.flight import FlightLog, FlightResult
from hovercraft_sim.sim.simulator import SimParams, Simulator
from hovercraft_sim.world.vector import VectorWorld

AZIMUTHS = np.asarray(FACET_AZIMUTHS)
NOISE_BLOCK = 64        #: eye refreshes (and control ticks) of noise drawn at once per craft
DEFAULT_BATCH = 2000    #: crafts flown at once by default
#: a sweep's chunk of fewer flights is flown flight by flight by the scalar runner, which is
#: then faster: a fleet tick costs a few hundred NumPy calls whatever the number of crafts
#: (about as much as 20 scalar flights' ticks; bench/bench_fleet.py, part 3)
MIN_FLEET = 24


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


class _Noise:
    """Standard normal draws of each craft's generator, ``NOISE_BLOCK`` uses at a time."""

    def __init__(self, gens: list[np.random.Generator], per_use: int) -> None:
        self.gens = gens
        self.per_use = per_use
        self.block = np.zeros((len(gens), 0, per_use))
        self.used = 0

    def next(self) -> np.ndarray:
        """(N, per_use) draws of the next use."""
        if self.used == self.block.shape[1]:
            self.block = np.stack([g.standard_normal(NOISE_BLOCK * self.per_use)
                                   .reshape(NOISE_BLOCK, self.per_use) for g in self.gens])
            self.used = 0
        out = self.block[:, self.used]
        self.used += 1
        return out

    def take(self, keep: np.ndarray) -> None:
        self.gens = [self.gens[i] for i in keep]
        self.block = self.block[keep]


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
    fw = fleet_world(world)
    ref = Simulator(world, starts[0], sp, 0)        # the schedule, stamps and eye constants
    hp = sp.hovercraft
    th = hp.thrusters
    t0 = ns_to_seconds(ref.stamp_ns(0))
    period = 1.0 / sp.control_rate
    pilot = FleetAutopilot(np.array([s.psi_set for s in starts], dtype=float), ap, period, t0,
                           eye_period(sp.eye.refresh_rate))
    eye_gens, sensor_gens = [], []
    for seed in seeds:
        ss = np.random.SeedSequence(seed).spawn(2)
        eye_gens.append(np.random.Generator(np.random.PCG64(ss[0])))
        sensor_gens.append(np.random.Generator(np.random.PCG64(ss[1])))
    eye_noise = _Noise(eye_gens, 8)
    n_sensor = int(sp.gyro_noise > 0.0) + int(sp.compass_noise > 0.0)
    sensor_noise = _Noise(sensor_gens, n_sensor) if n_sensor else None
    state = FleetState(*(np.array([getattr(s, f) for s in starts], dtype=float)
                         for f in ("x", "y", "psi")), np.zeros(n), np.zeros(n), np.zeros(n))
    ids = np.arange(n)
    min_wall = np.array([world.wall_distance(s.x, s.y) for s in starts], dtype=float)
    path = np.zeros(n)
    outcome = np.full(n, "", dtype=object)
    tail_n = max(0, keep_tail - 1)
    tail = np.zeros((n, tail_n))
    checked = np.zeros(n, dtype=np.int64)        # poses checked for contact so far
    prev_xy = np.full((n, 2), math.nan)           # pose checked before the last one
    last_xy = np.full((n, 3), math.nan)           # last pose checked
    done: dict[int, tuple] = {}
    n_ticks = round(duration * sp.control_rate)
    traces = np.full((n, n_ticks, 6), math.nan) if trace else None
    log = _Log(n, n_ticks, [ref.eye_refreshes(k) for k in range(n_ticks)]) if keep_log else None
    eye = ref.eye
    bar = None
    if progress is not None:
        from tqdm import tqdm
        bar = tqdm(total=round(n_ticks * period, 2), desc=f"{progress} ({n} flights)",
                   unit="s", file=sys.stderr, leave=False, position=position,
                   bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s simulated [{elapsed}{postfix}]")

    def finish(i_local: np.ndarray, k_steps: int) -> None:
        for i in i_local:
            done[int(ids[i])] = (outcome[i] or "timed_out", k_steps, path[i], min_wall[i],
                                 tuple(last_xy[i]) if checked[i] else None,
                                 _recent(tail[i], checked[i], tail_n),
                                 (math.hypot(last_xy[i, 0] - prev_xy[i, 0],
                                             last_xy[i, 1] - prev_xy[i, 1]) / period
                                  if checked[i] >= 2 else math.nan))

    for k in range(n_ticks):
        if len(ids) == 0:
            break
        s = state
        if traces is not None:
            traces[ids, k] = np.column_stack([s.x, s.y, s.psi, s.v_f, s.v_s, s.r])
        # sensors
        yaw_rate = s.r
        heading = s.psi
        if sensor_noise is not None:
            z = sensor_noise.next()
            j = 0
            if sp.gyro_noise > 0.0:
                yaw_rate = yaw_rate + sp.gyro_noise * z[:, j]
                j += 1
            if sp.compass_noise > 0.0:
                heading = wrap_angle(heading + sp.compass_noise * z[:, j])
        of = None
        if ref.eye_refreshes(k):
            dist = fw.raycast(s.x, s.y, s.psi[:, None] + AZIMUTHS, sp.eye.max_range)
            true_of = theoretical_of(dist, s.v_f[:, None], s.v_s[:, None], s.r[:, None],
                                     AZIMUTHS)
            seen = fw.seen(s.x, s.y, s.psi[:, None] + AZIMUTHS, dist, sp.eye.max_range)
            if seen is not None:   # the simulator's rule: no flow from a textureless wall
                true_of = np.where(seen, true_of, 0.0)
            of, status = lms_readings(true_of, eye_noise.next(), eye.dphi, eye.preferred,
                                      sp.eye)
            of = of.astype(np.float32).astype(np.float64)
        t = ns_to_seconds(ref.stamp_ns(k))
        fx, fy, tz, lift = pilot.tick(t, yaw_rate, heading, of)
        if log is not None:
            log.record(k, ids, s, yaw_rate, heading, pilot, fx, fy, tz, lift, th)
            if of is not None:
                log.record_of(k, ids, of, status, true_of, dist, pilot.isi_out)
        # the simulator's step
        finite = np.isfinite(fx) & np.isfinite(fy) & np.isfinite(tz)
        if not finite.all():
            fx, fy, tz = (np.where(finite, v, 0.0) for v in (fx, fy, tz))
        lift = np.where(np.isfinite(lift), lift, th.lift_fan_nominal)
        x0, y0 = s.x, s.y
        s = state = advance(s, fx, fy, tz, lift, hp, sp.steps_per_period)
        path += np.hypot(s.x - x0, s.y - y0)
        d = fw.wall_distance(s.x, s.y)
        min_wall = np.where(d < min_wall, d, min_wall)
        flying = outcome == ""
        if flying.any():
            idx = np.flatnonzero(flying)
            if tail_n:
                step = np.hypot(s.x[idx] - last_xy[idx, 0], s.y[idx] - last_xy[idx, 1])
                tail[idx, checked[idx] % tail_n] = np.where(checked[idx] >= 1, step, 0.0)
            prev_xy[idx] = last_xy[idx, :2]
            last_xy[idx] = np.column_stack([s.x[idx], s.y[idx], s.psi[idx]])
            checked[idx] += 1
            xs, ys, ps = s.x[idx], s.y[idx], s.psi[idx]
            hit = fw.hull_collides(xs, ys, ps, hp.length, hp.width, near=d[idx])
            ex = ~hit & fw.crossed_exit(x0[idx], y0[idx], xs, ys)
            out = ~hit & ~ex & ~fw.in_bounds(xs, ys)
            outcome[idx[hit]] = "collided"
            outcome[idx[ex]] = "exited"
            outcome[idx[out]] = "left_world"
            ended = idx[hit | ex | out]
            if stop_at_outcome and ended.size:
                finish(ended, k + 1)
                keep = np.ones(len(ids), dtype=bool)
                keep[ended] = False
                keep = np.flatnonzero(keep)
                state = state.take(keep)
                pilot.take(keep)
                eye_noise.take(keep)
                if sensor_noise is not None:
                    sensor_noise.take(keep)
                ids, min_wall, path, outcome = ids[keep], min_wall[keep], path[keep], \
                    outcome[keep]
                tail, checked, prev_xy, last_xy = tail[keep], checked[keep], prev_xy[keep], \
                    last_xy[keep]
        if bar is not None and (k + 1) % round(sp.control_rate) == 0:
            bar.update(1.0)
            bar.set_postfix(flying=len(ids), refresh=False)
    if len(ids) and n_ticks:
        finish(np.arange(len(ids)), n_ticks)
    if bar is not None:
        bar.close()
    events = pilot.events
    flights = []
    for i, (start, seed) in enumerate(zip(starts, seeds, strict=True)):
        oc, steps, p, mw, end, recent, speed = done.get(
            i, ("timed_out", 0, 0.0, world.wall_distance(start.x, start.y), None, 0.0,
                math.nan))
        elapsed = steps / sp.control_rate
        result = FlightResult(world=world.name, start=(start.x, start.y, start.psi,
                                                       start.psi_set),
                              seed=seed, outcome=oc, duration=elapsed,
                              mean_speed=p / elapsed if elapsed > 0 else 0.0,
                              min_wall_distance=float(mw), saccades=list(events[i]),
                              log=log.flight(i, steps, ref, t0) if log is not None else None)
        flights.append(FleetFlight(result, end, recent, speed,
                                   traces[i, :steps] if traces is not None else None))
    return flights


from hovercraft_sim.sim.fleet.loop import fly_vector_batch  # noqa: E402  (it imports this module)


class _Log:
    """The scalar runner's log columns of every craft, filled tick by tick."""

    TICK = ("x", "y", "psi", "v_f", "v_s", "r", "gyro", "compass", "setpoint", "lock", "u_f",
            "u_s", "u_psi", "fx", "fy", "tz", "lift_fan", "hl_tz", "isi_applied")
    OF = ("of", "of_status", "true_of", "distances")

    def __init__(self, n: int, n_ticks: int, refreshes: list[bool]) -> None:
        self.cols = {c: np.zeros((n, n_ticks)) for c in self.TICK}
        self.of_ticks = np.flatnonzero(refreshes)
        self.of_row = np.cumsum(refreshes) - 1
        m = len(self.of_ticks)
        self.of_cols = {c: np.zeros((n, m, 8)) for c in self.OF}
        self.isi = {c: np.zeros((n, m)) for c in ("isi_u_f", "isi_u_s")}

    def record(self, k: int, ids: np.ndarray, s: FleetState, gyro, compass, pilot, fx, fy,
               tz, lift, th) -> None:
        c = self.cols
        for name, v in (("x", s.x), ("y", s.y), ("psi", s.psi), ("v_f", s.v_f),
                        ("v_s", s.v_s), ("r", s.r), ("gyro", gyro), ("compass", compass),
                        ("setpoint", pilot.setpoint), ("lock", pilot.lock),
                        ("u_f", fx / th.surge_gain), ("u_s", fy / th.sway_gain),
                        ("u_psi", tz / th.yaw_gain), ("fx", fx), ("fy", fy), ("tz", tz),
                        ("lift_fan", lift), ("hl_tz", tz), ("isi_applied", pilot.isi_applied)):
            c[name][ids, k] = v

    def record_of(self, k: int, ids: np.ndarray, of, status, true_of, dist, isi) -> None:
        j = self.of_row[k]
        for name, v in (("of", of), ("of_status", status), ("true_of", true_of),
                        ("distances", dist)):
            self.of_cols[name][ids, j] = v
        self.isi["isi_u_f"][ids, j] = isi[0]
        self.isi["isi_u_s"][ids, j] = isi[1]

    def flight(self, i: int, steps: int, ref: Simulator, t0: float) -> FlightLog:
        """The FlightLog of craft ``i`` over its ``steps`` ticks, as fly() builds it."""
        stamps = [ref.stamp_ns(k) for k in range(steps)]
        arrays = {name: self.cols[name][i, :steps].copy() for name in self.TICK[:-1]}
        arrays["lock"] = arrays["lock"].astype(bool)
        m = int(np.searchsorted(self.of_ticks, steps))
        arrays.update({name: self.of_cols[name][i, :m].copy() for name in self.OF})
        arrays["of_status"] = arrays["of_status"].astype(np.int8)
        both = "fx,fy:intersaccadic tz:heading_lock"
        active = [both if a else "tz:heading_lock" for a in self.cols["isi_applied"][i, :steps]]
        return FlightLog(stamp_ns=np.asarray(stamps),
                         t=np.asarray([ns_to_seconds(st) - t0 for st in stamps]),
                         active=active, of_tick=self.of_ticks[:m].copy(),
                         isi_u_f=self.isi["isi_u_f"][i, :m].copy(),
                         isi_u_s=self.isi["isi_u_s"][i, :m].copy(), **arrays)


def _recent(ring: np.ndarray, checked: int, size: int) -> float:
    """Path [m] over the last ``size + 1`` poses checked, from the ring of step lengths
    (summed in time order, as TrackedWorld.recent_path sums them)."""
    if size == 0 or checked < 2:
        return 0.0
    m = min(checked - 1, size)
    start = (checked - m) % size
    order = (start + np.arange(m)) % size
    return float(np.sum(ring[order]))


__all__ = ["FleetFlight", "fly_fleet"]
