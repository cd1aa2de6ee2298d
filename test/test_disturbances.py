"""A craft that is not ideal: every disturbance of sim/disturbances against an oracle.

Off (their defaults, or neutral values that go through the disturbed kernels) the flight
is the ideal craft's bit for bit; on, each moves the flight the way an independent
reckoning says (a side wind's drift F / zeta, a battery's thrust ratio, a lag's 63 %
time, a gyro bias in the reading's mean, a stuck facet's repeated value...); the fleet
flies what the scalar runner flies, a seed gives the same flight, and a bad value is a
one-line error naming the parameter.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import FACET_NAMES, L45
from hovercraft_sim.data.config import load_params
from hovercraft_sim.sim.disturbances import (
    DISTURBANCES,
    GYRO_RANGE,
    DisturbanceParams,
    disturbance_streams,
)
from hovercraft_sim.sim.disturbed import (
    DIST_TICK,
    advance_disturbed,
    dist_draws,
    dist_record,
    dist_state,
)
from hovercraft_sim.sim.dynamics import (
    HovercraftParams,
    State,
    dynamics_record,
    friction_at,
    lift_record,
    state_record,
    step_scratch,
)
from hovercraft_sim.sim.eye import EyeParams
from hovercraft_sim.sim.fleet import fly_fleet
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.sim.schemas import simulator
from hovercraft_sim.sim.simulator import SimParams
from hovercraft_sim.sim.stepped import fly_stepped
from hovercraft_sim.world import StartPose, load_world

START = StartPose(0.5, 0.35, math.pi / 4.0, math.pi / 2.0)
DURATION = 12.0


@pytest.fixture(scope="module")
def world():
    return load_world("s_turn")


def flight(world, seed: int = 3, duration: float = DURATION, eye: EyeParams | None = None,
           **disturbances):
    sp = SimParams(disturbances=DisturbanceParams(**disturbances), eye=eye or EyeParams())
    return fly(world, START, seed=seed, duration=duration, sim_params=sp)


def same_flight(a, b) -> bool:
    """Bit for bit: every state column, the sensors and the commands, and the saccades."""
    cols = ("x", "y", "psi", "v_f", "v_s", "r", "gyro", "compass", "fx", "fy", "tz")
    return (a.outcome == b.outcome and a.duration == b.duration
            and [(e.t, e.amplitude) for e in a.saccades] == [(e.t, e.amplitude)
                                                              for e in b.saccades]
            and all(np.array_equal(getattr(a.log, c), getattr(b.log, c), equal_nan=True)
                    for c in cols)
            and np.array_equal(a.log.of, b.log.of))


# -- off: the ideal craft ----------------------------------------------------------------------

def test_every_disturbance_of_the_table_is_off_by_default() -> None:
    """The table names fields of DisturbanceParams, each with a unit string, a range and
    a description, and the defaults are the ideal craft (nothing active)."""
    names = {f for f in DisturbanceParams.__dataclass_fields__}
    assert {d.field for d in DISTURBANCES.values()} <= names
    assert all(d.description and len(d.range) >= 2 for d in DISTURBANCES.values())
    assert DisturbanceParams().active() == ()
    assert DisturbanceParams().ideal
    assert DisturbanceParams(gyro_bias=0.01).active() == ("gyro_bias",)


#: neutral values that switch the disturbed kernels on without changing any float: a
#: battery at the nominal U_batt, wrong sensors with a zero offset, a wind of no force
NEUTRAL = {
    "battery": dict(battery_start=8.2, battery_end=8.2),
    "gyro_wrong_0": dict(gyro_failure="wrong", gyro_failure_offset=0.0),
    "compass_wrong_0": dict(compass_failure="wrong", compass_failure_offset=0.0),
    "eye_wrong_0": dict(eye_fail_facet="all", eye_failure="wrong", eye_failure_offset=0.0),
    "gains_1_wind_0": dict(wind_direction=1.0, gust_time_constant=0.3),
    "latency_under_half_a_period": dict(eye_latency=0.004),
    "drop_0": dict(eye_drop_rate=0.0, eye_fail_time=3.0),
    "gyro_delayed_0": dict(gyro_failure="delayed", failure_delay=0.0),
    "compass_delayed_0": dict(compass_failure="delayed", failure_delay=0.0),
    "eye_delayed_0": dict(eye_fail_facet="all", eye_failure="delayed", failure_delay=0.0),
}


@pytest.mark.parametrize("values", NEUTRAL.values(), ids=NEUTRAL.keys())
def test_a_disturbance_at_zero_is_the_ideal_flight_bit_for_bit(world, values) -> None:
    ideal = flight(world)
    assert same_flight(flight(world, **values), ideal)


def test_the_ideal_craft_is_not_flown_by_the_disturbed_kernels() -> None:
    """With the defaults every flag of the kernels' record is off."""
    rec = dist_record(DisturbanceParams(), 100.0, 0.0005, 8.2, 12.0)
    assert not (rec["on"] or rec["craft"] or rec["sensors"] or rec["eye"] or rec["ring"])


