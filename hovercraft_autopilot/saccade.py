"""Saccadic system (paper section 3.2): detection, incidence estimate, new heading.

* Trigger (Eqs. 9-10): a body saccade fires when the trigger signal of the +-15 deg facets
  exceeds ``SaccadeParams.trigger_threshold`` (3.2.1 prints 35 deg/s; the signal is
  ``trigger_quantity``: Eq. 9's 1/TTC or Eq. 10's sum omega_15 + omega_-15; the defaults:
  :class:`SaccadeParams`, config/hovercraft.yaml), unless the previous saccade is younger
  than the minimum inter-saccadic interval ``min_isi``.
* Incidence (Eq. 15): i_hat = -atan( sqrt(3) (omega_30 - omega_-30) / (omega_30 + omega_-30) ).
* Side: the sign of omega_45 - omega_-45: the craft turns away from the side that sees more
  flow (the nearer side): left (+1) when the right side sees more, right (-1) otherwise.
* New set-point: psi_set <- psi_set + side * turn_base - i_hat (section 4.1, with the
  printed 90 deg: the first saccade of Fig. 3 adds 29 deg = 90 deg - 61 deg, 16 deg more
  incidence than the 45 deg bend).
* Saccade in progress: while the heading error exceeds ``saccade_end_error`` (4.2 prints 2
  deg; from the trigger until the heading lock has turned the body); meanwhile the
  intersaccadic layer is inhibited.

The start of a flight is treated like a saccade (``startup_as_saccade``): the ISI timer
starts at the flight's start and the craft first aligns with its initial set-point (the
corridor axis), so the rotational flow of that alignment cannot fire a saccade
(docs/model.md, "start-up").

All OF values are LMS magnitudes (front-to-back positive) in rad/s; angles in rad.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import L15, L30, L45, L90, R15, R30, R45, R90
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.records import Layout, RecordedParams
from hovercraft_autopilot.timing import isi_holds, lock_holds

DEG = math.pi / 180.0
SIN30 = 0.5


@dataclass(frozen=True)
class SaccadeParams:
    """Parameters of the saccade generator; defaults are the paper's values."""

    trigger_threshold: float = param(35.0 * DEG, "threshold of the saccade trigger (3.2.1: "
                                     "'the threshold value was fixed at 35 deg/s')",
                                     "rad/s", 0.0, 20.0)
    trigger_quantity: str = param(
        "inverse_ttc", "what is compared with the threshold: 'inverse_ttc', Eq. 9's 1/TTC = "
        "(omega_15 + omega_-15) / sin 30 deg (3.2.1's example: 35 deg/s 'e.g., a robot moving "
        "at V_f = 0.61 m/s towards an obstacle 1 m ahead'), or 'sum', the raw sum of Eq. 10 "
        "(3.2.1's 'TTC = 0.82 s'); the text supports both (docs/model.md)")
    trigger_while_turning: bool = param(
        False, "allow a new trigger while the previous saccade is still turning the body "
        "(3.2.2: 'ISI >= Tr': a saccade is not interrupted before the heading lock has reached "
        "its set-point); False: no trigger while the saccade lock holds")
    min_isi: float = param(2.25, "minimum inter-saccadic interval", "s", 0.0, 60.0)
    saccade_end_error: float = param(2.0 * DEG, "heading error below which a saccade ends "
                                     "and the intersaccadic layer resumes", "rad", 0.0, 1.0)
    turn_base: float = param(90.0 * DEG, "angle added to the incidence to update the set-point",
                             "rad", 0.0, math.pi)
    max_incidence: float = param(90.0 * DEG, "clamp of |i_hat|", "rad", 0.0, 90.0 * DEG)
    max_amplitude: float = param(
        90.0 * DEG, "clamp of |amplitude| of a saccade (1: 'adjusted continuously (from -90 "
        "deg to +90 deg)'; Fig. 6f's classes end at exactly -90 and 90 deg); pi: no clamp",
        "rad", 0.0, math.pi)
    startup_as_saccade: bool = param(True, "start the ISI timer at t = 0 (start-up treated "
                                     "as a saccade)")
    # -- beyond the paper (config/robust.yaml; off in the paper's reading) ----------------
    trigger_one_facet: bool = param(
        False, "beyond the paper: when one +-15 deg facet reads nothing (its flow under its "
        "band or in its null direction, e.g. aimed past a baffle's tip or along a 45 deg "
        "wall) and the other reads flow, the trigger takes twice the reading that is there, "
        "as if the wall were symmetric; False: Eq. 10's sum as it is")
    brake_time: float = param(
        0.0, "beyond the paper: a triggered saccade first holds the lock and the old "
        "set-point for this long (the intersaccadic layer off: the craft brakes) and applies "
        "its new set-point at the first optic flow this long after the trigger (the minimum "
        "ISI then counts from there), so that the turn in place starts slower; 0: the turn "
        "starts at the trigger (5.3: the robot 'does not decelerate before performing a body "
        "saccade')", "s", 0.0, 10.0)
    loop_limit: float = param(
        0.0, "beyond the paper: a loop breaker on the autopilot's own set-point history.  A "
        "saccade that would take the total turn of the heading set-point since the start (the "
        "sum of every saccade's amplitude, unwrapped) beyond +- this bound turns to the other "
        "side instead (its side flipped, its amplitude recomputed), so that the craft cannot "
        "circle a room or shuttle along a leg in one sense of rotation for ever; 0: off (the "
        "paper: the side is always the sign of omega_45 - omega_-45)", "rad", 0.0, 20.0)
    loop_memory: float = param(
        0.0, "beyond the paper: the loop breaker's memory.  Above 0 the set-point's total "
        "turn that loop_limit bounds decays with this time constant [s] between saccades, so "
        "that it counts the turns of the last tens of seconds (a craft circling a room, "
        "shuttling along a leg) and not a corridor's own turns, which add up beyond any "
        "fixed bound along a maze or a winding corridor (two U-turns: 360 deg); 0: the "
        "total since the start, never forgotten", "s", 0.0, 1000.0)
    side_weight_90: float = param(
        0.0, "beyond the paper: the side rule compares omega_45 + w omega_90 of each side "
        "instead of omega_45 alone (at a wall ahead both +-45 deg facets often see the same "
        "front wall, and the +-90 deg facets tell which side is open); 0: the paper's "
        "omega_45 - omega_-45", "", 0.0, 10.0)
    silent_flow: float = param(
        0.0, "beyond the paper: in Eq. 15, a +-30 deg facet that reads nothing (its flow under "
        "its band or in its null direction) beside one that reads flow is taken to read this "
        "instead of 0.  A silent LMS only says that its flow is under the bottom of its band, "
        "delta_phi(30 deg) / delta_t_max = 0.218 rad/s at the paper's eye (Eq. 3, Table III), "
        "so 0 is the most oblique wall the readings allow and the band's bottom the least "
        "oblique; with 0 every silent facet gives |i_hat| = 60 deg whatever the wall (a slow "
        "craft's flow drops under the band first at the farther facet); 0: the paper's Eq. 15 "
        "as it is", "rad/s", 0.0, 5.0)
    opening_ratio: float = param(
        0.0, "beyond the paper: a saccade turns towards the side whose wall has just ended.  "
        "Between saccades the generator keeps, for each +-90 deg facet, the peak of its "
        "reading (decaying with opening_memory), and forgets it at each turn; when one "
        "side's peak is more than this ratio times its reading now (or opening_floor, "
        "whichever is larger: the wall it saw has ended, at an inner corner, a baffle's end, "
        "a gap), the saccade turns towards that side (towards the larger fall, if both "
        "sides fell) instead of the side rule's choice; 0: off (the paper's side rule "
        "alone)", "", 0.0, 100.0)
    opening_memory: float = param(
        3.0, "beyond the paper: time constant of the decay of opening_ratio's peaks [s] (how "
        "long an ended wall is remembered)", "s", 0.01, 100.0)
    opening_floor: float = param(
        0.436, "beyond the paper: opening_ratio compares a peak with the current reading or "
        "this floor, whichever is larger [rad/s]: the bottom of the +-90 deg LMS's band, "
        "delta_phi_90 / delta_t_max = 3.5 deg / 140 ms (Eq. 3, Table III), under which a "
        "reading is 0, so that a far wall read at the band's bottom and then not at all is no "
        "opening", "rad/s", 1e-3, 10.0)
    opening_amplitude: float = param(
        0.0, "beyond the paper: a saccade whose side opening_ratio chose (a wall followed has "
        "just ended: the craft is at the inner corner of a turn) turns at least this far "
        "towards the opening (at most max_amplitude), whatever Eq. 15's incidence says: at "
        "a corner sharper than a square one the frontal wall seen at the trigger is the "
        "outer wall of the corner, and 90 deg less its incidence turns the body too little; "
        "0: off (the amplitude of Eq. 15 alone)", "rad", 0.0, math.pi)
    creep_ratio: float = param(
        0.0, "beyond the paper: a trigger for a craft that creeps towards a wall.  When the "
        "trigger signal has stayed above this fraction of trigger_threshold for creep_time "
        "without a break (between saccades: not while the body turns or brakes), a saccade "
        "fires as if the threshold had been crossed.  The forward regulator brakes the craft "
        "for the walls the frontolateral facets see (Eq. 5), and in the closed end of a "
        "hairpin, whose walls close in on both sides and ahead, it holds V / D_0 just under "
        "the threshold: the craft creeps into the apex and touches it without a saccade; 0: "
        "off (the trigger of Eqs. 9-10 alone)", "", 0.0, 1.0)
    creep_time: float = param(
        1.0, "beyond the paper: how long the trigger signal must stay above creep_ratio times "
        "the threshold before the creeping craft's saccade fires [s] (acts only with "
        "creep_ratio)", "s", 0.01, 60.0)

    def __post_init__(self) -> None:
        validate(self)
        if self.trigger_quantity not in TRIGGER_QUANTITIES:
            raise ParameterError(f"SaccadeParams.trigger_quantity: {self.trigger_quantity!r} is "
                                 f"not one of {', '.join(TRIGGER_QUANTITIES)}")


