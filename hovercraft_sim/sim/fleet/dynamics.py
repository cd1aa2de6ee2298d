"""Eq. 1 for N hovercraft at once: :mod:`hovercraft_sim.sim.dynamics` on arrays.

Each function mirrors the scalar function of the same name, operation for operation, so
that a flight of the fleet is the flight of :func:`hovercraft_sim.sim.flight.fly`: the complex
arithmetic of :meth:`Hovercraft.advance` is written out in real and imaginary parts in the
order CPython evaluates it (products ``(a + ib)(c + id) = (ac - bd) + i(ad + bc)``, quotients
by Smith's method as ``complex.__truediv__``, ``exp(x + iy) = e^x (cos y + i sin y)`` and
``rect(1, phi) = cos phi + i sin phi`` as ``cmath`` computes them).  The real exponential is
the C library's (:func:`libm_exp`: NumPy's own may differ in the last bit); the sines and
cosines are NumPy's, which on x86-64 are the C library's too, so that a flight is the
scalar runner's bit for bit there (on a platform where they differ by an ulp, within
1e-9 m: the equivalence tests check that bound).  A change of the model in
:mod:`hovercraft_sim.sim.dynamics` is made here too; the equivalence tests
(test/test_fleet.py) catch any drift.

Arrays have one entry per flight (shape (N,)); SI units as in the scalar module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.thrusters import ThrusterParams
from hovercraft_sim.sim import dynamics as scalar
from hovercraft_sim.sim.dynamics import TABLE_II_LIFT, TABLE_II_TAU, HovercraftParams

_LIFTS = np.asarray(TABLE_II_LIFT)
_TAUS = np.asarray(TABLE_II_TAU)


@dataclass
class FleetState:
    """Poses in the world frame and body-frame velocities of N crafts (arrays of shape (N,))."""

    x: np.ndarray       #: [m] east
    y: np.ndarray       #: [m] north
    psi: np.ndarray     #: heading [rad], counter-clockwise from east
    v_f: np.ndarray     #: forward speed [m/s]
    v_s: np.ndarray     #: side speed [m/s], + left
    r: np.ndarray       #: yaw rate [rad/s]

    def take(self, keep: np.ndarray) -> FleetState:
        """The crafts selected by ``keep`` (boolean mask or indices)."""
        return FleetState(self.x[keep], self.y[keep], self.psi[keep], self.v_f[keep],
                          self.v_s[keep], self.r[keep])


def libm_exp(x: np.ndarray) -> np.ndarray:
    """``math.exp`` of each element (the C library's, through the complex exponential;
    NumPy's real ``exp`` may differ from it in the last bit)."""
    return np.exp(np.asarray(x, dtype=complex)).real




def yaw_time_constant(lift_fan: np.ndarray) -> np.ndarray:
    """:func:`hovercraft_sim.sim.dynamics.yaw_time_constant` of each lift fan signal [-] -> [s]."""
    lifts = _LIFTS
    u = np.minimum(lifts[-1], np.maximum(lifts[0], lift_fan))
    # first segment i with u <= lifts[i + 1], as the scalar loop finds it
    i = np.minimum(np.searchsorted(lifts[1:], u, side="left"), len(lifts) - 2)
    lo = lifts[i]
    w = (u - lo) / (lifts[i + 1] - lo)
    return _TAUS[i] + w * (_TAUS[i + 1] - _TAUS[i])


def friction_at(p: HovercraftParams, lift_fan: np.ndarray) -> np.ndarray:
    """:func:`hovercraft_sim.sim.dynamics.friction_at` of each lift fan signal [-] -> [kg/s]:
    the scalar function itself, once per distinct signal (a fleet holds few: the nominal
    42 %, the saccade's 36 %, and the crafts braking), since NumPy's power may differ from
    the C library's in the last bit."""
    if p.zeta_lift_exponent == 0.0:
        return np.full(np.shape(lift_fan), p.zeta)
    values, index = np.unique(lift_fan, return_inverse=True)
    return np.array([scalar.friction_at(p, float(v)) for v in values])[index]


def saturate(u: np.ndarray) -> np.ndarray:
    """:func:`hovercraft_sim.sim.dynamics.saturate` of one control signal [-]."""
    return np.minimum(1.0, np.maximum(-1.0, u))


def signals(fx: np.ndarray, fy: np.ndarray, tz: np.ndarray, t: ThrusterParams
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`Hovercraft.signals`: (u_f, u_s, u_psi) [-] of wrench commands [N, N, N m]."""
    return saturate(fx / t.surge_gain), saturate(fy / t.sway_gain), saturate(tz / t.yaw_gain)


def _quotient(ar: np.ndarray, ai: np.ndarray, br: np.ndarray, bi: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """(ar + i ai) / (br + i bi) for a real part ``br`` > 0 (one per craft, shape (N,);
    the others (steps, N)), as CPython divides complex numbers (Smith's method: the branch
    on |br| >= |bi|)."""
    big = np.abs(bi) <= br
    ratio = bi / br
    den = br + bi * ratio
    re = (ar + ai * ratio) / den
    im = (ai - ar * ratio) / den
    if not big.all():
        small = ~big
        brs = np.broadcast_to(br, bi.shape)[small]
        ars = np.broadcast_to(ar, bi.shape)[small]
        ais = np.broadcast_to(ai, bi.shape)[small]
        bis = bi[small]
        ratio = brs / bis
        den = brs * ratio + bis
        re[small] = (ars * ratio + ais) / den
        im[small] = (ais * ratio - ars) / den
    return re, im


def advance(s: FleetState, fx: np.ndarray, fy: np.ndarray, tz: np.ndarray,
            lift_fan: np.ndarray, p: HovercraftParams, n_steps: int) -> FleetState:
    """:meth:`Hovercraft.advance` of every craft: ``n_steps`` steps of ``p.dt`` with the
    wrench (fx, fy, tz) [N, N, N m] and the lift fan signal [-] held.  Returns the new
    state (the step's sequence is computed for all steps at once where it does not depend
    on the velocity, then the velocity recurrence step by step)."""
    th = p.thrusters
    u_f, u_s, u_psi = signals(fx, fy, tz, th)
    tau = yaw_time_constant(lift_fan)
    mu = p.inertia / tau
    r_inf = th.yaw_gain * u_psi / mu
    dt = p.dt
    a_r = libm_exp(-dt / tau)
    b_r = tau * (1.0 - a_r)
    a = friction_at(p, lift_fan) / p.mass
    c = p.coriolis_factor
    b_re = th.surge_gain * u_f / p.mass
    b_im = th.sway_gain * u_s / p.mass
    n = len(s.x)
    # yaw rate and heading increments of every step (independent of the velocity)
    r_seq = np.empty((n_steps + 1, n))
    r_seq[0] = s.r
    tmp = np.empty(n)
    for j in range(n_steps):
        np.subtract(r_seq[j], r_inf, out=tmp)
        np.multiply(tmp, a_r, out=tmp)
        np.add(r_inf, tmp, out=r_seq[j + 1])
    dpsi = r_inf * dt + (r_seq[:-1] - r_inf) * b_r            # (n_steps, n)
    k_im = c * dpsi / dt
    vinf_re, vinf_im = _quotient(b_re, b_im, a, k_im)
    # exp(-k dt), k = a + i k_im: e^(-a dt) (cos + i sin)(-k_im dt), as cmath.exp
    e_a = libm_exp(-a * dt)
    theta = -k_im * dt
    e_re = e_a * np.cos(theta)
    e_im = e_a * np.sin(theta)
    v_re = np.empty((n_steps + 1, n))
    v_im = np.empty((n_steps + 1, n))
    v_re[0] = s.v_f
    v_im[0] = s.v_s
    pr = np.empty(n)
    pi = np.empty(n)
    t1 = np.empty(n)
    t2 = np.empty(n)
    for j in range(n_steps):
        # v_new = v_inf + (v - v_inf) exp(-k dt), in place
        np.subtract(v_re[j], vinf_re[j], out=pr)
        np.subtract(v_im[j], vinf_im[j], out=pi)
        np.multiply(pr, e_re[j], out=t1)
        np.multiply(pi, e_im[j], out=t2)
        np.subtract(t1, t2, out=t1)
        np.add(vinf_re[j], t1, out=v_re[j + 1])
        np.multiply(pr, e_im[j], out=t1)
        np.multiply(pi, e_re[j], out=t2)
        np.add(t1, t2, out=t1)
        np.add(vinf_im[j], t1, out=v_im[j + 1])
    # headings before each step: psi, psi + dpsi_0, ... (summed in order, as the loop does)
    psi_seq = np.cumsum(np.concatenate([s.psi[None, :], dpsi]), axis=0)
    phi = psi_seq[:-1] + 0.5 * dpsi
    cs = np.cos(phi)
    sn = np.sin(phi)
    half = 0.5 * dt
    hp = half * (v_re[:-1] + v_re[1:])
    hq = half * (v_im[:-1] + v_im[1:])
    dx = hp * cs - hq * sn
    dy = hp * sn + hq * cs
    pos = np.empty((n_steps + 1, 2, n))
    pos[0, 0] = s.x
    pos[0, 1] = s.y
    pos[1:, 0] = dx
    pos[1:, 1] = dy
    x, y = np.cumsum(pos, axis=0)[-1]
    psi = wrap_angle(psi_seq[-1])
    return FleetState(x, y, psi, v_re[-1], v_im[-1], r_seq[-1])
