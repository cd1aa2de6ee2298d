"""Eq. 1 for N hovercraft at once: the integrator of :mod:`hovercraft_sim.sim.dynamics`,
:func:`~hovercraft_sim.sim.dynamics.integrate`, called for each craft by one compiled loop.

There is no second copy of the model here: a fleet's craft is integrated by the very
function that :meth:`hovercraft_sim.sim.dynamics.Hovercraft.advance` calls, so a change of
the model is made once.  Arrays have one entry per flight (shape (N,)); SI units as in the
scalar module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_sim.sim.dynamics import HovercraftParams, integrate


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


@kernel
def integrate_all(state: np.ndarray, fx: np.ndarray, fy: np.ndarray, tz: np.ndarray,
                  lift_fan: np.ndarray, mass: float, inertia: float, zeta: float,
                  zeta_exponent: float, coriolis: float, dt: float, surge_gain: float,
                  sway_gain: float, yaw_gain: float, n_steps: int) -> np.ndarray:
    """:func:`~hovercraft_sim.sim.dynamics.integrate` of every craft: ``state`` (6, N) rows
    x, y, psi, v_f, v_s, r; returns the new (6, N) state."""
    n = state.shape[1]
    out = np.empty((6, n))
    for i in range(n):
        x, y, psi, v_f, v_s, r, _, _, _ = integrate(
            state[0, i], state[1, i], state[2, i], state[3, i], state[4, i], state[5, i],
            fx[i], fy[i], tz[i], lift_fan[i], mass, inertia, zeta, zeta_exponent, coriolis,
            dt, surge_gain, sway_gain, yaw_gain, n_steps)
        out[0, i] = x
        out[1, i] = y
        out[2, i] = psi
        out[3, i] = v_f
        out[4, i] = v_s
        out[5, i] = r
    return out


def advance(s: FleetState, fx: np.ndarray, fy: np.ndarray, tz: np.ndarray,
            lift_fan: np.ndarray, p: HovercraftParams, n_steps: int) -> FleetState:
    """:meth:`Hovercraft.advance` of every craft: ``n_steps`` steps of ``p.dt`` with the
    wrench (fx, fy, tz) [N, N, N m] and the lift fan signal [-] held; the new state."""
    th = p.thrusters
    state = np.stack([s.x, s.y, s.psi, s.v_f, s.v_s, s.r]).astype(float)
    f64 = [np.ascontiguousarray(v, dtype=float) for v in (fx, fy, tz, lift_fan)]
    out = integrate_all(state, *f64, p.mass, p.inertia, p.zeta, p.zeta_lift_exponent,
                        p.coriolis_factor, p.dt, th.surge_gain, th.sway_gain, th.yaw_gain,
                        n_steps)
    return FleetState(*out)
