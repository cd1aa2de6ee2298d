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

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import L15, L30, L45, R15, R30, R45
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.timing import (  # noqa: F401  (the lock's rules, by their old names)
    inhibited,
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

    def __post_init__(self) -> None:
        validate(self)
        if self.trigger_quantity not in TRIGGER_QUANTITIES:
            raise ParameterError(f"SaccadeParams.trigger_quantity: {self.trigger_quantity!r} is "
                                 f"not one of {', '.join(TRIGGER_QUANTITIES)}")


TRIGGER_QUANTITIES = ("inverse_ttc", "sum")


def trigger_signal(omega_left: float, omega_right: float, quantity: str = "inverse_ttc",
                   one_facet: bool = False) -> float:
    """What the trigger compares with its threshold [rad/s], from the +-15 deg magnitudes:
    Eq. 9's 1/TTC = (omega_15 + omega_-15) / sin(30 deg) (``inverse_ttc``) or the raw sum of
    Eq. 10 (``sum``).  ``one_facet`` (beyond the paper,
    :attr:`SaccadeParams.trigger_one_facet`): a facet reading 0 beside one reading flow
    counts as reading the same."""
    total = omega_left + omega_right
    if one_facet and (omega_left <= 0.0) != (omega_right <= 0.0):
        total = 2.0 * total
    return total / SIN30 if quantity == "inverse_ttc" else total


def incidence_estimate(omega_left: float, omega_right: float, azimuth: float = 30.0 * DEG) -> float:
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

    def on_optic_flow(self, t: float, of: Sequence[float]) -> SaccadeEvent | None:
        """New OF readings (8 magnitudes [rad/s]) at time ``t``; returns the saccade it fires."""
        p = self.params
        if self.pending is not None and t >= self.pending[0]:
            self.setpoint = self.pending[1]   # brake_time: the braking saccade turns now,
            self.pending = None               # and the minimum ISI counts from its turn
            self.last_trigger = t
        total = trigger_signal(of[L15], of[R15], p.trigger_quantity, p.trigger_one_facet)
        if total <= p.trigger_threshold:
            return None
        if within_isi(t, self.last_trigger, p.min_isi):
            return None
        if self.in_saccade and not p.trigger_while_turning:
            return None
        i_hat = incidence_estimate(of[L30], of[R30])
        i_hat = max(-p.max_incidence, min(p.max_incidence, i_hat))
        side = 1 if of[R45] > of[L45] else -1
        amplitude = side * p.turn_base - i_hat
        amplitude = max(-p.max_amplitude, min(p.max_amplitude, amplitude))
        before = self.setpoint
        after = wrap_angle(before + amplitude)
        if p.brake_time > 0.0:
            self.pending = (t + p.brake_time, after)
        else:
            self.setpoint = after
        self.last_trigger = t
        self.in_saccade = True
        event = SaccadeEvent(t, side, i_hat, amplitude, before, after, total)
        self.events.append(event)
        return event

    def on_heading(self, heading: float) -> bool:
        """Compass heading [rad]; returns whether the saccadic system holds the lock.

        Section 4.2: the speed and side control signals are clamped to zero while the
        absolute heading error exceeds 2 deg, so the lock is simply |psi_set - psi| > 2 deg.
        """
        self.in_saccade = saccade_lock(self.setpoint, heading, self.params.saccade_end_error)
        if self.pending is not None:   # brake_time: the lock holds while the craft brakes
            self.in_saccade = True
        return self.in_saccade
