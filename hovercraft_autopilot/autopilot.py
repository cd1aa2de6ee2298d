"""The whole autopilot of Fig. 2b in one object, following the node graph's rules.

The ROS graph runs four nodes (saccade_generator, intersaccadic, heading_lock,
thrust_arbiter); the batch runner and the bag replay run this class instead.  It calls the
same cores in the same order and applies the same visibility rules
(:mod:`hovercraft_autopilot.timing`), so that for the same sensor readings the commands are
the same, bit for bit, as the nodes' in a lockstep run.  At each control tick t_k:

1. saccade_generator (triggered by the compass reading of t_k): takes the newest optic flow
   stamped before t_k (a saccade may fire), then the heading error of t_k gives the
   saccade lock; publishes the lock and the heading set-point of t_k;
2. heading_lock (gyro, compass and set-point of t_k): u_psi, sent as a yaw torque;
3. thrust_arbiter (heading-lock command of t_k, newest lock, newest intersaccadic command
   stamped before t_k): the wrench and the lift fan signal for [t_k, t_k+1);
4. intersaccadic (on each optic-flow set, stamped t_k): inhibited when the heading error of
   the set-point and compass stamped before t_k exceeds ``saccade_end_error`` (the paper's
   2 deg); its command, stamped t_k,
   reaches the arbiter from the next tick on.

The whole tick is one kernel, :func:`autopilot_tick`, over one craft's state, a record of
:data:`STATE` (the saccade generator's, the heading lock's and the regulators' states, and
the stamped buffers of :mod:`hovercraft_autopilot.timing` as rings), and its parameters, a
record of :data:`PARAMS` (:func:`kernel_params`: each core's parameter record, the periods
and the arbiter's specs); it writes a record of :data:`TICK`.  :class:`Autopilot` (the
batch runner's and the bag replay's) calls it once per tick; the fleet engine
(:mod:`hovercraft_sim.sim.fleet`) calls it for each craft inside its compiled flight loop,
on the rows of ``np.zeros(n, STATE)`` (:func:`initial_state`), so there is one
implementation of the composition.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hovercraft_autopilot import arbiter, eye_check, heading_lock, intersaccadic, saccade, thrusters
from hovercraft_autopilot.arbiter import (
    AXES,
    BATTERY,
    Arbitration,
    BatteryParams,
    ThrustArbiter,
    arbitrate_held,
    battery_cut,
    describe_sources,
    input_records,
    lock_records,
    paper_arbiter,
    saccade_lock_priority,
)
from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.eye_check import EyeCheckParams, frozen_set, usable_set
from hovercraft_autopilot.heading_lock import (
    HeadingLockParams,
    fused_reading,
    heading_lock_step,
)
from hovercraft_autopilot.intersaccadic import (
    IntersaccadicOutput,
    IntersaccadicParams,
    intersaccadic_step,
)
from hovercraft_autopilot.records import new_record, ring_dtype
from hovercraft_autopilot.saccade import SaccadeEvent, SaccadeParams, saccade_on_flow
from hovercraft_autopilot.thrusters import Command, ThrusterParams, lift_fan
from hovercraft_autopilot.timing import (
    eye_period,
    flow_is_fresh,
    inhibition,
    lock_holds,
    ring_before,
    ring_push,
    ring_usable,
)


@dataclass(frozen=True)
class AutopilotParams:
    """All the autopilot's parameters (each group validates itself)."""

    intersaccadic: IntersaccadicParams = field(default_factory=IntersaccadicParams)
    saccade: SaccadeParams = field(default_factory=SaccadeParams)
    heading_lock: HeadingLockParams = field(default_factory=HeadingLockParams)
    thrusters: ThrusterParams = field(default_factory=ThrusterParams)
    eye_check: EyeCheckParams = field(default_factory=EyeCheckParams)
    battery: BatteryParams = field(default_factory=BatteryParams)


