"""The autopilot of Fig. 2b for N crafts at once: :mod:`hovercraft_autopilot` on arrays.

One class per scalar core, with per-craft state in arrays of shape (N,):

* :class:`FleetPI` -- :mod:`hovercraft_autopilot.filters`, :class:`FleetHeadingLock` --
  :mod:`hovercraft_autopilot.heading_lock`, :class:`FleetIntersaccadic` --
  :mod:`hovercraft_autopilot.intersaccadic`, :class:`FleetSaccades` --
  :mod:`hovercraft_autopilot.saccade` (its saccades; the end of a saccade from the compass
  is still its own NumPy code): state only, updated by the scalar cores' own compiled
  kernels (no copy of their arithmetic);

the last still mirrors its scalar core operation for operation:

* :class:`FleetAutopilot` -- :class:`hovercraft_autopilot.autopilot.Autopilot`, with the
  paper arbiter's rules (:func:`hovercraft_autopilot.arbiter.paper_arbiter`) read from the
  arbiter it builds.

Every craft of a fleet shares the tick grid, so the stamps, the optic-flow schedule and the
visibility rules of :mod:`hovercraft_autopilot.timing` are scalars here.  A change of the
model in a scalar core is made in its mirror too; test/test_fleet.py flies both.
"""

from __future__ import annotations

import math

import numpy as np

from hovercraft_autopilot.arbiter import paper_arbiter, saccade_lock_priority
from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.heading_lock import HeadingLockParams, heading_lock_step_all
from hovercraft_autopilot.intersaccadic import (
    INHIBIT_MODES,
    IntersaccadicParams,
    intersaccadic_step_all,
)
from hovercraft_autopilot.intersaccadic import kernel_params as intersaccadic_constants
from hovercraft_autopilot.saccade import SaccadeEvent, SaccadeParams, saccade_on_flow_all, trigger
from hovercraft_autopilot.saccade import kernel_params as saccade_constants
from hovercraft_autopilot.thrusters import ThrusterParams
from hovercraft_autopilot.timing import (
    eye_period,
    fresh_flow,
    inhibited,
    regulator_step,
    saccade_lock,
)


def clip(lo, hi, u: np.ndarray) -> np.ndarray:
    """``min(hi, max(lo, u))`` of each element, as the scalar cores write it."""
    return np.minimum(hi, np.maximum(lo, u))


class _State:
    """Per-craft arrays that follow the fleet when crafts drop out (:meth:`take`)."""

    _arrays: tuple[str, ...] = ()

    def take(self, keep: np.ndarray) -> None:
        """Keep only the crafts selected by ``keep``."""
        for name in self._arrays:
            setattr(self, name, getattr(self, name)[keep])


# -- filters ---------------------------------------------------------------------------------


class FleetPI(_State):
    """The state of a :class:`hovercraft_autopilot.filters.PIController` for each craft (the
    kernels of the cores that own one update it)."""

    _arrays = ("integral", "prev_error")

    def __init__(self, n: int, gain: float, tau: float, lo: float, hi: float) -> None:
        self.gain = gain
        self.tau = tau
        self.hi = hi
        self.lo = lo
        self.integral = np.zeros(n)
        self.prev_error = np.zeros(n)


# -- heading lock ----------------------------------------------------------------------------


class FleetHeadingLock(_State):
    """The state of a :class:`hovercraft_autopilot.heading_lock.HeadingLock` for each
    craft, updated by its kernel (``heading_lock_step_all``)."""

    def __init__(self, n: int, p: HeadingLockParams) -> None:
        self.params = p
        self.rate_pi = FleetPI(n, p.k1, p.tau1, -p.u_psi_max, p.u_psi_max)

    def take(self, keep: np.ndarray) -> None:
        self.rate_pi.take(keep)

    def update(self, setpoint: np.ndarray, heading: np.ndarray, yaw_rate: np.ndarray,
               dt: float) -> np.ndarray:
        """u_psi [-] of each craft (see :meth:`HeadingLock.update`)."""
        p = self.params
        n = len(self.rate_pi.integral)
        f64 = [np.ascontiguousarray(np.broadcast_to(v, (n,)), dtype=float)
               for v in (setpoint, heading, yaw_rate)]
        return heading_lock_step_all(self.rate_pi.integral, self.rate_pi.prev_error, *f64, dt,
                                     p.k_psi, p.k_c, p.k_g, p.max_yaw_rate, p.k1, p.tau1,
                                     p.u_psi_max)


# -- intersaccadic ---------------------------------------------------------------------------


