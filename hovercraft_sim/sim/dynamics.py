"""Dynamics of the simulated fully actuated hovercraft (paper section 2.2, Eq. 1).

In the body frame (REP 103: x forward, y left, yaw counter-clockwise), with V_f the forward
speed, V_s the side speed (+ left) and r = psi_dot:

    m dV_f/dt - c m V_s r + zeta_f V_f = 2 K_T U_batt u_f        (1a)
    m dV_s/dt + c m V_f r + zeta_s V_s =   K_T U_batt u_s        (1b)
    J dr/dt   + mu r                   = 2 K_T U_batt r_arm u_psi (1c)

The paper prints the Coriolis factor as c = 2 (a rigid body has 1); the model's c is the
``coriolis_factor`` parameter of :class:`HovercraftParams`, whose default
(:data:`CORIOLIS_FACTOR`, config/hovercraft.yaml) is calibrated, docs/model.md.  The paper
prints m = 0.857 kg, J = 0.0125 kg m^2, r_arm = 0.095 m, K_T = 0.094 N/V, U_batt = 8.2 V.

Yaw friction mu follows the lift fan signal through Table II: mu = J / tau_psi, tau_psi
interpolated linearly between the table's rows (lift fan 36 % ... 42 %), so the yaw step
response has exactly the table's time constant; the static gain H_psi = 2 K_T U_batt r / mu
then follows (docs/model.md compares it with the table's measured column).

Surge/sway friction zeta = zeta_f = zeta_s is not given by the paper (it cites Roubieu et
al. 2014).  The pole-cancelling reading zeta = m / tau_2 = 0.857 / 7 = 0.1224 kg/s (the
surge time constant equal to the zero tau_2 = 7 s of C_Vf) makes a craft that glides with
its controls clamped, and none of the paper's start sets got through in our sweep.  The
model's zeta at the nominal lift fan signal is the ``zeta`` parameter, rising as the lift
fan slows by the power law of ``zeta_lift_exponent``; both defaults (:data:`ZETA_DEFAULT`,
:data:`ZETA_LIFT_EXPONENT`) were found by ``hovercraft calibrate --pareto`` (docs/model.md,
"The forward loop's trade-off, searched").  The steep rise lets the craft lose most of its
speed within a saccade, as section 5.3 describes; docs/model.md shows how results depend
on it.

Integrator: fixed step dt (the ``dt`` parameter; the paper's Simulink model runs at 2 kHz),
an exponential integrator: yaw rate and heading are integrated exactly over the step
(Eq. 1c is linear with held input); the body velocity v = V_f + i V_s obeys
dv/dt = -(zeta/m + i c r) v + F/m, integrated exactly with r frozen at its step mean;
position uses the mid-step velocity and heading (midpoint rule).  Exact for the stiff linear
parts whatever the step, second order in the coupling; test/test_dynamics.py holds it to a
tight-tolerance Runge-Kutta reference (DOP853) over hard manoeuvres.
Inputs are held constant over each control period (zero-order hold) and saturate as the
thrusters do (see :func:`saturate`).  Within a control period the mid-step heading's
cosine and sine are turned from step to step by a rotation (one call of the C library a
period instead of one a step), and the step angles' ones come from their series
(:func:`small_cos_sin`; test/test_golden.py, test/test_dynamics.py).

The kernels read named records (style: fields declared once, offsets computed):
:data:`STATE` (a craft's state, the fields of :class:`State`), :data:`DYN` (the parameters,
built from :class:`HovercraftParams` by :func:`dynamics_record`), :data:`LIFT` (what a step
takes from the lift fan signal) and :data:`STEP` (the integrator's scratch rows).  The
composition of a control period's integration is one kernel, :func:`advance` (thruster
limits, the lift fan's terms, :func:`integrate_held`): :class:`Hovercraft` (the simulator
node, the stepped flights) and the flight loop (:mod:`hovercraft_sim.sim.fleet.loop`) both
call it, so there is one implementation of Eq. 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.thrusters import Command, ThrusterParams
from hovercraft_sim.world.base import HULL_LENGTH, HULL_WIDTH

#: Table II: lift fan control signal [-] -> yaw time constant tau_psi [s], static gain H [rad/s]
TABLE_II_LIFT = (0.36, 0.37, 0.38, 0.39, 0.40, 0.41, 0.42)
TABLE_II_TAU = (0.07172, 0.09437, 0.1087, 0.1424, 0.1852, 0.1859, 0.1882)
TABLE_II_GAIN = (0.906, 1.193, 1.351, 1.530, 1.898, 2.059, 2.205)

MASS = 0.857
#: zeta = m / tau_2 = 0.1224 kg/s would cancel the forward PI's zero (tau_2 = 7 s), but no
#: flight of the paper's start sets gets through with it; the default [kg/s] at 42 % lift is
#: a calibrated one (docs/model.md, "The forward loop's trade-off, searched": trial 72 of
#: the local search around the 300-trial Pareto front's trial 208), a surge time constant
#: m / zeta = 1.9 s at 42 %, 0.33 s at the 36 % of a saccade (ZETA_LIFT_EXPONENT), so that
#: with the controls clamped during a saccade the craft loses most of its speed within the
#: minimum ISI, as section 5.3 describes.  Not a sentence of the paper: tuned.
ZETA_DEFAULT = 0.4518
#: zeta_f = zeta_s grows as the lift fan slows and the skirt settles: zeta = zeta_42 (mu /
#: mu_42)^p.  Section 2.2 says only that the friction coefficients depend on the lift fan
#: signal; the power law on Table II's mu is our assumption (docs/model.md), its exponent
#: tuned with ZETA_DEFAULT.
ZETA_LIFT_EXPONENT = 1.8150
#: Eqs. 1a-1b print the Coriolis terms as 2 m V_s psi_dot and 2 m V_f psi_dot, a rigid body
#: has 1; the default is the calibration's value between the two (docs/model.md, "The
#: forward loop's trade-off, searched"): tuned, not read.  2: the letter (paper_literal.yaml).
CORIOLIS_FACTOR = 1.6038


@dataclass(frozen=True)
class HovercraftParams:
    """Physical parameters; defaults from section 2.2 but the calibrated ``zeta``,
    ``zeta_lift_exponent`` and ``coriolis_factor`` (see the module docstring)."""

    mass: float = param(MASS, "mass m", "kg", 1e-3, 1e3)
    inertia: float = param(0.0125, "moment of inertia J about the yaw axis", "kg m^2", 1e-6, 1e3)
    zeta: float = param(ZETA_DEFAULT, "surge and sway viscous friction zeta_f = zeta_s at the "
                        "nominal lift fan signal, 42 % (not in the paper: calibrated, see "
                        "docs/model.md)", "kg/s", 1e-4, 100.0)
    zeta_lift_exponent: float = param(
        ZETA_LIFT_EXPONENT, "zeta follows the lift fan as (mu / mu_42)^p, mu = J / tau_psi of "
        "Table II (2.2: friction coefficients 'whose values depend on the lift fan control "
        "signal'; the law is an assumption); 0: zeta constant", "", 0.0, 10.0)
    coriolis_factor: float = param(
        CORIOLIS_FACTOR, "factor of the Coriolis terms of Eqs. 1a-1b (printed: 2; a rigid "
        "body: 1; calibrated between them, docs/model.md)", "", 0.0, 2.0)
    dt: float = param(0.0005, "integration step (2 kHz)", "s", 1e-6, 0.01)
    length: float = param(HULL_LENGTH, "hull length (collision box)", "m", 0.01, 10.0)
    width: float = param(HULL_WIDTH, "hull width (collision box)", "m", 0.01, 10.0)
    thrusters: ThrusterParams = field(default_factory=ThrusterParams)

    def __post_init__(self) -> None:
        validate(self)


@dataclass
class State:
    """Pose in the world frame and velocities in the body frame."""

    x: float = 0.0      #: [m] east
    y: float = 0.0      #: [m] north
    psi: float = 0.0    #: heading [rad], counter-clockwise from east
    v_f: float = 0.0    #: forward speed [m/s]
    v_s: float = 0.0    #: side speed [m/s], + left
    r: float = 0.0      #: yaw rate [rad/s]

    def copy(self) -> State:
        """An independent copy."""
        return State(self.x, self.y, self.psi, self.v_f, self.v_s, self.r)


#: a craft's state as the kernels keep it: the fields of :class:`State` [m, m, rad, m/s,
#: m/s, rad/s], by name
STATE = np.dtype([(f.name, np.float64) for f in fields(State)])
#: the fields of :class:`~hovercraft_autopilot.thrusters.ThrusterParams` the integrator
#: reads: the gains [N, N, N m per unit signal] and the nominal lift fan signal [-]
DYN_THRUSTERS = ("surge_gain", "sway_gain", "yaw_gain", "lift_fan_nominal")
#: the dynamics parameters as the kernels read them: every field of
#: :class:`HovercraftParams` but its thrusters, then :data:`DYN_THRUSTERS` (SI units)
DYN = np.dtype([(f.name, np.float64) for f in fields(HovercraftParams)
                if f.name != "thrusters"] + [(name, np.float64) for name in DYN_THRUSTERS])
#: what a step of :func:`integrate_held` takes from the lift fan signal (:func:`lift_terms`),
#: kept while the signal stays the same: the signal [-] (NaN: none yet), the yaw friction
#: mu = J / tau_psi [N m s], the yaw rate's decay over a step ``a_r`` [-] and its integral
#: over the step ``b_r`` [s], the surge and sway friction over the mass ``a`` = zeta / m
#: [1/s] and its decay over a step ``e_a`` [-]
LIFT = np.dtype([("lift_fan", np.float64), ("mu", np.float64), ("a_r", np.float64),
                 ("b_r", np.float64), ("a", np.float64), ("e_a", np.float64)])
#: one row of the integrator's scratch (:func:`integrate_held`'s passes): the body
#: velocity's asymptote v_inf (re, im) [m/s], exp(-k dt) (re, im) [-], the mid-step
#: heading's cosine and sine [-], the step's heading change [rad] and Im k [1/s]
STEP = np.dtype([(name, np.float64) for name in ("vi_re", "vi_im", "e_re", "e_im", "c_phi",
                                                   "s_phi", "dpsi", "k_im")])


def dynamics_record(p: HovercraftParams) -> np.void:
    """The :data:`DYN` record of ``p``: each field by its name, from ``p`` or its
    thrusters."""
    rec = np.zeros(1, DYN)[0]
    for name in DYN.names:
        rec[name] = getattr(p.thrusters if name in DYN_THRUSTERS else p, name)
    return rec


def state_record(s: State) -> np.void:
    """The :data:`STATE` record of ``s`` (a copy)."""
    rec = np.zeros(1, STATE)[0]
    for name in STATE.names:
        rec[name] = getattr(s, name)
    return rec


def lift_record() -> np.void:
    """A :data:`LIFT` record holding no lift fan signal yet (NaN)."""
    rec = np.zeros(1, LIFT)[0]
    rec["lift_fan"] = math.nan
    return rec


def step_scratch() -> np.ndarray:
    """The integrator's scratch: :data:`STEP_BLOCK` rows of :data:`STEP` (the block a
    call holds at a time; its size changes no float)."""
    return np.zeros(STEP_BLOCK, STEP)


@kernel
def yaw_time_constant(lift_fan: float) -> float:
    """Table II: tau_psi [s] at lift fan signal ``lift_fan`` [-] (clamped to 36-42 %)."""
    lifts = TABLE_II_LIFT
    taus = TABLE_II_TAU
    u = min(lifts[-1], max(lifts[0], lift_fan))
    for i in range(len(lifts) - 1):
        if u <= lifts[i + 1]:
            w = (u - lifts[i]) / (lifts[i + 1] - lifts[i])
            return taus[i] + w * (taus[i + 1] - taus[i])
    return taus[-1]


@kernel
def friction(zeta: float, exponent: float, lift_fan: float) -> float:
    """zeta_f = zeta_s [kg/s] at lift fan signal ``lift_fan`` [-]: ``zeta`` at 42 %, times
    (tau_psi(42 %) / tau_psi(lift_fan))^p with p = ``exponent``."""
    if exponent == 0.0:
        return zeta
    ratio = TABLE_II_TAU[-1] / yaw_time_constant(lift_fan)
    return zeta * ratio ** exponent


def friction_at(params: HovercraftParams, lift_fan: float) -> float:
    """zeta_f = zeta_s [kg/s] at lift fan signal ``lift_fan`` [-]: ``params.zeta`` at 42 %,
    times (tau_psi(42 %) / tau_psi(lift_fan))^p with p = ``zeta_lift_exponent``."""
    return friction(params.zeta, params.zeta_lift_exponent, lift_fan)


@kernel
def clip_signal(u: float) -> float:
    """One thruster's control signal within [-1, 1] [-]."""
    return min(1.0, max(-1.0, u))


