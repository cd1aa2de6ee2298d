"""The disturbances of :mod:`hovercraft_sim.sim.disturbances` as the kernels apply them.

One implementation for the simulator (:class:`~hovercraft_sim.sim.simulator.Simulator`,
the node's and the stepped flights' path) and the compiled flight loop
(:mod:`hovercraft_sim.sim.fleet.loop`): the parameters as a named record, :data:`DIST`
(:func:`dist_record`, built once from :class:`DisturbanceParams` and the flight's
:class:`~hovercraft_sim.sim.simulator.SimParams`), each craft's disturbance state as
another, :data:`DIST_STATE`, and a control tick's and an eye refresh's draws as
:data:`DIST_TICK` and :data:`DIST_REFRESH`, drawn in Python from the disturbances' own
streams (:func:`dist_draws`) and passed to the kernels, as the eye's and the sensors'
noise is.  The kernels: :func:`remember` (the past states and the path flown, at the start
of each tick), :func:`disturb_sensors` (gyro and compass readings), :func:`disturb_eye`
(a refresh's readings), :func:`delay_slot` (the state the eye sees) and
:func:`advance_disturbed` (Eq. 1 with the thrusters' gains, lag and battery, the wind and
the gusts).  The craft's static scales (mass, inertia, friction) enter the dynamics'
record itself (:func:`~hovercraft_sim.sim.dynamics.dynamics_record`).  With every
disturbance off, no kernel here is called: the flight is the ideal craft's, bit for bit.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_sim.sim.disturbances import (
    DELAY_RING,
    FAILURES,
    GYRO_RANGE,
    DisturbanceParams,
)
from hovercraft_sim.sim.dynamics import (
    STATE,
    HovercraftParams,
    integrate_held,
    lift_terms,
    saturate,
)

#: the failure codes the kernels take: :data:`FAILURES`' index (0: none), and ``zero``
#: (``eye_fail_mode`` stuck_zero: reads 0)
NONE, OFF, STUCK, GARBAGE, WRONG, SLOW, DELAYED, INTERMITTENT = range(len(FAILURES))
ZERO = len(FAILURES)
#: past eye refreshes a facet's ``delayed`` failure can read back
EYE_RING = 16

#: the disturbances' parameters as the kernels read them (SI; the flags say which parts
#: are on): ``on`` (any of the next four), ``craft`` (gains, lag, battery, wind or
#: gusts), ``sensors`` (gyro or compass), ``eye`` (drops or a facet's failure), ``ring``
#: (past states kept: the eye's latency in control periods), the rear pair's half sum and
#: half difference of gains and the lateral
#: gain, the lag's step factor 1 - exp(-dt / tau) (0: none), the battery's voltage ratios
#: to U_batt at the start and the end and its duration [s], the steady wind's world force
#: [N], the gusts' decay a control period and innovation's std [N] and their std [N],
#: the arm of their yaw moment [m],
#: the gyro's bias [rad/s], random walk step std [rad/s] and noise std [rad/s], the
#: compass' noise std [rad], bias [rad] and its distance [m], each sensor's failure code,
#: time [s] and offset, the facets that fail (``eye_mask``), the slow sensors' divisor,
#: the delay in control periods and in eye refreshes, the drop probability, the
#: control period [s] and the nominal battery voltage U_batt [V]
DIST = np.dtype([
    ("on", np.bool_), ("craft", np.bool_), ("sensors", np.bool_), ("eye", np.bool_),
    ("ring", np.int64),
    ("g_sum", np.float64), ("g_diff", np.float64), ("g_lat", np.float64),
    ("lag_alpha", np.float64), ("battery", np.bool_), ("batt_start", np.float64),
    ("batt_end", np.float64), ("batt_duration", np.float64),
    ("wind_x", np.float64), ("wind_y", np.float64), ("gust", np.bool_), ("gust_a", np.float64),
    ("gust_b", np.float64), ("gust_sigma", np.float64), ("wind_arm", np.float64),
    ("gyro_bias", np.float64), ("gyro_walk", np.float64), ("gyro_noise", np.float64),
    ("compass_noise", np.float64), ("compass_bias", np.float64),
    ("compass_distance", np.float64),
    ("gyro_fail", np.int64), ("gyro_fail_t", np.float64), ("gyro_offset", np.float64),
    ("compass_fail", np.int64), ("compass_fail_t", np.float64),
    ("compass_offset", np.float64),
    ("eye_fail", np.int64), ("eye_fail_t", np.float64), ("eye_offset", np.float64),
    ("eye_mask", np.uint8, (8,)), ("slowdown", np.int64), ("delay", np.int64),
    ("eye_delay", np.int64), ("drop_rate", np.float64), ("period", np.float64),
    ("u_batt", np.float64)])
#: one craft's disturbance state: the thrusters' lagged signals [-], the gusts' world force
#: [N], the gyro's walked bias [rad/s], the path flown [m] and the last position [m], the
#: last delivered readings (gyro [rad/s], compass [rad], the facets [rad/s]), the readings
#: held by a stuck sensor, whether each has failed (``*_failed``: the stuck values taken),
#: the rings of past gyro and compass readings and of the eye's, the eye's refreshes
#: counted and the count at the failure, the ticks of the gyro's and the compass'
#: failures, and the ring of past states (:data:`~hovercraft_sim.sim.dynamics.STATE`)
DIST_STATE = np.dtype([
    ("lag_f", np.float64), ("lag_s", np.float64), ("lag_psi", np.float64),
    ("gust_x", np.float64), ("gust_y", np.float64), ("walk", np.float64),
    ("path", np.float64), ("px", np.float64), ("py", np.float64),
    ("gyro_last", np.float64), ("compass_last", np.float64), ("eye_last", np.float64, (8,)),
    ("gyro_stuck", np.float64), ("compass_stuck", np.float64),
    ("eye_stuck", np.float64, (8,)), ("gyro_failed", np.bool_), ("compass_failed", np.bool_),
    ("eye_failed", np.bool_), ("gyro_ring", np.float64, (DELAY_RING,)),
    ("compass_ring", np.float64, (DELAY_RING,)), ("eye_ring", np.float64, (EYE_RING, 8)),
    ("eye_count", np.int64), ("eye_fail_n", np.int64),
    ("gyro_fail_k", np.int64), ("compass_fail_k", np.int64), ("states", STATE, (DELAY_RING,))])
#: one control tick's draws: the gyro's random walk, the gyro's and the compass' white
#: noise, the gusts (x, y) (standard normal) and the gyro's and the compass' failures
#: (uniform in [0, 1))
DIST_TICK = np.dtype([("walk", np.float64), ("gyro", np.float64), ("compass", np.float64),
                      ("gust_x", np.float64), ("gust_y", np.float64),
                      ("gyro_u", np.float64), ("compass_u", np.float64)])
#: one eye refresh's draws: the facets' drops and their failures (uniform in [0, 1))
DIST_REFRESH = np.dtype([("drop", np.float64, (8,)), ("fail", np.float64, (8,))])


def dist_record(d: DisturbanceParams, control_rate: float, dt: float, u_batt: float,
                eye_rate: float) -> np.void:
    """The :data:`DIST` record of ``d`` for a flight of control rate ``control_rate`` [Hz],
    integration step ``dt`` [s], nominal battery ``u_batt`` [V] and eye refresh rate
    ``eye_rate`` [Hz] (a copy of the one built once for these arguments: no kernel writes
    it, and a lone flight does not pay for its forty fields)."""
    out = np.zeros(1, DIST)
    out[0] = _dist_record(d, control_rate, dt, u_batt, eye_rate)
    return out[0]


@functools.lru_cache(maxsize=64)
def _dist_record(d: DisturbanceParams, control_rate: float, dt: float, u_batt: float,
                 eye_rate: float) -> np.void:
    rec = np.zeros(1, DIST)[0]
    period = 1.0 / control_rate
    rec["period"] = period
    rec["u_batt"] = u_batt
    rec["g_sum"] = 0.5 * (d.thrust_gain_left + d.thrust_gain_right)
    rec["g_diff"] = 0.5 * (d.thrust_gain_right - d.thrust_gain_left)
    rec["g_lat"] = d.thrust_gain_lateral
    rec["lag_alpha"] = -math.expm1(-dt / d.thruster_lag) if d.thruster_lag > 0.0 else 0.0
    rec["battery"] = d.battery_start > 0.0
    rec["batt_start"] = d.battery_start / u_batt
    rec["batt_end"] = (d.battery_end or d.battery_start) / u_batt
    rec["batt_duration"] = d.battery_duration
    rec["wind_x"] = d.wind_force * math.cos(d.wind_direction)
    rec["wind_y"] = d.wind_force * math.sin(d.wind_direction)
    rec["gust"] = d.gust_force > 0.0
    a = math.exp(-period / d.gust_time_constant)
    rec["gust_a"] = a
    rec["gust_b"] = d.gust_force * math.sqrt(1.0 - a * a)
    rec["gust_sigma"] = d.gust_force
    rec["wind_arm"] = d.wind_arm
    rec["craft"] = (d.thrust_gain_left != 1.0 or d.thrust_gain_right != 1.0
                    or d.thrust_gain_lateral != 1.0 or d.thruster_lag > 0.0
                    or d.battery_start > 0.0 or d.wind_force > 0.0 or d.gust_force > 0.0)
    rec["gyro_bias"] = d.gyro_bias
    rec["gyro_walk"] = d.gyro_random_walk * math.sqrt(period)
    rec["gyro_noise"] = d.gyro_noise
    rec["compass_noise"] = d.compass_noise
    rec["compass_bias"] = d.compass_bias
    rec["compass_distance"] = d.compass_bias_distance
    rec["gyro_fail"] = FAILURES.index(d.gyro_failure)
    rec["gyro_fail_t"] = d.gyro_failure_time
    rec["gyro_offset"] = d.gyro_failure_offset
    rec["compass_fail"] = FAILURES.index(d.compass_failure)
    rec["compass_fail_t"] = d.compass_failure_time
    rec["compass_offset"] = d.compass_failure_offset
    rec["sensors"] = (d.gyro_bias != 0.0 or d.gyro_random_walk > 0.0 or d.gyro_noise > 0.0
                      or d.compass_noise > 0.0 or d.compass_bias != 0.0
                      or d.gyro_failure != "none" or d.compass_failure != "none")
    if d.eye_failure != "none":
        rec["eye_fail"] = FAILURES.index(d.eye_failure)
        rec["eye_fail_t"] = d.eye_failure_time
    elif d.eye_fail_facet != "none":
        rec["eye_fail"] = ZERO if d.eye_fail_mode == "stuck_zero" else STUCK
        rec["eye_fail_t"] = d.eye_fail_time
    rec["eye_offset"] = d.eye_failure_offset
    if d.eye_fail_facet == "all":
        rec["eye_mask"] = 1
    elif d.eye_fail_facet != "none":
        rec["eye_mask"][FACET_NAMES.index(d.eye_fail_facet)] = 1
    rec["slowdown"] = d.failure_slowdown
    rec["delay"] = round(d.failure_delay * control_rate)
    rec["eye_delay"] = max(1, round(d.failure_delay * eye_rate)) if d.failure_delay > 0 else 0
    rec["drop_rate"] = d.eye_drop_rate
    rec["eye"] = d.eye_drop_rate > 0.0 or rec["eye_fail"] != NONE
    rec["ring"] = round(d.eye_latency * control_rate)
    rec["on"] = rec["craft"] or rec["sensors"] or rec["eye"] or rec["ring"] > 0
    return rec


def dist_state(n: int = 1) -> np.ndarray:
    """``n`` crafts' :data:`DIST_STATE` at the start of a flight (no position yet: NaN)."""
    st = np.zeros(n, DIST_STATE)
    st["px"] = math.nan
    return st


