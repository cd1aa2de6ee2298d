"""Saccadic system (paper section 3.2): detection, incidence estimate, new heading.

* Trigger (Eq. 10): a body saccade fires when omega_15 + omega_-15 exceeds 35 deg/s, i.e. a
  time-to-contact of about 0.82 s, unless the previous saccade is less than the minimum
  inter-saccadic interval (ISI = 2.25 s) old.
* Incidence (Eq. 15): i_hat = -atan( sqrt(3) (omega_30 - omega_-30) / (omega_30 + omega_-30) ).
* Side: the sign of omega_45 - omega_-45: the craft turns away from the side that sees more
  flow (the nearer side): left (+1) when the right side sees more, right (-1) otherwise.
* New set-point: psi_set <- psi_set + side * 90 deg - i_hat (section 4.1: the first saccade
  of Fig. 3 adds 29 deg = 90 deg - 61 deg, 16 deg more incidence than the 45 deg bend).
* Saccade in progress: while the heading error exceeds 2 deg (from the trigger until the
  heading lock has turned the body); meanwhile the intersaccadic layer is inhibited.

The start of a flight is treated like a saccade: the ISI timer starts at t = 0 and the craft
first aligns with its initial set-point (the corridor axis), so the rotational flow of that
alignment cannot fire a saccade (docs/model.md, "start-up").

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
from hovercraft_autopilot.timing import (  # noqa: F401  (the lock's rules, by their old names)
    inhibited,
    isi_holds,
    lock_holds,
    saccade_lock,
    within_isi,
)

DEG = math.pi / 180.0
SQRT3 = math.sqrt(3.0)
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


class SaccadeGenerator:
    """Owns the heading set-point; fires saccades from the OF, ends them from the compass."""

    def __init__(self, initial_setpoint: float, params: SaccadeParams | None = None,
                 t0: float = 0.0) -> None:
        """``initial_setpoint`` [rad] (the corridor axis), flight start time ``t0`` [s]."""
        self.params = params or SaccadeParams()
        self.setpoint = float(initial_setpoint)
        self.last_trigger: float | None = t0 if self.params.startup_as_saccade else None
        self.in_saccade = False
        self.events: list[SaccadeEvent] = []
        #: beyond the paper (brake_time): (due time [s], new set-point [rad]) of a saccade
        #: that brakes before it turns, None otherwise
        self.pending: tuple[float, float] | None = None
        #: beyond the paper (loop_limit): the total turn of the set-point since the start,
        #: the sum of the saccades' amplitudes [rad]
        self.turned = 0.0
        #: beyond the paper (opening_ratio): the +-90 deg facets' decayed peaks [rad/s] and
        #: their stamp [s]
        self.peaks = np.zeros(3)

    def on_optic_flow(self, t: float, of: Sequence[float]) -> SaccadeEvent | None:
        """New OF readings (8 magnitudes [rad/s]) at time ``t``; returns the saccade it fires
        (:func:`saccade_on_flow`)."""
        last = math.nan if self.last_trigger is None else self.last_trigger
        due, after_brake = (math.nan, 0.0) if self.pending is None else self.pending
        (fired, side, i_hat, amplitude, before, after, total, self.setpoint, last,
         self.in_saccade, due, after_brake, self.turned) = saccade_on_flow(
            self.setpoint, last, self.in_saccade, due, after_brake, self.turned, float(t),
            np.asarray(of, dtype=float), *kernel_params(self.params), self.peaks)
        self.last_trigger = None if math.isnan(last) else last
        self.pending = None if math.isnan(due) else (due, after_brake)
        if not fired:
            return None
        event = SaccadeEvent(t, side, i_hat, amplitude, before, after, total)
        self.events.append(event)
        return event

    def on_heading(self, heading: float) -> bool:
        """Compass heading [rad]; returns whether the saccadic system holds the lock.

        Section 4.2: the speed and side control signals are clamped to zero while the
        absolute heading error exceeds 2 deg, so the lock is simply |psi_set - psi| > 2 deg.
        """
        # brake_time: the lock holds while the craft brakes
        self.in_saccade = bool(lock_holds(self.setpoint, float(heading),
                                          self.params.saccade_end_error,
                                          self.pending is not None))
        return self.in_saccade


def kernel_params(p: SaccadeParams) -> tuple:
    """The parameters of :func:`saccade_on_flow`, in its order, from ``p``."""
    return (p.trigger_quantity == "inverse_ttc", p.trigger_one_facet, p.trigger_threshold,
            p.min_isi, p.trigger_while_turning, p.max_incidence, p.turn_base,
            p.max_amplitude, p.brake_time, p.loop_limit, p.side_weight_90, p.silent_flow,
            p.opening_ratio, p.opening_memory, p.opening_floor)


@kernel
def remember_walls(peaks: np.ndarray, t: float, of: np.ndarray, memory: float) -> None:
    """``opening_ratio``'s memory (beyond the paper): the decayed peaks of the +-90 deg
    facets' readings [rad/s] (``peaks``: left, right, and the stamp [s] of the last update,
    NaN: none), updated in place with the readings ``of`` stamped ``t`` [s]."""
    decay = 0.0 if math.isnan(peaks[2]) else math.exp(-(t - peaks[2]) / memory)
    peaks[0] = max(of[L90], peaks[0] * decay)
    peaks[1] = max(of[R90], peaks[1] * decay)
    peaks[2] = t


@kernel
def saccade_on_flow(setpoint: float, last_trigger: float, in_saccade: bool, pending_t: float,
                    pending_setpoint: float, turned: float, t: float, of: np.ndarray,
                    inverse_ttc: bool, one_facet: bool, threshold: float, min_isi: float,
                    while_turning: bool, max_incidence: float, turn_base: float,
                    max_amplitude: float, brake_time: float, loop_limit: float,
                    side_weight_90: float, silent_flow: float, opening_ratio: float,
                    opening_memory: float, opening_floor: float, peaks: np.ndarray):
    """The saccade generator on one set of 8 OF magnitudes ``of`` [rad/s] stamped ``t``
    [s] (Eqs. 9-15): (fired, side, incidence, amplitude, set-point before, set-point
    after, trigger signal) of the saccade it fires (fired False: none, the rest
    meaningless), then the new state: set-point [rad], last trigger [s] (NaN: none yet),
    in saccade, the braking saccade's due time [s] (NaN: none) and set-point [rad], and the
    set-point's total turn since the start [rad] (``loop_limit``).  ``peaks`` (3: the +-90
    deg facets' decayed peaks [rad/s] and their stamp [s], ``opening_ratio``) is updated in
    place."""
    if t >= pending_t:              # brake_time: the braking saccade turns now,
        setpoint = pending_setpoint  # and the minimum ISI counts from its turn
        pending_t = math.nan
        last_trigger = t
    if opening_ratio > 0.0 and not in_saccade and math.isnan(pending_t):
        remember_walls(peaks, t, of, opening_memory)   # beyond the paper
    total = trigger(of[L15], of[R15], inverse_ttc, one_facet)
    none = (False, 0, 0.0, 0.0, 0.0, 0.0, total, setpoint, last_trigger, in_saccade,
            pending_t, pending_setpoint, turned)
    if total <= threshold:
        return none
    if isi_holds(t, last_trigger, min_isi):
        return none
    if in_saccade and not while_turning:
        return none
    o30l = of[L30]
    o30r = of[R30]
    if silent_flow > 0.0:           # beyond the paper: a silent facet's flow is under its band
        if o30l <= 0.0 < o30r:
            o30l = min(silent_flow, o30r)
        elif o30r <= 0.0 < o30l:
            o30r = min(silent_flow, o30l)
    i_hat = incidence_estimate(o30l, o30r, INCIDENCE_AZIMUTH)
    i_hat = max(-max_incidence, min(max_incidence, i_hat))
    side = 1 if of[R45] + side_weight_90 * of[R90] > of[L45] + side_weight_90 * of[L90] else -1
    if opening_ratio > 0.0:         # beyond the paper: towards a wall that has just ended
        drop_left = peaks[0] / max(of[L90], opening_floor)
        drop_right = peaks[1] / max(of[R90], opening_floor)
        if max(drop_left, drop_right) > opening_ratio:
            side = 1 if drop_left > drop_right else -1
        peaks[0] = 0.0               # the turn changes what each side sees
        peaks[1] = 0.0
        peaks[2] = math.nan
    amplitude = side * turn_base - i_hat
    amplitude = max(-max_amplitude, min(max_amplitude, amplitude))
    if loop_limit > 0.0 and abs(turned + amplitude) > loop_limit:   # beyond the paper
        side = -side
        amplitude = side * turn_base - i_hat
        amplitude = max(-max_amplitude, min(max_amplitude, amplitude))
    turned += amplitude
    before = setpoint
    after = wrap_angle(before + amplitude)
    if brake_time > 0.0:
        pending_t = t + brake_time
        pending_setpoint = after
    else:
        setpoint = after
    return (True, side, i_hat, amplitude, before, after, total, setpoint, t, True, pending_t,
            pending_setpoint, turned)


@kernel
def saccade_on_flow_all(setpoint: np.ndarray, last_trigger: np.ndarray,
                        in_saccade: np.ndarray, pending_t: np.ndarray,
                        pending_setpoint: np.ndarray, turned: np.ndarray, t: float,
                        of: np.ndarray, inverse_ttc: bool, one_facet: bool, threshold: float,
                        min_isi: float, while_turning: bool, max_incidence: float,
                        turn_base: float, max_amplitude: float, brake_time: float,
                        loop_limit: float, side_weight_90: float, silent_flow: float,
                        opening_ratio: float, opening_memory: float,
                        opening_floor: float, peaks: np.ndarray) -> np.ndarray:
    """:func:`saccade_on_flow` of each craft, ``of`` (N, 8), the state arrays (N,) updated
    in place; returns (N, 7) rows fired, side, incidence, amplitude, set-point before and
    after, trigger signal."""
    n = of.shape[0]
    out = np.zeros((n, 7))
    for i in range(n):
        (fired, side, i_hat, amplitude, before, after, total, setpoint[i], last_trigger[i],
         in_saccade[i], pending_t[i], pending_setpoint[i], turned[i]) = saccade_on_flow(
            setpoint[i], last_trigger[i], in_saccade[i], pending_t[i], pending_setpoint[i],
            turned[i], t, of[i], inverse_ttc, one_facet, threshold, min_isi, while_turning,
            max_incidence, turn_base, max_amplitude, brake_time, loop_limit, side_weight_90,
            silent_flow, opening_ratio, opening_memory, opening_floor, peaks[i])
        out[i, 0] = 1.0 if fired else 0.0
        out[i, 1] = side
        out[i, 2] = i_hat
        out[i, 3] = amplitude
        out[i, 4] = before
        out[i, 5] = after
        out[i, 6] = total
    return out