TRIGGER_QUANTITIES = ("inverse_ttc", "sum")
INCIDENCE_AZIMUTH = 30.0 * DEG   #: [rad] azimuth of the facets of Eq. 15


def trigger_signal(omega_left: float, omega_right: float, quantity: str = "inverse_ttc",
                   one_facet: bool = False) -> float:
    """What the trigger compares with its threshold [rad/s], from the +-15 deg magnitudes:
    Eq. 9's 1/TTC = (omega_15 + omega_-15) / sin(30 deg) (``inverse_ttc``) or the raw sum of
    Eq. 10 (``sum``).  ``one_facet`` (beyond the paper,
    :attr:`SaccadeParams.trigger_one_facet`): a facet reading 0 beside one reading flow
    counts as reading the same (:func:`trigger`)."""
    return trigger(float(omega_left), float(omega_right), quantity == "inverse_ttc",
                   bool(one_facet))


@kernel
def trigger(omega_left: float, omega_right: float, inverse_ttc: bool,
            one_facet: bool) -> float:
    """:func:`trigger_signal` with the quantity as a flag (True: 1/TTC, False: the sum)."""
    total = omega_left + omega_right
    if one_facet and (omega_left <= 0.0) != (omega_right <= 0.0):
        total = 2.0 * total
    return total / SIN30 if inverse_ttc else total


