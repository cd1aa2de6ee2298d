"""The simulated hovercraft in its world: dynamics, eye, gyro and compass on a fixed schedule.

Time is counted in control ticks k of the control period (:attr:`SimParams.control_rate`).
At each tick the simulator offers a :class:`SensorFrame` (gyro, compass, and the 8 LMS
readings when the eye refreshes), then integrates the dynamics over the period with the
command held (:meth:`Simulator.step`).  The eye refreshes on this grid
(:func:`eye_refreshes`): at tick k when floor(k f_eye / f_ctrl) advances (at the paper's
12 Hz and a 100 Hz control: ticks 0, 9, 17, 25, 34, ..., exactly f_eye refreshes per
second, each within one control period of its ideal time).  Stamps are integer
nanoseconds ``clock_origin + k * control_period``; the origin's default is not zero
because ROS reads a zero stamp as "unset".

The rules of a flight's sensing live here once, for this class (the ``simulator`` ROS
node, the stepped flights) and the compiled flight loop (:mod:`hovercraft_sim.sim.fleet.loop`)
alike: the noise streams of a seed (:func:`noise_streams`, :func:`sensor_draws`,
:func:`eye_draws`), the eye's schedule (:func:`eye_ratio`, :func:`eye_refreshes`), the
sensors' kernels (:func:`gyro_compass`, :func:`eye_readings`), the command a period
integrates (:func:`held_command`) and the outcome's order (:func:`outcome_code`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.thrusters import ZERO, Command
from hovercraft_autopilot.timing import NS_PER_S, ns_to_seconds
from hovercraft_sim.sim.disturbances import (
    DELAY_RING,
    IDEAL,
    DisturbanceParams,
    disturbance_streams,
)
from hovercraft_sim.sim.disturbed import (
    DIST_REFRESH,
    DIST_TICK,
    advance_disturbed,
    azimuth_errors,
    battery_voltage,
    craft_params,
    delay_slot,
    dist_draws,
    dist_record,
    dist_state,
    disturb_eye,
    disturb_sensors,
    disturbed_eye_record,
    remember,
)
from hovercraft_sim.sim.dynamics import (
    STATE,
    Hovercraft,
    HovercraftParams,
    State,
    state_record,
)
from hovercraft_sim.sim.eye import REFRESH, Eye, EyeParams, flow, lms_reading


@dataclass(frozen=True)
class SimParams:
    """Simulation schedule and sensor models."""

    control_rate: float = param(100.0, "control (and gyro/compass) rate", "Hz", 1.0, 2000.0)
    clock_origin: float = param(1.0, "simulated time of tick 0", "s", 0.0, 1e6)
    gyro_noise: float = param(0.0, "std of white noise on the gyro (not in the paper)",
                              "rad/s", 0.0, 10.0)
    compass_noise: float = param(0.0, "std of white noise on the compass (not in the paper)",
                                 "rad", 0.0, 1.0)
    hovercraft: HovercraftParams = field(default_factory=HovercraftParams)
    eye: EyeParams = field(default_factory=EyeParams)
    #: the departures from the paper's ideal craft, every one off by default
    #: (:mod:`hovercraft_sim.sim.disturbances`; the default is the one frozen ``IDEAL``,
    #: not checked again for every flight)
    disturbances: DisturbanceParams = field(default_factory=lambda: IDEAL)

    def __post_init__(self) -> None:
        validate(self)
        d = self.disturbances
        for name in ("eye_latency", "failure_delay"):
            if round(getattr(d, name) * self.control_rate) >= DELAY_RING:
                raise ParameterError(f"DisturbanceParams.{name}: {getattr(d, name)!r} s is "
                                     f"{DELAY_RING} control periods or more at "
                                     f"{self.control_rate!r} Hz")
        steps = 1.0 / (self.control_rate * self.hovercraft.dt)
        if abs(steps - round(steps)) > 1e-9:
            raise ParameterError(f"SimParams.control_rate: {self.control_rate!r} Hz is not a "
                                 f"divisor of the {1.0 / self.hovercraft.dt:g} Hz dynamics")
        if self.eye.refresh_rate > self.control_rate:
            raise ParameterError(f"EyeParams.refresh_rate: {self.eye.refresh_rate!r} Hz exceeds "
                                 f"the control rate {self.control_rate!r} Hz")

    @property
    def period_ns(self) -> int:
        """Control period [ns]."""
        return round(NS_PER_S / self.control_rate)

    @property
    def origin_ns(self) -> int:
        """Stamp of tick 0 [ns]."""
        return round(self.clock_origin * NS_PER_S)

    @property
    def steps_per_period(self) -> int:
        """Dynamics steps per control period."""
        return round(1.0 / (self.control_rate * self.hovercraft.dt))


@dataclass
class SensorFrame:
    """Everything sensed (and, for recording only, true) at one tick."""

    k: int
    stamp_ns: int
    t: float                       #: ns_to_seconds(stamp_ns)
    yaw_rate: float                #: gyro [rad/s]
    heading: float                 #: compass [rad], REP 103
    of: np.ndarray | None          #: 8 LMS readings [rad/s] when the eye refreshed (float32 values)
    of_status: np.ndarray | None
    true_of: np.ndarray | None     #: Eq. 2 signed flows [rad/s] (ground truth)
    distances: np.ndarray | None   #: D_phi [m] (ground truth)
    state: State                   #: ground truth (a copy)


class Simulator:
    """World + hovercraft + eye + gyro + compass."""

    def __init__(self, world, start, params: SimParams | None = None, seed: int = 0) -> None:
        """``world``: a loaded world; ``start``: a StartPose (x, y, psi [m, m, rad]);
        ``seed``: fixes the eye's and the sensors' noise."""
        self.params = params or SimParams()
        self.world = world
        self.start = start
        p = self.params
        eye_rng, self._rng = noise_streams(seed)
        self.eye = Eye(p.eye, rng=eye_rng)
        d = p.disturbances
        self.craft = Hovercraft(craft_params(p.hovercraft, d), State(start.x, start.y,
                                                                     start.psi))
        self.k = 0
        self.origin_ns = p.origin_ns
        self._eye_ratio = eye_ratio(p)
        self.outcome: str | None = None       #: None while flying, else "exited"/"collided"/...
        self.outcome_k: int | None = None     #: the tick count when the outcome came
        self.min_wall_distance = world.wall_distance(start.x, start.y)
        self.command = ZERO
        self.lift_fan = p.hovercraft.thrusters.lift_fan_nominal
        self._eye_record = self.eye.record()
        self._refresh = np.zeros(1, REFRESH)[0]
        self._sensor_z = np.zeros(1, SENSOR_DRAWS)
        self._dist = dist_record(d, p.control_rate, p.hovercraft.dt,
                                 p.hovercraft.thrusters.u_batt, p.eye.refresh_rate)
        if self._dist["on"] or d.eye_azimuth_error > 0.0:
            self._streams = disturbance_streams(seed)
            self._eye_record = disturbed_eye_record(self._eye_record,
                                                    azimuth_errors(d, self._streams))
            self._dist_state = dist_state(1)[0]
            self._dist_tick = np.zeros(1, DIST_TICK)
            self._dist_refresh = np.zeros(1, DIST_REFRESH)

    def stamp_ns(self, k: int | None = None) -> int:
        """Stamp [ns] of tick ``k`` (default: the current tick)."""
        return self.origin_ns + (self.k if k is None else k) * self.params.period_ns

    def battery_voltage(self) -> float | None:
        """The battery's voltage [V] during the current tick, None without the battery's
        disturbance (the nominal U_batt then, which nothing reads)."""
        if not self._dist["battery"]:
            return None
        return float(battery_voltage(self.k, self._dist))

    def eye_refreshes(self, k: int) -> bool:
        """Whether the eye delivers new readings at tick ``k`` (:func:`eye_refreshes`)."""
        return bool(eye_refreshes(k, self._eye_ratio))

    def sense(self) -> SensorFrame:
        """The sensor readings of the current tick (:func:`gyro_compass`,
        :func:`eye_readings`)."""
        p = self.params
        s = self.craft.state
        dp = self._dist
        if dp["on"]:                        # the disturbances' tick: draws, past states
            dst = self._dist_state
            dist_draws(self._streams, p.disturbances, self._dist_tick, self._dist_refresh[:0])
            rec = state_record(s)
            remember(self.k, rec, dst, dp)
        z = sensor_draws(self._rng, p.gyro_noise, p.compass_noise, self._sensor_z)[0]
        yaw_rate, heading = gyro_compass(s.r, s.psi, p.gyro_noise, p.compass_noise,
                                         float(z["z_gyro"]), float(z["z_compass"]))
        if dp["sensors"]:
            yaw_rate, heading = disturb_sensors(self.k, yaw_rate, heading,
                                                self._dist_tick[0], dst, dp)
        of = status = true_of = dist = None
        if self.eye_refreshes(self.k):
            seen_from = s
            if dp["ring"] > 0:              # the eye's latency: an earlier state's rays
                past = dst["states"][delay_slot(self.k, int(dp["ring"]))]
                seen_from = State(*(float(past[name]) for name in STATE.names))
            angles = seen_from.psi + self._eye_record["azimuth"]
            dist = self.world.raycast(seen_from.x, seen_from.y, angles, p.eye.max_range)
            seen = self.world.seen(seen_from.x, seen_from.y, angles, dist, p.eye.max_range)
            rays = self._refresh
            rays["distances"] = dist
            rays["seen"] = True if seen is None else seen
            eye_readings(rays, v_f=seen_from.v_f, v_s=seen_from.v_s, r=seen_from.r,
                         noise=eye_draws(self.eye.rng, np.empty((1, 8)))[0],
                         eye=self._eye_record)
            if dp["eye"]:
                dist_draws(self._streams, p.disturbances, self._dist_tick[:0],
                           self._dist_refresh)
                disturb_eye(self.k, rays, self._dist_refresh[0], dst, dp, self._eye_record)
            of, true_of = rays["of"].copy(), rays["true_of"].copy()
            status = rays["of_status"].astype(np.int8)
        stamp = self.stamp_ns()
        return SensorFrame(self.k, stamp, ns_to_seconds(stamp), yaw_rate, heading, of, status,
                           true_of, dist, s.copy())

    def step(self, command: Command, lift_fan: float) -> str | None:
        """Integrate one control period with ``command`` [N, N m] held; returns the outcome
        once the flight has ended (exited, collided, left_world).  A non-finite command or
        lift fan signal is replaced by zero thrust / the nominal lift (never integrated)."""
        p = self.params
        fx, fy, tz, lift_fan = held_command(float(command.fx), float(command.fy),
                                            float(command.tz), float(lift_fan),
                                            p.hovercraft.thrusters.lift_fan_nominal)
        if (fx, fy, tz) != (command.fx, command.fy, command.tz):
            command = ZERO
        self.command = command
        self.lift_fan = lift_fan
        s = self.craft.state
        x0, y0 = s.x, s.y
        if self._dist["craft"]:
            s = self.craft.advance_by(advance_disturbed, Command(fx, fy, tz), lift_fan,
                                      p.steps_per_period, self.k, self._dist_tick[0],
                                      self._dist_state, self._dist)
        else:
            s = self.craft.advance(command, lift_fan, p.steps_per_period)
        self.k += 1
        w = self.world
        d = w.wall_distance(s.x, s.y)
        if d < self.min_wall_distance:
            self.min_wall_distance = d
        if self.outcome is None:
            hit = w.hull_collides(s.x, s.y, s.psi, p.hovercraft.length, p.hovercraft.width)
            code = outcome_code(bool(hit), bool(not hit and w.crossed_exit(x0, y0, s.x, s.y)),
                                bool(w.in_bounds(s.x, s.y)))
            self.outcome = OUTCOMES[code] or None
            if self.outcome is not None:
                self.outcome_k = self.k
        return self.outcome


#: the outcomes of a flight by their codes (:func:`outcome_code`); "" while it flies
OUTCOMES = ("", "exited", "collided", "left_world")


@kernel
def outcome_code(hit: bool, exited: bool, inside: bool) -> int:
    """The outcome of a control period's motion (:data:`OUTCOMES`): collided when the
    hull touches a wall at its end (``hit``), else exited when it crossed an exit gate,
    else left_world when its end is out of the world's bounds (not ``inside``), else 0."""
    if hit:
        return 2
    if exited:
        return 1
    if not inside:
        return 3
    return 0


