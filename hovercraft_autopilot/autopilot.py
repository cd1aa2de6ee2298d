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
   the set-point and compass stamped before t_k exceeds 2 deg; its command, stamped t_k,
   reaches the arbiter from the next tick on.

The whole tick is one kernel, :func:`autopilot_tick`, over one craft's state as a float
array (:data:`N_STATE` entries: the saccade generator's, the heading lock's and the
regulators' states, and the stamped buffers of :mod:`hovercraft_autopilot.timing` as
rings) and its parameters as another (:func:`kernel_params`).  :class:`Autopilot` (the
batch runner's and the bag replay's) calls it once per tick; the fleet engine
(:mod:`hovercraft_sim.sim.fleet`) calls it for each craft inside its compiled flight loop,
so there is one implementation of the composition.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hovercraft_autopilot.arbiter import (
    AXES,
    Arbitration,
    ThrustArbiter,
    arbitrate_held,
    paper_arbiter,
    saccade_lock_priority,
)
from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.heading_lock import HeadingLockParams, heading_lock_step
from hovercraft_autopilot.intersaccadic import (
    INHIBIT_MODES,
    IntersaccadicOutput,
    IntersaccadicParams,
    intersaccadic_step,
)
from hovercraft_autopilot.intersaccadic import kernel_params as intersaccadic_params
from hovercraft_autopilot.saccade import SaccadeEvent, SaccadeParams, saccade_on_flow
from hovercraft_autopilot.saccade import kernel_params as saccade_params
from hovercraft_autopilot.thrusters import Command, ThrusterParams, lift_fan
from hovercraft_autopilot.timing import (
    eye_period,
    flow_is_fresh,
    inhibition,
    lock_holds,
    regulator_dt,
    ring_before,
    ring_push,
    ring_size,
    ring_usable,
)


@dataclass(frozen=True)
class AutopilotParams:
    """All the autopilot's parameters (each group validates itself)."""

    intersaccadic: IntersaccadicParams = field(default_factory=IntersaccadicParams)
    saccade: SaccadeParams = field(default_factory=SaccadeParams)
    heading_lock: HeadingLockParams = field(default_factory=HeadingLockParams)
    thrusters: ThrusterParams = field(default_factory=ThrusterParams)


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


# -- one craft's state as an array -------------------------------------------------------------

DEPTH = 4   #: values kept by each stamped buffer (as :class:`~.timing.StampedBuffer`)
# the saccade generator
SETPOINT, LAST_TRIGGER, IN_SACCADE, PENDING_T, PENDING_SETPOINT = 0, 1, 2, 3, 4
# the heading lock's rate PI and its last yaw-rate set-point
HL_INTEGRAL, HL_PREV, HL_RATE = 5, 6, 7
# the intersaccadic regulator: forward PI, side lead, time of its last set (known, stamp)
FWD_INTEGRAL, FWD_PREV, SIDE_X, SIDE_Y, SIDE_STARTED, ISI_KNOWN, ISI_LAST = 8, 9, 10, 11, 12, \
    13, 14
OF_USED = 15                 #: stamp of the optic flow the saccades took last (-inf: none)
LOCK_SET, LOCK_T, LOCK_ON = 16, 17, 18   #: the arbiter's saccade lock: set, stamp, state
TURNED = 19   #: the set-point's total turn since the start [rad] (saccade.loop_limit)
PEAKS = 20    #: 3 values: the +-90 deg facets' decayed peaks and their stamp (opening_ratio)
# rings: the optic flow (8 values), the set-points and headings the regulator's inhibition
# reads, and the arbiter's two inputs (fx, fy, tz)
SIZE_OF, SIZE_VALUE, SIZE_COMMAND = (ring_size(DEPTH, w) for w in (8, 1, 3))
RING_OF = 23
RING_SETPOINT = RING_OF + SIZE_OF
RING_HEADING = RING_SETPOINT + SIZE_VALUE
RING_HL = RING_HEADING + SIZE_VALUE
RING_ISI = RING_HL + SIZE_COMMAND
N_STATE = RING_ISI + SIZE_COMMAND