# -- on: each against an oracle ----------------------------------------------------------------

def run_craft(d: DisturbanceParams, periods: int, wrench=(0.0, 0.0, 0.0), psi: float = 0.0,
              hp: HovercraftParams | None = None):
    """A craft from rest flown ``periods`` control periods (100 Hz) with ``wrench`` held
    through the disturbed integration; the states and the lag's signals each period."""
    hp = hp or HovercraftParams()
    dyn = dynamics_record(hp)
    terms = lift_record()
    steps = step_scratch()
    dp = dist_record(d, 100.0, hp.dt, hp.thrusters.u_batt, 12.0)
    dst = dist_state(1)[0]
    z = np.zeros(1, DIST_TICK)[0]
    s = state_record(State(psi=psi))
    states, lags = [], []
    for k in range(periods):
        advance_disturbed(s, wrench, hp.thrusters.lift_fan_nominal, dyn, 20, terms, steps, k,
                          z, dst, dp)
        states.append(s.copy())
        lags.append((dst["lag_f"], dst["lag_s"], dst["lag_psi"]))
    return states, np.array(lags)


def test_a_steady_side_wind_drifts_a_craft_at_rest_at_f_over_zeta() -> None:
    """Eq. 1b with F_y = F and no thrust: V_s -> F / zeta (zeta at the nominal lift)."""
    hp = HovercraftParams()
    force = 0.05
    d = DisturbanceParams(wind_force=force, wind_direction=math.pi / 2.0)   # towards +y
    states, _ = run_craft(d, 3000, hp=hp)                                  # 30 s: ~16 m/zeta
    zeta = friction_at(hp, hp.thrusters.lift_fan_nominal)
    assert states[-1]["v_s"] == pytest.approx(force / zeta, rel=1e-6)
    assert states[-1]["v_f"] == pytest.approx(0.0, abs=1e-12)
    drift = (states[-1]["y"] - states[-101]["y"]) / 1.0                    # last second
    assert drift == pytest.approx(force / zeta, rel=1e-5)


@pytest.mark.parametrize("arm", [0.03, -0.03])
def test_a_side_wind_off_the_centre_of_mass_yaws_the_craft_by_arm_times_force(arm) -> None:
    """Eq. 1c with T_z = arm F and no thrust, from rest: r(t) = (T_z / mu)(1 - e^(-t mu /
    J)) while the heading has hardly moved (0.1 s); without an arm, no yaw at all."""
    from hovercraft_sim.sim.dynamics import yaw_time_constant

    hp = HovercraftParams()
    force = 0.05
    d = DisturbanceParams(wind_force=force, wind_direction=math.pi / 2.0, wind_arm=arm)
    states, _ = run_craft(d, 10, hp=hp)
    mu = hp.inertia / yaw_time_constant(hp.thrusters.lift_fan_nominal)
    t = 0.1
    expected = arm * force / mu * -math.expm1(-t * mu / hp.inertia)
    assert states[-1]["r"] == pytest.approx(expected, rel=2e-3)
    still, _ = run_craft(DisturbanceParams(wind_force=force, wind_direction=math.pi / 2.0),
                         10, hp=hp)
    assert still[-1]["r"] == 0.0


@pytest.mark.parametrize("volts", [7.0, 8.4])
def test_a_battery_at_u_gives_u_over_8_2_of_the_thrust(volts) -> None:
    """Eq. 1a at steady state: V_f = 2 K_T U u_f / zeta, so the speed ratio is U / 8.2."""
    hp = HovercraftParams()
    fx = 0.5 * hp.thrusters.surge_gain
    ideal, _ = run_craft(DisturbanceParams(battery_start=8.2), 3000, (fx, 0.0, 0.0), hp=hp)
    low, _ = run_craft(DisturbanceParams(battery_start=volts), 3000, (fx, 0.0, 0.0), hp=hp)
    zeta = friction_at(hp, hp.thrusters.lift_fan_nominal)
    assert ideal[-1]["v_f"] == pytest.approx(fx / zeta, rel=1e-6)
    assert low[-1]["v_f"] / ideal[-1]["v_f"] == pytest.approx(volts / 8.2, rel=1e-6)


def test_a_battery_sags_linearly_over_its_duration() -> None:
    from hovercraft_sim.sim.disturbed import battery_ratio
    dp = dist_record(DisturbanceParams(battery_start=8.4, battery_end=7.0,
                                       battery_duration=60.0), 100.0, 0.0005, 8.2, 12.0)
    assert battery_ratio(0.0, dp) == pytest.approx(8.4 / 8.2)
    assert battery_ratio(30.0, dp) == pytest.approx(7.7 / 8.2)
    assert battery_ratio(90.0, dp) == pytest.approx(7.0 / 8.2)


