"""The compiled flight loop: N crafts of a vector world flown to the end by one kernel call.

:func:`fly_span` flies every craft still flying through a span of control ticks, craft
after craft (the crafts are independent: each has its own state, its own noise and its own
rows of the logs), tick by tick as :func:`hovercraft_sim.sim.flight.fly` does:

1. the sensors of :class:`~hovercraft_sim.sim.simulator.Simulator` (:func:`sense`): gyro
   and compass with their noise, and at each eye refresh the ray casts of
   :mod:`hovercraft_sim.world.kernels`, Eq. 2 (:func:`hovercraft_sim.sim.eye.flow`), the
   textureless walls and the LMS black box (:func:`hovercraft_sim.sim.eye.lms_reading`),
   rounded to float32 as the nodes receive them;
2. the autopilot, :func:`hovercraft_autopilot.autopilot.autopilot_tick`;
3. the simulator's step (:func:`step`): Eq. 1's integrator
   (:func:`hovercraft_sim.sim.dynamics.integrate`), the wall distance, the contact check,
   the exit gates and the world's bounds, and the flight's outcome.

Each craft's noise is pre-drawn per span from the generators ``Simulator`` builds from its
seed, in the order the scalar runner draws it, so a flight here is the scalar runner's
flight bit for bit.  Logs and saccades go into preallocated arrays; a craft whose flight
ended is skipped from then on.  :func:`fly_vector_batch` is the Python side: it builds the
arrays, draws the noise, calls :func:`fly_span` once per :data:`SPAN` simulated seconds (the
progress bar's step) and turns the arrays into :class:`~hovercraft_sim.sim.flight.FlightResult`.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from hovercraft_autopilot import autopilot as ap
from hovercraft_autopilot.autopilot import AutopilotParams, autopilot_tick
from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.facets import FACET_AZIMUTHS
from hovercraft_autopilot.saccade import SaccadeEvent
from hovercraft_autopilot.timing import NS_PER_S, eye_period
from hovercraft_sim.sim.dynamics import STEP_BLOCK, integrate_held, lift_terms, saturate
from hovercraft_sim.sim.results import FleetFlight, FlightLog, FlightResult
from hovercraft_sim.sim.simulator import (
    OUTCOMES,
    SimParams,
    Simulator,
    eye_constants,
    eye_readings,
    gyro_compass,
    held_command,
    outcome_code,
)
from hovercraft_sim.world.kernels import (
    contact_radius,
    crosses_gate,
    hull_collides,
    ray_distance,
    wall_distance2,
    wall_distance_every,
)

AZIMUTHS = np.asarray(FACET_AZIMUTHS)
#: the per-tick log columns (``tick_log``'s last axis)
TICK = ("x", "y", "psi", "v_f", "v_s", "r", "gyro", "compass", "setpoint", "lock", "u_f",
        "u_s", "u_psi", "fx", "fy", "tz", "lift_fan", "hl_tz", "src_fx", "src_fy", "src_tz",
        "missing")
N_TICK = len(TICK)
N_OF_LOG = 34     #: of (8), status (8), true_of (8), distances (8), isi_u_f, isi_u_s
N_EVENT = 7       #: t, side, incidence, amplitude, set-point before and after, trigger
#: [s] simulated per :func:`fly_span` call: the noise of that long is drawn per craft at a
#: time, and the progress bar moves by as much
SPAN = 5.0
#: [m] what :func:`fly_span`'s lower bound of the wall distance loses at each step besides
#: the step's length: far above the rounding of a distance or a step length (1e-15 m here)
FLOOR_MARGIN = 1e-9


@kernel(borrowed=True)
def wall_distance(x: float, y: float, ax: np.ndarray, ay: np.ndarray, ex: np.ndarray,
                  ey: np.ndarray, inv_ee: np.ndarray, every: np.ndarray,
                  grid: np.ndarray) -> float:
    """:meth:`VectorWorld.wall_distance` [m] at (x, y) [m]: inside the bucket grid (its
    corner x, y, 1 / side, columns, rows in ``grid``) the kernel's distance over every
    segment (the bucket's candidates hold the nearest one), outside it the hypot of
    every segment; NaN for a position that is not finite."""
    fx = (x - grid[0]) * grid[2]
    fy = (y - grid[1]) * grid[2]
    if 0.0 <= fx < grid[3] and 0.0 <= fy < grid[4]:
        return math.sqrt(wall_distance2(x, y, ax, ay, ex, ey, inv_ee, every))
    if not (math.isfinite(x) and math.isfinite(y)):
        return math.nan
    return wall_distance_every(x, y, ax, ay, ex, ey, inv_ee)


@kernel(borrowed=True, inline=True)
def sense(x: float, y: float, psi: float, v_f: float, v_s: float, r: float,
          eye_noise: np.ndarray, world: tuple, eye: tuple, of: np.ndarray,
          status: np.ndarray, true_of: np.ndarray, dist: np.ndarray,
          seen: np.ndarray) -> None:
    """One eye refresh of :meth:`Simulator.sense` at the pose (x, y, psi) [m, m, rad] with
    the body speeds [m/s] and yaw rate [rad/s]: the ray casts of the world's kernels
    (``dist``, D_phi [m]; ``seen``, the first wall along the ray textured), then
    :func:`~hovercraft_sim.sim.simulator.eye_readings` (``true_of``, ``of``, ``status``)
    from the 8 draws ``eye_noise``."""
    ax, ay, ex, ey, length, seen_mode, tax, tay, tex, tey, tlen = world[:11]
    az = eye[0]
    max_range = eye[5][0]
    for f in range(8):
        angle = psi + az[f]
        c = math.cos(angle)
        s = math.sin(angle)
        d = ray_distance(x, y, c, s, ax, ay, ex, ey, length, max_range)
        dist[f] = d
        seen[f] = seen_mode == 0 or (seen_mode == 1 and ray_distance(
            x, y, c, s, tax, tay, tex, tey, tlen, max_range) <= d)
    eye_readings(dist, seen, v_f, v_s, r, eye_noise, eye, of, status, true_of)


@kernel(borrowed=True, inline=True)
def step(state: np.ndarray, fx: float, fy: float, tz: float, lift: float, dyn: np.ndarray,
         n_steps: int, held: np.ndarray, steps: np.ndarray) -> None:
    """:meth:`Simulator.step`'s integration (``dyn``: mass, inertia, zeta, its lift
    exponent, Coriolis factor, dt, the three gains, the nominal lift fan signal) of the
    command :func:`~hovercraft_sim.sim.simulator.held_command` makes of (fx, fy, tz,
    lift); ``state`` (x, y, psi, v_f, v_s, r) advanced in place: what
    :func:`~hovercraft_sim.sim.dynamics.integrate` does, with the lift fan's terms kept in
    ``held`` (the signal, then :func:`~hovercraft_sim.sim.dynamics.lift_terms`; NaN at
    first) while the signal stays the same (the lift fan changes only at saccades), and
    ``steps`` the integrator's scratch."""
    fx, fy, tz, lift = held_command(fx, fy, tz, lift, dyn[9])
    if lift != held[0]:
        held[0] = lift
        held[1], held[2], held[3], held[4], held[5] = lift_terms(lift, dyn[0], dyn[1],
                                                                  dyn[2], dyn[3], dyn[5])
    u_f, u_s, u_psi = saturate(fx / dyn[6], fy / dyn[7], tz / dyn[8])
    (state[0], state[1], state[2], state[3], state[4], state[5]) = integrate_held(
        state[0], state[1], state[2], state[3], state[4], state[5], u_f, u_s, u_psi,
        held[1], held[2], held[3], held[4], held[5], dyn[0], dyn[4], dyn[5], dyn[6], dyn[7],
        dyn[8], n_steps, steps)


