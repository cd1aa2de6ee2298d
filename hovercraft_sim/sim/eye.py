"""The hovercraft's eye: 8 local motion sensors (paper sections 2.3-2.4, Eq. 2-3, Table III).

Theoretical flow (Eq. 2), for a facet at azimuth phi (REP 103: + left) seeing a wall at
distance D_phi:

    omega_phi = -psi_dot + (V_f sin(phi) - V_s cos(phi)) / D_phi          [rad/s]

Each local motion sensor (LMS) is a black box of the time-of-travel type: two
photoreceptors Delta_phi apart, Delta_phi = Delta_phi_90 sin|phi| (Eq. 3), Delta_phi_90 =
3.5 deg; a contrast crosses them after Delta_t = Delta_phi / omega, and the sensor reports
Delta_phi / Delta_t_measured, where

* Gaussian noise N(0, sigma = 0.55 ms) is added to Delta_t,
* Delta_t is quantised to 0.5 ms (rounded to the nearest multiple),
* readings refresh at 12 Hz.

These are the paper's printed values, the defaults of :class:`EyeParams`.  Measurable band
(Table III): Delta_t in [10 ms, 140 ms], i.e. 25-350 deg/s at +-90 deg, 18-250 at +-45,
12.5-175 at +-30 and 6.5-91 at +-15 (the table rounds these).  Outside it
(documented choice, docs/model.md):

* the reading is the magnitude in the sensor's preferred direction, front-to-back image
  motion; flow in the null direction (back-to-front) or too slow (measured Delta_t over
  140 ms, including no wall in sight) reads 0.0: "no flow detected";
* too fast (measured Delta_t under 10 ms) saturates at the band's top, Delta_phi / 10 ms.

Each eye owns its random generator (numpy PCG64, seeded), so a seed fixes every reading.
The kernels read the eye's constants as one named record, :data:`EYE` (:meth:`Eye.record`),
and one refresh's rays and readings as another, :data:`REFRESH`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.facets import FACET_AZIMUTHS
from hovercraft_autopilot.params import param, validate

DEG = math.pi / 180.0


class Reading(IntEnum):
    """Status of one LMS reading."""

    OK = 0
    NULL_DIRECTION = 1   #: flow back-to-front (or exactly zero): reads 0
    TOO_SLOW = 2         #: measured Delta_t above the band: reads 0
    TOO_FAST = 3         #: measured Delta_t below the band: reads the band's top


@dataclass(frozen=True)
class EyeParams:
    """LMS black-box parameters; defaults from section 2.4 and Table III."""

    delta_phi_90: float = param(3.5 * DEG, "inter-receptor angle at +-90 deg (Eq. 3)", "rad",
                                1e-4, 0.5)
    noise_sigma: float = param(0.55e-3, "std of the Gaussian noise on Delta_t", "s", 0.0, 0.1)
    quantum: float = param(0.5e-3, "temporal resolution of Delta_t (0: none)", "s", 0.0, 0.1)
    dt_min: float = param(10e-3, "shortest measurable Delta_t (top of the OF band)", "s",
                          1e-5, 1.0)
    dt_max: float = param(140e-3, "longest measurable Delta_t (bottom of the OF band)", "s",
                          1e-4, 10.0)
    refresh_rate: float = param(12.0, "LMS refresh rate", "Hz", 0.1, 1000.0)
    max_range: float = param(20.0, "ray length beyond which no wall is seen", "m", 0.1, 1000.0)

    def __post_init__(self) -> None:
        validate(self)
        if self.dt_max <= self.dt_min:
            from hovercraft_autopilot.errors import ParameterError
            raise ParameterError(f"EyeParams.dt_max: {self.dt_max!r} must exceed dt_min "
                                 f"{self.dt_min!r}")


#: the facets' constants, 8 each: azimuth [rad], its sine and cosine, the inter-receptor
#: angle Delta_phi [rad] (Eq. 3) and the preferred direction (+1 left, -1 right)
EYE_FACETS = ("azimuth", "sin_az", "cos_az", "dphi", "preferred")
#: the eye's constants as the kernels read them: :data:`EYE_FACETS`, then every field of
#: :class:`EyeParams` by its name (SI units)
EYE = np.dtype([(name, np.float64, (8,)) for name in EYE_FACETS]
               + [(f.name, np.float64) for f in fields(EyeParams)])
#: one eye refresh of one craft: the rays' distances D_phi [m] and whether the first wall
#: along each is textured (``seen``, 1 or 0: numba has no boolean sub-arrays), then
#: Eq. 2's flows [rad/s] (``true_of``), the LMS readings [rad/s] (``of``) and their
#: :class:`Reading` (``of_status``)
REFRESH = np.dtype([("distances", np.float64, (8,)), ("seen", np.uint8, (8,)),
                    ("true_of", np.float64, (8,)), ("of", np.float64, (8,)),
                    ("of_status", np.int64, (8,))])


def delta_phi(azimuth: float, p: EyeParams) -> float:
    """Eq. 3: inter-receptor angle [rad] of the facet at ``azimuth`` [rad]."""
    return p.delta_phi_90 * abs(math.sin(azimuth))


def of_band(azimuth: float, p: EyeParams) -> tuple[float, float]:
    """(lowest, highest) measurable OF [rad/s] of the facet at ``azimuth``."""
    dphi = delta_phi(azimuth, p)
    return dphi / p.dt_max, dphi / p.dt_min


def theoretical_of(distances: np.ndarray, v_f: float, v_s: float, yaw_rate: float,
                   azimuths: np.ndarray) -> np.ndarray:
    """Eq. 2: signed OF [rad/s] (+ counter-clockwise) for facets at ``azimuths`` [rad]
    seeing walls at ``distances`` [m] (inf: nothing in sight, translational part 0).
    Broadcasts (a fleet's (N, 8) distances with (N, 1) speeds); :func:`flow` of each."""
    az = np.asarray(azimuths, dtype=float)
    d, vf, vs, r, sn, cs = np.broadcast_arrays(np.asarray(distances, dtype=float), v_f, v_s,
                                               yaw_rate, np.sin(az), np.cos(az))
    out = _flows(*(np.ascontiguousarray(a, dtype=float).ravel() for a in (d, vf, vs, r, sn, cs)))
    return out.reshape(d.shape)


@kernel
def flow(distance: float, v_f: float, v_s: float, yaw_rate: float, sin_az: float,
         cos_az: float) -> float:
    """Eq. 2 for one facet whose azimuth has sine ``sin_az`` and cosine ``cos_az``: the
    signed OF [rad/s] with a wall at ``distance`` [m] (not finite: no translational part),
    the body speeds [m/s] and the yaw rate [rad/s]."""
    inv = 1.0 / distance if math.isfinite(distance) else 0.0
    return -yaw_rate + (v_f * sin_az - v_s * cos_az) * inv


@kernel
def _flows(d: np.ndarray, vf: np.ndarray, vs: np.ndarray, r: np.ndarray, sn: np.ndarray,
           cs: np.ndarray) -> np.ndarray:
    out = np.empty(d.shape[0])
    for i in range(d.shape[0]):
        out[i] = flow(d[i], vf[i], vs[i], r[i], sn[i], cs[i])
    return out


def lms_readings(true_of: np.ndarray, noise: np.ndarray, dphi: np.ndarray,
                 preferred: np.ndarray, p: EyeParams) -> tuple[np.ndarray, np.ndarray]:
    """The LMS black box as a pure function: readings [rad/s] (>= 0) and their
    :class:`Reading` status for signed theoretical flows ``true_of`` [rad/s] (Eq. 2), given
    standard normal draws ``noise`` (scaled here by ``p.noise_sigma``), the facets'
    inter-receptor angles ``dphi`` [rad] and preferred directions ``preferred`` (+1 left,
    -1 right).  Any leading shape: the last axis is the facets' (one eye, or a fleet's);
    :func:`lms_reading` of each."""
    f, z, a, b = np.broadcast_arrays(np.asarray(true_of, dtype=float), noise, dphi, preferred)
    flat = [np.ascontiguousarray(v, dtype=float).ravel() for v in (f, z, a, b)]
    out, status = _readings(*flat, p.noise_sigma, p.quantum, p.dt_min, p.dt_max)
    return out.reshape(f.shape), status.reshape(f.shape)


@kernel
def lms_reading(true_of: float, noise: float, dphi: float, preferred: float, sigma: float,
                quantum: float, dt_min: float, dt_max: float) -> tuple[float, int]:
    """One LMS (the module docstring's black box): its reading [rad/s] (>= 0) and its
    :class:`Reading` status for the signed flow ``true_of`` [rad/s], the standard normal
    draw ``noise``, the inter-receptor angle ``dphi`` [rad] and the preferred direction
    (+1 left, -1 right); ``sigma``, ``quantum``, ``dt_min``, ``dt_max`` [s]: the
    :class:`EyeParams` fields ``noise_sigma``, ``quantum``, ``dt_min``, ``dt_max``."""
    magnitude = true_of * preferred
    if not magnitude > 0.0:
        return 0.0, 1                      # Reading.NULL_DIRECTION
    dt_meas = dphi / magnitude + noise * sigma
    if quantum > 0.0 and math.isfinite(dt_meas):
        dt_meas = np.rint(dt_meas / quantum) * quantum
    if dt_meas > dt_max:
        return 0.0, 2                      # Reading.TOO_SLOW
    if dt_meas < dt_min:
        return dphi / dt_min, 3            # Reading.TOO_FAST
    return dphi / dt_meas, 0               # Reading.OK


@kernel
def _readings(f: np.ndarray, z: np.ndarray, a: np.ndarray, b: np.ndarray, sigma: float,
              quantum: float, dt_min: float, dt_max: float) -> tuple[np.ndarray, np.ndarray]:
    out = np.empty(f.shape[0])
    status = np.empty(f.shape[0], dtype=np.int8)
    for i in range(f.shape[0]):
        v, st = lms_reading(f[i], z[i], a[i], b[i], sigma, quantum, dt_min, dt_max)
        out[i] = v
        status[i] = st
    return out, status


class Eye:
    """8 LMSs with their own seeded random generator."""

    def __init__(self, params: EyeParams | None = None, seed: int | None = 0,
                 azimuths: tuple[float, ...] = FACET_AZIMUTHS,
                 rng: np.random.Generator | None = None) -> None:
        """``seed`` seeds the eye's generator, unless ``rng`` gives it."""
        self.params = params or EyeParams()
        self.azimuths = np.asarray(azimuths, dtype=float)
        self.preferred = np.where(self.azimuths >= 0.0, 1.0, -1.0)   # left +, right -
        self.dphi = self.params.delta_phi_90 * np.abs(np.sin(self.azimuths))
        self.rng = rng if rng is not None else np.random.Generator(np.random.PCG64(seed))
        self.top = self.dphi / self.params.dt_min       # [rad/s] saturation value

    def record(self) -> np.void:
        """The eye's constants as the kernels read them (:data:`EYE`), each by name."""
        rec = np.zeros(1, EYE)[0]
        facets = {"azimuth": self.azimuths, "sin_az": np.sin(self.azimuths),
                  "cos_az": np.cos(self.azimuths), "dphi": self.dphi,
                  "preferred": self.preferred}
        for name in EYE_FACETS:
            rec[name] = facets[name]
        for f in fields(EyeParams):
            rec[f.name] = getattr(self.params, f.name)
        return rec

    def measure(self, true_of: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """LMS readings [rad/s] (>= 0) and their :class:`Reading` status for the signed
        theoretical flows ``true_of`` (Eq. 2).  Draws one noise sample per facet."""
        true_of = np.asarray(true_of, dtype=float)
        noise = self.rng.standard_normal(len(true_of))
        return lms_readings(true_of, noise, self.dphi, self.preferred, self.params)

    def variance(self, reading: np.ndarray) -> np.ndarray:
        """First-order variance [(rad/s)^2] of each reading from the Delta_t noise:
        d omega / d Delta_t = -omega^2 / Delta_phi, plus the quantisation's q^2 / 12."""
        p = self.params
        sigma_t2 = p.noise_sigma ** 2 + p.quantum ** 2 / 12.0
        return (np.asarray(reading) ** 2 / self.dphi) ** 2 * sigma_t2