@kernel
def incidence_estimate(omega_left: float, omega_right: float, azimuth: float = INCIDENCE_AZIMUTH
                       ) -> float:
    """Eq. 14 (Eq. 15 at azimuth 30 deg): angle of incidence [rad] from two symmetric facets.

    ``omega_left``/``omega_right``: magnitudes [rad/s] at +azimuth / -azimuth.  Positive when
    the right part of the frontal wall is nearer.  Zero when both read zero.
    """
    total = omega_left + omega_right
    if total <= 0.0:
        return 0.0
    return -math.atan((omega_left - omega_right) / (total * math.tan(azimuth)))


def time_to_contact(omega_left: float, omega_right: float, azimuth: float = 15.0 * DEG) -> float:
    """Eq. 9: TTC [s] from the two facets at +-azimuth (inf when the sum is not positive)."""
    total = omega_left + omega_right
    return math.inf if total <= 0.0 else math.sin(2.0 * azimuth) / total


@dataclass(frozen=True)
class SaccadeEvent:
    """One body saccade."""

    t: float              #: trigger time [s]
    side: int             #: +1 left turn, -1 right turn
    incidence: float      #: i_hat [rad]
    amplitude: float      #: change of the heading set-point [rad]
    setpoint_before: float  #: [rad]
    setpoint_after: float   #: [rad]
    trigger_sum: float    #: the trigger's signal (1/TTC or omega_15 + omega_-15) [rad/s]


