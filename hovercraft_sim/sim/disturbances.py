"""A craft that is not ideal: named disturbances and sensor faults of the simulator.

The paper's hovercraft is an ideal one: exact mass and gains, a full battery for ever,
thrust that follows its command at once, an eye whose only faults are Table III's noise and
quantisation, a perfect gyro and compass and no wind (section 2.2: "the wind will be not
considered").  :class:`DisturbanceParams` names every departure from it that the simulator
can fly with, each a parameter of its own with its unit and range, and every one **off by
default**: with the defaults a flight is the paper's craft's, bit for bit
(test/test_golden.py).  :class:`~hovercraft_sim.sim.simulator.SimParams` holds one (field
``disturbances``), so that the fleet (``fly_fleet``), the batch runner (``fly``,
``hovercraft run``) and the simulator node (ROS parameters ``disturbances.<name>``, the
parameter file's ``simulator`` section) all fly them.

:data:`DISTURBANCES` is the table a command iterates (``hovercraft tolerance``): name ->
:class:`Disturbance` (unit, the range issue #27 asks to explore, a one-line description,
the :class:`DisturbanceParams` field).  The range of the table is the one to sweep; the
range a field accepts (its ``param`` bounds) is wider, the physically meaningful one.

Models (SI inside; degrees only at the edge):

* craft: ``mass_scale``, ``inertia_scale`` and ``friction_scale`` multiply m, J and the surge
  and sway friction zeta of Eq. 1 (the yaw friction mu = J / tau_psi follows J, so Table
  II's tau_psi is kept); ``thrust_gain_left`` and ``thrust_gain_right`` multiply the thrust
  of the two rear thrusters, which make u_f (common mode) and u_psi (differential): left
  ``K_T U (u_f - u_psi)``, right ``K_T U (u_f + u_psi)``, so that F_x = K_T U ((g_l + g_r)
  u_f + (g_r - g_l) u_psi) and T_z = r K_T U ((g_r - g_l) u_f + (g_l + g_r) u_psi): an
  asymmetric pair yaws the craft as it pushes; ``thrust_gain_lateral`` multiplies the
  lateral thrusters' F_y.  ``thruster_lag``: each thrust follows its command through a
  first-order lag of that time constant (exact over each 0.5 ms integration step).
  ``battery_start`` / ``battery_end`` / ``battery_duration``: U_batt of Eq. 1 falls
  linearly from the start voltage to the end one over the duration (then stays), every
  thrust scaled by U(t) / U_batt (the autopilot keeps its nominal U_batt: it does not
  know); 0 V: off.
* eye: ``eye_drop_rate``: each facet's reading of a refresh is lost with that probability
  (the autopilot keeps the facet's last delivered reading, as a subscriber that got no new
  message does); ``eye_fail_facet`` (``none``, a facet name of
  :data:`~hovercraft_autopilot.facets.FACET_NAMES`, or ``all``) fails from
  ``eye_fail_time`` on as ``eye_fail_mode`` says (``stuck_zero``: reads 0, "no flow";
  ``stuck_last``: repeats its last reading), unless ``eye_failure`` names one of the
  failure types below, which then applies to that facet from ``eye_failure_time``;
  ``eye_latency``: every reading is that of the rays cast from the craft's state that long
  before (rounded to control periods); ``eye_azimuth_error``: the facets look off their
  nominal azimuths (the autopilot does not know): with ``eye_azimuth_facet`` ``all`` each
  by its own seeded uniform draw within +-the error, with a facet's name that facet alone
  by +the error exactly.
* gyro: ``gyro_bias`` (constant), ``gyro_random_walk`` (a bias that walks: its increment
  over a control period T is N(0, (sigma sqrt(T))^2), sigma in rad/s/sqrt(s)),
  ``gyro_noise`` (white, std per reading; adds to ``SimParams.gyro_noise``, from a stream of
  its own).  compass: ``compass_noise`` (white, std), ``compass_bias``: a steel beam's pull,
  reached linearly over the first ``compass_bias_distance`` metres of the path flown (0 m:
  from the start).
* air: ``wind_force`` [N], a steady force on the hull blowing towards ``wind_direction``
  (world frame, counter-clockwise from east), and gusts of ``gust_force`` [N, std per
  world axis] with time constant ``gust_time_constant``: first-order filtered Gaussian
  noise, the discrete Ornstein-Uhlenbeck process g_(k+1) = g_k e^(-T/tau) + sigma
  sqrt(1 - e^(-2T/tau)) z_k (exact at the control period T, stationary from the start).
  This is the first-order approximation of the Dryden turbulence model (MIL-F-8785C,
  "Flying Qualities of Piloted Airplanes", 1980; MIL-HDBK-1797, 1997), whose longitudinal
  spectrum is exactly first order; its scales (tau = L / V for a length scale L flown
  through at speed V) are those of aircraft, not of a room, so tau is a parameter here.
  The force is turned into the body frame with the heading at the start of each control
  period.  It acts at the hull's centre of pressure, ``wind_arm`` metres ahead of the
  centre of mass on the body's x axis (behind for a negative arm), so that its lateral
  component F_s makes a yaw moment T_z = arm F_s; with the default 0 the centre of
  pressure is assumed at the centre of mass (a symmetric hull, no moment: the paper has no
  wind at all).  A centre of pressure behind the centre of mass turns the bow into the
  wind (weathervane stable), one ahead of it turns the bow away.
* failure types of PX4's failure injection (``failure`` / ``failure_time`` per sensor, for
  the gyro, the compass and the facets ``eye_fail_facet`` names), from the failure time on:
  ``off``: no reading, NaN (what the autopilot's input guards see); ``stuck``: the last
  reading before the failure, for ever; ``garbage``: uniform random within the sensor's
  range (gyro +-:data:`GYRO_RANGE`, compass [-pi, pi), a facet [0, its band's top
  Delta_phi / dt_min]); ``wrong``: the reading plus the sensor's ``failure_offset``;
  ``slow``: the reading refreshes only every ``failure_slowdown``-th time (held between);
  ``delayed``: the reading is the one of ``failure_delay`` seconds before (rounded to
  control periods; a facet's to eye refreshes, at least one for a delay above 0);
  ``intermittent``: each reading is lost with probability 1/2 (the last delivered one is
  held).

Every random disturbance draws from its own numpy stream, seeded by the flight's seed and a
fixed key of its own (:data:`STREAMS`, :func:`disturbance_streams`), so that turning one on
changes no other draw and a seed gives the same flight bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.params import param, validate

DEG = math.pi / 180.0
#: the failure types (PX4's failure injection), ``none`` first: a sensor that does not fail
FAILURES: tuple[str, ...] = ("none", "off", "stuck", "garbage", "wrong", "slow", "delayed",
                             "intermittent")
#: the simple facet failures of ``eye_fail_mode``
EYE_FAIL_MODES: tuple[str, ...] = ("stuck_zero", "stuck_last")
#: what ``eye_fail_facet`` and ``eye_azimuth_facet`` accept: none, a facet name, or all
FACET_CHOICES: tuple[str, ...] = ("none", *FACET_NAMES, "all")
#: [rad/s] a garbage gyro reads uniformly within +-this (500 deg/s, a MEMS gyro's range)
GYRO_RANGE = 500.0 * DEG
#: control periods of the past states kept for ``eye_latency`` and the ``delayed`` failures
DELAY_RING = 64


@dataclass(frozen=True)
class DisturbanceParams:
    """Every departure from the paper's ideal craft; the defaults are the ideal craft (every
    disturbance off).  SI units; the module docstring gives each model."""

    # -- craft ------------------------------------------------------------------------------
    mass_scale: float = param(1.0, "mass m of Eq. 1 times this", "", 0.1, 10.0)
    inertia_scale: float = param(1.0, "moment of inertia J of Eq. 1c times this (the yaw "
                                 "friction mu = J / tau_psi follows)", "", 0.1, 10.0)
    friction_scale: float = param(1.0, "surge and sway friction zeta of Eqs. 1a-1b times this",
                                  "", 0.1, 10.0)
    thrust_gain_left: float = param(1.0, "thrust of the left rear thruster times this", "",
                                    0.0, 2.0)
    thrust_gain_right: float = param(1.0, "thrust of the right rear thruster times this", "",
                                     0.0, 2.0)
    thrust_gain_lateral: float = param(1.0, "thrust of the lateral thrusters (F_y) times this",
                                       "", 0.0, 2.0)
    thruster_lag: float = param(0.0, "time constant of the thrusters' first-order lag (0: "
                                "thrust follows the command at once)", "s", 0.0, 1.0)
    battery_start: float = param(0.0, "battery voltage at the start of the flight, falling "
                                 "linearly to battery_end (0: off, U_batt of Eq. 1)", "V",
                                 0.0, 100.0)
    battery_end: float = param(0.0, "battery voltage after battery_duration (0: "
                               "battery_start's)", "V", 0.0, 100.0)
    battery_duration: float = param(60.0, "time over which the battery falls from "
                                    "battery_start to battery_end", "s", 1e-3, 1e6)
    # -- eye --------------------------------------------------------------------------------
    eye_drop_rate: float = param(0.0, "probability that a facet's reading of a refresh is "
                                 "lost (the last one is held)", "", 0.0, 1.0)
    eye_fail_facet: str = param("none", "facet that fails (none, a facet name such as "
                                "left_45, or all)")
    eye_fail_mode: str = param("stuck_zero", "how eye_fail_facet fails when eye_failure is "
                               "none: stuck_zero (reads 0) or stuck_last (repeats its last "
                               "reading)")
    eye_fail_time: float = param(0.0, "flight time at which eye_fail_facet fails", "s",
                                 0.0, 1e6)
    eye_latency: float = param(0.0, "age of the state the eye's readings are of (rounded to "
                               "control periods)", "s", 0.0, 0.5)
    eye_azimuth_error: float = param(0.0, "error of the facets' azimuths: each a seeded "
                                     "uniform draw within +-this, or eye_azimuth_facet's "
                                     "alone by +this", "rad", 0.0, 0.5)
    eye_azimuth_facet: str = param("all", "facet whose azimuth is off by +eye_azimuth_error "
                                   "(a facet name), or all (each by its own draw)")
    # -- gyro and compass -------------------------------------------------------------------
    gyro_bias: float = param(0.0, "constant bias of the gyro", "rad/s", -1.0, 1.0)
    gyro_random_walk: float = param(0.0, "gyro bias random walk: std of its growth per "
                                    "square root of time", "rad/s/sqrt(s)", 0.0, 1.0)
    gyro_noise: float = param(0.0, "std of white noise on the gyro (its own stream, added "
                              "to SimParams.gyro_noise's)", "rad/s", 0.0, 10.0)
    compass_noise: float = param(0.0, "std of white noise on the compass (its own stream, "
                                 "added to SimParams.compass_noise's)", "rad", 0.0, 1.0)
    compass_bias: float = param(0.0, "compass bias reached over compass_bias_distance of the "
                                "path flown (a steel beam's pull)", "rad", -math.pi, math.pi)
    compass_bias_distance: float = param(0.0, "path over which compass_bias grows linearly "
                                         "(0: the whole bias from the start)", "m", 0.0, 1e6)
    # -- air --------------------------------------------------------------------------------
    wind_force: float = param(0.0, "steady wind force on the hull", "N", 0.0, 10.0)
    wind_direction: float = param(0.0, "direction the wind blows towards, world frame, "
                                  "counter-clockwise from east", "rad", -math.pi, math.pi)
    gust_force: float = param(0.0, "std of the gusts' force on each world axis (first-order "
                              "Dryden / Ornstein-Uhlenbeck)", "N", 0.0, 10.0)
    gust_time_constant: float = param(1.0, "time constant of the gusts", "s", 1e-3, 1e3)
    wind_arm: float = param(0.0, "centre of pressure of the wind and the gusts ahead of the "
                            "centre of mass on the body's x axis (negative: behind), the "
                            "arm of their yaw moment (0: no moment)", "m", -1.0, 1.0)
    # -- failure injection (PX4's failure types) --------------------------------------------
    gyro_failure: str = param("none", "gyro failure type: none, off, stuck, garbage, wrong, "
                              "slow, delayed or intermittent")
    gyro_failure_time: float = param(0.0, "flight time at which gyro_failure starts", "s",
                                     0.0, 1e6)
    gyro_failure_offset: float = param(0.2, "offset of a wrong gyro", "rad/s", -10.0, 10.0)
    compass_failure: str = param("none", "compass failure type: none, off, stuck, garbage, "
                                 "wrong, slow, delayed or intermittent")
    compass_failure_time: float = param(0.0, "flight time at which compass_failure starts",
                                        "s", 0.0, 1e6)
    compass_failure_offset: float = param(0.5, "offset of a wrong compass", "rad",
                                          -math.pi, math.pi)
    eye_failure: str = param("none", "failure type of eye_fail_facet: none (eye_fail_mode "
                             "applies), off, stuck, garbage, wrong, slow, delayed or "
                             "intermittent")
    eye_failure_time: float = param(0.0, "flight time at which eye_failure starts", "s",
                                    0.0, 1e6)
    eye_failure_offset: float = param(1.0, "offset of a wrong facet", "rad/s", -100.0, 100.0)
    failure_slowdown: int = param(4, "a slow sensor refreshes every this many times", "",
                                  2, 1000)
    failure_delay: float = param(0.05, "age of a delayed sensor's readings (rounded to "
                                 "control periods)", "s", 0.0, 0.5)

    def __post_init__(self) -> None:
        validate(self)
        owner = type(self).__name__
        for name, choices in (("eye_fail_facet", FACET_CHOICES),
                              ("eye_azimuth_facet", FACET_CHOICES[1:]),
                              ("eye_fail_mode", EYE_FAIL_MODES),
                              ("gyro_failure", FAILURES), ("compass_failure", FAILURES),
                              ("eye_failure", FAILURES)):
            value = getattr(self, name)
            if value not in choices:
                raise ParameterError(f"{owner}.{name}: {value!r} is not one of "
                                     f"{', '.join(choices)}")
        if isinstance(self.failure_slowdown, bool) or not isinstance(self.failure_slowdown,
                                                                     int):
            raise ParameterError(f"{owner}.failure_slowdown: expected an integer, got "
                                 f"{self.failure_slowdown!r}")
        if self.eye_failure != "none" and self.eye_fail_facet == "none":
            raise ParameterError(f"{owner}.eye_failure: {self.eye_failure!r} needs a facet "
                                 "(eye_fail_facet is none)")

    def active(self) -> tuple[str, ...]:
        """The names of the disturbances that differ from the ideal craft (the table's
        names whose field is not at its default)."""
        default = DisturbanceParams()
        return tuple(name for name, d in DISTURBANCES.items()
                     if getattr(self, d.field) != getattr(default, d.field))

    @property
    def ideal(self) -> bool:
        """Whether every disturbance is off (the paper's craft)."""
        return self == IDEAL


class Disturbance(NamedTuple):
    """One row of :data:`DISTURBANCES`: the unit of its value (SI), the range issue #27 asks
    to explore (lo, hi; for a text field the values to try), a one-line description, the
    :class:`DisturbanceParams` field it sets, and ``needs``: for a row that only shapes
    another disturbance (a direction, a time constant, a failure's time), the
    :data:`DISTURBANCES` name that must be on too for it to change a flight (empty: none;
    a sweep sets that one as well)."""

    unit: str
    range: tuple
    description: str
    field: str
    needs: str = ""


def _row(name: str, lo, hi=None, needs: str = "") -> tuple[str, Disturbance]:
    f = next(f for f in fields(DisturbanceParams) if f.name == name)
    spec = f.metadata["spec"]
    rng = tuple(lo) if hi is None else (lo, hi)
    return name, Disturbance(spec.unit, rng, spec.description, name, needs)


#: name -> :class:`Disturbance`: every disturbance a command can sweep, with the range of
#: issue #27 (SI: the degrees of the issue converted here once)
DISTURBANCES: dict[str, Disturbance] = dict((
    _row("mass_scale", 0.8, 1.2),
    _row("inertia_scale", 0.8, 1.2),
    _row("friction_scale", 0.7, 1.3),
    _row("thrust_gain_left", 0.9, 1.1),
    _row("thrust_gain_right", 0.9, 1.1),
    _row("thrust_gain_lateral", 0.9, 1.1),
    _row("thruster_lag", 0.0, 0.1),
    _row("battery_start", 7.0, 8.4),
    _row("battery_end", 7.0, 8.4, needs="battery_start"),
    _row("battery_duration", 30.0, 120.0, needs="battery_start"),
    _row("eye_drop_rate", 0.0, 0.3),
    _row("eye_fail_facet", FACET_CHOICES),
    _row("eye_fail_mode", EYE_FAIL_MODES, needs="eye_fail_facet"),
    _row("eye_fail_time", 0.0, 60.0, needs="eye_fail_facet"),
    _row("eye_latency", 0.0, 0.08),
    _row("eye_azimuth_error", 0.0, 5.0 * DEG),
    _row("eye_azimuth_facet", FACET_CHOICES[1:], needs="eye_azimuth_error"),
    _row("gyro_bias", 0.0, 3.0 * DEG),
    _row("gyro_random_walk", 0.0, 0.1 * DEG),
    _row("gyro_noise", 0.0, 1.0 * DEG),
    _row("compass_noise", 0.0, 5.0 * DEG),
    _row("compass_bias", 0.0, 15.0 * DEG),
    _row("compass_bias_distance", 0.0, 10.0, needs="compass_bias"),
    _row("wind_force", 0.0, 0.1),
    _row("wind_direction", -math.pi, math.pi, needs="wind_force"),
    _row("gust_force", 0.0, 0.05),
    _row("gust_time_constant", 0.2, 5.0, needs="gust_force"),
    _row("wind_arm", -0.05, 0.05, needs="wind_force"),
    _row("gyro_failure", FAILURES),
    _row("gyro_failure_time", 0.0, 60.0, needs="gyro_failure"),
    _row("gyro_failure_offset", -0.2, 0.2, needs="gyro_failure"),
    _row("compass_failure", FAILURES),
    _row("compass_failure_time", 0.0, 60.0, needs="compass_failure"),
    _row("compass_failure_offset", -0.5, 0.5, needs="compass_failure"),
    _row("eye_failure", FAILURES, needs="eye_fail_facet"),
    _row("eye_failure_time", 0.0, 60.0, needs="eye_failure"),
    _row("eye_failure_offset", -1.0, 1.0, needs="eye_failure"),
    _row("failure_slowdown", 2, 10, needs="gyro_failure"),
    _row("failure_delay", 0.0, 0.1, needs="gyro_failure"),
))

#: the ideal craft: every disturbance off
IDEAL = DisturbanceParams()

#: the random streams of the disturbances, each with the fixed key that seeds it together
#: with the flight's seed (:func:`disturbance_streams`): keys far from the eye's and the
#: sensors' (0 and 1, :func:`~hovercraft_sim.sim.simulator.noise_streams`)
STREAMS: dict[str, int] = {
    "eye_azimuth": 1001,       #: 8 uniform draws in [-1, 1), once a flight
    "eye_drop": 1002,          #: 8 uniform draws in [0, 1) a refresh
    "eye_failure": 1003,       #: 8 uniform draws in [0, 1) a refresh (garbage, intermittent)
    "gyro_random_walk": 1004,  #: a standard normal draw a control tick
    "gyro_noise": 1005,        #: a standard normal draw a control tick
    "compass_noise": 1006,     #: a standard normal draw a control tick
    "gust": 1007,              #: two standard normal draws a control tick (x, y)
    "gyro_failure": 1008,      #: a uniform draw in [0, 1) a control tick
    "compass_failure": 1009,   #: a uniform draw in [0, 1) a control tick
}


def disturbance_streams(seed: int) -> dict:
    """{stream name: numpy Generator} of a flight's seed ``seed``: PCG64 seeded by
    ``SeedSequence(seed, spawn_key=(key,))`` with each stream's fixed key of
    :data:`STREAMS`, so that no stream depends on another's use."""
    return {name: np.random.Generator(np.random.PCG64(
        np.random.SeedSequence(seed, spawn_key=(key,)))) for name, key in STREAMS.items()}


__all__ = ["DISTURBANCES", "FAILURES", "IDEAL", "STREAMS", "Disturbance",
           "DisturbanceParams", "disturbance_streams"]
