"""Heading lock (paper section 2.3, Table I, Fig. 4A of Roubieu et al. 2014).

Reading of Table I's two rows named C_psi: a cascade.

* Outer heading loop: the compass (gain K_c, printed 9.17e-3 V/deg) and a proportional
  controller K_psi (Table I prints 4) turn the heading error into a yaw-rate set-point,
  expressed in the gyro's volts.
* Inner rate loop: the rate gyro (K_g, printed 5e-3 V/(deg/s)) closes a PI loop
  K_1 (1 + tau_1 s) / s (printed K_1 = 30, tau_1 = 0.33 s) on the yaw-rate error, giving
  u_psi.

In rad, the outer loop commands psi_dot_set = (K_psi K_c / K_g) (psi_set - psi), a
bandwidth of K_psi K_c / K_g (7.3 1/s with the printed K_psi = 4).  The defaults are
:class:`HeadingLockParams`' (config/hovercraft.yaml; ``k_psi`` is tuned, docs/model.md).
Section 5.3 gives the robot's maximum rotational velocity, 50 deg/s: the rate set-point is
limited to ``max_yaw_rate``, and the PI has conditional-integration anti-windup at the
actuator limit ``u_psi_max``.  Runs at the control rate, Tustin-discretised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.filters import PI_STATE, PIController, pi_step, wrap_angle
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.records import Layout

DEG = math.pi / 180.0


@dataclass(frozen=True)
class HeadingLockParams:
    """Heading-lock gains; defaults from Table I and section 5.3, but ``k_psi`` (tuned: its
    description, docs/model.md)."""

    k_c: float = param(9.17e-3 / DEG, "compass gain K_c (9.17e-3 V/deg)", "V/rad", 0.0, 100.0)
    k_g: float = param(5e-3 / DEG, "gyro gain K_g (5e-3 V/(deg/s))", "V/(rad/s)", 1e-6, 100.0)
    k_psi: float = param(0.7546, "outer heading loop gain K_psi (Table I prints 4; "
                         "4.1's timeline needs ~0.55-0.75; calibrated: docs/model.md)", "",
                         0.0, 1000.0)
    k1: float = param(30.0, "inner rate PI gain K_1", "1/(V s)", 0.0, 1e4)
    tau1: float = param(0.33, "inner rate PI zero tau_1", "s", 0.0, 100.0)
    max_yaw_rate: float = param(50.0 * DEG, "yaw-rate set-point limit (section 5.3)", "rad/s",
                                0.0, 100.0)
    u_psi_max: float = param(1.0, "yaw control saturation |u_psi|", "", 0.0, 1.0)

    def __post_init__(self) -> None:
        validate(self)


#: the heading lock's parameter record: :class:`HeadingLockParams`' fields by name
PARAMS = Layout(HeadingLockParams)
#: its state: the rate PI's and the last yaw-rate set-point [rad/s]
STATE = np.dtype([("rate_pi", PI_STATE), ("rate_setpoint", np.float64)])


class HeadingLock:
    """Cascade heading controller.  Call :meth:`update` at every control period."""

    def __init__(self, params: HeadingLockParams | None = None) -> None:
        self.params = params or HeadingLockParams()
        p = self.params
        self._states = np.zeros(1, STATE)
        #: the state (:data:`STATE`), which :attr:`rate_pi` views
        self.state = self._states[0]
        self.rate_pi = PIController(p.k1, p.tau1, -p.u_psi_max, p.u_psi_max,
                                    state=self.state["rate_pi"])

    @property
    def params(self) -> HeadingLockParams:
        """The gains (setting them rebuilds the kernel's parameter record)."""
        return self._params

    @params.setter
    def params(self, p: HeadingLockParams) -> None:
        self._params = p
        self._records = np.zeros(1, PARAMS.dtype)
        PARAMS.fill(self._records[0], p)

    @property
    def rate_setpoint(self) -> float:
        """The last yaw-rate set-point [rad/s]."""
        return float(self.state["rate_setpoint"])

    def update(self, setpoint: float, heading: float, yaw_rate: float, dt: float) -> float:
        """Return u_psi [-] (+ counter-clockwise) from set-point and compass heading [rad],
        gyro yaw rate [rad/s] and the control period ``dt`` [s] (:func:`heading_lock_step`)."""
        return heading_lock_step_row(self._states, self._records, float(setpoint),
                                     float(heading), float(yaw_rate), dt)


@kernel
def heading_lock_step(st: np.void, prm: np.void, setpoint: float, heading: float,
                      yaw_rate: float, dt: float) -> float:
    """One update of the cascade (its state ``st``, :data:`STATE`, updated in place; its
    gains ``prm``, :data:`PARAMS`): u_psi [-] from the set-point and heading [rad], the
    gyro [rad/s] and the step ``dt`` [s]."""
    error = wrap_angle(setpoint - heading)
    rate_sp = prm["k_psi"] * prm["k_c"] * error / prm["k_g"]       # [rad/s]
    max_rate = prm["max_yaw_rate"]
    rate_sp = max(-max_rate, min(max_rate, rate_sp))
    st["rate_setpoint"] = rate_sp
    rate_error_volts = prm["k_g"] * (rate_sp - yaw_rate)            # [V]
    u_max = prm["u_psi_max"]
    return pi_step(st["rate_pi"], rate_error_volts, dt, gain=prm["k1"], tau=prm["tau1"],
                   lo=-u_max, hi=u_max, hold=False)


@kernel
def heading_lock_step_row(states: np.ndarray, prms: np.ndarray, setpoint: float,
                          heading: float, yaw_rate: float, dt: float) -> float:
    """:func:`heading_lock_step` on the first record of ``states`` and of ``prms`` (arrays
    of one): the call from Python (numba takes an array of records in well under a
    microsecond, a record alone in tens of them)."""
    return heading_lock_step(states[0], prms[0], setpoint, heading, yaw_rate, dt)
