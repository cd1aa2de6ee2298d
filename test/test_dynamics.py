"""Hovercraft dynamics (Eq. 1, Table II) against independent references."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.thrusters import Command, ThrusterParams
from hovercraft_sim.sim.dynamics import (
    DYN,
    DYN_THRUSTERS,
    SMALL_ANGLE,
    STATE,
    TABLE_II_LIFT,
    TABLE_II_TAU,
    Hovercraft,
    HovercraftParams,
    State,
    advance,
    dynamics_record,
    lift_record,
    saturate,
    small_cos_sin,
    state_record,
    step_scratch,
    yaw_time_constant,
)

TH = ThrusterParams()


def integrate(state, wrench, lift_fan: float, dyn, n_steps: int) -> tuple:
    """dynamics.advance from no lift fan terms yet, with a scratch of its own."""
    return advance(state, wrench, lift_fan, dyn, n_steps, lift_record(), step_scratch())


def reference_rhs(p: HovercraftParams, u_f: float, u_s: float, u_psi: float, lift: float):
    """Eq. 1 written out directly from the paper, for scipy's integrator."""
    tau = yaw_time_constant(lift)
    mu = p.inertia / tau
    k = TH.k_t * TH.u_batt
    zeta = p.zeta * (0.1882 / tau) ** p.zeta_lift_exponent   # Table II's tau_psi at 42 %

    def rhs(_t, z):
        _x, _y, psi, vf, vs, r = z
        dvf = (2 * k * u_f + p.coriolis_factor * p.mass * vs * r - zeta * vf) / p.mass
        dvs = (k * u_s - p.coriolis_factor * p.mass * vf * r - zeta * vs) / p.mass
        dr = (2 * k * TH.arm * u_psi - mu * r) / p.inertia
        return [vf * math.cos(psi) - vs * math.sin(psi), vf * math.sin(psi) + vs * math.cos(psi),
                r, dvf, dvs, dr]
    return rhs


def test_small_angles_take_the_library_cosine_and_sine_from_the_series() -> None:
    """The integrator's step angles (a few mrad) take cos and sin from their series: on a
    grid of the range and on random angles in it, the C library's floats to the last bit;
    beyond the range, the library's own."""
    rng = np.random.default_rng(7)
    angles = np.concatenate([np.linspace(-SMALL_ANGLE, SMALL_ANGLE, 40001),
                             rng.uniform(-SMALL_ANGLE, SMALL_ANGLE, 40000),
                             rng.uniform(-1e-4, 1e-4, 10000), [0.0, -0.0]])
    got = np.array([small_cos_sin(float(a)) for a in angles])
    assert np.array_equal(got[:, 0], np.cos(angles))
    assert np.array_equal(got[:, 1], np.sin(angles))
    for a in (SMALL_ANGLE * 1.0001, -SMALL_ANGLE * 1.0001, -0.5, 3.0, 1e6):
        assert small_cos_sin(a) == (math.cos(a), math.sin(a))


def reference_steps(state, u_f, u_s, u_psi, lift, p: HovercraftParams, n_steps: int):
    """advance()'s scheme step by step with the library's cosine and sine of every
    step's mid-heading (the scheme before the rotation), in plain Python."""
    x, y, psi, v_f, v_s, r = state
    tau = yaw_time_constant(lift)
    mu = p.inertia / tau
    zeta = p.zeta * (0.1882 / tau) ** p.zeta_lift_exponent
    a = zeta / p.mass
    dt = p.dt
    r_inf = TH.yaw_gain * u_psi / mu
    a_r, b_r = math.exp(-dt / tau), tau * (1.0 - math.exp(-dt / tau))
    b = complex(TH.surge_gain * u_f, TH.sway_gain * u_s) / p.mass
    v = complex(v_f, v_s)
    for _ in range(n_steps):
        dpsi = r_inf * dt + (r - r_inf) * b_r
        r = r_inf + (r - r_inf) * a_r
        k = complex(a, p.coriolis_factor * dpsi / dt)
        v_inf = b / k
        nv = v_inf + (v - v_inf) * complex(math.exp(-a * dt) * math.cos(-k.imag * dt),
                                           math.exp(-a * dt) * math.sin(-k.imag * dt))
        h = 0.5 * dt * (v + nv) * complex(math.cos(psi + 0.5 * dpsi), math.sin(psi + 0.5 * dpsi))
        x, y, psi, v = x + h.real, y + h.imag, psi + dpsi, nv
    return x, y, math.remainder(psi, 2 * math.pi), v.real, v.imag, r