def needs_tick_draws(d: DisturbanceParams) -> bool:
    """Whether a flight with ``d`` draws anything at its control ticks."""
    return (d.gyro_random_walk > 0.0 or d.gyro_noise > 0.0 or d.compass_noise > 0.0
            or d.gust_force > 0.0 or d.gyro_failure in ("garbage", "intermittent")
            or d.compass_failure in ("garbage", "intermittent"))


def needs_refresh_draws(d: DisturbanceParams) -> bool:
    """Whether a flight with ``d`` draws anything at its eye refreshes."""
    return d.eye_drop_rate > 0.0 or (d.eye_fail_facet != "none"
                                     and d.eye_failure in ("garbage", "intermittent"))


def dist_draws(streams: dict, d: DisturbanceParams, ticks: np.ndarray,
               refreshes: np.ndarray) -> None:
    """Draw the disturbances' noise of ``len(ticks)`` control ticks into ``ticks``
    (:data:`DIST_TICK`) and of ``len(refreshes)`` eye refreshes into ``refreshes``
    (:data:`DIST_REFRESH`), each from its own stream of ``streams``
    (:func:`~hovercraft_sim.sim.disturbances.disturbance_streams`) and only when its
    disturbance is on (zeros otherwise); a stream draws in tick (refresh) order, so that
    drawing a span at once gives the draws of its ticks one by one."""
    n = len(ticks)
    if n:
        if d.gyro_random_walk > 0.0:
            ticks["walk"] = streams["gyro_random_walk"].standard_normal(n)
        if d.gyro_noise > 0.0:
            ticks["gyro"] = streams["gyro_noise"].standard_normal(n)
        if d.compass_noise > 0.0:
            ticks["compass"] = streams["compass_noise"].standard_normal(n)
        if d.gust_force > 0.0:
            z = streams["gust"].standard_normal((n, 2))
            ticks["gust_x"] = z[:, 0]
            ticks["gust_y"] = z[:, 1]
        if d.gyro_failure in ("garbage", "intermittent"):
            ticks["gyro_u"] = streams["gyro_failure"].random(n)
        if d.compass_failure in ("garbage", "intermittent"):
            ticks["compass_u"] = streams["compass_failure"].random(n)
    m = len(refreshes)
    if m:
        if d.eye_drop_rate > 0.0:
            refreshes["drop"] = streams["eye_drop"].random((m, 8))
        if d.eye_fail_facet != "none" and d.eye_failure in ("garbage", "intermittent"):
            refreshes["fail"] = streams["eye_failure"].random((m, 8))