@dataclass
class TickOutput:
    """What the autopilot commands for one control period, and why."""

    command: Command
    lift_fan: float
    setpoint: float          #: heading set-point [rad]
    saccade_lock: bool
    u_f: float               #: arbitrated control signals [-]
    u_s: float
    u_psi: float
    arbitration: Arbitration
    heading_lock_tz: float = 0.0   #: the heading lock's own command [N m]
    saccade: SaccadeEvent | None = None
    intersaccadic: IntersaccadicOutput | None = None
    battery_cut: bool = False      #: the arbiter's battery cut-off holds (no translation)


# -- one craft's state, parameters and tick as records -------------------------------------

DEPTH = 4   #: values kept by each stamped buffer (as :class:`~.timing.StampedBuffer`)
#: the arbiter's inputs and locks, in the order of its records
INPUTS = ("heading_lock", "intersaccadic")
LOCKS = ("saccade",)
HL_INPUT, ISI_INPUT = (INPUTS.index(name) for name in ("heading_lock", "intersaccadic"))
SACCADE_LOCK = LOCKS.index("saccade")
FX_AXIS, FY_AXIS, TZ_AXIS = (AXES.index(axis) for axis in ("fx", "fy", "tz"))

#: one craft's autopilot state (a fleet's: ``np.zeros(n, STATE)``, :func:`initial_state`)
STATE = np.dtype([
    ("saccade", saccade.STATE),
    ("heading_lock", heading_lock.STATE),
    ("intersaccadic", intersaccadic.STATE),
    ("of_used", np.float64),      # stamp of the optic flow the saccades took last (-inf: none)
    # the arbiter's saccade lock: set yet, and its newest state
    ("lock_set", np.bool_),
    ("locks", arbiter.LOCK_STATE, (len(LOCKS),)),
    # rings: the optic flow, the set-points and headings the regulator's inhibition reads,
    # and the arbiter's two inputs (fx, fy, tz)
    ("of", ring_dtype(DEPTH, (8,))),
    ("setpoints", ring_dtype(DEPTH)),
    ("headings", ring_dtype(DEPTH)),
    ("hl_cmd", ring_dtype(DEPTH, (len(AXES),))),
    ("isi_cmd", ring_dtype(DEPTH, (len(AXES),))),
    # the arbiter's scratch, rewritten at every tick: what each input offers, the result
    ("held", arbiter.HELD, (len(INPUTS),)),
    ("result", arbiter.RESULT),
    # the optic-flow sets' checks (:mod:`~hovercraft_autopilot.eye_check`)
    ("eye_check", eye_check.STATE),
    # the battery's newest reading and the arbiter's cut-off
    ("battery", arbiter.BATTERY_STATE),
])

#: the parameters of :func:`autopilot_tick` (:func:`kernel_params`)
PARAMS = np.dtype([
    ("period", np.float64),       # the control period [s]
    ("of_period", np.float64),    # the eye's refresh period [s]
    ("saccade", saccade.PARAMS.dtype),
    ("heading_lock", heading_lock.PARAMS.dtype),
    ("intersaccadic", intersaccadic.PARAMS.dtype),
    ("thrusters", thrusters.PARAMS.dtype),
    ("inputs", arbiter.INPUT, (len(INPUTS),)),
    ("locks", arbiter.LOCK, (len(LOCKS),)),
    ("eye_check", eye_check.PARAMS.dtype),
    ("battery", arbiter.BATTERY.dtype),
])

#: what a tick gives (``out`` of :func:`autopilot_tick`): the wrench [N, N, N m], the lift
#: fan signal [-], the set-point [rad], the lock, the arbitrated control signals [-], the
#: heading lock's own torque [N m], the missing required input and the winning input of
#: each axis (-1: none, :data:`INPUTS`), whether the saccade lock is engaged; the saccade
#: fired (if ``fired``: :class:`SaccadeEvent`'s fields); and the intersaccadic layer's
#: output (if ``has_isi``: :class:`IntersaccadicOutput`'s)
TICK = np.dtype([
    ("fx", np.float64), ("fy", np.float64), ("tz", np.float64), ("lift_fan", np.float64),
    ("setpoint", np.float64), ("lock", np.bool_), ("u_f", np.float64), ("u_s", np.float64),
    ("u_psi", np.float64), ("hl_tz", np.float64), ("missing", np.int64),
    ("src_fx", np.int64), ("src_fy", np.int64), ("src_tz", np.int64), ("engaged", np.bool_),
    ("fired", np.bool_), ("side", np.int64), ("incidence", np.float64),
    ("amplitude", np.float64), ("before", np.float64), ("after", np.float64),
    ("trigger", np.float64), ("saccade_t", np.float64),
    ("has_isi", np.bool_), ("isi_u_f", np.float64), ("isi_u_s", np.float64),
    ("w_left", np.float64), ("w_right", np.float64), ("isi_inhibited", np.bool_),
    ("of_unusable", np.bool_), ("of_frozen", np.bool_), ("battery_cut", np.bool_),
])

