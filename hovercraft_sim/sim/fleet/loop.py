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
3. the simulator's step (:func:`step`): Eq. 1's integration
   (:func:`hovercraft_sim.sim.dynamics.advance`), the wall distance, the contact check,
   the exit gates and the world's bounds, and the flight's outcome.

Each craft's noise is pre-drawn per span from its seed's generators
(:func:`~hovercraft_sim.sim.simulator.noise_streams`, ``eye_draws``, ``sensor_draws``: the
simulator's own), in the order the scalar runner draws it, so a flight here is the scalar
runner's flight bit for bit.  Every argument of the kernels is a named record or a named
tuple of arrays, each declared once below.  Logs and saccades go into preallocated
arrays; a craft whose flight ended is skipped from then on.  :func:`fly_vector_batch` is
the Python side: it builds the arrays, draws the noise, calls :func:`fly_span` once per
:data:`SPAN` simulated seconds (the progress bar's step) and turns the arrays into
:class:`~hovercraft_sim.sim.flight.FlightResult`.
"""

from __future__ import annotations

import math
import sys
from collections import namedtuple
from dataclasses import dataclass, fields

import numpy as np

from hovercraft_autopilot import autopilot as ap
from hovercraft_autopilot.autopilot import AutopilotParams, autopilot_tick
from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.saccade import SaccadeEvent
from hovercraft_autopilot.timing import NS_PER_S, eye_period
from hovercraft_sim.sim.classify import track_end
from hovercraft_sim.sim.disturbances import disturbance_streams
from hovercraft_sim.sim.disturbed import (
    DIST_REFRESH,
    DIST_TICK,
    advance_disturbed,
    azimuth_errors,
    battery_voltage,
    craft_params,
    delay_slot,
    dist_draws,
    dist_record,
    dist_state,
    disturb_eye,
    disturb_sensors,
    disturbed_eye_record,
    needs_refresh_draws,
    needs_tick_draws,
    remember,
)
from hovercraft_sim.sim.dynamics import (
    STATE,
    advance,
    dynamics_record,
    lift_record,
    step_scratch,
)
from hovercraft_sim.sim.eye import EYE, REFRESH, Eye
from hovercraft_sim.sim.results import FleetFlight, FlightLog, FlightResult
from hovercraft_sim.sim.simulator import (
    OUTCOMES,
    SENSOR_DRAWS,
    SimParams,
    eye_draws,
    eye_ratio,
    eye_readings,
    eye_refreshes,
    gyro_compass,
    held_command,
    noise_streams,
    outcome_code,
    sensor_draws,
)
from hovercraft_sim.world.kernels import (
    Segments,
    contact_radius,
    crosses_gate,
    gate_records,
    hull_collides,
    ray_distance,
    wall_distance2,
    wall_distance_every,
)

# -- the records the loop reads and writes, each declared once ---------------------------

#: the per-tick log's columns (:data:`TICK_LOG`'s fields, in order): the craft's state
#: sensed at the tick (:data:`~hovercraft_sim.sim.dynamics.STATE`'s fields), the gyro and
#: the compass, the autopilot's outputs as :class:`FlightLog` names them, and the arbiter's
#: winning input of each axis and its missing required input (:data:`TICK_SOURCES`)
TICK = (*STATE.names, "gyro", "compass", "setpoint", "lock", "u_f", "u_s", "u_psi", "fx",
        "fy", "tz", "lift_fan", "hl_tz", "src_fx", "src_fy", "src_tz", "missing")
#: the arbiter's columns of :data:`TICK`: an input's index, -1 for none
TICK_SOURCES = ("src_fx", "src_fy", "src_tz", "missing")
#: one control tick of one craft's log
TICK_LOG = np.dtype([(name, np.bool_ if name == "lock" else
                      np.int64 if name in TICK_SOURCES else np.float64) for name in TICK])
#: one eye refresh of one craft's log, each field a :class:`FlightLog` field of that name:
#: the LMS readings [rad/s] and their status, Eq. 2's flows [rad/s], the rays' distances
#: [m] and the intersaccadic regulators' outputs [N] at the refresh
OF_LOG = np.dtype([("of", np.float64, (8,)), ("of_status", np.int8, (8,)),
                   ("true_of", np.float64, (8,)), ("distances", np.float64, (8,)),
                   ("isi_u_f", np.float64), ("isi_u_s", np.float64)])
#: one saccade: the fields of :class:`~hovercraft_autopilot.saccade.SaccadeEvent` by name
EVENT = np.dtype([(f.name, np.int64 if f.type in ("int", int) else np.float64)
                  for f in fields(SaccadeEvent)])
#: one control tick of the flight's clock: its time [s], whether the eye refreshes, and
#: that refresh's row in the refresh log (counted from the flight's first)
CLOCK = np.dtype([("t", np.float64), ("refresh", np.bool_), ("of_row", np.int64)])
#: what the loop keeps of each craft's flight besides its state: whether it flies, its
#: outcome code (:data:`~hovercraft_sim.sim.simulator.OUTCOMES`), the ticks flown, the
#: path [m], the shortest wall distance [m], the poses checked for contact, the last
#: one (``end_*``) and the one before (``prev_*``) [m, m, rad], and a lower bound of the
#: wall distance [m] (:func:`fly_span`)
BOOKS = np.dtype([("active", np.bool_), ("code", np.int64), ("ticks", np.int64),
                  ("path", np.float64), ("min_wall", np.float64), ("checked", np.int64),
                  ("end_x", np.float64), ("end_y", np.float64), ("end_psi", np.float64),
                  ("prev_x", np.float64), ("prev_y", np.float64), ("floor", np.float64)])
#: a vector world's shape as the loop reads it: how its walls are seen (0: all textured,
#: 1: some, through the textured walls' own segments, 2: none), its bounds [m] and its
#: bucket grid (lower-left corner [m], 1 / cell side [1/m], columns, rows)
SHAPE = np.dtype([("seen_mode", np.int64), ("xmin", np.float64), ("ymin", np.float64),
                  ("xmax", np.float64), ("ymax", np.float64), ("grid_x", np.float64),
                  ("grid_y", np.float64), ("grid_inv_side", np.float64),
                  ("grid_columns", np.float64), ("grid_rows", np.float64)])
#: the options of a batch's flights: the gyro and compass noise std [rad/s, rad], the
#: integrator's steps a control period, and whether a flight stops at its outcome and
#: whether the tick log and the refresh log are kept
RUN = np.dtype([("gyro_noise", np.float64), ("compass_noise", np.float64),
                ("n_steps", np.int64), ("stop_at_outcome", np.bool_), ("log_ticks", np.bool_),
                ("log_of", np.bool_)])

# The loop's arguments that hold arrays of a size only known at run time (a world's
# segments, a batch's crafts and ticks): tuples built in one place each (below), read by
# their names.  numba cannot put variable-length arrays into a record's fields.  The
# records they carry are one-record arrays, which the kernels index once (``[0]``): a call
# from Python unboxes an array faster than a NumPy record scalar (measured: 0.2 against
# 0.9 us each).

#: a vector world as the loop reads it (:func:`world_arrays`): its walls and its textured
#: walls (:class:`~hovercraft_sim.world.kernels.Segments`), its exit gates
#: (:data:`~hovercraft_sim.world.kernels.GATE`),
#: the indices of every wall segment, and its :data:`SHAPE` (one record)
LoopWorld = namedtuple("LoopWorld", ["walls", "textured", "gates", "every", "shape"])
#: the model: the world (:class:`LoopWorld`), the eye's constants of each craft
#: ((N,) :data:`~hovercraft_sim.sim.eye.EYE`: a craft's facets may look off their
#: azimuths), the dynamics' parameters (:data:`~hovercraft_sim.sim.dynamics.DYN`), the
#: batch's options (:data:`RUN`) and the disturbances'
#: (:data:`~hovercraft_sim.sim.disturbed.DIST`), one record each
Model = namedtuple("Model", ["world", "eye", "dyn", "run", "dist"])
#: the crafts: their states (N,) :data:`~hovercraft_sim.sim.dynamics.STATE`, their books
#: (N,) :data:`BOOKS`, the ring of the step lengths [m] between their last poses
#: checked (N, keep_tail - 1) and their disturbances' states (N,)
#: :data:`~hovercraft_sim.sim.disturbed.DIST_STATE`
Crafts = namedtuple("Crafts", ["state", "books", "tail", "dist"])
#: one span of ticks: ticks ``k0`` to ``k1`` - 1 of the flight's ``clock`` (:data:`CLOCK`),
#: the eye's draws of the span's refreshes (N, refreshes, 8) and the gyro's and compass'
#: (N, ticks) :data:`~hovercraft_sim.sim.simulator.SENSOR_DRAWS`
#: (:func:`~hovercraft_sim.sim.simulator.eye_draws`, ``sensor_draws``), and the
#: disturbances' draws of the span's ticks (N, ticks,
#: :data:`~hovercraft_sim.sim.disturbed.DIST_TICK`) and refreshes (N, refreshes,
#: ``DIST_REFRESH``), each of size 0 when none is drawn
#: (:func:`~hovercraft_sim.sim.disturbed.dist_draws`)
Span = namedtuple("Span", ["k0", "k1", "clock", "eye_z", "sensor_z", "dist_z", "dist_eye_z"])
#: the logs: ticks (N, ticks, :data:`TICK_LOG`), refreshes (N, refreshes, :data:`OF_LOG`),
#: the span's saccades (N, E, :data:`EVENT`) and their counts (N,)
Logs = namedtuple("Logs", ["ticks", "refreshes", "events", "n_events"])
#: the loop's scratch: the autopilot's tick output, one eye refresh
#: (:data:`~hovercraft_sim.sim.eye.REFRESH`, one record), the lift fan's terms
#: (:data:`~hovercraft_sim.sim.dynamics.LIFT`, one record), the integrator's rows and the
#: disturbances' draws where none is drawn (zeros: one ``DIST_TICK``, one ``DIST_REFRESH``)
Scratch = namedtuple("Scratch", ["out", "rays", "terms", "steps", "no_tick", "no_refresh"])

#: [s] simulated per :func:`fly_span` call: the noise of that long is drawn per craft at a
#: time, and the progress bar moves by as much
SPAN = 5.0
#: [m] what :func:`fly_span`'s lower bound of the wall distance loses at each step besides
#: the step's length: far above the rounding of a distance or a step length (1e-15 m here)
FLOOR_MARGIN = 1e-9


@kernel(borrowed=True)
def wall_distance(x: float, y: float, walls: Segments, every: np.ndarray,
                  shape: np.ndarray) -> float:
    """:meth:`VectorWorld.wall_distance` [m] at (x, y) [m] of a :class:`LoopWorld`'s
    ``walls``, ``every`` and ``shape``: inside the bucket grid the kernel's distance over
    every segment (the bucket's candidates hold the nearest one), outside it the hypot of
    every segment; NaN for a position that is not finite.  It takes the three it reads, not
    the world: a call that is not inlined copies its arguments, and the world's two segment
    tuples measurably slowed a lone flight."""
    shape = shape[0]
    fx = (x - shape["grid_x"]) * shape["grid_inv_side"]
    fy = (y - shape["grid_y"]) * shape["grid_inv_side"]
    if 0.0 <= fx < shape["grid_columns"] and 0.0 <= fy < shape["grid_rows"]:
        return math.sqrt(wall_distance2(x, y, walls, every))
    if not (math.isfinite(x) and math.isfinite(y)):
        return math.nan
    return wall_distance_every(x, y, walls)


@kernel(borrowed=True, inline=True)
def sense(state: np.void, rays: np.void, noise: np.ndarray, world: LoopWorld,
          eye: np.void) -> None:
    """One eye refresh of :meth:`Simulator.sense` of a craft in ``state``
    (:data:`~hovercraft_sim.sim.dynamics.STATE`): the ray casts of the world's kernels
    into ``rays`` (:data:`~hovercraft_sim.sim.eye.REFRESH`: the distances D_phi [m] and
    whether the first wall along each ray is textured), then
    :func:`~hovercraft_sim.sim.simulator.eye_readings` from the 8 draws ``noise``."""
    x = state["x"]
    y = state["y"]
    psi = state["psi"]
    az = eye["azimuth"]
    max_range = eye["max_range"]
    seen_mode = world.shape[0]["seen_mode"]
    dist = rays["distances"]
    seen = rays["seen"]
    for f in range(8):
        angle = psi + az[f]
        c = math.cos(angle)
        s = math.sin(angle)
        d = ray_distance(x, y, c, s, world.walls, max_range)
        dist[f] = d
        seen[f] = seen_mode == 0 or (seen_mode == 1 and ray_distance(
            x, y, c, s, world.textured, max_range) <= d)
    eye_readings(rays, state["v_f"], state["v_s"], state["r"], noise, eye)


@kernel(borrowed=True)
def sense_disturbed(k: int, state: np.void, rays: np.void, noise: np.ndarray,
                    world: LoopWorld, eye: np.void, dst: np.void, dp: np.void,
                    z: np.void) -> None:
    """:func:`sense` at tick ``k`` of a craft whose eye is disturbed: the rays cast from
    the state of its latency before (:func:`~hovercraft_sim.sim.disturbed.delay_slot`),
    then the drops and the facets' failures
    (:func:`~hovercraft_sim.sim.disturbed.disturb_eye`, the refresh's draws ``z``).  Not
    inlined: the ideal craft's loop keeps its own code."""
    if dp["ring"] > 0:
        sense(dst["states"][delay_slot(k, dp["ring"])], rays, noise, world, eye)
    else:
        sense(state, rays, noise, world, eye)
    if dp["eye"]:
        disturb_eye(k, rays, z, dst, dp, eye)


@kernel(borrowed=True, inline=True)
def step(state: np.void, command: tuple[float, float, float, float], dyn: np.void,
         n_steps: int, terms: np.void, steps: np.ndarray) -> None:
    """:meth:`Simulator.step`'s integration of ``state`` (in place) over a control period:
    :func:`~hovercraft_sim.sim.dynamics.advance` of the command
    :func:`~hovercraft_sim.sim.simulator.held_command` makes of ``command`` (fx, fy, tz
    [N, N, N m], lift fan signal [-]), with the lift fan's ``terms`` and the integrator's
    scratch ``steps``."""
    fx, fy, tz, lift = command
    fx, fy, tz, lift = held_command(fx, fy, tz, lift, dyn["lift_fan_nominal"])
    advance(state, (fx, fy, tz), lift, dyn, n_steps, terms, steps)


@kernel(borrowed=True)
def step_disturbed(state: np.void, command: tuple[float, float, float, float], dyn: np.void,
                   n_steps: int, terms: np.void, steps: np.ndarray, k: int, z: np.void,
                   dst: np.void, dp: np.void) -> None:
    """:func:`step` of tick ``k`` of a disturbed craft
    (:func:`~hovercraft_sim.sim.disturbed.advance_disturbed`, with the tick's draws ``z``,
    the craft's disturbance state ``dst`` and the disturbances' parameters ``dp``)."""
    fx, fy, tz, lift = command
    fx, fy, tz, lift = held_command(fx, fy, tz, lift, dyn["lift_fan_nominal"])
    advance_disturbed(state, (fx, fy, tz), lift, dyn, n_steps, terms, steps, k, z, dst, dp)


@kernel(borrowed=True, inline=True)
def outcome(x0: float, y0: float, state: np.void, near: float, world: LoopWorld,
            dyn: np.void, contact: float) -> int:
    """:func:`~hovercraft_sim.sim.simulator.outcome_code` of the motion (x0, y0) ->
    ``state``'s pose, with the vector world's kernels and the hull of ``dyn`` (``near``:
    the wall distance [m] there, to skip the contact check of a pose farther than
    ``contact`` [m], the hull's circumradius plus 1e-6 m (:func:`contact_radius`), from
    every wall; a pose that is not finite collides)."""
    x = state["x"]
    y = state["y"]
    psi = state["psi"]
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)):
        return outcome_code(True, False, False)
    hit = not near > contact and hull_collides(x, y, psi, dyn["length"], dyn["width"],
                                               world.walls, world.every)
    shape = world.shape[0]
    return outcome_code(hit, not hit and crosses_gate(x0, y0, x, y, world.gates),
                        shape["xmin"] <= x <= shape["xmax"]
                        and shape["ymin"] <= y <= shape["ymax"])


@kernel(borrowed=True)
def fly_span(span: Span, crafts: Crafts, pilots: np.ndarray, prms: np.ndarray, model: Model,
             logs: Logs, scratch: Scratch) -> None:
    """Fly ticks ``span.k0`` to ``span.k1`` - 1 of every craft still flying (its books'
    ``active``), with the span's noise draws, through the ``model`` (:class:`Model`);
    ``pilots`` (N, of ``ap.STATE``) and ``prms`` (1, of ``ap.PARAMS``): the crafts'
    autopilot states and the autopilot's parameters
    (:func:`~hovercraft_autopilot.autopilot.autopilot_tick`).
    The tick log, the refresh log (as ``model.run`` asks) and the span's saccades go to
    ``logs``; ``scratch``: :func:`scratch_arrays`."""
    run = model.run[0]
    world = model.world
    dyn = model.dyn[0]
    dp = model.dist[0]
    disturbed = dp["on"]
    disturbed_sensors = dp["sensors"]
    disturbed_eye = dp["eye"] or dp["ring"] > 0
    disturbed_craft = dp["craft"]
    tick_draws = span.dist_z.shape[1] > 0
    refresh_draws = span.dist_eye_z.shape[1] > 0
    clock = span.clock
    books = crafts.books
    tail = crafts.tail
    out = scratch.out[0]
    prm = prms[0]
    rays = scratch.rays[0]
    terms = scratch.terms[0]
    log_ticks = run["log_ticks"]
    log_of = run["log_of"]
    tail_n = tail.shape[1]
    contact = contact_radius(dyn["length"], dyn["width"])
    k0 = span.k0
    c0 = clock[k0]
    first_refresh = c0["of_row"] if c0["refresh"] else c0["of_row"] + 1
    for i in range(books.shape[0]):
        b = books[i]
        if not b["active"]:
            continue
        s = crafts.state[i]
        eye = model.eye[i]
        dst = crafts.dist[i if disturbed else 0]
        for k in range(k0, span.k1):
            x0 = s["x"]
            y0 = s["y"]
            if disturbed:
                remember(k, s, dst, dp)
            if log_ticks:
                row = logs.ticks[i, k]
                row["x"] = x0
                row["y"] = y0
                row["psi"] = s["psi"]
                row["v_f"] = s["v_f"]
                row["v_s"] = s["v_s"]
                row["r"] = s["r"]
            z = span.sensor_z[i, k - k0]
            yaw_rate, heading = gyro_compass(s["r"], s["psi"], run["gyro_noise"],
                                             run["compass_noise"], z["z_gyro"], z["z_compass"])
            if disturbed_sensors:
                yaw_rate, heading = disturb_sensors(
                    k, yaw_rate, heading,
                    span.dist_z[i, k - k0] if tick_draws else scratch.no_tick[0], dst, dp)
            tick = clock[k]
            has_of = tick["refresh"]
            if has_of:
                row_z = tick["of_row"] - first_refresh
                if disturbed_eye:
                    sense_disturbed(k, s, rays, span.eye_z[i, row_z], world, eye, dst, dp,
                                    span.dist_eye_z[i, row_z] if refresh_draws
                                    else scratch.no_refresh[0])
                else:
                    sense(s, rays, span.eye_z[i, row_z], world, eye)
            if disturbed_craft and dp["battery"]:     # the battery's reading, as the topic's
                pilots[i]["battery"]["voltage"] = battery_voltage(k, dp)
            autopilot_tick(pilots[i], prm, tick["t"], yaw_rate, heading, rays["of"], has_of, out)
            if out["fired"]:
                e = logs.n_events[i]
                ev = logs.events[i, e]
                ev["t"] = out["saccade_t"]
                ev["side"] = out["side"]
                ev["incidence"] = out["incidence"]
                ev["amplitude"] = out["amplitude"]
                ev["setpoint_before"] = out["before"]
                ev["setpoint_after"] = out["after"]
                ev["trigger_sum"] = out["trigger"]
                logs.n_events[i] = e + 1
            if log_ticks:
                row = logs.ticks[i, k]
                row["gyro"] = yaw_rate
                row["compass"] = heading
                row["setpoint"] = out["setpoint"]
                row["lock"] = out["lock"]
                row["u_f"] = out["u_f"]
                row["u_s"] = out["u_s"]
                row["u_psi"] = out["u_psi"]
                row["fx"] = out["fx"]
                row["fy"] = out["fy"]
                row["tz"] = out["tz"]
                row["lift_fan"] = out["lift_fan"]
                row["hl_tz"] = out["hl_tz"]
                row["src_fx"] = out["src_fx"]
                row["src_fy"] = out["src_fy"]
                row["src_tz"] = out["src_tz"]
                row["missing"] = out["missing"]
            if log_of and has_of:
                ref = logs.refreshes[i, tick["of_row"]]
                of = ref["of"]
                status = ref["of_status"]
                true_of = ref["true_of"]
                dist = ref["distances"]
                for f in range(8):
                    of[f] = rays["of"][f]
                    status[f] = rays["of_status"][f]
                    true_of[f] = rays["true_of"][f]
                    dist[f] = rays["distances"][f]
                ref["isi_u_f"] = out["isi_u_f"]
                ref["isi_u_s"] = out["isi_u_s"]
            # the simulator's step
            if disturbed_craft:
                step_disturbed(s, (out["fx"], out["fy"], out["tz"], out["lift_fan"]), dyn,
                               run["n_steps"], terms, scratch.steps, k,
                               span.dist_z[i, k - k0] if tick_draws else scratch.no_tick[0],
                               dst, dp)
            else:
                step(s, (out["fx"], out["fy"], out["tz"], out["lift_fan"]), dyn,
                     run["n_steps"], terms, scratch.steps)
            b["ticks"] = k + 1
            moved = math.hypot(s["x"] - x0, s["y"] - y0)
            b["path"] += moved
            # The wall distance moves by at most the step's length (it is 1-Lipschitz), so
            # the floor, its last value less the steps since (each less FLOOR_MARGIN, far
            # more than the rounding of a distance or a step), is below it.  While that
            # bound is above both the shortest distance so far and the hull's contact
            # radius, the distance can change neither the minimum nor the outcome (the
            # contact check reads it only to be skipped beyond that radius): it is not
            # computed, and the bound goes to the outcome check in its place.
            floor = b["floor"] - moved - FLOOR_MARGIN
            if floor > b["min_wall"] and floor > contact:
                d = floor
            else:
                d = wall_distance(s["x"], s["y"], world.walls, world.every, world.shape)
                floor = d - FLOOR_MARGIN
                if d < b["min_wall"]:
                    b["min_wall"] = d
            b["floor"] = floor
            if b["code"] == 0:
                checked = b["checked"]
                if tail_n:
                    slot = checked % tail_n
                    if checked < 1:
                        tail[i, slot] = 0.0
                    elif b["end_x"] == x0 and b["end_y"] == y0:
                        tail[i, slot] = moved      # the last pose checked is this step's start
                    else:
                        tail[i, slot] = math.hypot(s["x"] - b["end_x"], s["y"] - b["end_y"])
                b["prev_x"] = b["end_x"]
                b["prev_y"] = b["end_y"]
                b["end_x"] = s["x"]
                b["end_y"] = s["y"]
                b["end_psi"] = s["psi"]
                b["checked"] = checked + 1
                b["code"] = outcome(x0, y0, s, d, world, dyn, contact)
                if b["code"] != 0 and run["stop_at_outcome"]:
                    b["active"] = False
                    break


def scratch_arrays() -> Scratch:
    """The scratch of :func:`fly_span`'s calls (a batch's, reused from span to span: every
    value in it is written before it is read): the autopilot's tick record (an array of
    one :data:`~hovercraft_autopilot.autopilot.TICK`), one eye refresh (zeros), the lift
    fan's terms (none yet) and the integrator's rows."""
    return Scratch(out=np.zeros(1, ap.TICK), rays=np.zeros(1, REFRESH),
                   terms=_one(lift_record()), steps=step_scratch(),
                   no_tick=np.zeros(1, DIST_TICK), no_refresh=np.zeros(1, DIST_REFRESH))


def _one(record: np.void) -> np.ndarray:
    """A one-record array holding a copy of ``record``."""
    out = np.zeros(1, record.dtype)
    out[0] = record
    return out


def tick_clock(sp: SimParams, n_ticks: int) -> np.ndarray:
    """The flight's clock (:data:`CLOCK`) of ``n_ticks`` ticks: each tick's time [s],
    :func:`~hovercraft_autopilot.timing.ns_to_seconds` of its stamp, whether the eye
    refreshes (:func:`~hovercraft_sim.sim.simulator.eye_refreshes`) and that refresh's row."""
    clock = np.zeros(n_ticks, CLOCK)
    ns = sp.origin_ns + np.arange(n_ticks, dtype=np.int64) * sp.period_ns
    sec, nsec = np.divmod(ns, NS_PER_S)
    clock["t"] = sec.astype(float) + nsec.astype(float) * 1e-9
    clock["refresh"] = eye_refreshes(np.arange(n_ticks, dtype=np.int64), eye_ratio(sp))
    clock["of_row"] = np.cumsum(clock["refresh"]) - 1
    return clock


def world_arrays(world) -> LoopWorld:
    """The :class:`LoopWorld` of a VectorWorld."""
    walls = world.segment_arrays
    shape = np.zeros(1, SHAPE)
    if world.textured_world is not None:
        shape["seen_mode"] = 1
        textured = world.textured_world.segment_arrays
    else:
        shape["seen_mode"] = 0 if all(world.textured) else 2
        textured = Segments(*(np.zeros(0) for _ in Segments._fields))
    for name, value in zip(("xmin", "ymin", "xmax", "ymax"), world.bounds, strict=True):
        shape[name] = value
    for name, value in zip(("grid_x", "grid_y", "grid_inv_side", "grid_columns", "grid_rows"),
                           world.bucket_grid, strict=True):
        shape[name] = value
    return LoopWorld(walls=walls, textured=textured, gates=gate_records(world.exits),
                     every=np.arange(len(walls.ax)), shape=shape)


def run_record(sp: SimParams, options: FlightOptions) -> np.void:
    """The :data:`RUN` record of a batch flown with ``sp`` and ``options``."""
    run = np.zeros(1, RUN)[0]
    run["gyro_noise"] = sp.gyro_noise
    run["compass_noise"] = sp.compass_noise
    run["n_steps"] = sp.steps_per_period
    run["stop_at_outcome"] = options.stop_at_outcome
    run["log_ticks"] = options.keep_log or options.trace
    run["log_of"] = options.keep_log
    return run


@dataclass(frozen=True)
class FlightOptions:
    """How a batch of crafts is flown and what is kept of each flight (the options of
    :func:`~hovercraft_sim.sim.fleet.engine.fly_fleet`, which documents each)."""

    duration: float = 60.0            #: [s]
    stop_at_outcome: bool = True
    keep_tail: int = 0
    progress: str | None = None
    trace: bool = False
    position: int = 0
    keep_log: bool = False


def fly_vector_batch(world, starts, seeds, sp: SimParams, autopilot: AutopilotParams,
                     options: FlightOptions) -> list[FleetFlight]:
    """:func:`hovercraft_sim.sim.fleet.engine.fly_fleet`'s batch in a vector world, by
    :func:`fly_span`: the list of :class:`~hovercraft_sim.sim.fleet.engine.FleetFlight`."""
    n = len(starts)
    period = 1.0 / sp.control_rate
    n_ticks = round(options.duration * sp.control_rate)
    clock = tick_clock(sp, max(n_ticks, 1))
    t0 = float(clock["t"][0])
    clock = clock[:n_ticks] if n_ticks else clock
    refresh = clock["refresh"][:n_ticks]
    n_refresh = int(refresh.sum())
    of_period = eye_period(sp.eye.refresh_rate)
    arbiter = ap.paper_arbiter(period, of_period, saccade_lock_priority=ap.saccade_lock_priority(
        autopilot.intersaccadic.inhibit))
    prms = np.zeros(1, ap.PARAMS)
    prms[0] = ap.kernel_params(autopilot, period, of_period, arbiter)
    pilots = ap.initial_state([float(s.psi_set) for s in starts], autopilot, t0)
    state = np.zeros(n, STATE)
    state["x"] = [s.x for s in starts]
    state["y"] = [s.y for s in starts]
    state["psi"] = [s.psi for s in starts]
    streams = [noise_streams(seed) for seed in seeds]
    d = sp.disturbances
    dist = dist_record(d, sp.control_rate, sp.hovercraft.dt, sp.hovercraft.thrusters.u_batt,
                       sp.eye.refresh_rate)
    eye_base = Eye(sp.eye).record()
    eyes = np.zeros(n, EYE)
    eyes[:] = eye_base
    d_streams = []
    if dist["on"] or d.eye_azimuth_error > 0.0:
        d_streams = [disturbance_streams(seed) for seed in seeds]
        for i, st in enumerate(d_streams):
            eyes[i] = disturbed_eye_record(eye_base, azimuth_errors(d, st))
    tick_draws = needs_tick_draws(d)
    refresh_draws = needs_refresh_draws(d)
    tail_n = max(0, options.keep_tail - 1)
    books = np.zeros(n, BOOKS)
    books["active"] = True
    books["min_wall"] = [world.wall_distance(s.x, s.y) for s in starts]
    for name in ("end_x", "end_y", "end_psi", "prev_x", "prev_y"):
        books[name] = math.nan
    books["floor"] = -math.inf
    crafts = Crafts(state=state, books=books, tail=np.zeros((n, tail_n)),
                    dist=dist_state(n if dist["on"] else 1))
    run = run_record(sp, options)
    tick_log = np.zeros((n, n_ticks if run["log_ticks"] else 0), TICK_LOG)
    of_log = np.zeros((n, n_refresh if run["log_of"] else 0), OF_LOG)
    model = Model(world=world_arrays(world), eye=eyes,
                  dyn=_one(dynamics_record(craft_params(sp.hovercraft, d))), run=_one(run),
                  dist=_one(dist))
    scratch = scratch_arrays()
    saccades: list[list[SaccadeEvent]] = [[] for _ in range(n)]
    span = max(1, round(SPAN * sp.control_rate))
    bar = None
    if options.progress is not None:
        from tqdm import tqdm
        bar = tqdm(total=round(n_ticks * period, 2), desc=f"{options.progress} ({n} flights)",
                   unit="s", file=sys.stderr, leave=False, position=options.position,
                   bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s simulated [{elapsed}{postfix}]")
    for k0 in range(0, n_ticks, span):
        k1 = min(n_ticks, k0 + span)
        flying = np.flatnonzero(books["active"])
        if flying.size == 0:
            break
        m = int(refresh[k0:k1].sum())
        eye_z = np.zeros((n, m, 8))
        sensor_z = np.zeros((n, k1 - k0), SENSOR_DRAWS)
        dist_z = np.zeros((n, k1 - k0 if tick_draws else 0), DIST_TICK)
        dist_eye_z = np.zeros((n, m if refresh_draws else 0), DIST_REFRESH)
        for i in flying:
            eye_rng, sensor_rng = streams[i]
            eye_draws(eye_rng, out=eye_z[i])
            sensor_draws(sensor_rng, sp.gyro_noise, sp.compass_noise, out=sensor_z[i])
            if tick_draws or refresh_draws:
                dist_draws(d_streams[i], d, dist_z[i], dist_eye_z[i])
        logs = Logs(ticks=tick_log, refreshes=of_log, events=np.zeros((n, m + 2), EVENT),
                    n_events=np.zeros(n, dtype=np.int64))
        span_k = Span(k0=k0, k1=k1, clock=clock, eye_z=eye_z, sensor_z=sensor_z,
                      dist_z=dist_z, dist_eye_z=dist_eye_z)
        fly_span(span_k, crafts, pilots, prms, model, logs, scratch)
        for i in np.flatnonzero(logs.n_events):
            for row in logs.events[i, :logs.n_events[i]]:
                saccades[i].append(SaccadeEvent(**{name: row[name].item()
                                                   for name in EVENT.names}))
        if bar is not None:
            bar.update((k1 - k0) * period)
            bar.set_postfix(flying=int(books["active"].sum()), refresh=False)
    if bar is not None:
        bar.close()
    flights = []
    for i, (start, seed) in enumerate(zip(starts, seeds, strict=True)):
        b = books[i]
        k = int(b["ticks"])
        elapsed = k / sp.control_rate
        oc = OUTCOMES[b["code"]] or "timed_out"
        log = _log(tick_log[i], of_log[i], k, clock, t0, sp) if options.keep_log else None
        result = FlightResult(world=world.name, start=(start.x, start.y, start.psi,
                                                       start.psi_set),
                              seed=seed, outcome=oc, duration=elapsed,
                              mean_speed=b["path"] / elapsed if elapsed > 0 else 0.0,
                              min_wall_distance=float(b["min_wall"]), saccades=saccades[i],
                              log=log)
        c = int(b["checked"])
        poses = [(b["prev_x"], b["prev_y"], math.nan), (b["end_x"], b["end_y"], b["end_psi"])]
        end, speed = track_end(poses[2 - min(c, 2):], period)
        trace = None
        if options.trace:
            trace = np.stack([tick_log[i, :k][name] for name in STATE.names], axis=1)
        flights.append(FleetFlight(result, end, _recent(crafts.tail[i], c, tail_n), speed,
                                   trace))
    return flights


def _log(ticks: np.ndarray, ofs: np.ndarray, k: int, clock: np.ndarray, t0: float,
         sp: SimParams) -> FlightLog:
    """The :class:`FlightLog` of one craft's first ``k`` ticks, as fly() builds it: each
    column of :data:`TICK` but the arbiter's (:data:`TICK_SOURCES`, the active-source
    text), and each field of :data:`OF_LOG`, by name."""
    cols = {name: ticks[:k][name].copy() for name in TICK if name not in TICK_SOURCES}
    m = int(clock["refresh"][:k].sum())
    cols.update({name: ofs[:m][name].copy() for name in OF_LOG.names})
    texts: dict[tuple, str] = {}
    active = []
    codes = np.stack([ticks[:k][name] for name in TICK_SOURCES], axis=1)
    for row in map(tuple, codes.tolist()):
        if row not in texts:
            texts[row] = ap.active_source(row[:3], row[3])
        active.append(texts[row])
    stamps = sp.origin_ns + np.arange(k, dtype=np.int64) * sp.period_ns
    return FlightLog(stamp_ns=stamps, t=clock["t"][:k] - t0, active=active,
                     of_tick=np.flatnonzero(clock["refresh"][:k]), **cols)


def _recent(ring: np.ndarray, checked: int, size: int) -> float:
    """Path [m] over the last ``size + 1`` poses checked, from the ring of step lengths
    (summed in time order, as TrackedWorld.recent_path sums them)."""
    if size == 0 or checked < 2:
        return 0.0
    m = min(checked - 1, size)
    start = (checked - m) % size
    order = (start + np.arange(m)) % size
    return float(np.sum(ring[order]))


__all__ = ["contact_radius", "fly_span", "fly_vector_batch", "outcome", "sense",
           "sense_disturbed", "step", "step_disturbed", "wall_distance"]