@kernel
def held_command(fx: float, fy: float, tz: float, lift_fan: float,
                 nominal: float) -> tuple[float, float, float, float]:
    """The wrench [N, N, N m] and lift fan signal [-] integrated over a control period: a
    wrench with a value that is not finite becomes zero thrust, a lift fan signal that is
    not finite the ``nominal`` one."""
    if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(tz)):
        fx = 0.0
        fy = 0.0
        tz = 0.0
    if not math.isfinite(lift_fan):
        lift_fan = nominal
    return fx, fy, tz, lift_fan


@kernel
def gyro_compass(r: float, psi: float, gyro_noise: float, compass_noise: float,
                 z_gyro: float, z_compass: float) -> tuple[float, float]:
    """The gyro [rad/s] and compass [rad] readings of yaw rate ``r`` and heading ``psi``
    with their white noise (std ``gyro_noise``, ``compass_noise``; standard normal draws
    ``z_gyro``, ``z_compass``, drawn in this order and only for a noise above 0)."""
    yaw_rate = r
    heading = psi
    if gyro_noise > 0.0:
        yaw_rate = yaw_rate + gyro_noise * z_gyro
    if compass_noise > 0.0:
        heading = wrap_angle(heading + compass_noise * z_compass)
    return yaw_rate, heading


