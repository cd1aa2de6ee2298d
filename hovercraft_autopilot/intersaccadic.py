"""Intersaccadic system (paper section 3.1): the dual optic-flow regulator.

Between saccades the hovercraft's surge and sway are driven by two intertwined OF loops:

* the frontolateral criterion (Eqs. 4-5) turns the three facets of each side into one
  feedback signal, omega_side = max(K_30 omega_30, K_45 omega_45, K_90 omega_90) with
  K_phi = 1 / sin^2(phi);
* the forward (bilateral) regulator drives u_f with C_Vf(s) = K_2 (1 + tau_2 s) / s so that
  omega_L + omega_R follows omega_setFwd (Table I prints 130 deg/s);
* the side (unilateral) regulator drives u_s with C_Vs(s) = K_3 (1 + a T s) / (1 + T s) so
  that the larger of omega_L, omega_R follows omega_setSide (printed 90 deg/s), pushing the
  craft towards (positive error) or away from (negative error) the wall on that side; its
  input is that error signed by the side (+ left), and it is zero while neither side sees
  flow.

Reading of Table I's units (see docs/model.md): optic flow in rad/s, control signals
u_f, u_s dimensionless (the fraction of full thrust of Eq. 1), gains as printed (C_Vf's
with the factor ``forward_scale``); the defaults are :class:`IntersaccadicParams`'
(config/hovercraft.yaml).  The regulators update at each new set of OF readings (the LMS
refresh, printed 12 Hz), discretised by Tustin with the actual interval.  While the
saccadic system inhibits this layer (Fig. 2b), its states are frozen and its outputs are
zero.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import L30, L45, L90, R30, R45, R90
from hovercraft_autopilot.filters import (
    LEAD_STATE,
    PI_STATE,
    LeadFilter,
    PIController,
    lead_rest,
    lead_step,
    pi_step,
)
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.records import Layout, RecordedParams
from hovercraft_autopilot.timing import eye_period, regulator_dt

DEG = math.pi / 180.0


@dataclass(frozen=True)
class IntersaccadicParams:
    """Parameters of the dual OF regulator; defaults are the paper's values, but
    ``forward_scale`` (calibrated: its description, docs/model.md)."""

    omega_set_fwd: float = param(130.0 * DEG, "forward OF set-point (sum of both sides)",
                                 "rad/s", 0.0, 20.0)
    omega_set_side: float = param(90.0 * DEG, "side OF set-point (larger side)", "rad/s",
                                  0.0, 20.0)
    k2: float = param(0.14, "forward PI gain K_2 (Table I)", "1/(rad)", 0.0, 100.0)
    tau2: float = param(7.0, "forward PI zero tau_2 (Table I)", "s", 0.0, 100.0)
    forward_scale: float = param(0.3288, "factor on C_Vf's gain (Table I gives K_2 = 0.14 "
                                 "without units; calibrated by hovercraft calibrate "
                                 "--pareto, docs/model.md); 1: K_2 in 1/rad as printed", "",
                                 0.0, 10.0)
    k3: float = param(0.15, "side lead gain K_3 (Table I)", "s/rad", 0.0, 100.0)
    lead_a: float = param(6.0, "side lead ratio a (Table I)", "", 1.0, 100.0)
    lead_t: float = param(0.2, "side lead time constant T (Table I)", "s", 1e-4, 100.0)
    u_f_max: float = param(1.0, "forward control saturation, forward thrust: 1, the full "
                           "range of Eq. 1 (the calibration's 0.8898 exits no more flights "
                           "with the same claims, docs/model.md); lower: a bounded forward "
                           "command (config/robust.yaml)", "", 0.0, 1.0)
    u_f_min: float = param(-1.0, "forward control saturation, braking (reverse) thrust", "",
                           -1.0, 0.0)
    u_s_max: float = param(1.0, "side control saturation |u_s|", "", 0.0, 1.0)
    u_f_min_saccade: float = param(-1.0, "forward control saturation, braking, while the "
                                   "saccadic lock holds (set-point modes)", "", -1.0, 0.0)
    inhibit: str = param("outputs", "what the saccadic lock clamps to zero: 'setpoints' "
                         "(the OF set-points: the regulators brake and back off during a "
                         "saccade), 'forward_setpoint' (forward set-point only, side output "
                         "zero) or 'outputs' (u_f = u_s = 0, states frozen)")
    max_dt: float = param(0.5, "longest OF interval integrated; longer gaps restart the "
                          "regulators' sampling", "s", 0.01, 10.0)
    # -- beyond the paper (config/robust.yaml; off in the paper's reading) ----------------
    blind_u_f_max: float = param(
        1.0, "beyond the paper: while no frontolateral facet of either side reads any flow "
        "(a textureless wall, nothing in range, or the craft at rest), the forward command "
        "is capped at this and the forward integral is held, instead of winding up to full "
        "thrust on a zero feedback; u_f_max or more: off", "", 0.0, 1.0)
    silent_side_share: float = param(
        0.0, "beyond the paper (the blind side): while one side's frontolateral feedback "
        "reads no flow and the other's does (a textureless wall, or nothing in range, on one "
        "side), the forward loop's sum counts the silent side as reading this share of the "
        "seen side's, so that a side it cannot see is not taken for a far wall and the craft "
        "does not speed up towards it; 1: the sum is twice the seen side (the speed of a "
        "centred craft); 0: off (Eq. 6's sum, the seen side alone)", "", 0.0, 1.0)

    def __post_init__(self) -> None:
        validate(self)
        if self.inhibit not in INHIBIT_MODES:
            raise ParameterError(f"IntersaccadicParams.inhibit: {self.inhibit!r} is not one of "
                                 f"{', '.join(INHIBIT_MODES)}")


INHIBIT_MODES = ("setpoints", "forward_setpoint", "outputs")
SETPOINTS, FORWARD_SETPOINT, OUTPUTS = 0, 1, 2     #: their indices, as the kernels take them


@kernel
def frontolateral(omega_30: float, omega_45: float, omega_90: float) -> float:
    """Eq. 5: max(4 omega_30, 2 omega_45, omega_90) [rad/s], magnitudes of one side."""
    return max(4.0 * omega_30, 2.0 * omega_45, omega_90)


@dataclass(frozen=True)
class IntersaccadicOutput:
    """Commands of the intersaccadic layer and the signals behind them."""

    u_f: float            #: forward control signal [-], + forward
    u_s: float            #: side control signal [-], + to the left (REP 103)
    omega_left: float     #: frontolateral feedback, left side [rad/s]
    omega_right: float    #: frontolateral feedback, right side [rad/s]
    inhibited: bool       #: True while the saccadic system holds this layer off


#: the regulator's parameter record: :class:`IntersaccadicParams`' fields by name, ``inhibit``
#: as its index in :data:`INHIBIT_MODES` (``mode``)
PARAMS = Layout(IntersaccadicParams,
                convert={"inhibit": ("mode", np.int64, INHIBIT_MODES.index)})
#: its state: the forward PI's, the side lead's, and the stamp [s] of its last set
#: (``known`` False: none yet)
STATE = np.dtype([("forward", PI_STATE), ("side", LEAD_STATE), ("known", np.bool_),
                  ("last_t", np.float64)])


class DualOFRegulator:
    """The intersaccadic system.  Call :meth:`update` with each new set of 8 OF readings."""

    def __init__(self, params: IntersaccadicParams | None = None,
                 of_period: float = eye_period()) -> None:
        """``of_period`` [s]: the eye's refresh period, the first set's step."""
        self.params = params or IntersaccadicParams()
        self.of_period = of_period
        p = self.params
        self._states = np.zeros(1, STATE)
        #: the state (:data:`STATE`), which :attr:`forward` and :attr:`side` view
        self.state = self._states[0]
        self.forward = PIController(p.k2 * p.forward_scale, p.tau2, p.u_f_min, p.u_f_max,
                                    state=self.state["forward"])
        self.side = LeadFilter(p.k3, p.lead_a, p.lead_t, state=self.state["side"])
        self.last = IntersaccadicOutput(0.0, 0.0, 0.0, 0.0, True)

    params = RecordedParams(PARAMS)

    def update(self, t: float, of: Sequence[float], inhibited: bool = False) -> IntersaccadicOutput:
        """New OF readings at time ``t`` [s].

        ``of``: the 8 LMS magnitudes [rad/s] in :data:`~hovercraft_autopilot.facets.FACET_NAMES`
        order.  ``inhibited``: the saccadic system's lock; while set, the states are frozen
        and the outputs are zero.
        """
        p = self.params
        inhibited = bool(inhibited)
        if inhibited:
            self.forward.lo = p.u_f_min_saccade if p.inhibit != "outputs" else self.forward.lo
        else:
            self.forward.lo = p.u_f_min
        u_f, u_s, w_left, w_right = intersaccadic_step_row(
            self._states, self._records, float(t), np.asarray(of, dtype=float),
            self.of_period, inhibited)
        self.last = IntersaccadicOutput(u_f, u_s, w_left, w_right, inhibited)
        return self.last


@kernel(borrowed=True)
def intersaccadic_step(st: np.void, prm: np.void, t: float, of: np.ndarray, of_period: float,
                       inhibited: bool) -> tuple[float, float, float, float]:
    """One update of the dual OF regulator (Eqs. 6-7; its state ``st``, :data:`STATE`,
    updated in place; its parameters ``prm``, :data:`PARAMS`) on the 8 OF magnitudes
    ``of`` [rad/s] stamped ``t`` [s] (the step: :func:`~.timing.regulator_dt`, one eye
    period ``of_period`` [s] for the first set): (u_f, u_s, w_left, w_right).  ``prm``'s
    ``mode`` (``inhibit``) says what the saccadic lock ``inhibited`` clamps."""
    dt = regulator_dt(st["known"], st["last_t"], t, of_period, prm["max_dt"])
    st["known"] = True
    st["last_t"] = t
    mode = prm["mode"]
    w_left = frontolateral(of[L30], of[L45], of[L90])
    w_right = frontolateral(of[R30], of[R45], of[R90])
    if inhibited and mode == OUTPUTS:
        # Turned off: states frozen; the lead restarts from rest when turned on again,
        # so the error seen before the saccade does not kick the craft after it.
        lead_rest(st["side"])
        return (0.0, 0.0, w_left, w_right)
    set_fwd = 0.0 if inhibited else prm["omega_set_fwd"]
    lo = prm["u_f_min_saccade"] if inhibited else prm["u_f_min"]
    set_side = 0.0 if inhibited and mode == SETPOINTS else prm["omega_set_side"]
    # While the lock holds, the forward set-point is zero and the integral is held: the
    # proportional action brakes in proportion to the flow, and stops at standstill
    # (an integral would wind up on a flow that cannot go negative, and reverse).
    # beyond the paper (blind_u_f_max): the eye reads nothing, a bounded forward command
    u_f_max = prm["u_f_max"]
    blind = prm["blind_u_f_max"] < u_f_max and not inhibited and w_left + w_right <= 0.0
    w_sum = w_left + w_right
    share = prm["silent_side_share"]
    if share > 0.0 and (w_left <= 0.0) != (w_right <= 0.0):
        # beyond the paper (silent_side_share): one side silent, read as a share of the
        # seen one, so that the sum is not half a corridor's (the speed does not climb)
        w_sum = (1.0 + share) * w_sum
    u_f = pi_step(st["forward"], set_fwd - w_sum, dt,
                  gain=prm["k2"] * prm["forward_scale"], tau=prm["tau2"], lo=lo, hi=u_f_max,
                  hold=inhibited or blind)
    if blind:
        u_f = min(prm["blind_u_f_max"], u_f)
    larger = max(w_left, w_right)
    # The wall followed: + left, - right; none while neither side sees any flow.
    toward = 0.0 if larger <= 0.0 else (1.0 if w_left >= w_right else -1.0)
    # Signed error (+: move left).  The lead acts on the signed error, so that a change
    # of the wall followed is a step of the filter's input in the new wall's direction.
    e_side = toward * (set_side - larger)
    if inhibited and mode == FORWARD_SETPOINT:
        lead_rest(st["side"])
        u_s = 0.0
    else:
        u_s = lead_step(st["side"], e_side, dt, gain=prm["k3"], a=prm["lead_a"],
                        T=prm["lead_t"])
    u_s_max = prm["u_s_max"]
    u_s = min(u_s_max, max(-u_s_max, u_s))
    return (u_f, u_s, w_left, w_right)


@kernel(borrowed=True)
def intersaccadic_step_row(states: np.ndarray, prms: np.ndarray, t: float, of: np.ndarray,
                           of_period: float, inhibited: bool) -> tuple[float, float, float, float]:
    """:func:`intersaccadic_step` on the first record of ``states`` and of ``prms``
    (arrays of one): the call from Python (numba takes an array of records in well under a
    microsecond, a record alone in tens of them)."""
    return intersaccadic_step(states[0], prms[0], t, of, of_period, inhibited)