class FleetIntersaccadic(_State):
    """The state of a :class:`hovercraft_autopilot.intersaccadic.DualOFRegulator` for each
    craft (its forward PI and side lead), updated by the same kernel
    (``intersaccadic_step_all``).  The time of the last update is shared: every craft gets
    its optic flow at the same ticks."""

    _arrays = ("fwd_integral", "fwd_prev", "side_x", "side_y", "side_started")

    def __init__(self, n: int, p: IntersaccadicParams, of_period: float = eye_period()) -> None:
        self.params = p
        self.of_period = of_period
        self.fwd_integral = np.zeros(n)
        self.fwd_prev = np.zeros(n)
        self.side_x = np.zeros(n)
        self.side_y = np.zeros(n)
        self.side_started = np.zeros(n, dtype=bool)
        self._mode = INHIBIT_MODES.index(p.inhibit)
        self._constants = intersaccadic_constants(p)
        self._last_t: float | None = None

    def update(self, t: float, of: np.ndarray, inhibited: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """(u_f, u_s) [-] of each craft for its 8 OF magnitudes ``of`` (N, 8) [rad/s] at
        ``t`` [s] and its saccadic lock ``inhibited`` (see :meth:`DualOFRegulator.update`)."""
        p = self.params
        dt = regulator_step(self._last_t, t, self.of_period, p.max_dt)
        self._last_t = t
        return intersaccadic_step_all(
            self.fwd_integral, self.fwd_prev, self.side_x, self.side_y, self.side_started,
            np.ascontiguousarray(of, dtype=float), dt, np.asarray(inhibited, dtype=bool),
            self._mode, *self._constants)


# -- saccade generator -----------------------------------------------------------------------


def trigger_signal(omega_left: np.ndarray, omega_right: np.ndarray,
                   quantity: str, one_facet: bool = False) -> np.ndarray:
    """:func:`hovercraft_autopilot.saccade.trigger_signal` of each craft [rad/s]."""
    return np.array([trigger(float(a), float(b), quantity == "inverse_ttc", bool(one_facet))
                     for a, b in zip(np.ravel(omega_left), np.ravel(omega_right), strict=True)]
                    ).reshape(np.shape(omega_left))


class FleetSaccades(_State):
    """:class:`hovercraft_autopilot.saccade.SaccadeGenerator` of each craft: its state as
    arrays, updated by the scalar core's kernel.  ``events[i]``: the saccades of craft
    ``ids[i]``."""

    _arrays = ("setpoint", "last_trigger", "in_saccade", "ids", "pending_t", "pending_setpoint",
               "turned")

    def __init__(self, setpoints: np.ndarray, p: SaccadeParams, t0: float) -> None:
        n = len(setpoints)
        self.params = p
        self.setpoint = np.asarray(setpoints, dtype=float).copy()
        self.last_trigger = np.full(n, t0 if p.startup_as_saccade else math.nan)
        self.in_saccade = np.zeros(n, dtype=bool)
        self.ids = np.arange(n)
        self.events: list[list[SaccadeEvent]] = [[] for _ in range(n)]
        # beyond the paper (brake_time): due time [s] (nan: none) and set-point [rad] of a
        # saccade that brakes before it turns
        self.pending_t = np.full(n, math.nan)
        self.pending_setpoint = np.zeros(n)
        # beyond the paper (loop_limit): the set-point's total turn since the start [rad]
        self.turned = np.zeros(n)

    def on_optic_flow(self, t: float, of: np.ndarray) -> np.ndarray:
        """New OF readings (N, 8) [rad/s] stamped ``t``: fires the saccades (the scalar
        core's kernel, ``saccade_on_flow_all``); returns the indices of the crafts that
        fired."""
        rows = saccade_on_flow_all(self.setpoint, self.last_trigger, self.in_saccade,
                                   self.pending_t, self.pending_setpoint, self.turned,
                                   float(t),
                                   np.ascontiguousarray(of, dtype=float),
                                   *saccade_constants(self.params))
        fired = np.flatnonzero(rows[:, 0])
        for i in fired:
            _, side, i_hat, amplitude, before, after, total = rows[i].tolist()
            self.events[self.ids[i]].append(
                SaccadeEvent(t, int(side), i_hat, amplitude, before, after, total))
        return fired

    def on_heading(self, heading: np.ndarray) -> np.ndarray:
        """Compass headings [rad]: the saccadic lock of each craft."""
        self.in_saccade = saccade_lock(self.setpoint, heading, self.params.saccade_end_error)
        self.in_saccade = self.in_saccade | ~np.isnan(self.pending_t)   # brake_time
        return self.in_saccade


# -- thrusters and the whole autopilot -------------------------------------------------------


def lift_fan_signal(u_f: np.ndarray, p: ThrusterParams) -> np.ndarray:
    """:func:`hovercraft_autopilot.thrusters.lift_fan_signal` of each craft [-]."""
    return np.maximum(p.lift_fan_min, np.minimum(p.lift_fan_nominal, p.lift_fan_nominal + u_f))


def lift_fan_command(u_f: np.ndarray, saccade: np.ndarray, p: ThrusterParams) -> np.ndarray:
    """:func:`hovercraft_autopilot.thrusters.lift_fan_command` of each craft [-]."""
    law = lift_fan_signal(u_f, p)
    if p.lift_fan_saccade > 0.0:
        return np.where(saccade, p.lift_fan_saccade, law)
    return law


class FleetAutopilot:
    """:class:`hovercraft_autopilot.autopilot.Autopilot` of each craft, tick by tick."""

    def __init__(self, setpoints: np.ndarray, params: AutopilotParams | None,
                 control_period: float, t0: float, of_period: float = eye_period()) -> None:
        self.params = params or AutopilotParams()
        p = self.params
        n = len(setpoints)
        self.control_period = control_period
        self.saccades = FleetSaccades(setpoints, p.saccade, t0)
        self.heading_lock = FleetHeadingLock(n, p.heading_lock)
        self.intersaccadic = FleetIntersaccadic(n, p.intersaccadic, of_period)
        arbiter = paper_arbiter(
            control_period, of_period,
            saccade_lock_priority=saccade_lock_priority(p.intersaccadic.inhibit))
        isi = arbiter.inputs["intersaccadic"]
        self._isi_timeout = isi.timeout
        self._isi_masked = isi.priority < arbiter.locks["saccade"].priority
        # newest optic flow (stamp shared by the fleet) and the one the saccades used
        self._of_t: float | None = None
        self._of = np.zeros((n, 8))
        self._of_used = -math.inf
        # newest intersaccadic command, as forces [N]
        self._isi_t: float | None = None
        self._isi_fx = np.zeros(n)
        self._isi_fy = np.zeros(n)
        # set-point and compass of the previous tick
        self._prev_t: float | None = None
        self._prev_setpoint = np.zeros(n)
        self._prev_heading = np.zeros(n)
        self.lock = np.zeros(n, dtype=bool)
        #: after each tick: whether the intersaccadic command was applied (else the arbiter
        #: gave fx = fy = 0), and the intersaccadic outputs (u_f, u_s) [-] of an OF tick
        self.isi_applied = np.zeros(n, dtype=bool)
        self.isi_out: tuple[np.ndarray, np.ndarray] | None = None

    def take(self, keep: np.ndarray) -> None:
        """Keep only the crafts selected by ``keep`` (crafts whose flight ended drop out)."""
        self.saccades.take(keep)
        self.heading_lock.take(keep)
        self.intersaccadic.take(keep)
        for name in ("_of", "_isi_fx", "_isi_fy", "_prev_setpoint", "_prev_heading", "lock"):
            setattr(self, name, getattr(self, name)[keep])

    def tick(self, t: float, yaw_rate: np.ndarray, heading: np.ndarray,
             of: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control period at ``t`` [s] (see :meth:`Autopilot.tick`): the wrench
        (fx, fy, tz) [N, N, N m] and the lift fan signal [-] of each craft."""
        p = self.params
        th = p.thrusters
        # 1. saccade generator
        if fresh_flow(self._of_t, self._of_used, t):
            self._of_used = self._of_t
            self.saccades.on_optic_flow(self._of_t, self._of)
        lock = self.saccades.on_heading(heading)
        self.lock = lock
        setpoint = self.saccades.setpoint
        # 2. heading lock
        u_psi_cmd = self.heading_lock.update(setpoint, heading, yaw_rate, self.control_period)
        tz = u_psi_cmd * th.yaw_gain
        # 3. arbiter: the heading lock is live (stamped t); the intersaccadic command,
        # stamped before t, while it is live and not masked by the saccade lock
        isi_live = self._isi_t is not None and self._isi_t < t and \
            t - self._isi_t <= self._isi_timeout
        if isi_live:
            use = ~lock if self._isi_masked else np.ones(len(lock), dtype=bool)
            fx = np.where(use, self._isi_fx, 0.0)
            fy = np.where(use, self._isi_fy, 0.0)
        else:
            use = np.zeros(len(lock), dtype=bool)
            fx = np.zeros(len(lock))
            fy = np.zeros(len(lock))
        self.isi_applied = use
        self.isi_out = None
        u_f = fx / th.surge_gain
        lift = lift_fan_command(u_f, lock, th)   # the saccade lock never expires (timeout 0)
        # 4. intersaccadic, on a new OF set
        if of is not None:
            self._of_t = t
            self._of = of
            known = self._prev_t is not None
            clamp = np.broadcast_to(inhibited(self._prev_setpoint if known else None,
                                              self._prev_heading, p.saccade.saccade_end_error),
                                    len(lock))
            isi_u_f, isi_u_s = self.intersaccadic.update(t, of, clamp)
            self.isi_out = (isi_u_f, isi_u_s)
            self._isi_t = t
            self._isi_fx = isi_u_f * th.surge_gain
            self._isi_fy = isi_u_s * th.sway_gain
        self._prev_t = t
        self._prev_setpoint = setpoint.copy()
        self._prev_heading = heading
        return fx, fy, tz, lift