#: the generator's parameter record: :class:`SaccadeParams`' fields by name,
#: ``trigger_quantity`` as the flag ``inverse_ttc`` (``startup_as_saccade`` sets the initial
#: state instead: :func:`initial_state`)
PARAMS = Layout(SaccadeParams,
                convert={"trigger_quantity": ("inverse_ttc", np.bool_,
                                              lambda q: q == "inverse_ttc")},
                omit=("startup_as_saccade",))
#: its state: the heading set-point [rad], the last trigger [s] (NaN: none yet), the lock;
#: beyond the paper, the braking saccade's due time [s] (NaN: none) and set-point [rad]
#: (``brake_time``), the set-point's total turn since the start [rad] (``loop_limit``) and
#: the +-90 deg facets' decayed peaks [rad/s] with their stamp [s] (``opening_ratio``) and
#: the stamp [s] of the total turn (``loop_memory``), and since when [s] the trigger signal
#: has stayed above ``creep_ratio`` times the threshold (NaN: it has not; ``creep_ratio``)
STATE = np.dtype([("setpoint", np.float64), ("last_trigger", np.float64),
                  ("in_saccade", np.bool_), ("pending_t", np.float64),
                  ("pending_setpoint", np.float64), ("turned", np.float64),
                  ("peak_left", np.float64), ("peak_right", np.float64),
                  ("peak_t", np.float64), ("turned_t", np.float64),
                  ("creep_since", np.float64)])


def initial_state(st: np.void, setpoint: float, p: SaccadeParams, t0: float) -> None:
    """The generator's state ``st`` at the start of a flight at ``t0`` [s] with the
    set-point ``setpoint`` [rad]: the ISI timer started at ``t0`` if
    ``p.startup_as_saccade``, no braking saccade, no turn, no peaks, no creep."""
    st["setpoint"] = setpoint
    st["last_trigger"] = t0 if p.startup_as_saccade else math.nan
    st["in_saccade"] = False
    st["pending_t"] = math.nan
    st["pending_setpoint"] = 0.0
    st["turned"] = 0.0
    st["peak_left"] = 0.0
    st["peak_right"] = 0.0
    st["peak_t"] = 0.0
    st["turned_t"] = t0
    st["creep_since"] = math.nan