def azimuth_errors(d: DisturbanceParams, streams: dict) -> np.ndarray:
    """The facets' azimuth errors [rad] of a flight (8, in
    :data:`~hovercraft_autopilot.facets.FACET_NAMES`' order): zeros, each facet's seeded
    uniform draw within +-``eye_azimuth_error`` (``eye_azimuth_facet`` all), or the one
    facet's +``eye_azimuth_error``."""
    err = np.zeros(8)
    if d.eye_azimuth_error > 0.0:
        if d.eye_azimuth_facet == "all":
            err[:] = d.eye_azimuth_error * (2.0 * streams["eye_azimuth"].random(8) - 1.0)
        else:
            err[FACET_NAMES.index(d.eye_azimuth_facet)] = d.eye_azimuth_error
    return err


def disturbed_eye_record(eye: np.void, errors: np.ndarray) -> np.void:
    """A copy of the eye's record (:data:`~hovercraft_sim.sim.eye.EYE`) whose facets look
    ``errors`` [rad] off their nominal azimuths (the rays and Eq. 2's sines and cosines;
    the inter-receptor angles and preferred directions stay the nominal facets')."""
    arr = np.zeros(1, eye.dtype)
    arr[0] = eye
    out = arr[0]
    if np.any(errors != 0.0):
        az = np.asarray(eye["azimuth"]) + errors
        out["azimuth"] = az
        out["sin_az"] = np.sin(az)
        out["cos_az"] = np.cos(az)
    return out


