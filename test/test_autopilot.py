"""Autopilot cores against independent oracles: geometry of Eqs. 8-15, control loops."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import signal

from hovercraft_autopilot.arbiter import InputSpec, LockSpec, ThrustArbiter, paper_arbiter
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import FACET_AZIMUTHS
from hovercraft_autopilot.filters import LeadFilter, PIController, wrap_angle
from hovercraft_autopilot.heading_lock import HeadingLock, HeadingLockParams
from hovercraft_autopilot.intersaccadic import DualOFRegulator, IntersaccadicParams, frontolateral
from hovercraft_autopilot.saccade import (
    SaccadeGenerator,
    SaccadeParams,
    incidence_estimate,
    time_to_contact,
    trigger_signal,
)
from hovercraft_autopilot.thrusters import (
    Command,
    ThrusterParams,
    lift_fan_command,
    lift_fan_signal,
)
from hovercraft_autopilot.timing import StampedBuffer
from hovercraft_sim.sim.dynamics import Hovercraft, HovercraftParams, friction_at, yaw_time_constant

DEG = math.pi / 180.0
AZ = np.asarray(FACET_AZIMUTHS)


def wall_flow(v: float, d0: float, incidence: float) -> np.ndarray:
    """LMS magnitudes for pure forward motion towards a straight wall at distance d0 ahead
    whose normal is turned by ``incidence`` to the right (right part nearer), from ray-line
    intersection: D_phi = d0 cos(i) / cos(phi + i)."""
    d = d0 * math.cos(incidence) / np.cos(AZ + incidence)
    d = np.where(d > 0, d, np.inf)
    return np.abs(v * np.sin(AZ) / d)


@pytest.mark.parametrize("incidence_deg", [-60, -30, -10, 0, 10, 30, 45, 60])
def test_eq14_recovers_the_incidence_and_eq9_the_time_to_contact(incidence_deg: float) -> None:
    i = incidence_deg * DEG
    of = wall_flow(0.5, 0.8, i)
    assert incidence_estimate(of[2], of[3]) == pytest.approx(i, abs=1e-12)
    assert incidence_estimate(of[0], of[1], 15 * DEG) == pytest.approx(i, abs=1e-12)
    assert time_to_contact(of[0], of[1]) == pytest.approx(0.8 / 0.5, rel=1e-12)


def test_eq10_threshold_is_a_time_to_contact_of_0_82_s() -> None:
    # omega_15 + omega_-15 = sin(30 deg) / TTC; 35 deg/s on the raw sum <-> TTC = 0.82 s.
    assert math.sin(30 * DEG) / (35 * DEG) == pytest.approx(0.82, abs=0.005)
    of = wall_flow(1.0 / 0.8197, 1.0, 0.0)
    assert math.degrees(of[0] + of[1]) == pytest.approx(35.0, abs=0.1)


@pytest.mark.parametrize(("quantity", "v_over_d0"), [("inverse_ttc", 0.61), ("sum", 1.22)])
def test_trigger_readings_fire_where_section_3_2_1_says(quantity: str, v_over_d0: float) -> None:
    """'inverse_ttc' (Eq. 9's 1/TTC against 35 deg/s) fires at the example's 0.61 m/s towards a
    wall 1 m ahead; 'sum' (Eq. 10's raw sum) at 1.22 1/s (TTC 0.82 s).  Square on, 2 % either
    side of that V / D_0."""
    p = SaccadeParams(trigger_quantity=quantity, startup_as_saccade=False)
    assert trigger_signal(0.1, 0.2, quantity) == pytest.approx(
        0.3 / 0.5 if quantity == "inverse_ttc" else 0.3, rel=1e-12)
    below = SaccadeGenerator(90 * DEG, p).on_optic_flow(0.0, wall_flow(0.98 * v_over_d0, 1.0, 0.0))
    above = SaccadeGenerator(90 * DEG, p).on_optic_flow(0.0, wall_flow(1.02 * v_over_d0, 1.0, 0.0))
    assert below is None and above is not None
    with pytest.raises(ParameterError, match="trigger_quantity: 'ttc'"):
        SaccadeParams(trigger_quantity="ttc")


def test_saccade_turns_parallel_to_the_wall() -> None:
    gen = SaccadeGenerator(90 * DEG, SaccadeParams(), t0=0.0)
    of = wall_flow(0.5, 0.35, 45 * DEG)          # right part nearer: turn left by 45 deg
    assert of[0] + of[1] > 35 * DEG
    assert gen.on_optic_flow(1.0, of) is None    # within the minimum ISI of the start
    ev = gen.on_optic_flow(2.3, of)
    assert ev is not None and ev.side == 1
    assert ev.amplitude == pytest.approx(45 * DEG, abs=1e-12)
    assert gen.setpoint == pytest.approx(135 * DEG, abs=1e-12)
    assert gen.on_optic_flow(2.3 + 2.2, of) is None        # ISI 2.25 s
    mirrored = wall_flow(0.5, 0.35, -30 * DEG)              # left part nearer: turn right
    assert gen.on_optic_flow(2.3 + 2.25, mirrored) is None  # still turning: no new trigger
    assert gen.on_heading(134 * DEG) is False               # the turn is done (within 2 deg)
    ev2 = gen.on_optic_flow(2.3 + 2.26, mirrored)
    assert ev2 is not None and ev2.side == -1
    assert ev2.amplitude == pytest.approx(-60 * DEG, abs=1e-12)


def test_a_trigger_while_turning_needs_trigger_while_turning() -> None:
    """3.2.2's 'ISI >= Tr': by default a saccade is not interrupted by a new trigger while
    the heading error exceeds 2 deg; trigger_while_turning=True restores the ISI alone."""
    of = wall_flow(0.5, 0.35, 45 * DEG)
    for allowed in (False, True):
        gen = SaccadeGenerator(90 * DEG, SaccadeParams(trigger_while_turning=allowed), t0=0.0)
        assert gen.on_optic_flow(2.3, of) is not None
        assert gen.on_heading(100 * DEG) is True            # 35 deg still to turn
        assert (gen.on_optic_flow(4.6, of) is not None) is allowed


def test_no_trigger_below_threshold_and_lock_follows_heading_error() -> None:
    gen = SaccadeGenerator(0.0, SaccadeParams(startup_as_saccade=False))
    assert gen.on_optic_flow(0.0, wall_flow(0.1, 2.0, 0.0)) is None
    assert gen.on_heading(3 * DEG) is True
    assert gen.on_heading(-1.9 * DEG) is False


def test_frontolateral_criterion_eq5() -> None:
    assert frontolateral(0.1, 0.3, 0.5) == pytest.approx(0.6)
    assert frontolateral(0.2, 0.1, 0.5) == pytest.approx(0.8)
    assert frontolateral(0.0, 0.0, 0.5) == pytest.approx(0.5)


def test_dual_regulator_directions() -> None:
    reg = DualOFRegulator()
    slow = np.full(8, 0.2) * np.sin(AZ) ** 2   # both sides 0.2 rad/s: too slow, too far
    out = reg.update(0.0, slow)
    assert out.u_f > 0 and out.u_s > 0        # speed up; approach the (tied) left wall
    reg2 = DualOFRegulator()
    near_right = np.where(AZ > 0, 0.5, 3.0) * np.sin(AZ) ** 2
    out2 = reg2.update(0.0, near_right)
    assert out2.u_f < 0 and out2.u_s > 0      # too much flow: brake, move away from the right
    assert reg2.update(0.1, near_right, inhibited=True).u_f == 0.0     # 'outputs' reading
    braking = DualOFRegulator(IntersaccadicParams(inhibit="forward_setpoint"))
    assert braking.update(0.0, slow, inhibited=True).u_f < 0.0         # set-point 0: brake
    blind = DualOFRegulator().update(0.0, np.zeros(8))
    assert blind.u_s == 0.0


def test_pi_is_exact_for_a_constant_input_and_winds_up_not() -> None:
    pi = PIController(0.14, 7.0)
    u = [pi.update(0.5, 0.1) for _ in range(10)]
    # trapezoid from rest: the first interval integrates from a zero input
    assert u[-1] == pytest.approx(0.14 * 7.0 * 0.5 + 0.14 * 0.5 * 0.95, rel=1e-12)
    sat = PIController(1.0, 1.0, -1.0, 1.0)
    for _ in range(100):
        sat.update(5.0, 0.1)
    assert sat.integral < 1.0                 # integral held while saturated
    assert sat.update(-5.0, 0.1) < 0.0        # recovers at once


def test_lead_filter_dc_and_high_frequency_gain() -> None:
    lead = LeadFilter(0.15, 6.0, 0.2)
    assert lead.update(1.0, 0.01) == pytest.approx(0.15)
    for _ in range(2000):
        y = lead.update(1.0, 0.01)
    assert y == pytest.approx(0.15, rel=1e-9)
    jump = lead.update(2.0, 1e-5) - y
    assert jump == pytest.approx(0.15 * 6.0, rel=1e-3)


def heading_step(step: float, seconds: float = 4.0, lift: float = 0.42,
                 params: HeadingLockParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    craft = Hovercraft()
    lock = HeadingLock(params)
    psi, rate = [], []
    for _ in range(int(seconds * 100)):
        s = craft.state
        u = lock.update(step, s.psi, s.r, 0.01)
        craft.advance(Command(0.0, 0.0, u * ThrusterParams().yaw_gain), lift, 20)
        psi.append(craft.state.psi)
        rate.append(craft.state.r)
    return np.asarray(psi), np.asarray(rate)


def test_heading_lock_small_step_matches_the_sampled_cascade() -> None:
    """Below the rate limit the loop is linear: compare with Table I's cascade built from
    transfer functions (plant discretised by zero-order hold, PI by Tustin, with scipy) and,
    more loosely, with the continuous-time cascade (within two 100 Hz sampling periods)."""
    p = HeadingLockParams()
    dt = 0.01
    tau = yaw_time_constant(0.42)
    h = ThrusterParams().yaw_gain * tau / 0.0125
    ko = p.k_psi * p.k_c / p.k_g
    # plant u -> (r, psi), state [r, psi], exact ZOH discretisation
    a, b, _, _, _ = signal.cont2discrete((np.array([[-1 / tau, 0], [1, 0]]),
                                          np.array([[h / tau], [0]]), np.eye(2),
                                          np.zeros((2, 1))), dt, method="zoh")
    # PI K_1 (1 + tau_1 s) / s by Tustin: u_k = u_{k-1} + b0 e_k + b1 e_{k-1}
    (bz,), az, _ = signal.cont2discrete(([p.k1 * p.tau1, p.k1], [1, 0]), dt, method="bilinear")
    b0, b1 = bz[0] / az[0], bz[1] / az[0]
    x = np.zeros(2)
    u = 0.0
    e_prev = 0.0
    oracle = []
    for _ in range(150):
        e = p.k_g * (ko * (1 * DEG - x[1]) - x[0])
        u = u + b0 * e + b1 * e_prev
        e_prev = e
        x = a @ x + b[:, 0] * u
        oracle.append(x[1])
    psi, _ = heading_step(1 * DEG, 1.5)   # small enough for |u_psi| < 1 and the rate limit
    np.testing.assert_allclose(psi, oracle, atol=1e-6)
    # continuous cascade
    inner_num = np.polymul([p.k1 * p.tau1, p.k1], [p.k_g * h])
    inner_den = np.polymul([1.0, 0.0], [tau, 1.0])
    t_inner = signal.TransferFunction(inner_num, np.polyadd(inner_den, inner_num))
    num = ko * t_inner.num
    den = np.polyadd(np.polymul([1.0, 0.0], t_inner.den), num)
    t, y = signal.step(signal.TransferFunction(num, den), T=np.linspace(0, 1.5, 1501))
    t63_linear = float(np.interp(1 - math.exp(-1), y, t))
    t63 = float(np.interp((1 - math.exp(-1)) * 1 * DEG, psi, np.arange(1, 151) * dt))
    assert abs(t63 - t63_linear) < 0.02      # measured: 0.144 s sampled, 0.150 s continuous


def test_heading_lock_large_step_is_rate_limited_and_settles() -> None:
    """90 deg (a saccade, lift fan at 36 %): never faster than 50 deg/s, so no sooner than
    88 deg / 50 deg/s; no later than the rate-limited first-order outer loop (rate
    K = K_psi K_c / K_g) would take, (90 deg - 50 deg/s / K) / 50 deg/s +
    ln(50 deg/s / K / 2 deg) / K = 3.3 s, plus 0.3 s of inner-loop lag.  Measured: 2.97 s (at
    36 % the thrusters saturate at 48 deg/s, and the rate PI's integral shortens the tail)."""
    p = HeadingLockParams()
    k = p.k_psi * p.k_c / p.k_g
    knee = p.max_yaw_rate / k                             # error where the limit ends [rad]
    expected = (90 * DEG - knee) / p.max_yaw_rate + math.log(knee / (2 * DEG)) / k
    psi, rate = heading_step(90 * DEG, 8.0, lift=0.36)
    assert rate.max() <= 50 * DEG * 1.05
    settle = np.argmax(np.abs(psi - 90 * DEG) < 2 * DEG) * 0.01
    assert 88 * DEG / p.max_yaw_rate < settle < expected + 0.3
    assert abs(psi[-1] - 90 * DEG) < 0.2 * DEG
    assert np.max(psi) < 92 * DEG


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "with the calibrated K_psi = 0.7546 the 15 deg alignment takes 1.39 s (paper 2.2 s) and "
    "the 29 deg step 1.76 s (paper 2.6 s); K_psi = 0.578 took 1.89 s and 2.42 s, but the "
    "reading with it exits 271 of the 275 paper flights instead of 275 (docs/model.md)"))
@pytest.mark.parametrize(("step_deg", "paper_s"), [(15.0, 2.2), (29.0, 2.6)],
                         ids=["alignment", "first_saccade"])
def test_heading_lock_follows_section_4_1s_timeline(step_deg: float, paper_s: float) -> None:
    """Section 4.1: the 15 deg start-up alignment is done within 2.2 s, and the first saccade's
    +29 deg set-point is reached 2.6 s after its trigger (6.6 s -> 9.2 s); with Table I's
    K_psi = 4 both take a fraction of that.  Tolerance: the 0.5 s of `hovercraft reproduce`'s
    timeline claims.  Measured: 1.39 s and 1.76 s (K_psi 0.7546)."""
    def settle(params: HeadingLockParams) -> float:
        psi, _ = heading_step(step_deg * DEG, 6.0, lift=0.36, params=params)
        return float(np.argmax(np.abs(psi - step_deg * DEG) < 2 * DEG) * 0.01)

    assert abs(settle(HeadingLockParams()) - paper_s) < 0.5
    assert settle(HeadingLockParams(k_psi=4.0)) < 0.5 * paper_s


def test_lift_fan_follows_table_ii() -> None:
    p = ThrusterParams()
    assert lift_fan_signal(0.3, p) == pytest.approx(0.42)
    assert lift_fan_signal(-0.03, p) == pytest.approx(0.39)
    assert lift_fan_signal(-0.5, p) == pytest.approx(0.36)


def test_lift_fan_is_held_at_36_percent_during_a_saccade() -> None:
    p = ThrusterParams()
    assert lift_fan_command(0.3, True, p) == 0.36
    assert lift_fan_command(0.3, False, p) == pytest.approx(0.42)
    off = ThrusterParams(lift_fan_saccade=0.0)            # follow u_f as between saccades
    assert lift_fan_command(-0.03, True, off) == pytest.approx(0.39)


def test_friction_follows_the_lift_fan() -> None:
    """zeta = zeta_42 (mu / mu_42)^p with mu = J / tau_psi (Table II): x (188.2 / 71.72)^p at
    36 %, zeta_42 at 42 %, constant for p = 0."""
    p = HovercraftParams(zeta=0.5, zeta_lift_exponent=1.5)
    assert friction_at(p, 0.42) == 0.5
    assert friction_at(p, 0.36) == pytest.approx(0.5 * (188.2 / 71.72) ** 1.5, rel=1e-12)
    lifts = np.linspace(0.36, 0.42, 13)
    values = [friction_at(p, u) for u in lifts]
    assert all(a >= b for a, b in itertools.pairwise(values))
    assert friction_at(HovercraftParams(zeta=0.5, zeta_lift_exponent=0.0), 0.36) == 0.5


def test_arbiter_priorities_locks_timeouts_and_required() -> None:
    arb = ThrustArbiter([InputSpec("yaw", 200, 0.015, ("tz",), required=True),
                         InputSpec("trans", 100, 0.2, ("fx", "fy"), strict=True),
                         InputSpec("override", 150, 0.05, ("fx",))],
                        [LockSpec("stop", 120)])
    assert arb.arbitrate(0.0).command == Command()          # nothing live: zero
    arb.submit("yaw", 0.0, Command(0, 0, 0.1))
    arb.submit("trans", 0.0, Command(1.0, 0.5, 0))
    res = arb.arbitrate(0.0)
    assert res.command == Command(0, 0, 0.1)                # strict: trans of t=0 not yet
    res = arb.arbitrate(0.01)
    assert res.command == Command(1.0, 0.5, 0.1)
    assert res.describe() == "fx,fy:trans tz:yaw"
    arb.submit("override", 0.01, Command(-2.0, 9.0, 9.0))
    assert arb.arbitrate(0.012).command == Command(-2.0, 0.5, 0.1)
    arb.set_lock("stop", 0.012, True)
    assert arb.arbitrate(0.013).command == Command(-2.0, 0.0, 0.1)   # trans masked
    assert arb.arbitrate(0.02).command == Command(0, 0, 0)          # yaw timed out: all zero
    assert "yaw not live" in arb.arbitrate(0.02).describe()
    assert not arb.submit("trans", 0.5, Command(float("nan"), 0, 0))


def test_paper_arbiter_zeroes_within_two_control_periods() -> None:
    arb = paper_arbiter(0.01)
    arb.submit("heading_lock", 1.00, Command(0, 0, 0.2))
    arb.submit("intersaccadic", 0.99, Command(0.5, 0, 0))
    arb.set_lock("saccade", 1.00, False)
    assert arb.arbitrate(1.01).command.fx == 0.5
    assert arb.arbitrate(1.02).command == Command()


@pytest.mark.parametrize("spec", [dict(name="a", priority=300, timeout=0.1),
                                  dict(name="a", priority=1, timeout=0.0),
                                  dict(name="a", priority=1, timeout=0.1, axes=("fz",))],
                         ids=["priority", "timeout", "axes"])
def test_arbiter_refuses_bad_inputs(spec: dict) -> None:
    with pytest.raises(ParameterError, match="arbiter input 'a'"):
        InputSpec(**spec)


def test_stamped_buffer_visibility_rules() -> None:
    buf: StampedBuffer[int] = StampedBuffer(3)
    assert buf.before(1.0) is None
    for t, v in [(0.0, 0), (0.01, 1), (0.02, 2)]:
        buf.push(t, v)
    assert buf.at(0.01) == 1 and buf.at(0.015) is None
    assert buf.before(0.02) == (0.01, 1)
    assert not buf.push(0.005, 9)


def test_wrap_angle() -> None:
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


@pytest.mark.parametrize("cls,field,value", [
    (IntersaccadicParams, "omega_set_fwd", -1.0),
    (SaccadeParams, "min_isi", float("inf")),
    (HeadingLockParams, "max_yaw_rate", "fast"),
], ids=["negative", "infinite", "not-a-number"])
def test_parameters_are_validated_with_names(cls, field: str, value) -> None:
    with pytest.raises(ParameterError, match=f"{cls.__name__}.{field}"):
        cls(**{field: value})


def test_the_first_regulator_step_is_one_eye_period() -> None:
    """The regulators' first step is the eye's period (1/12 s by default, 1/20 s for a
    20 Hz eye), not a constant: the forward PI's integral after one set is
    K * dt * e / 2 (Tustin from rest)."""
    from hovercraft_autopilot.timing import eye_period, regulator_dt

    of = np.zeros(8)
    for rate in (12.0, 20.0):
        reg = DualOFRegulator(of_period=eye_period(rate))
        reg.update(0.0, of)
        p = reg.params
        gain = p.k2 * p.forward_scale
        assert reg.forward.integral == pytest.approx(gain * (1.0 / rate) * 0.5 * p.omega_set_fwd,
                                                     rel=1e-12)
    assert regulator_dt(False, 0.0, 1.0, 0.05, 0.5) == 0.05
    assert regulator_dt(True, 1.0, 1.0, 0.05, 0.5) == 0.05
    assert regulator_dt(True, 1.0, 1.1, 0.05, 0.5) == pytest.approx(0.1)
    assert regulator_dt(True, 1.0, 3.0, 0.05, 0.5) == 0.5