@kernel(borrowed=True, inline=True)
def outcome(x0: float, y0: float, state: np.ndarray, near: float, world: tuple,
            hull: np.ndarray, contact: float) -> int:
    """:func:`~hovercraft_sim.sim.simulator.outcome_code` of the motion (x0, y0) ->
    ``state``'s pose, with the vector world's kernels (``near``: the wall distance [m]
    there, to skip the contact check of a pose farther than ``contact`` [m], the hull's
    circumradius plus 1e-6 m (:func:`contact_radius`), from every wall; a pose that is not
    finite collides)."""
    ax, ay, ex, ey = world[0], world[1], world[2], world[3]
    gates, bounds, every = world[11], world[12], world[14]
    x, y, psi = state[0], state[1], state[2]
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)):
        return outcome_code(True, False, False)
    hit = not near > contact and hull_collides(x, y, psi, hull[0], hull[1], ax, ay, ex, ey,
                                               every)
    return outcome_code(hit, not hit and crosses_gate(x0, y0, x, y, gates),
                        bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3])


@kernel(borrowed=True)
def fly_span(k0: int, k1: int, ts: np.ndarray, refresh: np.ndarray, of_row: np.ndarray,
             sim: np.ndarray, pilots: np.ndarray, prms: np.ndarray,
             books: tuple, eye_z: np.ndarray, sensor_z: np.ndarray, sensor: np.ndarray,
             world: tuple, eye: tuple, dyn: np.ndarray, hull: np.ndarray, n_steps: int,
             stop_at_outcome: bool, log_ticks: bool, tick_log: np.ndarray, log_of: bool,
             of_log: np.ndarray, events: np.ndarray, n_events: np.ndarray,
             scratch: tuple) -> None:
    """Fly ticks ``k0`` to ``k1`` - 1 of every craft still flying (``books[0]``, active).
    ``ts``, ``refresh``, ``of_row``: each tick's time [s], whether the eye refreshes and
    its row in ``of_log``; ``sim`` (N, 6) and ``pilots`` (N, of ``ap.STATE``): the states,
    ``prms`` (1, of ``ap.PARAMS``) the autopilot's parameters;
    ``books``: active, outcome code, ticks flown, path [m], minimum wall distance [m], the
    track's ring of step lengths [m], poses checked, the two last poses checked, a lower
    bound of the wall distance [m] (below);
    ``eye_z`` (N, refreshes in the span, 8) and ``sensor_z`` (N, ticks in the span, gyro
    and/or compass) the span's noise; ``sensor``: gyro and compass noise std [rad/s,
    rad].  Saccades go to ``events`` (N, E, 7), ``n_events`` counting them.  ``scratch``
    (:func:`scratch_arrays`, zeros): the tick's outputs and the eye's readings."""
    active, code, steps, path, min_wall, tail, checked, prev_xy, last_xy, floor = books
    outs, of, status, true_of, dist, seen, held, steps_scratch = scratch
    out = outs[0]
    prm = prms[0]
    tail_n = tail.shape[1]
    contact = contact_radius(hull[0], hull[1])
    first_refresh = of_row[k0] if refresh[k0] else of_row[k0] + 1
    for i in range(sim.shape[0]):
        if not active[i]:
            continue
        s = sim[i]
        for k in range(k0, k1):
            x0 = s[0]
            y0 = s[1]
            if log_ticks:
                for c in range(6):
                    tick_log[i, k, c] = s[c]
            z = sensor_z[i, k - k0]
            yaw_rate, heading = gyro_compass(s[5], s[2], sensor[0], sensor[1], z[0],
                                             z[1] if sensor[0] > 0.0 else z[0])
            has_of = refresh[k]
            if has_of:
                sense(s[0], s[1], s[2], s[3], s[4], s[5], eye_z[i, of_row[k] - first_refresh],
                      world, eye, of, status, true_of, dist, seen)
            autopilot_tick(pilots[i], prm, ts[k], yaw_rate, heading, of, has_of, out)
            if out["fired"]:
                e = n_events[i]
                events[i, e, 0] = out["saccade_t"]
                events[i, e, 1] = out["side"]
                events[i, e, 2] = out["incidence"]
                events[i, e, 3] = out["amplitude"]
                events[i, e, 4] = out["before"]
                events[i, e, 5] = out["after"]
                events[i, e, 6] = out["trigger"]
                n_events[i] = e + 1
            if log_ticks:
                row = tick_log[i, k]
                row[6] = yaw_rate
                row[7] = heading
                row[8] = out["setpoint"]
                row[9] = 1.0 if out["lock"] else 0.0
                row[10] = out["u_f"]
                row[11] = out["u_s"]
                row[12] = out["u_psi"]
                row[13] = out["fx"]
                row[14] = out["fy"]
                row[15] = out["tz"]
                row[16] = out["lift_fan"]
                row[17] = out["hl_tz"]
                row[18] = out["src_fx"]
                row[19] = out["src_fy"]
                row[20] = out["src_tz"]
                row[21] = out["missing"]
            if log_of and has_of:
                row = of_log[i, of_row[k]]
                for f in range(8):
                    row[f] = of[f]
                    row[8 + f] = status[f]
                    row[16 + f] = true_of[f]
                    row[24 + f] = dist[f]
                row[32] = out["isi_u_f"]
                row[33] = out["isi_u_s"]
            # the simulator's step
            step(s, out["fx"], out["fy"], out["tz"], out["lift_fan"], dyn, n_steps, held,
                 steps_scratch)
            steps[i] = k + 1
            moved = math.hypot(s[0] - x0, s[1] - y0)
            path[i] += moved
            # The wall distance moves by at most the step's length (it is 1-Lipschitz), so
            # floor[i], its last value less the steps since (each less FLOOR_MARGIN, far
            # more than the rounding of a distance or a step), is below it.  While that
            # bound is above both the shortest distance so far and the hull's contact
            # radius, the distance can change neither the minimum nor the outcome (the
            # contact check reads it only to be skipped beyond that radius): it is not
            # computed, and the bound goes to the outcome check in its place.
            floor[i] = floor[i] - moved - FLOOR_MARGIN
            if floor[i] > min_wall[i] and floor[i] > contact:
                d = floor[i]
            else:
                d = wall_distance(s[0], s[1], world[0], world[1], world[2], world[3],
                                  world[13], world[14], world[15])
                floor[i] = d - FLOOR_MARGIN
                if d < min_wall[i]:
                    min_wall[i] = d
            if code[i] == 0:
                if tail_n:
                    slot = checked[i] % tail_n
                    if checked[i] < 1:
                        tail[i, slot] = 0.0
                    elif last_xy[i, 0] == x0 and last_xy[i, 1] == y0:
                        tail[i, slot] = moved      # the last pose checked is this step's start
                    else:
                        tail[i, slot] = math.hypot(s[0] - last_xy[i, 0], s[1] - last_xy[i, 1])
                prev_xy[i, 0] = last_xy[i, 0]
                prev_xy[i, 1] = last_xy[i, 1]
                last_xy[i, 0] = s[0]
                last_xy[i, 1] = s[1]
                last_xy[i, 2] = s[2]
                checked[i] += 1
                code[i] = outcome(x0, y0, s, d, world, hull, contact)
                if code[i] != 0 and stop_at_outcome:
                    active[i] = False
                    break