@kernel(borrowed=True)
def eye_readings(rays: np.void, v_f: float, v_s: float, r: float, noise: np.ndarray,
                 eye: np.void) -> None:
    """One eye refresh (``rays``, :data:`~hovercraft_sim.sim.eye.REFRESH`) from its rays'
    distances [m] and whether the first wall along each is textured (``seen``), the body
    speeds [m/s] and the yaw rate [rad/s]: ``true_of``, Eq. 2 [rad/s] (zero where the wall
    is textureless: no flow to read), and the LMS readings ``of`` [rad/s] with their
    ``of_status`` for the 8 standard normal draws ``noise``, with the eye's constants
    ``eye`` (:data:`~hovercraft_sim.sim.eye.EYE`).  The readings travel as
    sensor_msgs/Range, whose fields are float32: they are rounded to float32 here, so that
    the batch runner uses exactly what a node receives."""
    dist = rays["distances"]
    seen = rays["seen"]
    true_of = rays["true_of"]
    of = rays["of"]
    status = rays["of_status"]
    sin_az = eye["sin_az"]
    cos_az = eye["cos_az"]
    dphi = eye["dphi"]
    preferred = eye["preferred"]
    for f in range(8):
        w = flow(dist[f], v_f, v_s, r, sin_az[f], cos_az[f]) if seen[f] else 0.0
        true_of[f] = w
        v, st = lms_reading(w, noise[f], dphi[f], preferred[f], eye["noise_sigma"],
                            eye["quantum"], eye["dt_min"], eye["dt_max"])
        of[f] = np.float64(np.float32(v))
        status[f] = st