# -- what a tick gives (the array ``out`` of :func:`autopilot_tick`) ---------------------------
(FX, FY, TZ, LIFT, OUT_SETPOINT, LOCK, U_F, U_S, U_PSI, HL_TZ, MISSING, SRC_FX, SRC_FY, SRC_TZ,
 ENGAGED, FIRED, SIDE, INCIDENCE, AMPLITUDE, BEFORE, AFTER, TRIGGER, SACCADE_T, HAS_ISI,
 ISI_U_F, ISI_U_S, W_LEFT, W_RIGHT, ISI_INHIBITED) = range(29)
N_OUT = 29

# -- the parameters as an array (:func:`kernel_params`) ----------------------------------------
P_PERIOD, P_OF_PERIOD, P_END_ERROR, P_MODE, P_MAX_DT = 0, 1, 2, 3, 4
# the 15 of saccade.kernel_params; k_psi, k_c, k_g, max_yaw_rate, k1, tau1, u_psi_max; the
# 12 of intersaccadic.kernel_params; gains (surge, sway, yaw) and lift fan (nominal, min,
# saccade); the arbiter's inputs heading_lock and intersaccadic (priority, timeout, axes
# (3), required, strict each), and the lock's priority and timeout
P_SACCADE = 5
P_HL = P_SACCADE + len(saccade_params(SaccadeParams()))
P_ISI = P_HL + 7
P_TH = P_ISI + 12
P_ARB = P_TH + 6
N_PARAMS = P_ARB + 16
INPUTS = ("heading_lock", "intersaccadic")


def kernel_params(p: AutopilotParams, control_period: float, of_period: float,
                  arbiter: ThrustArbiter) -> np.ndarray:
    """The parameters of :func:`autopilot_tick` as an array, from ``p``, the periods [s]
    and the paper arbiter's specs (:func:`paper_arbiter`)."""
    th = p.thrusters
    hl = p.heading_lock
    out = [control_period, of_period, p.saccade.saccade_end_error,
           float(INHIBIT_MODES.index(p.intersaccadic.inhibit)), p.intersaccadic.max_dt,
           *[float(v) for v in saccade_params(p.saccade)],
           hl.k_psi, hl.k_c, hl.k_g, hl.max_yaw_rate, hl.k1, hl.tau1, hl.u_psi_max,
           *[float(v) for v in intersaccadic_params(p.intersaccadic)],
           th.surge_gain, th.sway_gain, th.yaw_gain, th.lift_fan_nominal, th.lift_fan_min,
           th.lift_fan_saccade]
    if tuple(arbiter.inputs) != INPUTS or tuple(arbiter.locks) != ("saccade",):
        raise ValueError("autopilot_tick: the arbiter must be the paper's")
    for name in INPUTS:
        spec = arbiter.inputs[name]
        out += [spec.priority, spec.timeout, *[float(a in spec.axes) for a in AXES],
                float(spec.required), float(spec.strict)]
    lock = arbiter.locks["saccade"]
    out += [lock.priority, lock.timeout]
    assert len(out) == N_PARAMS
    return np.array(out, dtype=float)


def initial_state(setpoint: float, p: AutopilotParams, t0: float) -> np.ndarray:
    """A craft's autopilot state at the start of its flight: set-point ``setpoint``
    [rad], flight start ``t0`` [s] (the ISI timer's start, ``startup_as_saccade``)."""
    st = np.zeros(N_STATE)
    st[SETPOINT] = setpoint
    st[LAST_TRIGGER] = t0 if p.saccade.startup_as_saccade else math.nan
    st[PENDING_T] = math.nan
    st[OF_USED] = -math.inf
    return st


def work_arrays() -> tuple:
    """Scratch arrays of :func:`autopilot_tick`'s arbitration (reused from tick to tick)."""
    flags = np.bool_
    return (np.zeros(2), np.zeros(2), np.zeros((2, 3), dtype=flags), np.zeros(2, dtype=flags),
            np.zeros(2, dtype=flags), np.zeros(2), np.zeros((2, 3)), np.zeros(1), np.zeros(1),
            np.zeros(1), np.zeros(1, dtype=flags), np.zeros(3), np.zeros(3, dtype=np.int64),
            np.zeros(1, dtype=flags))


@kernel
def _ring_value(st: np.ndarray, ring: int, width: int, slot: int, j: int) -> float:
    return st[ring + 2 + DEPTH + slot * width + j]