@pytest.mark.parametrize("tau", [0.02, 0.05, 0.1])
def test_a_thrust_lag_reaches_63_percent_of_a_step_at_tau(tau) -> None:
    """A step of u_f from rest: the applied signal 1 - exp(-t / tau), 63 % at t = tau
    (within one 0.5 ms integration step)."""
    hp = HovercraftParams()
    _, lags = run_craft(DisturbanceParams(thruster_lag=tau), 50,
                        (hp.thrusters.surge_gain, 0.0, 0.0), hp=hp)
    t = 0.01 * np.arange(1, 51)                    # the end of each control period
    np.testing.assert_allclose(lags[:, 0], 1.0 - np.exp(-t / tau), atol=1e-12)
    t63 = t[np.argmax(lags[:, 0] >= 1.0 - math.exp(-1.0))]
    assert tau <= t63 < tau + 0.01 + 1e-12


def test_an_asymmetric_rear_pair_yaws_a_craft_pushed_straight() -> None:
    """A right thruster stronger than the left turns the craft left (counter-clockwise):
    steady r = T_z / mu with T_z = r_arm K_T U (g_r - g_l) u_f."""
    hp = HovercraftParams()
    u_f = 0.5
    d = DisturbanceParams(thrust_gain_left=0.9, thrust_gain_right=1.1)
    states, _ = run_craft(d, 400, (u_f * hp.thrusters.surge_gain, 0.0, 0.0), hp=hp)
    mu = hp.inertia / 0.1882                       # Table II's tau_psi at 42 %
    expected = hp.thrusters.yaw_gain * 0.5 * (1.1 - 0.9) * u_f / mu
    assert states[-1]["r"] == pytest.approx(expected, rel=1e-8)


def test_mass_inertia_and_friction_scales_enter_eq_1() -> None:
    """A craft 20 % heavier with 30 % more friction: the surge time constant m / zeta of
    Eq. 1a and its steady speed F / zeta."""
    hp = HovercraftParams()
    from hovercraft_sim.sim.disturbed import craft_params
    scaled = craft_params(hp, DisturbanceParams(mass_scale=1.2, inertia_scale=0.8,
                                                friction_scale=1.3))
    assert (scaled.mass, scaled.inertia, scaled.zeta) == pytest.approx(
        (1.2 * hp.mass, 0.8 * hp.inertia, 1.3 * hp.zeta))
    assert craft_params(hp, DisturbanceParams()) is hp


def test_a_gyro_bias_appears_in_the_readings_mean(world) -> None:
    b = 2.0 * math.pi / 180.0
    log = flight(world, gyro_bias=b).log
    np.testing.assert_allclose(log.gyro - log.r, b, atol=1e-12)


def test_a_gyro_random_walk_grows_as_the_square_root_of_time() -> None:
    """Over many seeds the walked bias after t has std sigma sqrt(t)."""
    sigma, ticks = 0.01, 400                     # 4 s at 100 Hz
    d = DisturbanceParams(gyro_random_walk=sigma)
    dp = dist_record(d, 100.0, 0.0005, 8.2, 12.0)
    from hovercraft_sim.sim.disturbed import disturb_sensors
    ends = []
    for seed in range(400):
        z = np.zeros(ticks, DIST_TICK)
        dist_draws(disturbance_streams(seed), d, z, np.zeros(0, z.dtype))
        dst = dist_state(1)[0]
        for k in range(ticks):
            g, _ = disturb_sensors(k, 0.0, 0.0, z[k], dst, dp)
        ends.append(g)
    assert np.std(ends) == pytest.approx(sigma * math.sqrt((ticks - 1) / 100.0), rel=0.1)


def test_a_compass_bias_grows_over_its_distance(world) -> None:
    bias, distance = 0.2, 2.0
    log = flight(world, compass_bias=bias, compass_bias_distance=distance).log
    path = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(log.x), np.diff(log.y)))])
    err = (log.compass - log.psi + math.pi) % (2.0 * math.pi) - math.pi
    np.testing.assert_allclose(err, bias * np.minimum(1.0, path / distance), atol=1e-9)


@pytest.mark.parametrize("mode", ["stuck_last", "stuck_zero"])
def test_a_stuck_facet_repeats_its_value(world, mode) -> None:
    t_fail = 4.0
    log = flight(world, eye_fail_facet="left_45", eye_fail_mode=mode, eye_fail_time=t_fail).log
    t_of = log.t[log.of_tick]
    before, after = log.of[t_of < t_fail - 1e-9, L45], log.of[t_of >= t_fail - 1e-9, L45]
    expected = before[-1] if mode == "stuck_last" else 0.0
    assert len(after) > 10 and np.all(after == expected)
    assert len(np.unique(before)) > 1             # it moved before it stuck
    others = log.of[t_of >= t_fail, :][:, [f for f in range(8) if f != L45]]
    assert len(np.unique(others)) > 10


