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

Beyond the paper, off by default: a gyro-bias estimator from the compass
(``gyro_bias_bandwidth`` omega > 0).  A rate gyro's bias b makes the rate PI hold the gyro's
reading, not the craft's rate, at the set-point: at rest the craft holds a steady heading
error b K_g / (K_psi K_c) (2.2 deg for b = 3 deg/s at K_psi = 0.7546, beyond the saccade
lock's 2 deg, so the lock never releases and the intersaccadic layer stays inhibited).  A
second-order complementary observer integrates the gyro less its bias estimate and corrects
both with the compass: e = wrap(psi_c - psi_hat), psi_hat += T (g - b_hat + 2 omega e),
b_hat -= T omega^2 e (critically damped, poles at -omega), and the rate loop reads
g - b_hat.  A constant compass bias only shifts psi_hat (b_hat does not see it); a compass
bias that grows by c per second is read as a gyro bias of -c.  With ``fused_heading`` the
whole autopilot reads the observer's heading psi_hat (the compass filtered by the gyro,
its white noise cut above omega) and the rate g - b_hat instead of the raw readings: the
saccade generator's lock and set-points, the intersaccadic layer's inhibition and the
heading lock (:func:`fused_reading`, called once a tick by
:func:`~hovercraft_autopilot.autopilot.autopilot_tick`; in the graph the heading lock node
calls it through :meth:`HeadingLock.fuse` on each compass reading paired with its gyro
reading and publishes the heading on ``heading_lock/heading``, which the saccade generator
and the intersaccadic node read in place of the compass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.filters import PI_STATE, PIController, pi_step, wrap_angle
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.records import Layout, RecordedParams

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
    gyro_bias_bandwidth: float = param(0.0, "bandwidth of the gyro-bias estimator from the "
                                       "compass (0: off; beyond the paper)", "rad/s", 0.0,
                                       10.0)
    fused_heading: bool = param(False, "the whole autopilot reads the estimator's heading "
                                "psi_hat (the compass filtered by the gyro) and rate instead "
                                "of the raw readings (needs gyro_bias_bandwidth > 0; beyond the "
                                "paper)")

    def __post_init__(self) -> None:
        validate(self)
        if self.fused_heading and self.gyro_bias_bandwidth <= 0.0:
            raise ParameterError("HeadingLockParams.fused_heading: true needs the estimator "
                                 f"(gyro_bias_bandwidth is {self.gyro_bias_bandwidth!r})")


#: the heading lock's parameter record: :class:`HeadingLockParams`' fields by name
PARAMS = Layout(HeadingLockParams)
#: its state: the rate PI's and the last yaw-rate set-point [rad/s]; the gyro-bias
#: estimator's bias [rad/s] and heading [rad] estimates, and whether it has started
STATE = np.dtype([("rate_pi", PI_STATE), ("rate_setpoint", np.float64),
                  ("gyro_bias", np.float64), ("heading_est", np.float64),
                  ("estimating", np.bool_)])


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

    params = RecordedParams(PARAMS)

    @property
    def gyro_bias(self) -> float:
        """The gyro-bias estimate [rad/s] (0 with the estimator off)."""
        return float(self.state["gyro_bias"])

    @property
    def rate_setpoint(self) -> float:
        """The last yaw-rate set-point [rad/s]."""
        return float(self.state["rate_setpoint"])

    def update(self, setpoint: float, heading: float, yaw_rate: float, dt: float) -> float:
        """Return u_psi [-] (+ counter-clockwise) from set-point and compass heading [rad],
        gyro yaw rate [rad/s] and the control period ``dt`` [s] (:func:`heading_lock_step`)."""
        return heading_lock_step_row(self._states, self._records, float(setpoint),
                                     float(heading), float(yaw_rate), dt)

    def fuse(self, heading: float, yaw_rate: float, dt: float) -> tuple[float, float]:
        """The fused heading [rad] and yaw rate [rad/s] of this step from the compass
        ``heading`` [rad] and the gyro ``yaw_rate`` [rad/s], the observer stepped by ``dt``
        [s] (:func:`fused_reading`; ``fused_heading``: called once a step, before
        :meth:`update` is given what it returns)."""
        fused, rate = fused_reading_row(self._states, self._records, float(heading),
                                        float(yaw_rate), dt)
        return float(fused), float(rate)


@kernel
def heading_lock_step(st: np.void, prm: np.void, setpoint: float, heading: float,
                      yaw_rate: float, dt: float) -> float:
    """One update of the cascade (its state ``st``, :data:`STATE`, updated in place; its
    gains ``prm``, :data:`PARAMS`): u_psi [-] from the set-point and heading [rad], the
    gyro [rad/s] and the step ``dt`` [s]."""
    omega = 0.0 if prm["fused_heading"] else prm["gyro_bias_bandwidth"]  # fused: read
    bias = 0.0                                                            # fused already
    if omega > 0.0:
        bias, _ = gyro_bias_update(st, omega, heading, yaw_rate, dt)
    error = wrap_angle(setpoint - heading)
    rate_sp = prm["k_psi"] * prm["k_c"] * error / prm["k_g"]       # [rad/s]
    max_rate = prm["max_yaw_rate"]
    rate_sp = max(-max_rate, min(max_rate, rate_sp))
    st["rate_setpoint"] = rate_sp
    if omega > 0.0:
        yaw_rate = yaw_rate - bias
    rate_error_volts = prm["k_g"] * (rate_sp - yaw_rate)            # [V]
    u_max = prm["u_psi_max"]
    return pi_step(st["rate_pi"], rate_error_volts, dt, gain=prm["k1"], tau=prm["tau1"],
                   lo=-u_max, hi=u_max, hold=False)


@kernel
def gyro_bias_update(st: np.void, omega: float, heading: float, yaw_rate: float,
                     dt: float) -> tuple[float, float]:
    """The gyro-bias estimate [rad/s] to take from the gyro ``yaw_rate`` [rad/s] at this
    step and the heading estimate [rad] of this step (the prediction corrected by the
    compass ``heading`` [rad]), then the observer's prediction for the next step ``dt`` [s]
    later (the module docstring; bandwidth ``omega`` [rad/s]), in ``st`` (:data:`STATE`).
    A reading that is not finite leaves the estimates as they are."""
    bias = st["gyro_bias"]
    if not (math.isfinite(heading) and math.isfinite(yaw_rate)):
        return bias, heading
    if not st["estimating"]:
        st["estimating"] = True
        st["heading_est"] = heading
    e = wrap_angle(heading - st["heading_est"])
    fused = wrap_angle(st["heading_est"] + 2.0 * omega * dt * e)
    st["heading_est"] = wrap_angle(fused + dt * (yaw_rate - bias))
    st["gyro_bias"] = bias - dt * omega * omega * e
    return bias, fused


@kernel
def fused_reading(st: np.void, prm: np.void, heading: float, yaw_rate: float,
                  dt: float) -> tuple[float, float]:
    """The autopilot's heading [rad] and yaw rate [rad/s] of this step with
    ``fused_heading`` (the module docstring): the observer's corrected heading and the gyro
    ``yaw_rate`` less the bias estimate, from the compass ``heading`` [rad], one step
    ``dt`` [s] of the observer in ``st`` (:data:`STATE`; ``prm``: :data:`PARAMS`)."""
    bias, fused = gyro_bias_update(st, prm["gyro_bias_bandwidth"], heading, yaw_rate, dt)
    return fused, yaw_rate - bias


@kernel
def heading_lock_step_row(states: np.ndarray, prms: np.ndarray, setpoint: float,
                          heading: float, yaw_rate: float, dt: float) -> float:
    """:func:`heading_lock_step` on the first record of ``states`` and of ``prms`` (arrays
    of one): the call from Python (numba takes an array of records in well under a
    microsecond, a record alone in tens of them)."""
    return heading_lock_step(states[0], prms[0], setpoint, heading, yaw_rate, dt)


@kernel
def fused_reading_row(states: np.ndarray, prms: np.ndarray, heading: float, yaw_rate: float,
                      dt: float) -> tuple[float, float]:
    """:func:`fused_reading` on the first record of ``states`` and of ``prms`` (arrays of
    one): the call from Python."""
    return fused_reading(states[0], prms[0], heading, yaw_rate, dt)


def load_first_kernel() -> None:
    """Load one kernel (a heading-lock tick's) from the cache, compiling it if absent:
    numba's CPU target and its registries come with the first kernel a process calls
    (about 0.3-0.45 s of a node's start), so a process that will make a node later (the
    graph's spawner, a standby node) pays for them before it is needed and its node's own
    kernels then load in tens of milliseconds."""
    core = HeadingLock(HeadingLockParams())
    core.fuse(0.0, 0.2, 0.01)
    core.update(0.1, 0.0, 0.2, 0.01)