#: a tick's output as Python values (bool, int, float), its fields by :data:`TICK`'s names
TickValues = namedtuple("TickValues", TICK.names)


def kernel_params(p: AutopilotParams, control_period: float, of_period: float,
                  arbiter: ThrustArbiter) -> np.void:
    """The parameter record (:data:`PARAMS`) of :func:`autopilot_tick`, from ``p``, the
    periods [s] and the paper arbiter's specs (:func:`paper_arbiter`)."""
    if tuple(arbiter.inputs) != INPUTS or tuple(arbiter.locks) != LOCKS:
        raise ValueError("autopilot_tick: the arbiter must be the paper's")
    rec = new_record(PARAMS)
    rec["period"] = control_period
    rec["of_period"] = of_period
    saccade.PARAMS.fill(rec["saccade"], p.saccade)
    heading_lock.PARAMS.fill(rec["heading_lock"], p.heading_lock)
    intersaccadic.PARAMS.fill(rec["intersaccadic"], p.intersaccadic)
    thrusters.PARAMS.fill(rec["thrusters"], p.thrusters)
    eye_check.PARAMS.fill(rec["eye_check"], p.eye_check)
    BATTERY.fill(rec["battery"], p.battery)
    rec["inputs"] = input_records([arbiter.inputs[name] for name in INPUTS])
    rec["locks"] = lock_records([arbiter.locks[name] for name in LOCKS])
    return rec


def initial_state(setpoints: Sequence[float], p: AutopilotParams, t0: float) -> np.ndarray:
    """The autopilot states (:data:`STATE`) of crafts at the start of their flights: one
    per set-point of ``setpoints`` [rad], flight start ``t0`` [s] (the ISI timer's start,
    ``startup_as_saccade``)."""
    states = np.zeros(len(setpoints), STATE)
    for i, setpoint in enumerate(setpoints):
        st = states[i]
        saccade.initial_state(st["saccade"], float(setpoint), p.saccade, t0)
        st["of_used"] = -math.inf
        st["battery"]["voltage"] = math.nan
    return states


@kernel(borrowed=True)
def _submit(ring: np.void, t: float, fx: float, fy: float, tz: float) -> None:
    """ThrustArbiter.submit: a finite command stamped a finite ``t`` [s] into its ring."""
    if not (math.isfinite(t) and math.isfinite(fx) and math.isfinite(fy)
            and math.isfinite(tz)):
        return
    slot = ring_push(ring, t)
    if slot >= 0:
        value = ring["value"]
        value[slot, FX_AXIS] = fx
        value[slot, FY_AXIS] = fy
        value[slot, TZ_AXIS] = tz


@kernel(borrowed=True)
def _offer(ring: np.void, strict: bool, now: float, held: np.void) -> None:
    """ThrustArbiter.current: the command of ``ring`` usable at ``now`` [s] into ``held``
    (:data:`~.arbiter.HELD`)."""
    slot = ring_usable(ring, strict, now)
    held["held"] = slot >= 0
    held["stamp"] = ring["stamp"][slot] if slot >= 0 else 0.0
    command = held["command"]
    for k in range(command.shape[0]):
        command[k] = ring["value"][slot, k] if slot >= 0 else 0.0


@kernel(borrowed=True)
def _push_value(ring: np.void, t: float, value: float) -> None:
    slot = ring_push(ring, t)
    if slot >= 0:
        ring["value"][slot] = value