def test_dropped_readings_hold_the_last_delivered_one() -> None:
    """Refreshes of readings that all differ: a share ``rate`` of them is held (the last
    delivered reading again), the rest delivered as read."""
    from hovercraft_sim.sim.disturbed import DIST_REFRESH, disturb_eye
    from hovercraft_sim.sim.eye import REFRESH, Eye
    rate, n = 0.3, 3000
    d = DisturbanceParams(eye_drop_rate=rate)
    dp = dist_record(d, 100.0, 0.0005, 8.2, 12.0)
    dst = dist_state(1)[0]
    eye = Eye().record()
    z = np.zeros(n, DIST_REFRESH)
    dist_draws(disturbance_streams(9), d, np.zeros(0, DIST_TICK), z)
    rays = np.zeros(1, REFRESH)[0]
    read = 1.0 + np.arange(n * 8, dtype=np.float32).reshape(n, 8)     # all different
    out = np.empty((n, 8))
    for j in range(n):
        rays["of"] = read[j]
        disturb_eye(9 * j, rays, z[j], dst, dp, eye)
        out[j] = rays["of"]
    held = out[1:] == out[:-1]
    assert np.all(held | (out[1:] == read[1:]))
    assert np.mean(held) == pytest.approx(rate, abs=0.02)


def test_the_eye_latency_casts_its_rays_from_an_earlier_state(world) -> None:
    """With a 50 ms latency the readings' distances are the ray casts of the state five
    control periods before each refresh."""
    log = flight(world, eye_latency=0.05).log
    az = np.array([math.radians(a) for a in (15, -15, 30, -30, 45, -45, 90, -90)])
    for row, k in enumerate(log.of_tick[:40]):
        j = max(int(k) - 5, 0)
        expected = world.raycast(log.x[j], log.y[j], log.psi[j] + az, 20.0)
        np.testing.assert_allclose(log.distances[row], expected, rtol=0, atol=1e-12)


def test_one_facets_azimuth_error_turns_its_ray(world) -> None:
    err = math.radians(5.0)
    log = flight(world, eye_azimuth_error=err, eye_azimuth_facet="left_45").log
    az = np.array([math.radians(a) for a in (15, -15, 30, -30, 45, -45, 90, -90)])
    az[L45] += err
    for row, k in enumerate(log.of_tick[:40]):
        expected = world.raycast(log.x[k], log.y[k], log.psi[k] + az, 20.0)
        np.testing.assert_allclose(log.distances[row], expected, rtol=0, atol=1e-12)


def test_gusts_are_an_ornstein_uhlenbeck_process_of_their_std_and_time_constant() -> None:
    """Stationary std sigma and lag-one correlation exp(-T / tau) of the gusts' force."""
    sigma, tau = 0.03, 0.5
    d = DisturbanceParams(gust_force=sigma, gust_time_constant=tau)
    hp = HovercraftParams()
    dyn, terms, steps = dynamics_record(hp), lift_record(), step_scratch()
    dp = dist_record(d, 100.0, hp.dt, 8.2, 12.0)
    dst = dist_state(1)[0]
    s = state_record(State())
    ticks = 40_000
    z = np.zeros(ticks, DIST_TICK)
    dist_draws(disturbance_streams(5), d, z, np.zeros(0, z.dtype))
    g = np.empty(ticks)
    for k in range(ticks):
        advance_disturbed(s, (0.0, 0.0, 0.0), 0.42, dyn, 1, terms, steps, k, z[k], dst, dp)
        g[k] = dst["gust_x"]
    assert np.std(g) == pytest.approx(sigma, rel=0.1)
    assert np.corrcoef(g[1:], g[:-1])[0, 1] == pytest.approx(math.exp(-0.01 / tau), abs=0.01)


FAILING_GYRO = ["off", "stuck", "garbage", "wrong", "slow", "delayed", "intermittent"]


@pytest.mark.parametrize("kind", FAILING_GYRO)
def test_each_gyro_failure_does_what_its_name_says(world, kind) -> None:
    t_fail = 3.0
    log = flight(world, gyro_failure=kind, gyro_failure_time=t_fail, gyro_failure_offset=0.2,
                 failure_slowdown=4, failure_delay=0.05).log
    after = log.t >= t_fail - 1e-9
    k0 = int(np.argmax(after))
    g, r = log.gyro[after], log.r[after]
    if kind == "off":
        assert np.all(np.isnan(g))
    elif kind == "stuck":
        assert np.all(g == log.gyro[k0 - 1])
    elif kind == "garbage":
        assert np.all(np.abs(g) <= GYRO_RANGE) and np.std(g) > 1.0
    elif kind == "wrong":
        np.testing.assert_allclose(g - r, 0.2, atol=1e-12)
    elif kind == "slow":
        assert np.all(g[1:4] == g[0]) and np.all(g[::4] == r[::4])
    elif kind == "delayed":
        np.testing.assert_array_equal(g, log.r[k0 - 5:len(log.r) - 5])
    elif kind == "intermittent":
        fresh = np.mean(g == r)
        assert 0.35 < fresh < 0.65
    assert np.array_equal(log.gyro[:k0], log.r[:k0])     # ideal before the failure