def scratch_arrays(n_steps: int) -> tuple:
    """Scratch arrays of one :func:`fly_span` call: the autopilot's tick record (an array
    of one :data:`~hovercraft_autopilot.autopilot.TICK`), the eye's 8 flows, statuses, true
    flows, distances and textured flags (zeros), :func:`step`'s lift fan terms (NaN: none
    yet) and the integrator's scratch for ``n_steps`` steps a control period."""
    return (np.zeros(1, ap.TICK), np.zeros(8), np.zeros(8, dtype=np.int64), np.zeros(8),
            np.zeros(8), np.zeros(8, dtype=np.bool_), np.full(6, math.nan),
            np.zeros((max(1, min(n_steps, STEP_BLOCK)), 8)))


def tick_times(origin_ns: int, period_ns: int, n_ticks: int) -> np.ndarray:
    """[s] :func:`~hovercraft_autopilot.timing.ns_to_seconds` of every tick's stamp."""
    ns = origin_ns + np.arange(n_ticks, dtype=np.int64) * period_ns
    sec, nsec = np.divmod(ns, NS_PER_S)
    return sec.astype(float) + nsec.astype(float) * 1e-9


def refreshes(sim: Simulator, n_ticks: int) -> np.ndarray:
    """Whether the eye refreshes at each tick (:meth:`Simulator.eye_refreshes`)."""
    k = np.arange(n_ticks, dtype=np.int64)
    num, den = sim._eye_num, sim._eye_den
    out = (k * num) // den != ((k - 1) * num) // den
    if n_ticks:
        out[0] = True
    return out