@kernel(borrowed=True)
def remember(k: int, state: np.void, dst: np.void, dp: np.void) -> None:
    """At the start of tick ``k``: the path flown [m] up to ``state``'s position, and
    (``dp["ring"]`` > 0) the state in the ring of past states."""
    x = state["x"]
    y = state["y"]
    if dst["px"] == dst["px"]:
        dst["path"] += math.hypot(x - dst["px"], y - dst["py"])
    dst["px"] = x
    dst["py"] = y
    if dp["ring"] > 0:
        slot = dst["states"][k % DELAY_RING]
        slot["x"] = x
        slot["y"] = y
        slot["psi"] = state["psi"]
        slot["v_f"] = state["v_f"]
        slot["v_s"] = state["v_s"]
        slot["r"] = state["r"]


@kernel
def delay_slot(k: int, ring: int) -> int:
    """The slot of the ring of past states (:func:`remember`) that holds the state the eye
    sees at tick ``k`` with a latency of ``ring`` > 0 control periods: the state of that
    many ticks before (the start's before then)."""
    back = k - ring if k >= ring else 0
    return back % DELAY_RING


@kernel
def failed(code: int, value: float, last: float, stuck: float, u: float, offset: float,
           lo: float, hi: float, n_since: int, slowdown: int, delayed: float) -> float:
    """A failed sensor's reading: of failure ``code`` (:data:`FAILURES`' index, or
    :data:`ZERO`) given the true reading ``value``, the last delivered one ``last``, the
    one before the failure ``stuck``, a uniform draw ``u`` in [0, 1), the ``offset`` of
    a wrong sensor, the sensor's range [lo, hi], the readings since the failure
    ``n_since``, the slow sensor's divisor and the ``delayed`` reading."""
    if code == OFF:
        return math.nan
    if code == STUCK:
        return stuck
    if code == GARBAGE:
        return lo + (hi - lo) * u
    if code == WRONG:
        return value + offset
    if code == SLOW:
        return value if n_since % slowdown == 0 else last
    if code == DELAYED:
        return delayed
    if code == INTERMITTENT:
        return value if u >= 0.5 else last
    if code == ZERO:
        return 0.0
    return value