@pytest.mark.parametrize("u_psi", [0.0, 0.3, -1.0, 1.0])
def test_the_mid_step_heading_turned_by_a_rotation_is_the_library_s(u_psi: float) -> None:
    """A control period's twenty steps turn the mid-step heading's cosine and sine by a
    rotation instead of calling the library at each step: at full yaw thrust from a
    turning start the position stays within 1e-14 m of the step-by-step library one, the
    heading, the yaw rate and the body velocity within 1e-15."""
    p = HovercraftParams()
    for psi0, r0 in ((0.3, 0.0), (-3.1, 4.0), (2.0, -6.0)):
        start = (1.0, 2.0, psi0, 0.4, -0.1, r0)
        u = (0.6, -0.4, u_psi)
        fx, fy, tz = u[0] * TH.surge_gain, u[1] * TH.sway_gain, u[2] * TH.yaw_gain
        rec = state_record(State(*start))
        integrate(rec, (fx, fy, tz), 0.42, dynamics_record(p), 20)
        got = [float(rec[name]) for name in STATE.names]
        ref = reference_steps(start, *u, 0.42, p, 20)
        assert abs(got[0] - ref[0]) < 1e-14 and abs(got[1] - ref[1]) < 1e-14
        assert abs(math.remainder(got[2] - ref[2], 2 * math.pi)) < 1e-15
        assert all(abs(g - e) < 1e-15 for g, e in zip(got[3:], ref[3:], strict=True))


def test_the_dynamics_record_holds_every_parameter_by_its_name() -> None:
    """DYN is declared from the dataclasses: every field of HovercraftParams but its
    thrusters, and the thruster values the integrator reads; the record of parameters with
    a distinct value in each field gives each back under its own name."""
    hull = {f.name for f in fields(HovercraftParams)} - {"thrusters"}
    assert set(DYN.names) == hull | set(DYN_THRUSTERS)
    assert STATE.names == tuple(f.name for f in fields(State))
    p = HovercraftParams(mass=0.9, inertia=0.013, zeta=0.43, zeta_lift_exponent=1.7,
                         coriolis_factor=1.3, dt=0.00025, length=0.37, width=0.22,
                         thrusters=ThrusterParams(k_t=0.095, u_batt=8.1, arm=0.096,
                                                  lift_fan_nominal=0.41))
    rec = dynamics_record(p)
    values = [float(rec[name]) for name in DYN.names]
    assert len(set(values)) == len(values)              # no two fields alike: a swap shows
    for name in DYN.names:
        assert rec[name] == getattr(p.thrusters if name in DYN_THRUSTERS else p, name), name


def test_the_integrator_reads_its_records_by_name_not_by_position() -> None:
    """The same parameters and state in records whose fields lie in the reverse order: the
    same floats (a kernel that read an offset would read another field)."""
    p = HovercraftParams()
    start = State(1.0, 2.0, 0.3, 0.4, -0.1, 2.0)
    reverse_dyn = np.dtype([(name, np.float64) for name in reversed(DYN.names)])
    reverse_state = np.dtype([(name, np.float64) for name in reversed(STATE.names)])
    dyn = dynamics_record(p)
    other = np.zeros(1, reverse_dyn)[0]
    for name in DYN.names:
        other[name] = dyn[name]
    a = state_record(start)
    b = np.zeros(1, reverse_state)[0]
    for name in STATE.names:
        b[name] = a[name]
    wrench = (0.6 * TH.surge_gain, -0.4 * TH.sway_gain, 0.3 * TH.yaw_gain)
    assert integrate(a, wrench, 0.38, dyn, 20) == integrate(b, wrench, 0.38, other, 20)
    assert [a[name] for name in STATE.names] == [b[name] for name in STATE.names]
    assert a["x"] != 1.0 and a["r"] != 2.0


@pytest.mark.parametrize("cf", [2.0, 1.0], ids=["coriolis2", "coriolis1"])
def test_integrator_matches_tight_runge_kutta(cf: float) -> None:
    p = HovercraftParams(coriolis_factor=cf)
    signals = [(0.3, 0.2, 0.4, 0.42), (0.05, -0.5, -0.3, 0.39), (-0.06, 0.1, 0.8, 0.36)]
    craft = Hovercraft(p, State(1.0, 2.0, 0.3, 0.2, -0.1, 0.0))
    z = [1.0, 2.0, 0.3, 0.2, -0.1, 0.0]
    for u_f, u_s, u_psi, lift in signals:
        cmd = Command(u_f * TH.surge_gain, u_s * TH.sway_gain, u_psi * TH.yaw_gain)
        craft.advance(cmd, lift, 4000)          # 2 s at 2 kHz
        sol = solve_ivp(reference_rhs(p, u_f, u_s, u_psi, lift), (0.0, 2.0), z, method="DOP853",
                        rtol=1e-11, atol=1e-12)
        z = list(sol.y[:, -1])
    s = craft.state
    # Measured: 4.5e-8 m, 1.6e-8 m/s, 1.5e-12 rad/s; the bounds leave a factor 2-3.
    assert abs(s.x - z[0]) < 1e-7 and abs(s.y - z[1]) < 1e-7
    assert abs(math.remainder(s.psi - z[2], 2 * math.pi)) < 1e-6
    assert abs(s.v_f - z[3]) < 5e-8 and abs(s.v_s - z[4]) < 5e-8 and abs(s.r - z[5]) < 1e-9