def test_a_compass_off_reads_nan_and_the_flight_goes_on(world) -> None:
    result = flight(world, compass_failure="off", compass_failure_time=2.0)
    after = result.log.t >= 2.0 - 1e-9
    assert np.all(np.isnan(result.log.compass[after]))
    assert np.all(np.isfinite(result.log.x))


def test_a_garbage_facet_reads_within_its_band(world) -> None:
    log = flight(world, eye_fail_facet="all", eye_failure="garbage", eye_failure_time=1.0).log
    t_of = log.t[log.of_tick]
    after = log.of[t_of >= 1.0 - 1e-9]
    top = math.radians(3.5) * np.abs(np.sin(np.radians([15, 15, 30, 30, 45, 45, 90, 90]))) / 0.01
    assert np.all((after >= 0.0) & (after <= top + 1e-6))
    assert len(np.unique(after)) > 0.9 * after.size


# -- one engine: the fleet, the scalar runner, the seeds ---------------------------------------

CASES = {
    "gusts": dict(gust_force=0.03, gust_time_constant=0.5),
    "wind_lag_battery": dict(wind_force=0.05, wind_direction=1.0, thruster_lag=0.05,
                             battery_start=8.4, battery_end=7.0),
    "gains": dict(thrust_gain_left=0.95, thrust_gain_right=1.05, thrust_gain_lateral=0.9,
                  mass_scale=1.1, inertia_scale=0.9, friction_scale=0.8),
    "gyro_compass": dict(gyro_bias=0.01, gyro_random_walk=0.01, gyro_noise=0.01,
                         compass_noise=0.02, compass_bias=0.1, compass_bias_distance=2.0),
    "eye": dict(eye_drop_rate=0.2, eye_latency=0.03, eye_azimuth_error=0.05),
    "failures": dict(gyro_failure="intermittent", compass_failure="delayed",
                     eye_fail_facet="right_30", eye_failure="garbage",
                     eye_failure_time=4.0),
}


@pytest.mark.parametrize("values", CASES.values(), ids=CASES.keys())
def test_the_fleet_flies_the_scalar_runners_disturbed_flight(world, values) -> None:
    sp = SimParams(disturbances=DisturbanceParams(**values))
    seeds = [3, 4]
    starts = [START, StartPose(0.45, 0.4, math.pi / 3.0, math.pi / 2.0)]
    fleet = fly_fleet(world, starts, seeds, duration=DURATION, sim_params=sp, keep_log=True)
    for start, seed, ff in zip(starts, seeds, fleet, strict=True):
        scalar, _ = fly_stepped(world, start, seed=seed, duration=DURATION, sim_params=sp)
        assert same_flight(ff.result, scalar)
    assert not same_flight(fleet[0].result, fly(world, START, seed=3, duration=DURATION))


def test_a_seed_gives_the_same_disturbed_flight_and_another_seed_another(world) -> None:
    values = CASES["gusts"] | CASES["eye"]
    assert same_flight(flight(world, seed=7, **values), flight(world, seed=7, **values))
    assert not same_flight(flight(world, seed=7, **values), flight(world, seed=8, **values))


def test_turning_one_disturbance_on_changes_no_other_draw() -> None:
    one = DisturbanceParams(gust_force=0.03)
    two = DisturbanceParams(gust_force=0.03, gyro_noise=0.01, compass_noise=0.01,
                            gyro_random_walk=0.01, gyro_failure="garbage")
    a, b = np.zeros(500, DIST_TICK), np.zeros(500, DIST_TICK)
    dist_draws(disturbance_streams(11), one, a, np.zeros(0, a.dtype))
    dist_draws(disturbance_streams(11), two, b, np.zeros(0, b.dtype))
    assert np.array_equal(a["gust_x"], b["gust_x"]) and np.array_equal(a["gust_y"], b["gust_y"])
    assert np.any(b["gyro"] != 0.0)


def test_the_eye_and_sensor_noise_do_not_move_when_a_disturbance_is_on(world) -> None:
    """The eye's LMS noise and SimParams' gyro noise draw from their own streams: a
    disturbance that only offsets the gyro leaves the first eye refresh's readings and the
    gyro's noise (reading minus true rate minus bias) as they were."""
    sp_noise = dict(gyro_noise=0.01)
    a = fly(world, START, seed=2, duration=1.0, sim_params=SimParams(**sp_noise))
    b = fly(world, START, seed=2, duration=1.0, sim_params=SimParams(
        **sp_noise, disturbances=DisturbanceParams(gyro_bias=0.01)))
    assert np.array_equal(a.log.of[0], b.log.of[0])
    np.testing.assert_allclose((b.log.gyro - b.log.r - 0.01)[:1], (a.log.gyro - a.log.r)[:1],
                               atol=1e-15)


# -- the edge: parameter files, the node's declarations, bad values ----------------------------