@kernel(borrowed=True)
def disturb_sensors(k: int, yaw_rate: float, heading: float, z: np.void, dst: np.void,
                    dp: np.void) -> tuple[float, float]:
    """The gyro's [rad/s] and the compass' [rad] readings at tick ``k`` of the ideal ones
    ``yaw_rate`` and ``heading`` with the gyro's bias, random walk and noise, the compass'
    noise and bias, and their failures; ``z``: the tick's draws (one :data:`DIST_TICK`
    record, zeros where none is drawn)."""
    t = k * dp["period"]
    g = yaw_rate + dp["gyro_bias"] + dst["walk"]
    if dp["gyro_walk"] > 0.0:
        dst["walk"] += dp["gyro_walk"] * z["walk"]
    if dp["gyro_noise"] > 0.0:
        g += dp["gyro_noise"] * z["gyro"]
    c = heading
    if dp["compass_noise"] > 0.0 or dp["compass_bias"] != 0.0:
        if dp["compass_noise"] > 0.0:
            c += dp["compass_noise"] * z["compass"]
        if dp["compass_bias"] != 0.0:
            share = 1.0
            if dp["compass_distance"] > 0.0:
                share = min(1.0, dst["path"] / dp["compass_distance"])
            c += dp["compass_bias"] * share
        c = wrap_angle(c)
    slot = k % DELAY_RING
    dst["gyro_ring"][slot] = g
    dst["compass_ring"][slot] = c
    back = (k - dp["delay"] if k >= dp["delay"] else 0) % DELAY_RING
    code = dp["gyro_fail"]
    if code != NONE and t >= dp["gyro_fail_t"]:
        if not dst["gyro_failed"]:
            dst["gyro_failed"] = True
            dst["gyro_stuck"] = dst["gyro_last"] if k > 0 else g
            dst["gyro_fail_k"] = k
        n_since = k - dst["gyro_fail_k"]
        g = failed(code, g, dst["gyro_last"], dst["gyro_stuck"], z["gyro_u"] if code in (
            GARBAGE, INTERMITTENT) else 0.0, dp["gyro_offset"], -GYRO_RANGE, GYRO_RANGE,
            n_since, dp["slowdown"], dst["gyro_ring"][back])
    code = dp["compass_fail"]
    if code != NONE and t >= dp["compass_fail_t"]:
        if not dst["compass_failed"]:
            dst["compass_failed"] = True
            dst["compass_stuck"] = dst["compass_last"] if k > 0 else c
            dst["compass_fail_k"] = k
        n_since = k - dst["compass_fail_k"]
        c = failed(code, c, dst["compass_last"], dst["compass_stuck"],
                   z["compass_u"] if code in (GARBAGE, INTERMITTENT) else 0.0,
                   dp["compass_offset"], -math.pi, math.pi, n_since, dp["slowdown"],
                   dst["compass_ring"][back])
        if code == WRONG and dp["compass_offset"] != 0.0:
            c = wrap_angle(c)
    dst["gyro_last"] = g
    dst["compass_last"] = c
    return g, c