@kernel
def saturate(u_f: float, u_s: float, u_psi: float) -> tuple[float, float, float]:
    """Thruster limits: each control signal of Eq. 1 within [-1, 1] (full reverse to full
    forward), independently, as Eq. 1 treats them.  A real pair of rear thrusters shares
    its range between surge (common mode) and yaw (differential), |u_f| + |u_psi| <= 1;
    the paper's model does not, and neither does this one (docs/model.md)."""
    return clip_signal(u_f), clip_signal(u_s), clip_signal(u_psi)


#: most integration steps :func:`integrate_held` holds in its scratch array at a time
STEP_BLOCK = 64
#: [rad] largest angle whose cosine and sine :func:`small_cos_sin` takes from its series
SMALL_ANGLE = 0.01


@kernel(borrowed=True, inline=True)
def small_cos_sin(angle: float) -> tuple[float, float]:
    """cos and sin of ``angle`` [rad]: within +-SMALL_ANGLE from their Taylor series (to
    the t^6 and t^7 terms: the next terms are under 1e-20 of the result, far below its last
    bit), beyond it the C library's.  An integrator step turns the heading and the body
    velocity by angles of a few milliradians (r dt, 2 kHz), where the series costs a fifth
    of the library's sine and cosine and gives the library's floats (to the last bit on
    the 90,000 angles of test/test_dynamics.py)."""
    if not abs(angle) <= SMALL_ANGLE:
        return math.cos(angle), math.sin(angle)
    t2 = angle * angle
    c = 1.0 - t2 * (0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0)))
    s = angle - angle * t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 * (1.0 / 5040.0)))
    return c, s