@kernel(borrowed=True)
def _submit(st: np.ndarray, ring: int, t: float, fx: float, fy: float, tz: float) -> None:
    """ThrustArbiter.submit: a finite command stamped a finite ``t`` [s] into its ring."""
    if not (math.isfinite(t) and math.isfinite(fx) and math.isfinite(fy)
            and math.isfinite(tz)):
        return
    slot = ring_push(st[ring:ring + SIZE_COMMAND], DEPTH, t)
    if slot >= 0:
        base = ring + 2 + DEPTH + slot * 3
        st[base] = fx
        st[base + 1] = fy
        st[base + 2] = tz


@kernel(borrowed=True)
def _held(st: np.ndarray, ring: int, strict: bool, now: float) -> int:
    """ThrustArbiter.current: the slot of the command usable at ``now`` [s], or -1."""
    return ring_usable(st[ring:ring + SIZE_COMMAND], DEPTH, strict, now)


@kernel(borrowed=True)
def _push_value(st: np.ndarray, ring: int, t: float, value: float) -> None:
    slot = ring_push(st[ring:ring + SIZE_VALUE], DEPTH, t)
    if slot >= 0:
        st[ring + 2 + DEPTH + slot] = value


@kernel(borrowed=True, inline=True)
def autopilot_tick(st: np.ndarray, prm: np.ndarray, work: tuple, t: float, yaw_rate: float,
                   heading: float, of: np.ndarray, has_of: bool, out: np.ndarray) -> None:
    """One control period of one craft at ``t`` [s] (the module docstring's four steps):
    gyro ``yaw_rate`` [rad/s], compass ``heading`` [rad], and, when ``has_of``, the 8 OF
    magnitudes ``of`` [rad/s] of an eye refresh at ``t``.  ``st`` (:data:`N_STATE`) is
    updated in place; ``out`` (:data:`N_OUT`) gets the wrench [N, N, N m], the lift fan
    signal and the signals behind them (the indices FX ... ISI_INHIBITED)."""
    for j in range(N_OUT):
        out[j] = 0.0
    q = P_SACCADE
    # 1. saccade generator: the newest optic flow stamped before t, if not taken yet
    of_ring = st[RING_OF:RING_OF + SIZE_OF]
    slot = ring_before(of_ring, DEPTH, t)
    if slot >= 0 and flow_is_fresh(of_ring[2 + slot], st[OF_USED], t):
        of_t = of_ring[2 + slot]
        st[OF_USED] = of_t
        base = 2 + DEPTH + slot * 8
        (fired, side, i_hat, amplitude, before, after, total, st[SETPOINT], st[LAST_TRIGGER],
         in_saccade, st[PENDING_T], st[PENDING_SETPOINT], st[TURNED]) = saccade_on_flow(
            st[SETPOINT], st[LAST_TRIGGER], st[IN_SACCADE] != 0.0, st[PENDING_T],
            st[PENDING_SETPOINT], st[TURNED], of_t, of_ring[base:base + 8], prm[q] != 0.0,
            prm[q + 1] != 0.0, prm[q + 2], prm[q + 3], prm[q + 4] != 0.0, prm[q + 5],
            prm[q + 6], prm[q + 7], prm[q + 8], prm[q + 9], prm[q + 10], prm[q + 11],
            prm[q + 12], prm[q + 13], prm[q + 14],
            st[PEAKS:PEAKS + 3])
        st[IN_SACCADE] = 1.0 if in_saccade else 0.0
        if fired:
            out[FIRED] = 1.0
            out[SIDE] = side
            out[INCIDENCE] = i_hat
            out[AMPLITUDE] = amplitude
            out[BEFORE] = before
            out[AFTER] = after
            out[TRIGGER] = total
            out[SACCADE_T] = of_t
    end_error = prm[P_END_ERROR]
    lock = lock_holds(st[SETPOINT], heading, end_error, not math.isnan(st[PENDING_T]))
    st[IN_SACCADE] = 1.0 if lock else 0.0
    setpoint = st[SETPOINT]
    # 2. heading lock
    h = P_HL
    u_psi_cmd, st[HL_RATE], st[HL_INTEGRAL], st[HL_PREV] = heading_lock_step(
        st[HL_INTEGRAL], st[HL_PREV], setpoint, heading, yaw_rate, prm[P_PERIOD], prm[h],
        prm[h + 1], prm[h + 2], prm[h + 3], prm[h + 4], prm[h + 5], prm[h + 6])
    g = P_TH
    surge, sway, yaw = prm[g], prm[g + 1], prm[g + 2]
    hl_tz = u_psi_cmd * yaw
    _submit(st, RING_HL, t, 0.0 * surge, 0.0 * sway, hl_tz)
    if math.isfinite(t):
        st[LOCK_SET] = 1.0
        st[LOCK_T] = t
        st[LOCK_ON] = 1.0 if lock else 0.0
    # 3. arbiter
    (priority, timeout, axes, required, held, stamps, commands, lock_priority, lock_timeout,
     lock_stamp, lock_on, values, sources, engaged) = work
    a = P_ARB
    for i in range(2):
        b = a + 7 * i
        priority[i] = prm[b]
        timeout[i] = prm[b + 1]
        for k in range(3):
            axes[i, k] = prm[b + 2 + k] != 0.0
        required[i] = prm[b + 5] != 0.0
        ring = RING_HL if i == 0 else RING_ISI
        slot = _held(st, ring, prm[b + 6] != 0.0, t)
        held[i] = slot >= 0
        stamps[i] = st[ring + 2 + slot] if slot >= 0 else 0.0
        for k in range(3):
            commands[i, k] = st[ring + 2 + DEPTH + slot * 3 + k] if slot >= 0 else 0.0
    n_locks = 1 if st[LOCK_SET] != 0.0 else 0
    lock_priority[0] = prm[a + 14]
    lock_timeout[0] = prm[a + 15]
    lock_stamp[0] = st[LOCK_T]
    lock_on[0] = st[LOCK_ON] != 0.0
    missing = arbitrate_held(t, priority, timeout, axes, required, held, stamps, commands,
                             lock_priority[:n_locks], lock_timeout[:n_locks],
                             lock_stamp[:n_locks], lock_on[:n_locks], values, sources,
                             engaged[:n_locks])
    saccade_engaged = n_locks == 1 and engaged[0]
    fx = 0.0 if missing >= 0 else values[0]
    fy = 0.0 if missing >= 0 else values[1]
    tz = 0.0 if missing >= 0 else values[2]
    u_f = fx / surge
    out[FX] = fx
    out[FY] = fy
    out[TZ] = tz
    out[LIFT] = lift_fan(u_f, saccade_engaged, prm[g + 3], prm[g + 4], prm[g + 5])
    out[OUT_SETPOINT] = setpoint
    out[LOCK] = 1.0 if lock else 0.0
    out[U_F] = u_f
    out[U_S] = fy / sway
    out[U_PSI] = tz / yaw
    out[HL_TZ] = hl_tz
    out[MISSING] = missing
    out[SRC_FX] = -1 if missing >= 0 else sources[0]
    out[SRC_FY] = -1 if missing >= 0 else sources[1]
    out[SRC_TZ] = -1 if missing >= 0 else sources[2]
    out[ENGAGED] = 1.0 if saccade_engaged else 0.0 if n_locks == 1 else -1.0
    # 4. intersaccadic, on a new OF set
    if has_of:
        slot = ring_push(of_ring, DEPTH, t)
        if slot >= 0:
            base = 2 + DEPTH + slot * 8
            for k in range(8):
                of_ring[base + k] = of[k]
        sp_ring = st[RING_SETPOINT:RING_SETPOINT + SIZE_VALUE]
        hd_ring = st[RING_HEADING:RING_HEADING + SIZE_VALUE]
        sp = ring_before(sp_ring, DEPTH, t)
        hd = ring_before(hd_ring, DEPTH, t)
        clamp = inhibition(sp >= 0 and hd >= 0, sp_ring[2 + DEPTH + sp],
                           hd_ring[2 + DEPTH + hd], end_error)
        r = P_ISI
        dt = regulator_dt(st[ISI_KNOWN] != 0.0, st[ISI_LAST], t, prm[P_OF_PERIOD],
                          prm[P_MAX_DT])
        st[ISI_KNOWN] = 1.0
        st[ISI_LAST] = t
        (isi_u_f, isi_u_s, w_left, w_right, st[FWD_INTEGRAL], st[FWD_PREV], st[SIDE_X],
         st[SIDE_Y], side_started) = intersaccadic_step(
            st[FWD_INTEGRAL], st[FWD_PREV], st[SIDE_X], st[SIDE_Y], st[SIDE_STARTED] != 0.0,
            of, dt, clamp, int(prm[P_MODE]), prm[r], prm[r + 1], prm[r + 2], prm[r + 3],
            prm[r + 4], prm[r + 5], prm[r + 6], prm[r + 7], prm[r + 8], prm[r + 9],
            prm[r + 10], prm[r + 11])
        st[SIDE_STARTED] = 1.0 if side_started else 0.0
        _submit(st, RING_ISI, t, isi_u_f * surge, isi_u_s * sway, 0.0 * yaw)
        out[HAS_ISI] = 1.0
        out[ISI_U_F] = isi_u_f
        out[ISI_U_S] = isi_u_s
        out[W_LEFT] = w_left
        out[W_RIGHT] = w_right
        out[ISI_INHIBITED] = 1.0 if clamp else 0.0
    _push_value(st, RING_SETPOINT, t, setpoint)
    _push_value(st, RING_HEADING, t, heading)