@kernel(borrowed=True, inline=True)
def autopilot_tick(st: np.void, prm: np.void, t: float, yaw_rate: float, heading: float,
                   of: np.ndarray, has_of: bool, out: np.void) -> None:
    """One control period of one craft at ``t`` [s] (the module docstring's four steps):
    gyro ``yaw_rate`` [rad/s], compass ``heading`` [rad], and, when ``has_of``, the 8 OF
    magnitudes ``of`` [rad/s] of an eye refresh at ``t``.  ``st`` (:data:`STATE`) is
    updated in place with the parameters ``prm`` (:data:`PARAMS`); ``out``
    (:data:`TICK`) gets the wrench [N, N, N m], the lift fan signal and the signals behind
    them."""
    out["fired"] = False
    out["side"] = 0
    out["incidence"] = 0.0
    out["amplitude"] = 0.0
    out["before"] = 0.0
    out["after"] = 0.0
    out["trigger"] = 0.0
    out["saccade_t"] = 0.0
    out["has_isi"] = False
    out["isi_u_f"] = 0.0
    out["isi_u_s"] = 0.0
    out["w_left"] = 0.0
    out["w_right"] = 0.0
    out["isi_inhibited"] = False
    # 0. the heading the autopilot reads: the compass, or fused with the gyro (heading_lock)
    hl_prm = prm["heading_lock"]
    if hl_prm["fused_heading"]:
        heading, yaw_rate = fused_reading(st["heading_lock"], hl_prm, heading, yaw_rate,
                                          prm["period"])
    # and the set: an unusable one is no set (the nodes' input guard drops it), a frozen one
    # is not taken by the intersaccadic regulators (eye_check)
    out["of_unusable"] = False
    out["of_frozen"] = False
    frozen = False
    if has_of:
        if usable_set(st["eye_check"], of):
            frozen = frozen_set(st["eye_check"], prm["eye_check"], of)
        else:
            has_of = False
            out["of_unusable"] = True
        out["of_frozen"] = frozen
    sac = st["saccade"]
    sac_prm = prm["saccade"]
    # 1. saccade generator: the newest optic flow stamped before t, if not taken yet
    of_ring = st["of"]
    slot = ring_before(of_ring, t)
    if slot >= 0 and flow_is_fresh(of_ring["stamp"][slot], st["of_used"], t):
        of_t = of_ring["stamp"][slot]
        st["of_used"] = of_t
        fired, side, i_hat, amplitude, before, after, total = saccade_on_flow(
            sac, sac_prm, of_t, of_ring["value"][slot])
        if fired:
            out["fired"] = True
            out["side"] = side
            out["incidence"] = i_hat
            out["amplitude"] = amplitude
            out["before"] = before
            out["after"] = after
            out["trigger"] = total
            out["saccade_t"] = of_t
    end_error = sac_prm["saccade_end_error"]
    lock = lock_holds(sac["setpoint"], heading, end_error, not math.isnan(sac["pending_t"]))
    sac["in_saccade"] = lock
    setpoint = sac["setpoint"]
    # 2. heading lock
    u_psi_cmd = heading_lock_step(st["heading_lock"], prm["heading_lock"], setpoint=setpoint,
                                  heading=heading, yaw_rate=yaw_rate, dt=prm["period"])
    th = prm["thrusters"]
    surge, sway, yaw = th["surge_gain"], th["sway_gain"], th["yaw_gain"]
    hl_tz = u_psi_cmd * yaw
    _submit(st["hl_cmd"], t, 0.0 * surge, 0.0 * sway, hl_tz)
    locks = st["locks"]
    if math.isfinite(t):
        st["lock_set"] = True
        locks[SACCADE_LOCK]["stamp"] = t
        locks[SACCADE_LOCK]["on"] = lock
    # 3. arbiter
    inputs = prm["inputs"]
    held = st["held"]
    _offer(st["hl_cmd"], inputs[HL_INPUT]["strict"], t, held[HL_INPUT])
    _offer(st["isi_cmd"], inputs[ISI_INPUT]["strict"], t, held[ISI_INPUT])
    n_locks = locks.shape[0] if st["lock_set"] else 0
    result = st["result"]
    missing = arbitrate_held(t, inputs, held, prm["locks"][:n_locks], locks[:n_locks],
                             result["command"], result["source"])
    saccade_engaged = n_locks > 0 and locks[SACCADE_LOCK]["engaged"]
    command = result["command"]
    source = result["source"]
    cut = battery_cut(st["battery"], prm["battery"])
    fx = 0.0 if missing >= 0 or cut else command[FX_AXIS]
    fy = 0.0 if missing >= 0 or cut else command[FY_AXIS]
    tz = 0.0 if missing >= 0 else command[TZ_AXIS]
    u_f = fx / surge
    out["fx"] = fx
    out["fy"] = fy
    out["tz"] = tz
    out["lift_fan"] = lift_fan(u_f, saccade_engaged, nominal=th["lift_fan_nominal"],
                               minimum=th["lift_fan_min"],
                               during_saccade=th["lift_fan_saccade"])
    out["setpoint"] = setpoint
    out["lock"] = lock
    out["u_f"] = u_f
    out["u_s"] = fy / sway
    out["u_psi"] = tz / yaw
    out["hl_tz"] = hl_tz
    out["missing"] = missing
    out["src_fx"] = -1 if missing >= 0 or cut else source[FX_AXIS]
    out["src_fy"] = -1 if missing >= 0 or cut else source[FY_AXIS]
    out["battery_cut"] = cut
    out["src_tz"] = -1 if missing >= 0 else source[TZ_AXIS]
    out["engaged"] = saccade_engaged
    # 4. intersaccadic, on a new OF set
    if has_of:
        slot = ring_push(of_ring, t)
        if slot >= 0:
            value = of_ring["value"]
            for k in range(value.shape[1]):
                value[slot, k] = of[k]
    if has_of and not frozen:
        sp_ring = st["setpoints"]
        hd_ring = st["headings"]
        sp = ring_before(sp_ring, t)
        hd = ring_before(hd_ring, t)
        clamp = inhibition(sp >= 0 and hd >= 0, sp_ring["value"][sp], hd_ring["value"][hd],
                           end_error)
        isi_u_f, isi_u_s, w_left, w_right = intersaccadic_step(
            st["intersaccadic"], prm["intersaccadic"], t, of, of_period=prm["of_period"],
            inhibited=clamp)
        _submit(st["isi_cmd"], t, isi_u_f * surge, isi_u_s * sway, 0.0 * yaw)
        out["has_isi"] = True
        out["isi_u_f"] = isi_u_f
        out["isi_u_s"] = isi_u_s
        out["w_left"] = w_left
        out["w_right"] = w_right
        out["isi_inhibited"] = clamp
    _push_value(st["setpoints"], t, setpoint)
    _push_value(st["headings"], t, heading)