@kernel(borrowed=True)
def lift_terms(lift_fan: float, dyn: np.void, terms: np.void) -> None:
    """``terms`` (:data:`LIFT`) of the lift fan signal ``lift_fan`` [-] with the parameters
    ``dyn`` (:data:`DYN`): what a step of :func:`integrate_held` takes from it."""
    dt = dyn["dt"]
    tau = yaw_time_constant(lift_fan)
    a_r = math.exp(-dt / tau)
    a = friction(dyn["zeta"], dyn["zeta_lift_exponent"], lift_fan) / dyn["mass"]
    terms["lift_fan"] = lift_fan
    terms["mu"] = dyn["inertia"] / tau
    terms["a_r"] = a_r
    terms["b_r"] = tau * (1.0 - a_r)          # integral of exp(-s/tau) over the step
    terms["a"] = a
    terms["e_a"] = math.exp(-a * dt)


@kernel(borrowed=True, inline=True)
def integrate_held(state: np.void, signals: tuple[float, float, float], terms: np.void,
                   dyn: np.void, n_steps: int, steps: np.ndarray) -> None:
    """``n_steps`` steps of ``dyn["dt"]`` [s] of ``state`` (:data:`STATE`, advanced in
    place; psi wrapped into [-pi, pi)) from the saturated control signals (u_f, u_s, u_psi)
    [-] and the lift fan's ``terms`` (:data:`LIFT`), ``steps`` (K >= 1 rows of
    :data:`STEP`) its scratch.

    The body velocity v = V_f + i V_s is complex in the scheme; it is written here in real
    and imaginary parts exactly as CPython computes complex arithmetic (products
    (a + ib)(c + id) = (ac - bd) + i(ad + bc), the quotient b / k by Smith's method as
    ``complex.__truediv__``, exp(x + iy) = e^x (cos y + i sin y) as ``cmath.exp``), so that
    compiled or not it gives the floats of the model's complex form.

    K steps at a time, in three passes: the yaw rate and what it alone decides (the step's
    heading change and the body velocity's asymptote v_inf, three divisions in a chain
    that the steps overlap), then the heading with the cosines and sines of exp(-k dt)
    and of the mid-step heading, then the body velocity and the position.  The angle of
    exp(-k dt) is a few milliradians (:func:`small_cos_sin`); the mid-step heading's
    cosine and sine are the C library's at the first step and, at each later one, the
    previous ones turned by the mean of the two steps' heading changes (an exact rotation
    in exact arithmetic: phi_n - phi_(n-1) = (dpsi_(n-1) + dpsi_n) / 2), so that a call
    makes one sine-cosine pair of the library instead of two a step.  Each pass
    needs only what the ones before it gave, so these are the operations of one loop
    doing the whole step, on the same floats, in an order in which the divisions do not
    wait on the C library's sines and cosines."""
    x = state["x"]
    y = state["y"]
    psi = state["psi"]
    v_f = state["v_f"]
    v_s = state["v_s"]
    r = state["r"]
    u_f, u_s, u_psi = signals
    a_r = terms["a_r"]
    b_r = terms["b_r"]
    a = terms["a"]
    e_a = terms["e_a"]
    mass = dyn["mass"]
    dt = dyn["dt"]
    r_inf = dyn["yaw_gain"] * u_psi / terms["mu"]
    c = dyn["coriolis_factor"]
    # dv/dt = -(a + i c r) v + b, b = (surge_gain u_f + i sway_gain u_s) / m
    b_re = dyn["surge_gain"] * u_f / mass
    b_im = dyn["sway_gain"] * u_s / mass
    half = 0.5 * dt
    block = steps.shape[0]
    prev_dpsi = 0.0                          # the last step's heading change [rad]
    c_phi = 1.0                              # the cosine and sine of its mid-step heading
    s_phi = 0.0
    for first in range(0, n_steps, block):
        m = min(block, n_steps - first)
        for n in range(m):                   # the yaw rate, and what it alone decides
            r_new = r_inf + (r - r_inf) * a_r
            dpsi = r_inf * dt + (r - r_inf) * b_r
            k_im = c * dpsi / dt             # k = a + i c r, yaw rate frozen at its step mean
            if abs(k_im) <= a:               # v_inf = b / k (Smith's method)
                ratio = k_im / a
                den = a + k_im * ratio
                vi_re = (b_re + b_im * ratio) / den
                vi_im = (b_im - b_re * ratio) / den
            else:
                ratio = a / k_im
                den = a * ratio + k_im
                vi_re = (b_re * ratio + b_im) / den
                vi_im = (b_im * ratio - b_re) / den
            row = steps[n]
            row["vi_re"] = vi_re
            row["vi_im"] = vi_im
            row["dpsi"] = dpsi
            row["k_im"] = k_im
            r = r_new
        for n in range(m):                   # the heading, and the sines and cosines
            row = steps[n]
            dpsi = row["dpsi"]
            theta = -row["k_im"] * dt        # exp(-k dt) = e^(-a dt) (cos theta + i sin theta)
            c_theta, s_theta = small_cos_sin(theta)
            row["e_re"] = e_a * c_theta
            row["e_im"] = e_a * s_theta
            if first + n == 0:               # the mid-step heading: its cosine and sine
                phi = psi + 0.5 * dpsi
                c_phi = math.cos(phi)
                s_phi = math.sin(phi)
            else:                            # turned on by the step's mean heading change
                c_d, s_d = small_cos_sin(0.5 * (prev_dpsi + dpsi))
                c_phi, s_phi = c_phi * c_d - s_phi * s_d, s_phi * c_d + c_phi * s_d
            row["c_phi"] = c_phi
            row["s_phi"] = s_phi
            prev_dpsi = dpsi
            psi += dpsi
        for n in range(m):
            row = steps[n]
            vi_re = row["vi_re"]
            vi_im = row["vi_im"]
            e_re = row["e_re"]
            e_im = row["e_im"]
            p_re = v_f - vi_re               # v_new = v_inf + (v - v_inf) exp(-k dt)
            p_im = v_s - vi_im
            nv_f = vi_re + (p_re * e_re - p_im * e_im)
            nv_s = vi_im + (p_re * e_im + p_im * e_re)
            # world displacement: mid-step body velocity rotated by the mid-step heading
            cs = row["c_phi"]
            sn = row["s_phi"]
            h_re = half * (v_f + nv_f)
            h_im = half * (v_s + nv_s)
            x += h_re * cs - h_im * sn
            y += h_re * sn + h_im * cs
            v_f = nv_f
            v_s = nv_s
    state["x"] = x
    state["y"] = y
    state["psi"] = wrap_angle(psi)
    state["v_f"] = v_f
    state["v_s"] = v_s
    state["r"] = r