def noise_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The two generators of a flight's noise seed ``seed``: the eye's and the gyro's and
    compass' (numpy PCG64 from ``SeedSequence(seed).spawn(2)``), drawn by
    :func:`eye_draws` and :func:`sensor_draws`."""
    eye, sensors = np.random.SeedSequence(seed).spawn(2)
    return np.random.Generator(np.random.PCG64(eye)), np.random.Generator(np.random.PCG64(sensors))


def eye_draws(rng: np.random.Generator, out: np.ndarray) -> np.ndarray:
    """The eye's standard normal draws of ``len(out)`` refreshes into ``out`` (refreshes,
    8): the 8 facets' in turn, refresh after refresh; returns ``out``."""
    if out.size:
        rng.standard_normal(out=out)
    return out


#: one control tick's standard normal draws of the gyro's and the compass' noise, as
#: :func:`gyro_compass` takes them
SENSOR_DRAWS = np.dtype([("z_gyro", np.float64), ("z_compass", np.float64)])


def sensor_draws(rng: np.random.Generator, gyro_noise: float, compass_noise: float,
                 out: np.ndarray) -> np.ndarray:
    """The gyro's and compass' standard normal draws of ``len(out)`` control ticks into
    ``out`` ((ticks,) :data:`SENSOR_DRAWS`, zeros where none is drawn); returns ``out``.
    Each tick draws the gyro's, then the compass', each only if its noise std [rad/s,
    rad] is above 0."""
    gyro = gyro_noise > 0.0
    compass = compass_noise > 0.0
    if gyro and compass:
        out.view(np.float64).reshape(-1, 2)[:] = rng.standard_normal((len(out), 2))
    elif gyro:
        out["z_gyro"] = rng.standard_normal(len(out))
    elif compass:
        out["z_compass"] = rng.standard_normal(len(out))
    return out


def eye_ratio(p: SimParams) -> Fraction:
    """The eye's refresh rate over the control rate, as the exact fraction the schedule
    (:func:`eye_refreshes`) counts with."""
    return (Fraction(p.eye.refresh_rate).limit_denominator(10_000)
            / Fraction(p.control_rate).limit_denominator(10_000))


def eye_refreshes(k, ratio: Fraction):
    """Whether the eye delivers new readings at tick ``k`` >= 0 (an int, or an integer
    array for many ticks at once): at tick 0, and whenever floor(k ``ratio``) advances
    (in integers: exact)."""
    num, den = ratio.numerator, ratio.denominator
    return (k == 0) | ((k * num) // den != ((k - 1) * num) // den)


def deadline_text(missed: int, periods: int,
                  detail: str = ": stepped without their own command") -> str:
    """The realtime deadline line: ``missed`` of ``periods`` control periods stepped
    without their own command, the share, then ``detail`` (the simulator's log says what a
    miss is; ``hovercraft graph``'s summary goes on after it)."""
    share = 100.0 * missed / periods if periods else 0.0
    return (f"realtime: {missed} of {periods} control periods missed their deadline "
            f"({share:.2f} %{detail})")