def test_the_simulator_declares_every_disturbance_with_its_range() -> None:
    declared = {d.name: d for d in simulator()}
    for name, f in DisturbanceParams.__dataclass_fields__.items():
        d = declared[f"disturbances.{name}"]
        spec = f.metadata["spec"]
        assert (d.default, d.spec.lo, d.spec.hi) == (f.default, spec.lo, spec.hi)
        assert d.spec.description


def test_a_parameter_files_simulator_section_sets_the_disturbances(tmp_path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("simulator:\n  ros__parameters:\n    disturbances.wind_force: 0.05\n"
                    "    disturbances.eye_fail_facet: left_90\n")
    sp, _ = load_params(path)
    assert (sp.disturbances.wind_force, sp.disturbances.eye_fail_facet) == (0.05, "left_90")


BAD = {
    "mass_scale_zero": (dict(mass_scale=0.0), "mass_scale: 0.0 is below"),
    "wind_too_strong": (dict(wind_force=11.0), "wind_force: 11.0 is above"),
    "facet_name": (dict(eye_fail_facet="nose"), "eye_fail_facet: 'nose' is not one of"),
    "failure_name": (dict(gyro_failure="broken"), "gyro_failure: 'broken' is not one of"),
    "mode_name": (dict(eye_fail_mode="stuck"), "eye_fail_mode: 'stuck' is not one of"),
    "eye_failure_without_facet": (dict(eye_failure="off"), "eye_failure: 'off' needs a facet"),
    "nan_bias": (dict(gyro_bias=math.nan), "gyro_bias: value must be finite"),
    "slowdown_float": (dict(failure_slowdown=2.5), "failure_slowdown: expected an integer"),
    "azimuth_facet_none": (dict(eye_azimuth_facet="none"), "eye_azimuth_facet: 'none'"),
}


@pytest.mark.parametrize(("values", "message"), BAD.values(), ids=BAD.keys())
def test_a_bad_value_is_a_one_line_error_naming_it(values, message) -> None:
    with pytest.raises(ParameterError, match=message) as info:
        DisturbanceParams(**values)
    assert "\n" not in str(info.value)


def test_a_latency_beyond_the_ring_is_refused() -> None:
    with pytest.raises(ParameterError, match=r"eye_latency: 0\.5 s is 64 control periods"):
        SimParams(control_rate=200.0, disturbances=DisturbanceParams(eye_latency=0.5))


def test_a_bad_value_in_a_parameter_file_names_the_file(tmp_path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("simulator:\n  ros__parameters:\n    disturbances.eye_fail_facet: nose\n")
    with pytest.raises(ParameterError, match=r"p\.yaml: simulator: .*eye_fail_facet: 'nose'"):
        load_params(path)


def test_no_disturbance_kernel_subscripts_by_an_integer_literal() -> None:
    """Records are read by name: test_fleet's rule for the loop's, the dynamics' and the
    sensors' kernels holds for the disturbances' too (a facet's index in a sub-array of
    eight is a loop variable, never a literal)."""
    import ast
    import inspect

    from hovercraft_sim.sim import disturbed
    found, kernels = [], 0
    for node in ast.walk(ast.parse(inspect.getsource(disturbed))):
        if isinstance(node, ast.FunctionDef) and any(
                getattr(d.func if isinstance(d, ast.Call) else d, "id", None) == "kernel"
                for d in node.decorator_list):
            kernels += 1
            for sub in ast.walk(node):
                if isinstance(sub, ast.Subscript):
                    parts = sub.slice.elts if isinstance(sub.slice, ast.Tuple) else [sub.slice]
                    found += [f"{node.name}:{sub.lineno}" for p in parts
                              if isinstance(p, ast.Constant) and isinstance(p.value, int)]
    assert kernels >= 7
    assert found == []


def test_the_facet_choices_are_the_eyes_facets() -> None:
    assert set(FACET_NAMES) < set(DISTURBANCES["eye_fail_facet"].range)


def test_a_disturbed_flights_bag_replays_as_any_other(world, tmp_path) -> None:
    """The bag of a disturbed batch flight holds the readings as the autopilot got them:
    the autopilot's cores replayed on them give its recorded commands exactly."""
    from hovercraft_sim.data.recording import write_flight_bag
    from hovercraft_sim.data.replay import replay_autopilot

    sp = SimParams(disturbances=DisturbanceParams(
        gust_force=0.03, gyro_bias=0.01, compass_bias=0.05, eye_drop_rate=0.2,
        eye_fail_facet="right_45", eye_fail_mode="stuck_last", eye_fail_time=3.0,
        thruster_lag=0.03))
    result = fly(world, START, seed=5, duration=8.0, sim_params=sp)
    bag = write_flight_bag(result, world, tmp_path / "bag", sim_params=sp)
    report = replay_autopilot(bag, tolerance=0.0)
    assert not report.diverged()
    assert all(d.max_abs_diff == 0.0 and d.compared > 0 for d in report.topics), report.topics


# -- the simulator node: the same parameters, as ROS parameters -------------------------------

@pytest.mark.ros
def test_the_simulator_node_flies_its_disturbances() -> None:
    """A craft at rest with ``disturbances.gyro_bias`` set: every imu message reads the
    bias, and a steady wind towards north drifts the ground truth north."""
    from nav_msgs.msg import Odometry
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness
    from sensor_msgs.msg import Imu

    from hovercraft_sim.nodes.simulator_node import SimulatorNode

    bias = 0.03
    with ros_harness() as h:
        h.add(SimulatorNode(context=h.context, parameter_overrides=[
            Parameter("real_time_factor", value=4.0),
            Parameter("disturbances.gyro_bias", value=bias),
            Parameter("disturbances.wind_force", value=0.05),
            Parameter("disturbances.wind_direction", value=math.pi / 2.0)]))
        imu = h.collect(Imu, "imu")
        odom = h.collect(Odometry, "ground_truth/odom")
        assert h.spin_until(lambda: len(imu) >= 50 and len(odom) >= 50, timeout=60.0)
        assert all(m.angular_velocity.z == bias for m in imu)
        assert odom[-1].pose.pose.position.y > odom[0].pose.pose.position.y
        assert odom[-1].pose.pose.position.x == pytest.approx(odom[0].pose.pose.position.x,
                                                              abs=1e-9)


@pytest.mark.ros
def test_the_simulator_node_refuses_a_bad_disturbance_at_start() -> None:
    from rclpy.parameter import Parameter
    from ros_harness import ros_harness

    from hovercraft_sim.nodes.simulator_node import SimulatorNode

    with ros_harness() as h, pytest.raises(ParameterError, match="eye_fail_facet: 'nose'") as e:
        SimulatorNode(context=h.context, parameter_overrides=[
            Parameter("disturbances.eye_fail_facet", value="nose")])
    assert "\n" not in str(e.value)


def test_a_shaping_row_of_the_table_names_a_row_it_needs() -> None:
    """Every ``needs`` names a row of the table, and a shaping row alone does not change
    the disturbances' kernels' flags (it needs that row on)."""
    for name, row in DISTURBANCES.items():
        if not row.needs:
            continue
        assert row.needs in DISTURBANCES, name
        value = row.range[-1]
        try:
            d = DisturbanceParams(**{row.field: value})
        except ParameterError as e:          # refused outright: it names what it needs
            assert "eye_fail_facet" in str(e) and row.needs == "eye_fail_facet", name
            continue
        rec = dist_record(d, 100.0, 0.0005, 8.2, 12.0)
        assert not (rec["craft"] or rec["sensors"] or rec["eye"]), name


# -- the autopilot's answers: the gyro-bias estimator of the heading lock --------------------

def _held_heading_error(bias: float, bandwidth: float, seconds: float = 40.0,
                        compass_noise: float = 0.0) -> tuple[float, float]:
    """The heading lock holding a set-point of 0 on a yaw axis of Eq. 1c (J r' = T_z -
    mu r, the paper's J and tau_psi at the nominal lift fan), its gyro reading r + ``bias``
    [rad/s]: the mean heading error [rad] over the last 5 s and the bias estimate [rad/s]
    at the end."""
    from hovercraft_autopilot.heading_lock import HeadingLock, HeadingLockParams
    from hovercraft_autopilot.thrusters import ThrusterParams
    from hovercraft_sim.sim.dynamics import yaw_time_constant

    hp = HovercraftParams()
    j = hp.inertia
    mu = j / yaw_time_constant(ThrusterParams().lift_fan_nominal)
    yaw_gain = ThrusterParams().yaw_gain
    lock = HeadingLock(HeadingLockParams(gyro_bias_bandwidth=bandwidth))
    dt, sub = 0.01, 20
    rng = np.random.default_rng(0)
    psi = r = 0.0
    errors = []
    for k in range(round(seconds / dt)):
        compass = psi + compass_noise * rng.standard_normal()
        tz = yaw_gain * lock.update(0.0, compass, r + bias, dt)
        for _ in range(sub):                    # Eq. 1c, explicit Euler at 0.5 ms
            r += dt / sub * (tz - mu * r) / j
            psi += dt / sub * r
        if k * dt >= seconds - 5.0:
            errors.append(psi)
    return float(np.mean(errors)), lock.gyro_bias


def test_a_gyro_bias_holds_the_heading_off_by_b_k_g_over_k_psi_k_c() -> None:
    """The oracle: the rate PI's integral holds the gyro's reading at the rate set-point,
    r + b = K_psi K_c / K_g (0 - psi) with r = 0 at rest, so the heading settles at
    -b K_g / (K_psi K_c): 2.17 deg for 3 deg/s, beyond the saccade lock's 2 deg."""
    from hovercraft_autopilot.heading_lock import HeadingLockParams

    p = HeadingLockParams()
    b = 3.0 * math.pi / 180.0
    error, estimate = _held_heading_error(b, 0.0)
    assert error == pytest.approx(-b * p.k_g / (p.k_psi * p.k_c), rel=1e-3)
    assert abs(error) > 2.0 * math.pi / 180.0
    assert estimate == 0.0


@pytest.mark.parametrize("noise_deg", [0.0, 1.0])
def test_the_gyro_bias_estimator_brings_the_heading_back_to_its_set_point(noise_deg) -> None:
    """With the estimator on (gyro_bias_bandwidth 0.3 rad/s) the bias is learnt from the
    compass, within 5 % after 40 s (with the realistic craft's 1 deg of compass noise
    too), and the heading error falls below a tenth of a degree."""
    b = 3.0 * math.pi / 180.0
    error, estimate = _held_heading_error(b, 0.3, compass_noise=math.radians(noise_deg))
    assert estimate == pytest.approx(b, rel=0.05)
    assert abs(error) < 0.1 * math.pi / 180.0


def test_an_unquoted_off_in_yaml_is_refused_with_the_reason(tmp_path) -> None:
    """YAML 1.1 reads ``eye_failure: off`` as the bool false: not the failure type ``off``
    and not ``none`` either, so the file is refused, naming the file, the field, the value
    and the cure (quote it); quoted, it is the failure type."""
    path = tmp_path / "off.yaml"
    path.write_text("/**/simulator:\n  ros__parameters:\n    disturbances:\n"
                    "      eye_fail_facet: all\n      eye_failure: off\n")
    with pytest.raises(ParameterError, match=r"off\.yaml: simulator\.disturbances\."
                       r"eye_failure: expected a string, got False \(YAML reads an unquoted "
                       r"off.*quote the word"):
        load_params(str(path))
    path.write_text(path.read_text().replace("eye_failure: off", "eye_failure: 'off'"))
    assert load_params(str(path))[0].disturbances.eye_failure == "off"


def test_the_fused_heading_filters_the_compass_noise_and_needs_the_estimator() -> None:
    """The observer's heading: a craft turning at a steady 0.2 rad/s with 1 deg of white
    compass noise and a 3 deg/s gyro bias; after 30 s the fused heading's error is a small
    share of the compass's (the noise is cut above omega) and the rate it gives is the
    craft's.  fused_heading without the estimator is refused."""
    from hovercraft_autopilot.heading_lock import (
        PARAMS,
        STATE,
        HeadingLockParams,
        fused_reading,
    )

    p = HeadingLockParams(gyro_bias_bandwidth=0.3, fused_heading=True)
    prm = PARAMS.record(p)
    st = np.zeros(1, STATE)[0]
    rng = np.random.default_rng(1)
    dt, rate, b, sigma = 0.01, 0.2, 3.0 * math.pi / 180.0, math.radians(1.0)
    raw, fused, rates = [], [], []
    for k in range(4000):
        psi = (rate * k * dt + math.pi) % (2.0 * math.pi) - math.pi
        compass = psi + sigma * rng.standard_normal()
        heading, r = fused_reading(st, prm, compass, rate + b, dt)
        if k * dt >= 30.0:
            raw.append((compass - psi + math.pi) % (2.0 * math.pi) - math.pi)
            fused.append((heading - psi + math.pi) % (2.0 * math.pi) - math.pi)
            rates.append(r)
    assert np.std(raw) == pytest.approx(sigma, rel=0.1)
    assert np.sqrt(np.mean(np.square(fused))) < 0.2 * sigma
    assert np.mean(rates) == pytest.approx(rate, rel=0.02)
    with pytest.raises(ParameterError, match="fused_heading: true needs the estimator"):
        HeadingLockParams(fused_heading=True)


@pytest.mark.parametrize("bandwidth,exits", [(0.0, False), (0.3, True)],
                         ids=["no_estimator", "estimator"])
def test_a_3_deg_s_gyro_bias_holds_the_craft_at_its_start_without_the_estimator(
        world, bandwidth: float, exits: bool) -> None:
    """The paper's craft in s_turn with a 3 deg/s gyro bias: without the estimator the
    first saccade lock never releases (the heading held 2.17 deg off), the intersaccadic
    layer stays inhibited and the craft never leaves its start; with it (and the fused
    heading) it flies out of the corridor."""
    from hovercraft_autopilot.autopilot import AutopilotParams
    from hovercraft_autopilot.heading_lock import HeadingLockParams

    sp = SimParams(disturbances=DisturbanceParams(gyro_bias=3.0 * math.pi / 180.0))
    ap = AutopilotParams(heading_lock=HeadingLockParams(
        gyro_bias_bandwidth=bandwidth, fused_heading=bandwidth > 0.0))
    r = fly(world, START, seed=3, duration=60.0, sim_params=sp, autopilot_params=ap)
    assert (r.outcome == "exited") == exits, r.outcome
    if not exits:
        assert r.outcome == "timed_out" and r.mean_speed < 0.01, r.mean_speed