@kernel(borrowed=True, inline=True)
def advance(state: np.void, wrench: tuple[float, float, float], lift_fan: float,
            dyn: np.void, n_steps: int, terms: np.void,
            steps: np.ndarray) -> tuple[float, float, float]:
    """Eq. 1 over ``n_steps`` steps of ``dyn["dt"]`` [s] with the wrench (fx, fy, tz)
    [N, N, N m] and the lift fan signal [-] held: the one composition of the model's
    integration (the module docstring gives the scheme).  The control signals of the
    wrench within the thrusters' limits (:func:`saturate`), the lift fan's ``terms``
    (:data:`LIFT`, computed again only when the signal differs from the one they hold:
    the lift fan changes only at saccades), then :func:`integrate_held` of ``state``
    (:data:`STATE`, in place) with ``steps`` its scratch (:func:`step_scratch`).  Returns
    the saturated control signals (u_f, u_s, u_psi) [-]."""
    fx, fy, tz = wrench
    signals = saturate(fx / dyn["surge_gain"], fy / dyn["sway_gain"], tz / dyn["yaw_gain"])
    if lift_fan != terms["lift_fan"]:
        lift_terms(lift_fan, dyn, terms)
    integrate_held(state, signals, terms, dyn, n_steps, steps)
    return signals


