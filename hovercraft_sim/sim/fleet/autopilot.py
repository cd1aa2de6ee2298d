"""The autopilot of Fig. 2b for N crafts at once: :mod:`hovercraft_autopilot` on arrays.

One class per scalar core, with per-craft state in arrays of shape (N,):

* :class:`FleetPI` -- :mod:`hovercraft_autopilot.filters`, :class:`FleetHeadingLock` --
  :mod:`hovercraft_autopilot.heading_lock`, :class:`FleetIntersaccadic` --
  :mod:`hovercraft_autopilot.intersaccadic`, :class:`FleetSaccades` --
  :mod:`hovercraft_autopilot.saccade`: state only, updated by the scalar cores' own
  compiled kernels (no copy of their arithmetic);
* :class:`FleetAutopilot` -- :class:`hovercraft_autopilot.autopilot.Autopilot`: each
  craft's state array, updated by the autopilot's own tick kernel
  (:func:`~hovercraft_autopilot.autopilot.autopilot_tick`: the stamped buffers, the
  visibility rules, the arbiter and the lift fan included).

The fleet engine's compiled flight loop (:mod:`hovercraft_sim.sim.fleet.loop`) calls the
same tick kernel inside the loop; these classes are the array interfaces to the kernels,
one call from Python for many crafts.
"""

from __future__ import annotations

import math

import numpy as np

from hovercraft_autopilot import autopilot as ap
from hovercraft_autopilot.arbiter import paper_arbiter, saccade_lock_priority
from hovercraft_autopilot.autopilot import AutopilotParams, autopilot_tick
from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.heading_lock import HeadingLockParams, heading_lock_step_all
from hovercraft_autopilot.intersaccadic import (
    INHIBIT_MODES,
    IntersaccadicParams,
    intersaccadic_step_all,
)
from hovercraft_autopilot.intersaccadic import kernel_params as intersaccadic_constants
from hovercraft_autopilot.saccade import SaccadeEvent, SaccadeParams, saccade_on_flow_all, trigger
from hovercraft_autopilot.saccade import kernel_params as saccade_constants
from hovercraft_autopilot.timing import eye_period, lock_holds, regulator_step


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
               "turned", "peaks")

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
        # beyond the paper (opening_ratio): the +-90 deg facets' decayed peaks and stamp
        self.peaks = np.zeros((n, 3))

    def on_optic_flow(self, t: float, of: np.ndarray) -> np.ndarray:
        """New OF readings (N, 8) [rad/s] stamped ``t``: fires the saccades (the scalar
        core's kernel, ``saccade_on_flow_all``); returns the indices of the crafts that
        fired."""
        rows = saccade_on_flow_all(self.setpoint, self.last_trigger, self.in_saccade,
                                   self.pending_t, self.pending_setpoint, self.turned,
                                   float(t),
                                   np.ascontiguousarray(of, dtype=float),
                                   *saccade_constants(self.params), self.peaks)
        fired = np.flatnonzero(rows[:, 0])
        for i in fired:
            _, side, i_hat, amplitude, before, after, total = rows[i].tolist()
            self.events[self.ids[i]].append(
                SaccadeEvent(t, int(side), i_hat, amplitude, before, after, total))
        return fired

    def on_heading(self, heading: np.ndarray) -> np.ndarray:
        """Compass headings [rad]: the saccadic lock of each craft (the scalar core's
        kernel, :func:`~hovercraft_autopilot.timing.lock_holds`)."""
        self.in_saccade = locks_hold(self.setpoint, np.ascontiguousarray(
            np.broadcast_to(heading, self.setpoint.shape), dtype=float),
            self.params.saccade_end_error, self.pending_t)
        return self.in_saccade


@kernel
def locks_hold(setpoint: np.ndarray, heading: np.ndarray, threshold: float,
               pending_t: np.ndarray) -> np.ndarray:
    """:func:`~hovercraft_autopilot.timing.lock_holds` of each craft."""
    out = np.empty(setpoint.shape[0], dtype=np.bool_)
    for i in range(setpoint.shape[0]):
        out[i] = lock_holds(setpoint[i], heading[i], threshold, not math.isnan(pending_t[i]))
    return out


