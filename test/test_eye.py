"""The eye: Eq. 2 against closed forms, and the LMS black box against its definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hovercraft_autopilot.facets import FACET_AZIMUTHS
from hovercraft_sim.sim.eye import Eye, EyeParams, Reading, delta_phi, of_band, theoretical_of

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