class Hovercraft:
    """The rigid body and its thrusters.  :meth:`advance` integrates with held inputs."""

    def __init__(self, params: HovercraftParams | None = None, state: State | None = None) -> None:
        self.params = params or HovercraftParams()
        self.state = state or State()
        p = self.params
        self.u = (0.0, 0.0, 0.0)     #: last applied (saturated) control signals
        self.lift_fan = p.thrusters.lift_fan_nominal
        self._dyn = dynamics_record(p)
        self._terms = lift_record()
        self._steps = step_scratch()
        self._record = np.zeros(1, STATE)[0]

    def signals(self, cmd: Command) -> tuple[float, float, float]:
        """Control signals (u_f, u_s, u_psi) for a wrench command, after saturation."""
        t = self.params.thrusters
        return saturate(cmd.fx / t.surge_gain, cmd.fy / t.sway_gain, cmd.tz / t.yaw_gain)

    def advance(self, cmd: Command, lift_fan: float, n_steps: int) -> State:
        """Integrate ``n_steps`` steps of ``dt`` with the command held (:func:`advance`);
        return the state."""
        s = self.state
        rec = self._record
        for name in STATE.names:
            rec[name] = getattr(s, name)
        self.u = advance(rec, wrench=(float(cmd.fx), float(cmd.fy), float(cmd.tz)),
                         lift_fan=float(lift_fan), dyn=self._dyn, n_steps=n_steps,
                         terms=self._terms, steps=self._steps)
        for name in STATE.names:
            setattr(s, name, float(rec[name]))
        self.lift_fan = lift_fan
        return s

    def advance_by(self, step, cmd: Command, lift_fan: float, n_steps: int, *extra) -> State:
        """:meth:`advance` by another kernel of :func:`advance`'s arguments followed by
        ``extra`` (the disturbed craft's
        :func:`~hovercraft_sim.sim.disturbed.advance_disturbed`); return the state."""
        s = self.state
        rec = self._record
        for name in STATE.names:
            rec[name] = getattr(s, name)
        self.u = step(rec, (float(cmd.fx), float(cmd.fy), float(cmd.tz)), float(lift_fan),
                      self._dyn, n_steps, self._terms, self._steps, *extra)
        for name in STATE.names:
            setattr(s, name, float(rec[name]))
        self.lift_fan = lift_fan
        return s