@kernel(borrowed=True)
def autopilot_tick_row(states: np.ndarray, prms: np.ndarray, t: float, yaw_rate: float,
                       heading: float, of: np.ndarray, has_of: bool, outs: np.ndarray) -> None:
    """:func:`autopilot_tick` on the first record of each of ``states``, ``prms`` and
    ``outs`` (arrays of one): the call from Python, which hands numba an array of records
    in well under a microsecond and a record alone (``np.void``) in tens of them."""
    autopilot_tick(states[0], prms[0], t, yaw_rate, heading, of, has_of, outs[0])


class SaccadeState:
    """The saccade generator of an :class:`Autopilot`: its saccades and a view of its
    state (read from the autopilot's state record)."""

    def __init__(self, st: np.void) -> None:
        self._st = st
        self.events: list[SaccadeEvent] = []

    @property
    def setpoint(self) -> float:
        """Heading set-point [rad]."""
        return float(self._st["setpoint"])

    @property
    def last_trigger(self) -> float | None:
        """Time [s] of the last saccade (or of the start), None: none yet."""
        v = float(self._st["last_trigger"])
        return None if math.isnan(v) else v

    @property
    def in_saccade(self) -> bool:
        """Whether the saccade lock holds."""
        return bool(self._st["in_saccade"])


def saccade_event(out: TickValues) -> SaccadeEvent:
    """The saccade a tick's output reports (``out.fired`` set)."""
    return SaccadeEvent(out.saccade_t, out.side, out.incidence, out.amplitude, out.before,
                        out.after, out.trigger)