class SaccadeGenerator:
    """Owns the heading set-point; fires saccades from the OF, ends them from the compass."""

    def __init__(self, initial_setpoint: float, params: SaccadeParams | None = None,
                 t0: float = 0.0) -> None:
        """``initial_setpoint`` [rad] (the corridor axis), flight start time ``t0`` [s]."""
        self.params = params or SaccadeParams()
        self._states = np.zeros(1, STATE)
        #: the state (:data:`STATE`)
        self.state = self._states[0]
        initial_state(self.state, float(initial_setpoint), self.params, t0)
        self.events: list[SaccadeEvent] = []

    params = RecordedParams(PARAMS)

    @property
    def setpoint(self) -> float:
        """The heading set-point [rad]."""
        return float(self.state["setpoint"])

    @property
    def last_trigger(self) -> float | None:
        """Time [s] of the last saccade (or of the start), None: none yet."""
        v = float(self.state["last_trigger"])
        return None if math.isnan(v) else v

    @property
    def in_saccade(self) -> bool:
        """Whether the saccade lock holds."""
        return bool(self.state["in_saccade"])

    @in_saccade.setter
    def in_saccade(self, value: bool) -> None:
        self.state["in_saccade"] = bool(value)

    @property
    def pending(self) -> tuple[float, float] | None:
        """Beyond the paper (brake_time): (due time [s], new set-point [rad]) of a saccade
        that brakes before it turns, None otherwise."""
        due = float(self.state["pending_t"])
        return None if math.isnan(due) else (due, float(self.state["pending_setpoint"]))

    @property
    def turned(self) -> float:
        """Beyond the paper (loop_limit): the set-point's total turn since the start, the
        sum of the saccades' amplitudes [rad]."""
        return float(self.state["turned"])

    @property
    def peaks(self) -> np.ndarray:
        """Beyond the paper (opening_ratio): the +-90 deg facets' decayed peaks [rad/s]
        (left, right) and their stamp [s] (a copy)."""
        st = self.state
        return np.array([st["peak_left"], st["peak_right"], st["peak_t"]])

    def on_optic_flow(self, t: float, of: Sequence[float]) -> SaccadeEvent | None:
        """New OF readings (8 magnitudes [rad/s]) at time ``t``; returns the saccade it fires
        (:func:`saccade_on_flow`)."""
        fired, side, i_hat, amplitude, before, after, total = saccade_on_flow_row(
            self._states, self._records, float(t), np.asarray(of, dtype=float))
        if not fired:
            return None
        event = SaccadeEvent(t, side, i_hat, amplitude, before, after, total)
        self.events.append(event)
        return event

    def on_heading(self, heading: float) -> bool:
        """Compass heading [rad]; returns whether the saccadic system holds the lock.

        Section 4.2: the speed and side control signals are clamped to zero while the
        absolute heading error exceeds ``saccade_end_error``, so the lock is simply
        |psi_set - psi| > saccade_end_error (held too while a braking saccade waits,
        ``brake_time``)."""
        self.in_saccade = bool(lock_holds(self.setpoint, float(heading),
                                          self.params.saccade_end_error,
                                          self.pending is not None))
        return self.in_saccade


@kernel
def remember_walls(st: np.void, t: float, of: np.ndarray, memory: float) -> None:
    """``opening_ratio``'s memory (beyond the paper): the decayed peaks of the +-90 deg
    facets' readings [rad/s] in the generator's state ``st`` (``peak_left``,
    ``peak_right``, and ``peak_t``, the stamp [s] of the last update, NaN: none), updated
    in place with the readings ``of`` stamped ``t`` [s]."""
    decay = 0.0 if math.isnan(st["peak_t"]) else math.exp(-(t - st["peak_t"]) / memory)
    st["peak_left"] = max(of[L90], st["peak_left"] * decay)
    st["peak_right"] = max(of[R90], st["peak_right"] * decay)
    st["peak_t"] = t