@kernel(borrowed=True)
def disturb_eye(k: int, rays: np.void, z: np.void, dst: np.void, dp: np.void,
                eye: np.void) -> None:
    """The readings ``rays["of"]`` [rad/s] of an eye refresh at tick ``k`` with the drops
    and the facets' failures, as delivered (float32 values); ``z``: the refresh's draws
    (one :data:`DIST_REFRESH` record, zeros where none is drawn)."""
    t = k * dp["period"]
    of = rays["of"]
    n = dst["eye_count"]
    ring = dst["eye_ring"]
    for f in range(8):
        ring[n % EYE_RING, f] = of[f]
    code = dp["eye_fail"]
    failing = code != NONE and t >= dp["eye_fail_t"]
    if failing and not dst["eye_failed"]:
        dst["eye_failed"] = True
        dst["eye_fail_n"] = n
        for f in range(8):
            dst["eye_stuck"][f] = dst["eye_last"][f] if n > 0 else of[f]
    n_since = n - dst["eye_fail_n"]
    d = dp["eye_delay"]
    back = (n - d if n >= d else 0) % EYE_RING
    for f in range(8):
        v = of[f]
        if dp["drop_rate"] > 0.0 and z["drop"][f] < dp["drop_rate"]:
            v = dst["eye_last"][f]
        if failing and dp["eye_mask"][f]:
            v = failed(code, v, dst["eye_last"][f], dst["eye_stuck"][f], z["fail"][f],
                       dp["eye_offset"], 0.0, eye["dphi"][f] / eye["dt_min"], n_since,
                       dp["slowdown"], ring[back, f])
        v = np.float64(np.float32(v))
        of[f] = v
        dst["eye_last"][f] = v
    dst["eye_count"] = n + 1


@kernel(borrowed=True)
def battery_ratio(t: float, dp: np.void) -> float:
    """U(t) / U_batt [-] at flight time ``t`` [s]: 1 without the battery's disturbance."""
    if not dp["battery"]:
        return 1.0
    w = min(1.0, t / dp["batt_duration"])
    return dp["batt_start"] + (dp["batt_end"] - dp["batt_start"]) * w