@pytest.mark.parametrize("lift,tau", list(zip(TABLE_II_LIFT, TABLE_II_TAU, strict=True)),
                         ids=[f"lift{round(v * 100)}" for v in TABLE_II_LIFT])
def test_yaw_step_response_has_table_ii_time_constant(lift: float, tau: float) -> None:
    craft = Hovercraft()
    cmd = Command(0.0, 0.0, 0.2 * TH.yaw_gain)
    rates = []
    for _ in range(4000):
        craft.advance(cmd, lift, 1)
        rates.append(craft.state.r)
    rates = np.asarray(rates)
    final = rates[-1]
    t = (np.arange(len(rates)) + 1) * 0.0005
    t63 = float(np.interp(final * (1 - math.exp(-1)), rates, t))
    assert t63 == pytest.approx(tau, abs=0.0005)
    # Static gain follows mu = J / tau: H = 2 K_T U_batt r tau / J.
    assert final / 0.2 == pytest.approx(TH.yaw_gain * tau / 0.0125, rel=1e-3)


def test_surge_terminal_speed_and_time_constant() -> None:
    p = HovercraftParams(zeta=0.857 / 7.0)
    craft = Hovercraft(p)
    u_f = 0.04
    cmd = Command(u_f * TH.surge_gain, 0.0, 0.0)
    craft.advance(cmd, 0.42, 2 * 7000)      # one time constant m / zeta = 7 s
    v_inf = u_f * TH.surge_gain / p.zeta
    assert craft.state.v_f == pytest.approx(v_inf * (1 - math.exp(-1)), rel=1e-6)
    craft.advance(cmd, 0.42, 2 * 70000)
    assert craft.state.v_f == pytest.approx(v_inf, rel=1e-4)
    assert craft.state.v_s == 0.0 and craft.state.y == 0.0


def test_saturation_is_per_signal_as_in_eq1() -> None:
    assert saturate(2.0, -3.0, 0.5) == (1.0, -1.0, 0.5)
    assert saturate(-0.9, 0.2, -1.5) == (-0.9, 0.2, -1.0)
    assert saturate(0.1, 0.0, 0.0) == (0.1, 0.0, 0.0)


def test_yaw_time_constant_interpolates_and_clamps() -> None:
    assert yaw_time_constant(0.42) == pytest.approx(0.1882)
    assert yaw_time_constant(0.50) == pytest.approx(0.1882)
    assert yaw_time_constant(0.30) == pytest.approx(0.07172)
    assert yaw_time_constant(0.365) == pytest.approx(0.5 * (0.07172 + 0.09437))


@pytest.mark.parametrize("field,value", [("mass", -1.0), ("zeta", float("nan")),
                                         ("coriolis_factor", 3.0), ("dt", 0.0)])
def test_bad_parameters_are_refused_with_their_name(field: str, value: float) -> None:
    with pytest.raises(ParameterError, match=f"HovercraftParams.{field}"):
        HovercraftParams(**{field: value})


def test_the_shipped_parameter_file_writes_the_thrusters_once() -> None:
    """config/hovercraft.yaml holds one thrusters block, the simulator's; the batch runner
    gives it to the autopilot, and rcl (``--params-file``) reads the file (it refuses YAML
    aliases, so the block is not aliased into the autopilot nodes' sections)."""
    from pathlib import Path

    import yaml

    from hovercraft_sim.data.config import load_params

    path = Path(__file__).resolve().parents[1] / "config" / "hovercraft.yaml"
    text = path.read_text()
    doc = yaml.safe_load(text)

    def blocks(node) -> int:
        if not isinstance(node, dict):
            return 0
        return sum((k == "thrusters") + blocks(v) for k, v in node.items())

    assert blocks(doc) == 1
    assert "thrusters" in doc["/**/simulator"]["ros__parameters"]["hovercraft"]
    sim, ap = load_params(path)
    assert ap.thrusters == sim.hovercraft.thrusters == ThrusterParams()
    rclpy = pytest.importorskip("rclpy")
    context = rclpy.context.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=context)
    rclpy.shutdown(context=context)