@kernel
def saccade_on_flow(st: np.void, prm: np.void, t: float, of: np.ndarray):
    """The saccade generator (its state ``st``, :data:`STATE`, updated in place; its
    parameters ``prm``, :data:`PARAMS`) on one set of 8 OF magnitudes ``of`` [rad/s]
    stamped ``t`` [s] (Eqs. 9-15): (fired, side, incidence, amplitude, set-point before,
    set-point after, trigger signal) of the saccade it fires (fired False: none, the rest
    meaningless but the trigger signal)."""
    if t >= st["pending_t"]:                  # brake_time: the braking saccade turns now,
        st["setpoint"] = st["pending_setpoint"]  # and the minimum ISI counts from its turn
        st["pending_t"] = math.nan
        st["last_trigger"] = t
    opening_ratio = prm["opening_ratio"]
    if opening_ratio > 0.0 and not st["in_saccade"] and math.isnan(st["pending_t"]):
        remember_walls(st, t, of, prm["opening_memory"])   # beyond the paper
    total = trigger(of[L15], of[R15], prm["inverse_ttc"], prm["trigger_one_facet"])
    none = (False, 0, 0.0, 0.0, 0.0, 0.0, total)
    crept = False
    creep_ratio = prm["creep_ratio"]
    if creep_ratio > 0.0:           # beyond the paper: a craft creeping towards a wall
        if (total > creep_ratio * prm["trigger_threshold"] and not st["in_saccade"]
                and math.isnan(st["pending_t"])):
            if math.isnan(st["creep_since"]):
                st["creep_since"] = t
            crept = t - st["creep_since"] >= prm["creep_time"]
        else:
            st["creep_since"] = math.nan
    if total <= prm["trigger_threshold"] and not crept:
        return none
    if isi_holds(t, st["last_trigger"], prm["min_isi"]):
        return none
    if st["in_saccade"] and not prm["trigger_while_turning"]:
        return none
    o30l = of[L30]
    o30r = of[R30]
    silent_flow = prm["silent_flow"]
    if silent_flow > 0.0:           # beyond the paper: a silent facet's flow is under its band
        if o30l <= 0.0 < o30r:
            o30l = min(silent_flow, o30r)
        elif o30r <= 0.0 < o30l:
            o30r = min(silent_flow, o30l)
    max_incidence = prm["max_incidence"]
    i_hat = incidence_estimate(o30l, o30r, INCIDENCE_AZIMUTH)
    i_hat = max(-max_incidence, min(max_incidence, i_hat))
    w90 = prm["side_weight_90"]
    side = 1 if of[R45] + w90 * of[R90] > of[L45] + w90 * of[L90] else -1
    opened = False
    if opening_ratio > 0.0:         # beyond the paper: towards a wall that has just ended
        drop_left = st["peak_left"] / max(of[L90], prm["opening_floor"])
        drop_right = st["peak_right"] / max(of[R90], prm["opening_floor"])
        if max(drop_left, drop_right) > opening_ratio:
            side = 1 if drop_left > drop_right else -1
            opened = True
        st["peak_left"] = 0.0        # the turn changes what each side sees
        st["peak_right"] = 0.0
        st["peak_t"] = math.nan
    turn_base = prm["turn_base"]
    max_amplitude = prm["max_amplitude"]
    amplitude = side * turn_base - i_hat
    amplitude = max(-max_amplitude, min(max_amplitude, amplitude))
    if opened and side * amplitude < prm["opening_amplitude"]:   # beyond the paper
        amplitude = side * min(prm["opening_amplitude"], max_amplitude)
    loop_memory = prm["loop_memory"]
    if loop_memory > 0.0:           # beyond the paper: the loop breaker forgets old turns
        st["turned"] = st["turned"] * math.exp(-(t - st["turned_t"]) / loop_memory)
        st["turned_t"] = t
    loop_limit = prm["loop_limit"]
    if loop_limit > 0.0 and abs(st["turned"] + amplitude) > loop_limit:   # beyond the paper
        side = -side
        amplitude = side * turn_base - i_hat
        amplitude = max(-max_amplitude, min(max_amplitude, amplitude))
    st["turned"] = st["turned"] + amplitude
    before = st["setpoint"]
    after = wrap_angle(before + amplitude)
    brake_time = prm["brake_time"]
    if brake_time > 0.0:
        st["pending_t"] = t + brake_time
        st["pending_setpoint"] = after
    else:
        st["setpoint"] = after
    st["last_trigger"] = t
    st["in_saccade"] = True
    st["creep_since"] = math.nan
    return (True, side, i_hat, amplitude, before, after, total)


@kernel
def saccade_on_flow_row(states: np.ndarray, prms: np.ndarray, t: float, of: np.ndarray):
    """:func:`saccade_on_flow` on the first record of ``states`` and of ``prms`` (arrays
    of one): the call from Python (numba takes an array of records in well under a
    microsecond, a record alone in tens of them)."""
    return saccade_on_flow(states[0], prms[0], t, of)