# -- the whole autopilot ---------------------------------------------------------------------


@kernel
def autopilot_tick_all(states: np.ndarray, prm: np.ndarray, work: tuple, t: float,
                       yaw_rate: np.ndarray, heading: np.ndarray, of: np.ndarray,
                       has_of: bool, outs: np.ndarray) -> None:
    """:func:`hovercraft_autopilot.autopilot.autopilot_tick` of each craft: ``states``
    (N, N_STATE) updated in place, ``outs`` (N, N_OUT) filled."""
    for i in range(states.shape[0]):
        autopilot_tick(states[i], prm, work, t, yaw_rate[i], heading[i], of[i], has_of,
                       outs[i])


class FleetAutopilot:
    """:class:`hovercraft_autopilot.autopilot.Autopilot` of each craft, tick by tick: the
    same kernel (:func:`~hovercraft_autopilot.autopilot.autopilot_tick`) on each craft's
    row of ``states``."""

    def __init__(self, setpoints: np.ndarray, params: AutopilotParams | None,
                 control_period: float, t0: float, of_period: float = eye_period()) -> None:
        self.params = params or AutopilotParams()
        p = self.params
        n = len(setpoints)
        self.control_period = control_period
        arbiter = paper_arbiter(
            control_period, of_period,
            saccade_lock_priority=saccade_lock_priority(p.intersaccadic.inhibit))
        self._isi_masked = arbiter.inputs["intersaccadic"].priority < \
            arbiter.locks["saccade"].priority
        self.kernel_params = ap.kernel_params(p, control_period, of_period, arbiter)
        self.states = np.stack([ap.initial_state(float(s), p, t0) for s in setpoints]) \
            if n else np.zeros((0, ap.N_STATE))
        self.outs = np.zeros((n, ap.N_OUT))
        self._work = ap.work_arrays()
        self.ids = np.arange(n)
        #: ``events[i]``: the saccades of craft i (its index in the fleet as built)
        self.events: list[list[SaccadeEvent]] = [[] for _ in range(n)]
        self.isi_out: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def setpoint(self) -> np.ndarray:
        """Each craft's heading set-point after the last tick [rad]."""
        return self.outs[:, ap.OUT_SETPOINT]

    @property
    def lock(self) -> np.ndarray:
        """Each craft's saccade lock at the last tick."""
        return self.outs[:, ap.LOCK] != 0.0

    @property
    def isi_applied(self) -> np.ndarray:
        """Whether the intersaccadic command was applied at the last tick (else the arbiter
        gave fx = fy = 0)."""
        return self.outs[:, ap.SRC_FX] == ap.INPUTS.index("intersaccadic")

    def take(self, keep: np.ndarray) -> None:
        """Keep only the crafts selected by ``keep`` (crafts whose flight ended drop out)."""
        self.states = self.states[keep]
        self.outs = self.outs[keep]
        self.ids = self.ids[keep]

    def tick(self, t: float, yaw_rate: np.ndarray, heading: np.ndarray,
             of: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control period at ``t`` [s] (see :meth:`Autopilot.tick`): the wrench
        (fx, fy, tz) [N, N, N m] and the lift fan signal [-] of each craft."""
        n = len(self.ids)
        f64 = [np.ascontiguousarray(np.broadcast_to(v, (n,)), dtype=float)
               for v in (yaw_rate, heading)]
        has_of = of is not None
        flows = np.ascontiguousarray(of, dtype=float) if has_of else np.zeros((n, 8))
        autopilot_tick_all(self.states, self.kernel_params, self._work, float(t), *f64, flows,
                           has_of, self.outs)
        o = self.outs
        for i in np.flatnonzero(o[:, ap.FIRED]):
            self.events[self.ids[i]].append(ap.saccade_event(o[i]))
        self.isi_out = (o[:, ap.ISI_U_F].copy(), o[:, ap.ISI_U_S].copy()) if has_of else None
        return o[:, ap.FX].copy(), o[:, ap.FY].copy(), o[:, ap.TZ].copy(), o[:, ap.LIFT].copy()