class SaccadeState:
    """The saccade generator of an :class:`Autopilot`: its saccades and a view of its
    state (read from the autopilot's state array)."""

    def __init__(self, st: np.ndarray) -> None:
        self._st = st
        self.events: list[SaccadeEvent] = []

    @property
    def setpoint(self) -> float:
        """Heading set-point [rad]."""
        return float(self._st[SETPOINT])

    @property
    def last_trigger(self) -> float | None:
        """Time [s] of the last saccade (or of the start), None: none yet."""
        v = float(self._st[LAST_TRIGGER])
        return None if math.isnan(v) else v

    @property
    def in_saccade(self) -> bool:
        """Whether the saccade lock holds."""
        return bool(self._st[IN_SACCADE])


def saccade_event(out: np.ndarray) -> SaccadeEvent:
    """The saccade a tick's ``out`` reports (``out[FIRED]`` set)."""
    return SaccadeEvent(float(out[SACCADE_T]), int(out[SIDE]), float(out[INCIDENCE]),
                        float(out[AMPLITUDE]), float(out[BEFORE]), float(out[AFTER]),
                        float(out[TRIGGER]))


def arbitration(out: np.ndarray) -> Arbitration:
    """The arbiter's result a tick's ``out`` reports."""
    fx, fy, tz = (float(out[k]) for k in (FX, FY, TZ))
    engaged = ("saccade",) if out[ENGAGED] > 0.0 else ()
    if out[MISSING] >= 0:
        return Arbitration(Command(), dict.fromkeys(AXES),
                           f"{INPUTS[int(out[MISSING])]} not live", engaged)
    return Arbitration(Command(fx, fy, tz),
                       {a: INPUTS[int(out[k])] if out[k] >= 0 else None
                        for a, k in zip(AXES, (SRC_FX, SRC_FY, SRC_TZ), strict=True)},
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
        self.kernel_params = kernel_params(p, control_period, of_period, self.arbiter)
        self.state = initial_state(float(initial_setpoint), p, t0)
        self.saccades = SaccadeState(self.state)
        self._work = work_arrays()
        self._out = np.zeros(N_OUT)
        self._no_of = np.zeros(8)

    def tick(self, t: float, yaw_rate: float, heading: float,
             of: Sequence[float] | None = None) -> TickOutput:
        """One control period at ``t`` [s]: gyro ``yaw_rate`` [rad/s], compass ``heading``
        [rad], and the 8 OF magnitudes [rad/s] if the eye refreshed at ``t``."""
        out = self._out
        has_of = of is not None
        autopilot_tick(self.state, self.kernel_params, self._work, float(t), float(yaw_rate),
                       float(heading),
                       np.asarray(of, dtype=float) if has_of else self._no_of, has_of, out)
        event = None
        if out[FIRED]:
            event = saccade_event(out)
            self.saccades.events.append(event)
        isi = None
        if out[HAS_ISI]:
            isi = IntersaccadicOutput(float(out[ISI_U_F]), float(out[ISI_U_S]),
                                      float(out[W_LEFT]), float(out[W_RIGHT]),
                                      bool(out[ISI_INHIBITED]))
        return TickOutput(Command(float(out[FX]), float(out[FY]), float(out[TZ])),
                          float(out[LIFT]), float(out[OUT_SETPOINT]), bool(out[LOCK]),
                          float(out[U_F]), float(out[U_S]), float(out[U_PSI]),
                          arbitration(out), float(out[HL_TZ]), event, isi)