def world_arrays(world) -> tuple:
    """The arrays of :func:`fly_span`'s ``world`` of a VectorWorld."""
    ax, ay, ex, ey, length, inv_ee = world.segment_arrays
    if world.textured_world is not None:
        mode = 1
        tax, tay, tex, tey, tlen, _ = world.textured_world.segment_arrays
    else:
        mode = 0 if all(world.textured) else 2
        tax = tay = tex = tey = tlen = np.zeros(0)
    gates = np.ascontiguousarray(np.asarray(world.exits, dtype=float).reshape(-1, 4))
    grid = np.array(world.bucket_grid, dtype=float)
    return (ax, ay, ex, ey, length, mode, tax, tay, tex, tey, tlen, gates,
            np.array(world.bounds, dtype=float), inv_ee, np.arange(len(ax)), grid)


def fly_vector_batch(world, starts, seeds, duration: float, sp: SimParams,
                     autopilot: AutopilotParams, stop_at_outcome: bool, keep_tail: int,
                     progress: str | None, trace: bool, position: int, keep_log: bool):
    """:func:`hovercraft_sim.sim.fleet.engine.fly_fleet`'s batch in a vector world, by
    :func:`fly_span`: the list of :class:`~hovercraft_sim.sim.fleet.engine.FleetFlight`."""
    n = len(starts)
    ref = Simulator(world, starts[0], sp, 0)        # the schedule, stamps and eye constants
    hp = sp.hovercraft
    th = hp.thrusters
    period = 1.0 / sp.control_rate
    n_ticks = round(duration * sp.control_rate)
    ts = tick_times(ref.origin_ns, sp.period_ns, max(n_ticks, 1))
    t0 = float(ts[0])
    refresh = refreshes(ref, n_ticks)
    of_row = (np.cumsum(refresh) - 1).astype(np.int64)
    n_refresh = int(refresh.sum())
    of_period = eye_period(sp.eye.refresh_rate)
    arbiter = ap.paper_arbiter(period, of_period, saccade_lock_priority=ap.saccade_lock_priority(
        autopilot.intersaccadic.inhibit))
    prms = np.zeros(1, ap.PARAMS)
    prms[0] = ap.kernel_params(autopilot, period, of_period, arbiter)
    pilots = ap.initial_state([float(s.psi_set) for s in starts], autopilot, t0)
    sim = np.array([[s.x, s.y, s.psi, 0.0, 0.0, 0.0] for s in starts], dtype=float)
    eye_gens, sensor_gens = [], []
    for seed in seeds:
        ss = np.random.SeedSequence(seed).spawn(2)
        eye_gens.append(np.random.Generator(np.random.PCG64(ss[0])))
        sensor_gens.append(np.random.Generator(np.random.PCG64(ss[1])))
    n_sensor = int(sp.gyro_noise > 0.0) + int(sp.compass_noise > 0.0)
    tail_n = max(0, keep_tail - 1)
    books = (np.ones(n, dtype=np.bool_), np.zeros(n, dtype=np.int64),
             np.zeros(n, dtype=np.int64), np.zeros(n),
             np.array([world.wall_distance(s.x, s.y) for s in starts], dtype=float),
             np.zeros((n, tail_n)), np.zeros(n, dtype=np.int64), np.full((n, 2), math.nan),
             np.full((n, 3), math.nan), np.full(n, -math.inf))
    active, code, steps, path, min_wall, tail, checked, prev_xy, last_xy, _ = books
    log_ticks = keep_log or trace
    tick_log = np.zeros((n, n_ticks, N_TICK)) if log_ticks else np.zeros((1, 1, N_TICK))
    of_log = np.zeros((n, n_refresh, N_OF_LOG)) if keep_log else np.zeros((1, 1, N_OF_LOG))
    w = world_arrays(world)
    e = eye_constants(ref.eye, sp.eye)
    dyn = np.array([hp.mass, hp.inertia, hp.zeta, hp.zeta_lift_exponent, hp.coriolis_factor,
                    hp.dt, th.surge_gain, th.sway_gain, th.yaw_gain, th.lift_fan_nominal])
    hull = np.array([hp.length, hp.width])
    sensor = np.array([sp.gyro_noise, sp.compass_noise])
    saccades: list[list[SaccadeEvent]] = [[] for _ in range(n)]
    span = max(1, round(SPAN * sp.control_rate))
    bar = None
    if progress is not None:
        from tqdm import tqdm
        bar = tqdm(total=round(n_ticks * period, 2), desc=f"{progress} ({n} flights)",
                   unit="s", file=sys.stderr, leave=False, position=position,
                   bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s simulated [{elapsed}{postfix}]")
    for k0 in range(0, n_ticks, span):
        k1 = min(n_ticks, k0 + span)
        flying = np.flatnonzero(active)
        if flying.size == 0:
            break
        m = int(refresh[k0:k1].sum())
        eye_z = np.zeros((n, m, 8))
        sensor_z = np.zeros((n, k1 - k0, 2))
        for i in flying:
            if m:
                eye_gens[i].standard_normal(out=eye_z[i])
            if n_sensor:
                sensor_z[i, :, :n_sensor] = sensor_gens[i].standard_normal(
                    (k1 - k0) * n_sensor).reshape(k1 - k0, n_sensor)
        events = np.zeros((n, m + 2, N_EVENT))
        n_events = np.zeros(n, dtype=np.int64)
        fly_span(k0, k1, ts, refresh, of_row, sim, pilots, prms, books, eye_z, sensor_z,
                 sensor, w, e, dyn, hull, sp.steps_per_period, stop_at_outcome, log_ticks,
                 tick_log, keep_log, of_log, events, n_events,
                 scratch_arrays(sp.steps_per_period))
        for i in np.flatnonzero(n_events):
            for row in events[i, :n_events[i]]:
                t, side, i_hat, amplitude, before, after, total = row.tolist()
                saccades[i].append(SaccadeEvent(t, int(side), i_hat, amplitude, before, after,
                                                total))
        if bar is not None:
            bar.update((k1 - k0) * period)
            bar.set_postfix(flying=int(active.sum()), refresh=False)
    if bar is not None:
        bar.close()
    flights = []
    for i, (start, seed) in enumerate(zip(starts, seeds, strict=True)):
        k = int(steps[i])
        elapsed = k / sp.control_rate
        oc = OUTCOMES[code[i]] or "timed_out"
        log = _log(tick_log[i], of_log[i], k, refresh, ts, t0, ref) if keep_log else None
        result = FlightResult(world=world.name, start=(start.x, start.y, start.psi,
                                                       start.psi_set),
                              seed=seed, outcome=oc, duration=elapsed,
                              mean_speed=path[i] / elapsed if elapsed > 0 else 0.0,
                              min_wall_distance=float(min_wall[i]), saccades=saccades[i],
                              log=log)
        c = int(checked[i])
        end = tuple(float(v) for v in last_xy[i]) if c else None
        speed = (math.hypot(last_xy[i, 0] - prev_xy[i, 0], last_xy[i, 1] - prev_xy[i, 1])
                 / period if c >= 2 else math.nan)
        flights.append(FleetFlight(result, end, _recent(tail[i], c, tail_n), speed,
                                   tick_log[i, :k, :6].copy() if trace else None))
    return flights


def _log(ticks: np.ndarray, ofs: np.ndarray, k: int, refresh: np.ndarray, ts: np.ndarray,
         t0: float, ref: Simulator) -> FlightLog:
    """The :class:`FlightLog` of one craft's first ``k`` ticks, as fly() builds it."""
    cols = {name: ticks[:k, j].copy() for j, name in enumerate(TICK[:18])}
    cols["lock"] = cols["lock"].astype(bool)
    m = int(refresh[:k].sum())
    codes = ticks[:k, 18:22].astype(np.int64)
    texts: dict[tuple, str] = {}
    active = []
    for row in map(tuple, codes.tolist()):
        if row not in texts:
            texts[row] = ap.active_source(row[:3], row[3])
        active.append(texts[row])
    stamps = ref.origin_ns + np.arange(k, dtype=np.int64) * ref.params.period_ns
    return FlightLog(stamp_ns=stamps, t=ts[:k] - t0, active=active,
                     of_tick=np.flatnonzero(refresh[:k]), of=ofs[:m, 0:8].copy(),
                     of_status=ofs[:m, 8:16].astype(np.int8), true_of=ofs[:m, 16:24].copy(),
                     distances=ofs[:m, 24:32].copy(), isi_u_f=ofs[:m, 32].copy(),
                     isi_u_s=ofs[:m, 33].copy(), **cols)


def _recent(ring: np.ndarray, checked: int, size: int) -> float:
    """Path [m] over the last ``size + 1`` poses checked, from the ring of step lengths
    (summed in time order, as TrackedWorld.recent_path sums them)."""
    if size == 0 or checked < 2:
        return 0.0
    m = min(checked - 1, size)
    start = (checked - m) % size
    order = (start + np.arange(m)) % size
    return float(np.sum(ring[order]))


__all__ = ["contact_radius", "fly_span", "fly_vector_batch", "outcome", "sense", "step",
           "wall_distance"]