@kernel(borrowed=True)
def battery_voltage(k: int, dp: np.void) -> float:
    """The battery's voltage [V] during control tick ``k`` (what its sensor reads: the
    simulator's ``battery`` topic; the nominal U_batt without the battery's
    disturbance), rounded to float32 as sensor_msgs/BatteryState carries it, so that the
    batch engine's cut-off and the graph's see the same reading."""
    return np.float64(np.float32(battery_ratio(k * dp["period"], dp) * dp["u_batt"]))


@kernel(borrowed=True)
def advance_disturbed(state: np.void, wrench: tuple[float, float, float], lift_fan: float,
                      dyn: np.void, n_steps: int, terms: np.void, steps: np.ndarray, k: int,
                      z: np.void, dst: np.void, dp: np.void) -> tuple[float, float, float]:
    """:func:`~hovercraft_sim.sim.dynamics.advance` of control tick ``k`` with the
    thrusters' gains, lag and battery, the steady wind and the gusts (the module
    docstring of :mod:`~hovercraft_sim.sim.disturbances` gives each); ``z``: the tick's
    draws (one :data:`DIST_TICK` record, zeros where none is drawn).  Returns the saturated
    control signals as commanded (u_f, u_s, u_psi) [-]."""
    fx, fy, tz = wrench
    signals = saturate(fx / dyn["surge_gain"], fy / dyn["sway_gain"], tz / dyn["yaw_gain"])
    if lift_fan != terms["lift_fan"]:
        lift_terms(lift_fan, dyn, terms)
    u_f, u_s, u_psi = signals
    scale = battery_ratio(k * dp["period"], dp)
    e_f = scale * (dp["g_sum"] * u_f + dp["g_diff"] * u_psi)
    e_s = scale * dp["g_lat"] * u_s
    e_psi = scale * (dp["g_sum"] * u_psi + dp["g_diff"] * u_f)
    wx = dp["wind_x"]
    wy = dp["wind_y"]
    if dp["gust"]:
        if k == 0:                                   # stationary from the start
            dst["gust_x"] = dp["gust_sigma"] * z["gust_x"]
            dst["gust_y"] = dp["gust_sigma"] * z["gust_y"]
        else:
            dst["gust_x"] = dp["gust_a"] * dst["gust_x"] + dp["gust_b"] * z["gust_x"]
            dst["gust_y"] = dp["gust_a"] * dst["gust_y"] + dp["gust_b"] * z["gust_y"]
        wx += dst["gust_x"]
        wy += dst["gust_y"]
    c = math.cos(state["psi"])
    s = math.sin(state["psi"])
    w_f = (c * wx + s * wy) / dyn["surge_gain"]      # the world force in the body frame,
    w_s = (c * wy - s * wx) / dyn["sway_gain"]       # as signals of the thrusters' gains
    w_psi = dp["wind_arm"] * (c * wy - s * wx) / dyn["yaw_gain"]
    alpha = dp["lag_alpha"]
    if alpha > 0.0:
        for _ in range(n_steps):
            dst["lag_f"] += alpha * (e_f - dst["lag_f"])
            dst["lag_s"] += alpha * (e_s - dst["lag_s"])
            dst["lag_psi"] += alpha * (e_psi - dst["lag_psi"])
            integrate_held(state, (dst["lag_f"] + w_f, dst["lag_s"] + w_s,
                                   dst["lag_psi"] + w_psi), terms, dyn, 1, steps)
    else:
        integrate_held(state, (e_f + w_f, e_s + w_s, e_psi + w_psi), terms, dyn, n_steps,
                       steps)
    return signals


def craft_params(p: HovercraftParams, d: DisturbanceParams) -> HovercraftParams:
    """The craft's parameters with ``d``'s mass, inertia and friction scales (``p`` itself
    when all three are 1)."""
    if d.mass_scale == 1.0 and d.inertia_scale == 1.0 and d.friction_scale == 1.0:
        return p
    return replace(p, mass=p.mass * d.mass_scale, inertia=p.inertia * d.inertia_scale,
                   zeta=p.zeta * d.friction_scale)
