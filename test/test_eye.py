"""The eye: Eq. 2 against closed forms, and the LMS black box against its definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hovercraft_autopilot.facets import FACET_AZIMUTHS
from hovercraft_sim.sim.eye import (
    Eye,
    EyeParams,
    Reading,
    delta_phi,
    lms_readings,
    of_band,
    theoretical_of,
)

DEG = math.pi / 180.0
AZ = np.asarray(FACET_AZIMUTHS)


def corridor_distances(d_left: float, d_right: float) -> np.ndarray:
    """Distances along each facet to two walls parallel to the heading (closed form)."""
    return np.where(AZ > 0, d_left / np.abs(np.sin(AZ)), d_right / np.abs(np.sin(AZ)))


def test_eq2_straight_corridor_closed_form() -> None:
    v, dl, dr = 0.48, 0.69, 0.31
    of = theoretical_of(corridor_distances(dl, dr), v, 0.0, 0.0, AZ)
    # A wall parallel to the motion: omega_phi = V sin^2(phi) / d, + on the left, - on the right.
    expected = np.where(AZ > 0, v * np.sin(AZ) ** 2 / dl, -v * np.sin(AZ) ** 2 / dr)
    np.testing.assert_allclose(of, expected, rtol=1e-12)
    # K_phi = 1 / sin^2 phi makes every facet of one side read V / d (the reason for Eq. 4).
    np.testing.assert_allclose(np.abs(of) / np.sin(AZ) ** 2,
                               np.where(AZ > 0, v / dl, v / dr), rtol=1e-12)


def test_eq2_rotation_and_side_speed() -> None:
    of = theoretical_of(corridor_distances(0.5, 0.5), 0.0, 0.1, 0.3, AZ)
    expected = -0.3 - 0.1 * np.cos(AZ) * np.abs(np.sin(AZ)) / 0.5
    np.testing.assert_allclose(of, expected, rtol=1e-12)
    nothing = theoretical_of(np.full(8, np.inf), 1.0, 0.0, 0.2, AZ)
    np.testing.assert_allclose(nothing, -0.2)


def test_table_iii_inter_receptor_angles_and_bands() -> None:
    p = EyeParams()
    table = {90: (3.50, 25, 350), 45: (2.50, 18, 250), 30: (1.75, 13, 175), 15: (0.91, 7, 91)}
    for az, (dphi, lo, hi) in table.items():
        assert math.degrees(delta_phi(az * DEG, p)) == pytest.approx(dphi, abs=0.03)
        band = of_band(az * DEG, p)
        assert math.degrees(band[1]) == pytest.approx(hi, rel=0.015)
        assert math.degrees(band[0]) == pytest.approx(lo, abs=0.6)   # the table rounds these


def test_noise_statistics_match_the_definition() -> None:
    p = EyeParams(quantum=0.0)
    eye = Eye(p, seed=3)
    omega = eye.dphi / 40e-3            # Delta_t = 40 ms: mid-band for every facet
    true = np.where(AZ > 0, omega, -omega)
    dts = []
    for _ in range(5000):
        reading, status = eye.measure(true)
        assert np.all(status == Reading.OK)
        dts.append(eye.dphi / reading)
    dts = np.asarray(dts)
    dt_true = eye.dphi / omega
    np.testing.assert_allclose(dts.mean(axis=0), dt_true, atol=4 * 0.55e-3 / math.sqrt(5000))
    np.testing.assert_allclose(dts.std(axis=0), 0.55e-3, rtol=0.05)


def test_quantisation_gives_multiples_of_half_a_millisecond() -> None:
    eye = Eye(EyeParams(noise_sigma=0.0), seed=0)
    true = np.where(AZ > 0, 1.1, -1.1)
    reading, _ = eye.measure(true)
    dt_meas = eye.dphi / reading
    np.testing.assert_allclose(dt_meas / 0.5e-3, np.round(dt_meas / 0.5e-3), atol=1e-9)
    np.testing.assert_allclose(dt_meas, np.round(eye.dphi / 1.1 / 0.5e-3) * 0.5e-3, atol=1e-12)


def test_out_of_band_readings() -> None:
    eye = Eye(EyeParams(noise_sigma=0.0), seed=0)
    top = eye.dphi / 10e-3
    bottom = eye.dphi / 140e-3
    fast, st = eye.measure(np.where(AZ > 0, 1.5, -1.5) * top)
    np.testing.assert_allclose(fast, top)
    assert np.all(st == Reading.TOO_FAST)
    slow, st = eye.measure(np.where(AZ > 0, 0.5, -0.5) * bottom)
    assert np.all(slow == 0.0) and np.all(st == Reading.TOO_SLOW)
    null, st = eye.measure(np.where(AZ > 0, -1.0, 1.0))          # back-to-front on both sides
    assert np.all(null == 0.0) and np.all(st == Reading.NULL_DIRECTION)


def test_seeded_eye_is_reproducible_and_seeds_differ() -> None:
    true = np.where(AZ > 0, 1.0, -1.0)
    a = [Eye(seed=7).measure(true)[0] for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
    b = Eye(seed=8).measure(true)[0]
    assert not np.array_equal(a[0], b)


def test_variance_is_first_order_propagation() -> None:
    eye = Eye()
    reading = np.full(8, 1.0)
    var = eye.variance(reading)
    expected = (1.0 / eye.dphi) ** 2 * (0.55e-3 ** 2 + 0.5e-3 ** 2 / 12)
    np.testing.assert_allclose(var, expected)


def test_the_eye_record_holds_every_constant_by_its_name() -> None:
    """EYE is declared from EyeParams: every field of it, and the facets' constants; the
    record of parameters with a distinct value in each field gives each back by name."""
    from dataclasses import fields

    from hovercraft_sim.sim.eye import EYE, EYE_FACETS

    assert EYE.names == EYE_FACETS + tuple(f.name for f in fields(EyeParams))
    p = EyeParams(delta_phi_90=0.07, noise_sigma=0.6e-3, quantum=0.4e-3, dt_min=11e-3,
                  dt_max=130e-3, refresh_rate=13.0, max_range=19.0)
    eye = Eye(p)
    rec = eye.record()
    values = [float(rec[f.name]) for f in fields(EyeParams)]
    assert len(set(values)) == len(values)
    for f in fields(EyeParams):
        assert rec[f.name] == getattr(p, f.name), f.name
    np.testing.assert_array_equal(rec["azimuth"], FACET_AZIMUTHS)
    np.testing.assert_array_equal(rec["sin_az"], np.sin(FACET_AZIMUTHS))
    np.testing.assert_array_equal(rec["cos_az"], np.cos(FACET_AZIMUTHS))
    np.testing.assert_array_equal(rec["dphi"], eye.dphi)
    np.testing.assert_array_equal(rec["preferred"], eye.preferred)


def test_one_eye_refresh_reads_its_records_by_name() -> None:
    """eye_readings with the eye's constants in a record of the reverse field order gives
    the same readings, and they are the LMS black box's of Eq. 2's flows."""
    from hovercraft_sim.sim.eye import EYE, REFRESH
    from hovercraft_sim.sim.simulator import eye_readings

    eye = Eye(EyeParams())
    rec = eye.record()
    other = np.zeros(1, np.dtype([(n, EYE.fields[n][0]) for n in reversed(EYE.names)]))[0]
    for name in EYE.names:
        other[name] = rec[name]
    rays = [np.zeros(1, REFRESH)[0] for _ in range(2)]
    noise = np.random.default_rng(4).standard_normal(8)
    for r, e in zip(rays, (rec, other), strict=True):
        r["distances"] = np.linspace(0.3, 1.2, 8)
        r["seen"] = 1
        eye_readings(r, 0.4, 0.05, 0.3, noise, e)
    for name in ("true_of", "of", "of_status"):
        np.testing.assert_array_equal(rays[0][name], rays[1][name])
    true_of = theoretical_of(rays[0]["distances"], 0.4, 0.05, 0.3, np.asarray(FACET_AZIMUTHS))
    np.testing.assert_allclose(rays[0]["true_of"], true_of, rtol=1e-15)
    expected, status = lms_readings(true_of, noise, eye.dphi, eye.preferred, EyeParams())
    np.testing.assert_array_equal(rays[0]["of"], expected.astype(np.float32))
    np.testing.assert_array_equal(rays[0]["of_status"], status)


def test_the_eye_schedule_is_one_rule_for_one_tick_and_for_many() -> None:
    """At 12 Hz on a 100 Hz control grid the eye refreshes at ticks 0, 9, 17, 25, 34, ...:
    exactly 12 a second; the rule for an array of ticks is the rule for each tick."""
    from hovercraft_sim.sim.simulator import SimParams, eye_ratio, eye_refreshes

    ratio = eye_ratio(SimParams())
    k = np.arange(1000)
    many = eye_refreshes(k, ratio)
    assert list(np.flatnonzero(many[:40])) == [0, 9, 17, 25, 34]
    assert many.sum() == 120
    assert [bool(eye_refreshes(int(j), ratio)) for j in k] == many.tolist()


def test_the_noise_streams_of_a_seed_are_the_simulators() -> None:
    """The simulator draws its gyro's, compass' and eye's noise from noise_streams(seed) as
    sensor_draws and eye_draws draw them for many ticks at once."""
    from hovercraft_sim.sim.simulator import (
        SENSOR_DRAWS,
        SimParams,
        Simulator,
        eye_draws,
        noise_streams,
        sensor_draws,
    )
    from hovercraft_sim.world import StartPose, load_world

    sp = SimParams(gyro_noise=0.01, compass_noise=0.02)
    world = load_world("bend45")
    sim = Simulator(world, StartPose(0.5, 0.5, 0.0, 0.0), sp, seed=11)
    eye_rng, sensor_rng = noise_streams(11)
    z = sensor_draws(sensor_rng, sp.gyro_noise, sp.compass_noise, np.zeros(3, SENSOR_DRAWS))
    sim_draws = [(sim._rng.standard_normal(), sim._rng.standard_normal()) for _ in range(3)]
    assert sim_draws == [(r["z_gyro"], r["z_compass"]) for r in z]
    np.testing.assert_array_equal(eye_draws(eye_rng, np.zeros((2, 8))),
                                  sim.eye.rng.standard_normal((2, 8)))
    only_compass = sensor_draws(noise_streams(11)[1], 0.0, 0.02, np.zeros(2, SENSOR_DRAWS))
    assert (only_compass["z_gyro"] == 0.0).all()
    assert only_compass["z_compass"].tolist() == [z["z_gyro"][0], z["z_compass"][0]]
