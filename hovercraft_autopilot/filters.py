"""Discrete-time versions of the continuous controllers of Table I.

Every continuous transfer function is discretised with the bilinear (Tustin) transform,
s = (2 / dt) (z - 1) / (z + 1), recomputed at each update from the actual sample interval,
so that a regulator fed at an irregular rate (the 12 Hz optic-flow sensors land on the
100 Hz control grid) stays exact in its steady state and stable for any dt.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.records import new_record

#: an angle [rad], or a NumPy array of them (the fleet engine's, one per craft)
Angle = TypeVar("Angle", float, "np.ndarray")

#: the state of a :class:`PIController`: its integral and its previous input
PI_STATE = np.dtype([("integral", np.float64), ("prev_error", np.float64)])
#: the state of a :class:`LeadFilter`: its previous input and output, and whether it has
#: started (False: the next sample is taken as a steady input)
LEAD_STATE = np.dtype([("x", np.float64), ("y", np.float64), ("started", np.bool_)])


class PIController:
    """K (1 + tau s) / s  =  K tau + K / s, with trapezoidal integration.

    Output saturation [lo, hi] with conditional-integration anti-windup: the integral is
    not advanced when doing so would push a saturated output further into saturation.
    Starts at rest (previous input zero), so that without saturation it is exactly the
    Tustin difference equation u_k = u_{k-1} + K (tau + dt/2) e_k + K (dt/2 - tau) e_{k-1}.
    """

    def __init__(self, gain: float, tau: float, lo: float = -math.inf, hi: float = math.inf,
                 integral: float = 0.0, state: np.void | None = None) -> None:
        """``gain`` K [output/(input s)], ``tau`` [s], output limits ``lo``/``hi``;
        ``state``: a :data:`PI_STATE` record to keep the state in (None: its own)."""
        self.gain = gain
        self.tau = tau
        self.lo = lo
        self.hi = hi
        #: the state (:data:`PI_STATE`): a record of its own, or a view into a core's
        self.state = new_record(PI_STATE) if state is None else state
        self.state["integral"] = integral
        self.state["prev_error"] = 0.0

    @property
    def integral(self) -> float:
        """The integral term [output]."""
        return float(self.state["integral"])

    @integral.setter
    def integral(self, value: float) -> None:
        self.state["integral"] = value

    def reset(self, integral: float = 0.0) -> None:
        """Back to rest: integral set to ``integral``, previous input zero."""
        self.state["integral"] = integral
        self.state["prev_error"] = 0.0

    def update(self, error: float, dt: float, hold: bool = False) -> float:
        """Advance by ``dt`` [s] with the new input sample ``error``; return the output.
        ``hold``: keep the integral as it is (proportional action only)."""
        return pi_step(self.state, float(error), dt, gain=self.gain, tau=self.tau, lo=self.lo,
                       hi=self.hi, hold=bool(hold))


@kernel
def pi_step(st: np.void, error: float, dt: float, gain: float, tau: float, lo: float,
            hi: float, hold: bool) -> float:
    """One update of :class:`PIController` (its state ``st``, :data:`PI_STATE`, updated in
    place) with the input ``error`` after the step ``dt`` [s]: the output; ``hold`` keeps
    the integral (proportional action only)."""
    integral = st["integral"]
    prev_error = st["prev_error"]
    st["prev_error"] = error
    if hold:
        return min(hi, max(lo, gain * tau * error + integral))
    candidate = integral + gain * dt * 0.5 * (error + prev_error)
    proportional = gain * tau * error
    u = proportional + candidate
    winding_up = candidate > integral if u > hi else candidate < integral
    if (u > hi or u < lo) and winding_up:
        u = proportional + integral  # hold the integral: anti-windup
    else:
        st["integral"] = candidate
    return min(hi, max(lo, u))


@kernel
def lead_coefficients(gain: float, a: float, T: float, dt: float
                      ) -> tuple[float, float, float, float]:
    """Tustin coefficients (b_now, b_prev, a_now, a_prev) of K (1 + a T s) / (1 + T s) over a
    step ``dt`` [s]: a_now y_k = b_now x_k + b_prev x_{k-1} - a_prev y_{k-1}."""
    c = 2.0 / dt
    aT = a * T
    return gain * (aT * c + 1.0), gain * (1.0 - aT * c), T * c + 1.0, 1.0 - T * c


class LeadFilter:
    """K (1 + a T s) / (1 + T s), Tustin-discretised (a > 1: phase lead)."""

    def __init__(self, gain: float, a: float, T: float, state: np.void | None = None) -> None:
        """``gain`` K, lead ratio ``a`` [-], time constant ``T`` [s]; ``state``: a
        :data:`LEAD_STATE` record to keep the state in (None: its own)."""
        self.gain = gain
        self.a = a
        self.T = T
        #: the state (:data:`LEAD_STATE`): a record of its own, or a view into a core's
        self.state = new_record(LEAD_STATE) if state is None else state
        self.reset()

    def reset(self) -> None:
        """Back to rest: the next sample is taken as a steady input."""
        lead_rest(self.state)

    def update(self, x: float, dt: float) -> float:
        """Advance by ``dt`` [s] with input ``x``; return the output."""
        return lead_step(self.state, float(x), dt, gain=self.gain, a=self.a, T=self.T)


@kernel
def lead_step(st: np.void, x: float, dt: float, gain: float, a: float, T: float) -> float:
    """One update of :class:`LeadFilter` (its state ``st``, :data:`LEAD_STATE`, updated in
    place) with input ``x`` after the step ``dt`` [s]: the output.  Not started: the
    filter starts at the steady state of ``x`` (no kick)."""
    if not st["started"]:
        y = gain * x
    else:
        b_now, b_prev, a_now, a_prev = lead_coefficients(gain, a, T, dt)
        y = (b_now * x + b_prev * st["x"] - a_prev * st["y"]) / a_now
    st["x"] = x
    st["y"] = y
    st["started"] = True
    return y


@kernel
def lead_rest(st: np.void) -> None:
    """A :class:`LeadFilter`'s state ``st`` back to rest (not started, zeros)."""
    st["x"] = 0.0
    st["y"] = 0.0
    st["started"] = False


@kernel
def wrap_angle(angle: Angle) -> Angle:
    """Wrap an angle [rad] into [-pi, pi): (angle + pi) mod 2 pi - pi, the one wrap of the
    package.  Elementwise on a NumPy array, with the same floats as on each element (a
    kernel, so that the compiled cores use this one too).

    A float v = angle + pi within (-2 pi, 2 pi) skips the C library's ``fmod``: there
    fmod(v, 2 pi) is v itself, so Python's floor modulo is v (v > 0), v + 2 pi (v < 0) or
    +0.0 (v == 0), the same floats as ``v % (2 pi)`` (test/test_conventions.py)."""
    if isinstance(angle, float):
        v = angle + math.pi
        two_pi = 2.0 * math.pi
        if -two_pi < v < two_pi:
            if v > 0.0:
                return v - math.pi
            if v < 0.0:
                return (v + two_pi) - math.pi
            return 0.0 - math.pi
        return v % two_pi - math.pi
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