def active_source(sources: Sequence[int], missing: int) -> str:
    """The arbiter's active-source text (:func:`~.arbiter.describe_sources`) of a tick's
    winning input of each axis (indices of :data:`INPUTS`, -1: none) and its missing
    required input (-1: none), as ``out``'s ``src_fx``, ``src_fy``, ``src_tz`` and
    ``missing`` give them."""
    if missing >= 0:
        return describe_sources({}, f"{INPUTS[int(missing)]} not live")
    return describe_sources({a: INPUTS[int(j)] if j >= 0 else None
                             for a, j in zip(AXES, sources, strict=True)})


def arbitration(out: TickValues) -> Arbitration:
    """The arbiter's result a tick's output reports."""
    engaged = ("saccade",) if out.engaged else ()
    if out.missing >= 0:
        return Arbitration(Command(), dict.fromkeys(AXES), f"{INPUTS[out.missing]} not live",
                           engaged)
    return Arbitration(Command(out.fx, out.fy, out.tz),
                       {a: INPUTS[j] if j >= 0 else None
                        for a, j in zip(AXES, (out.src_fx, out.src_fy, out.src_tz),
                                        strict=True)},
                       "", engaged)


class Autopilot:
    """Saccade generator, heading lock, intersaccadic regulator and arbiter, composed: one
    craft's :func:`autopilot_tick`."""

    def __init__(self, initial_setpoint: float, params: AutopilotParams | None = None,
                 control_period: float = 0.01, t0: float = 0.0,
                 of_period: float = eye_period()) -> None:
        """``initial_setpoint`` [rad]; ``control_period`` [s]; flight start ``t0`` [s];
        ``of_period`` [s]: the eye's refresh period (the regulators' first step, the
        intersaccadic command's timeout in the arbiter)."""
        self.params = params or AutopilotParams()
        p = self.params
        self.control_period = control_period
        self.of_period = of_period
        #: the arbiter's specs (priorities, timeouts) the tick applies
        self.arbiter = paper_arbiter(
            control_period, of_period,
            saccade_lock_priority=saccade_lock_priority(p.intersaccadic.inhibit))
        self._prms = np.zeros(1, PARAMS)
        self._prms[0] = kernel_params(p, control_period, of_period, self.arbiter)
        #: the parameter record (:data:`PARAMS`) the tick applies
        self.kernel_params = self._prms[0]
        self._states = initial_state([float(initial_setpoint)], p, t0)
        #: the state record (:data:`STATE`)
        self.state = self._states[0]
        self.saccades = SaccadeState(self.state["saccade"])
        self._outs = np.zeros(1, TICK)
        self._no_of = np.zeros(8)

    def battery(self, voltage: float) -> None:
        """The battery's newest reading [V] (the ``battery`` topic's), read by the
        arbiter's cut-off from the next tick on."""
        self.state["battery"]["voltage"] = float(voltage)

    def tick(self, t: float, yaw_rate: float, heading: float,
             of: Sequence[float] | None = None) -> TickOutput:
        """One control period at ``t`` [s]: gyro ``yaw_rate`` [rad/s], compass ``heading``
        [rad], and the 8 OF magnitudes [rad/s] if the eye refreshed at ``t``."""
        has_of = of is not None
        autopilot_tick_row(self._states, self._prms, float(t), float(yaw_rate), float(heading),
                           np.asarray(of, dtype=float) if has_of else self._no_of, has_of,
                           self._outs)
        out = TickValues._make(self._outs.tolist()[0])
        event = None
        if out.fired:
            event = saccade_event(out)
            self.saccades.events.append(event)
        isi = None
        if out.has_isi:
            isi = IntersaccadicOutput(out.isi_u_f, out.isi_u_s, out.w_left, out.w_right,
                                      out.isi_inhibited)
        return TickOutput(Command(out.fx, out.fy, out.tz), out.lift_fan, out.setpoint,
                          out.lock, out.u_f, out.u_s, out.u_psi, arbitration(out), out.hl_tz,
                          event, isi, out.battery_cut)
