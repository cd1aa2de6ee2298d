"""Heading lock (paper section 2.3, Table I, Fig. 4A of Roubieu et al. 2014).

Reading of Table I's two rows named C_psi: a cascade.

* Outer heading loop: the compass (gain K_c = 9.17e-3 V/deg) and a proportional controller
  K_psi = 4 turn the heading error into a yaw-rate set-point, expressed in the gyro's volts.
* Inner rate loop: the rate gyro (K_g = 5e-3 V/(deg/s)) closes a PI loop
  K_1 (1 + tau_1 s) / s (K_1 = 30, tau_1 = 0.33 s) on the yaw-rate error, giving u_psi.

In rad, the outer loop commands psi_dot_set = (K_psi K_c / K_g) (psi_set - psi), a bandwidth
of 7.3 1/s.  Section 5.3 gives the robot's maximum rotational velocity, 50 deg/s: the
rate set-point is limited to it, and the PI has conditional-integration anti-windup at the
actuator limit |u_psi| <= 1.  Runs at the control rate (100 Hz), Tustin-discretised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.filters import PIController, pi_step, wrap_angle
from hovercraft_autopilot.params import param, validate

DEG = math.pi / 180.0
K_PSI_DEFAULT = 0.7546


@dataclass(frozen=True)
class HeadingLockParams:
    """Heading-lock gains; defaults from Table I and section 5.3."""

    k_c: float = param(9.17e-3 / DEG, "compass gain K_c (9.17e-3 V/deg)", "V/rad", 0.0, 100.0)
    k_g: float = param(5e-3 / DEG, "gyro gain K_g (5e-3 V/(deg/s))", "V/(rad/s)", 1e-6, 100.0)
    k_psi: float = param(K_PSI_DEFAULT, "outer heading loop gain K_psi (Table I prints 4; "
                         "4.1's timeline needs ~0.55-0.75; calibrated: docs/model.md)", "",
                         0.0, 1000.0)
    k1: float = param(30.0, "inner rate PI gain K_1", "1/(V s)", 0.0, 1e4)
    tau1: float = param(0.33, "inner rate PI zero tau_1", "s", 0.0, 100.0)
    max_yaw_rate: float = param(50.0 * DEG, "yaw-rate set-point limit (section 5.3)", "rad/s",
                                0.0, 100.0)
    u_psi_max: float = param(1.0, "yaw control saturation |u_psi|", "", 0.0, 1.0)

    def __post_init__(self) -> None:
        validate(self)


class HeadingLock:
    """Cascade heading controller.  Call :meth:`update` at every control period."""

    def __init__(self, params: HeadingLockParams | None = None) -> None:
        self.params = params or HeadingLockParams()
        p = self.params
        self.rate_pi = PIController(p.k1, p.tau1, -p.u_psi_max, p.u_psi_max)
        self.rate_setpoint = 0.0   #: last yaw-rate set-point [rad/s]

    def update(self, setpoint: float, heading: float, yaw_rate: float, dt: float) -> float:
        """Return u_psi [-] (+ counter-clockwise) from set-point and compass heading [rad],
        gyro yaw rate [rad/s] and the control period ``dt`` [s] (:func:`heading_lock_step`)."""
        p = self.params
        pi = self.rate_pi
        u, self.rate_setpoint, pi.integral, pi._prev_error = heading_lock_step(
            pi.integral, pi._prev_error, float(setpoint), float(heading), float(yaw_rate), dt,
            p.k_psi, p.k_c, p.k_g, p.max_yaw_rate, p.k1, p.tau1, p.u_psi_max)
        return u


@kernel
def heading_lock_step(integral: float, prev_error: float, setpoint: float, heading: float,
                      yaw_rate: float, dt: float, k_psi: float, k_c: float, k_g: float,
                      max_yaw_rate: float, k1: float, tau1: float, u_psi_max: float
                      ) -> tuple[float, float, float, float]:
    """One update of the cascade: (u_psi [-], yaw-rate set-point [rad/s], the rate PI's new
    integral and previous input) from its state, the set-point and heading [rad], the
    gyro [rad/s] and the step ``dt`` [s]; the gains are :class:`HeadingLockParams`'."""
    error = wrap_angle(setpoint - heading)
    rate_sp = k_psi * k_c * error / k_g                      # [rad/s]
    rate_sp = max(-max_yaw_rate, min(max_yaw_rate, rate_sp))
    rate_error_volts = k_g * (rate_sp - yaw_rate)            # [V]
    u, integral, prev_error = pi_step(integral, prev_error, rate_error_volts, dt, k1, tau1,
                                      -u_psi_max, u_psi_max, False)
    return u, rate_sp, integral, prev_error


@kernel
def heading_lock_step_all(integral: np.ndarray, prev_error: np.ndarray,
                          setpoint: np.ndarray, heading: np.ndarray, yaw_rate: np.ndarray,
                          dt: float, k_psi: float, k_c: float, k_g: float,
                          max_yaw_rate: float, k1: float, tau1: float, u_psi_max: float
                          ) -> np.ndarray:
    """:func:`heading_lock_step` of each craft (arrays of shape (N,), the rate PI's state
    updated in place); returns u_psi of each."""
    out = np.empty(setpoint.shape[0])
    for i in range(setpoint.shape[0]):
        u, _, integral[i], prev_error[i] = heading_lock_step(
            integral[i], prev_error[i], setpoint[i], heading[i], yaw_rate[i], dt, k_psi, k_c,
            k_g, max_yaw_rate, k1, tau1, u_psi_max)
        out[i] = u
    return out
