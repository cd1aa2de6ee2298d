"""Write a batch flight as a rosbag2 bag with the topics and types of the ROS graph.

The messages are those the nodes publish (msg_conventions.md), built by the same functions
(:mod:`hovercraft_autopilot.messages`), stamped with the same simulated times, and logged at
their stamps, as a recorder in a lockstep graph logs them; so a batch bag and a graph bag
are read by the same tools.  With ``heading_lock.fused_heading`` the bag holds the heading
lock's fused heading (``heading_lock/heading``) as the graph's heading lock publishes it:
the observer stepped once a tick on the logged compass and gyro readings, as the batch
tick steps it (the same kernel, so the same floats); without it the topic is left out, as
the graph publishes nothing on it.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

from hovercraft_autopilot import messages as msgs
from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.conventions import (
    ARBITER_ACTIVE,
    BATTERY,
    CLOCK,
    CMD_WRENCH,
    COMPASS,
    FACET_TRANSFORMS,
    FUSED_HEADING,
    GRAPH_TOPICS,
    HEADING_LOCK_CMD,
    HEADING_SETPOINT,
    IMU,
    INTERSACCADIC_CMD,
    LIFT_FAN,
    ODOM,
    OUTCOME,
    SACCADE_ACTIVE,
    TRANSFORM,
    WALLS,
    Topic,
    facet_topic,
    full_name,
)
from hovercraft_autopilot.facets import FACET_AZIMUTHS, FACET_NAMES
from hovercraft_autopilot.heading_lock import HeadingLock
from hovercraft_autopilot.thrusters import Command
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.writer import BagWriter
from hovercraft_sim.data.markers import walls_marker_array
from hovercraft_sim.data.tf import (
    TF_TYPE,
    StaticTransforms,
    base_link_msg,
    facet_msgs,
    tf_message_cdr,
)
from hovercraft_sim.sim.disturbed import battery_voltage, dist_record
from hovercraft_sim.sim.eye import Eye, delta_phi, of_band
from hovercraft_sim.sim.flight import FlightResult
from hovercraft_sim.sim.simulator import SimParams

LATCHED = QosSpec(durability="transient_local", depth=1)


def bag_qos(topic: Topic) -> QosSpec:
    """The QoS a bag records for ``topic``: what its publisher offers."""
    return QosSpec(durability="transient_local" if topic.latched else "volatile",
                   depth=topic.depth)


#: (relative topic, type, QoS) of every topic of the graph, in msg_conventions.md's order
#: (:data:`hovercraft_autopilot.conventions.GRAPH_TOPICS` with the QoS of a bag)
TOPICS: list[tuple[str, str, QosSpec]] = [(t.name, t.type, bag_qos(t)) for t in GRAPH_TOPICS]
#: (global topic, type, QoS) of what a bag holds beside the graph's topics: the transforms
#: of ``ground_truth/transform`` and ``facet_transforms`` as tf2 has them (hovercraft_sim.data.tf)
TF_BAG_TOPICS: list[tuple[str, str, QosSpec]] = [("/tf", TF_TYPE, QosSpec()),
                                                 ("/tf_static", TF_TYPE, LATCHED)]


def default_bag_dir(world_name: str, root: str | Path = "bags") -> Path:
    """``bags/<UTC time>_<world>``, the place every run is recorded by default."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S_%fZ")
    return Path(root) / f"{stamp}_{world_name}"


def write_flight_bag(result: FlightResult, world, directory: str | Path,
                     sim_params: SimParams | None = None, overwrite: bool = False,
                     autopilot_params: AutopilotParams | None = None) -> Path:
    """Write ``result`` (which must carry its log) to a bag directory; returns its path.
    ``sim_params`` and ``autopilot_params``: what it was flown with (the defaults if None:
    the battery's readings and the fused heading are written only when they flew)."""
    log = result.log
    if log is None:
        raise ValueError("write_flight_bag: the flight was flown without keep_log")
    sp = sim_params or SimParams()
    hl = (autopilot_params or AutopilotParams()).heading_lock
    observer = HeadingLock(hl) if hl.fused_heading else None
    period = 1.0 / sp.control_rate
    eye = Eye(sp.eye, seed=0)
    bands = [of_band(a, sp.eye) for a in FACET_AZIMUTHS]
    dphis = [delta_phi(a, sp.eye) for a in FACET_AZIMUTHS]
    names = {t: full_name(t) for t, _, _ in TOPICS}
    dp = dist_record(sp.disturbances, sp.control_rate, sp.hovercraft.dt,
                     sp.hovercraft.thrusters.u_batt, sp.eye.refresh_rate)
    with BagWriter(directory, overwrite=overwrite) as bag:
        for topic, msg_type, qos in (*TOPICS, *TF_BAG_TOPICS):
            if topic == BATTERY and not dp["battery"]:
                continue        # an ideal battery: no reading, as the simulator publishes
            if topic == FUSED_HEADING and observer is None:
                continue        # the raw compass: no fused heading, as the heading lock
            bag.add_topic(names.get(topic, topic), msg_type, qos)
        stamps = [int(s) for s in log.stamp_ns]
        bag.write(names[WALLS], walls_marker_array(world, stamps[0]), stamps[0])
        facets = facet_msgs(stamps[0])
        for m in facets:
            bag.write(names[FACET_TRANSFORMS], m, stamps[0])
        bag.write("/tf_static", StaticTransforms().add(facets), stamps[0])
        of_rows = {int(k): j for j, k in enumerate(log.of_tick)}
        gyro_var = sp.gyro_noise ** 2
        active_prev = None
        for k, ns in enumerate(stamps):
            if dp["battery"]:       # the simulator's reading, first in its tick
                bag.write(names[BATTERY], msgs.battery_msg(ns, battery_voltage(k, dp)), ns)
            j = of_rows.get(k)
            if j is not None:
                var = eye.variance(log.of[j])
                for f in range(len(FACET_NAMES)):
                    lo, hi = bands[f]
                    bag.write(names[facet_topic(FACET_NAMES[f])],
                              msgs.range_msg(ns, f, log.of[j, f], dphis[f], lo, hi, var[f]), ns)
            bag.write(names[IMU], msgs.imu_msg(ns, log.gyro[k], gyro_var), ns)
            bag.write(names[COMPASS], msgs.yaw_msg(ns, log.compass[k]), ns)
            if observer is not None:
                psi_hat, _ = observer.fuse(log.compass[k], log.gyro[k], period)
                bag.write(names[FUSED_HEADING], msgs.yaw_msg(ns, psi_hat), ns)
            bag.write(names[ODOM],
                      msgs.odom_msg(ns, log.x[k], log.y[k], log.psi[k], log.v_f[k], log.v_s[k],
                                 log.r[k]), ns)
            transform = base_link_msg(ns, log.x[k], log.y[k], log.psi[k])
            bag.write(names[TRANSFORM], transform, ns)
            bag.write("/tf", tf_message_cdr([transform]), ns)
            bag.write(names[CLOCK], msgs.clock_msg(ns), ns)
            bag.write(names[SACCADE_ACTIVE], msgs.bool_msg(bool(log.lock[k])), ns)
            bag.write(names[HEADING_SETPOINT], msgs.yaw_msg(ns, log.setpoint[k]), ns)
            bag.write(names[HEADING_LOCK_CMD],
                      msgs.wrench_msg(ns, Command(0.0, 0.0, log.hl_tz[k])), ns)
            if log.active[k] != active_prev:
                active_prev = log.active[k]
                bag.write(names[ARBITER_ACTIVE], msgs.string_msg(active_prev), ns)
            bag.write(names[LIFT_FAN], msgs.float_msg(log.lift_fan[k]), ns)
            bag.write(names[CMD_WRENCH],
                      msgs.wrench_msg(ns, Command(log.fx[k], log.fy[k], log.tz[k])), ns)
            if j is not None:
                th = sp.hovercraft.thrusters
                bag.write(names[INTERSACCADIC_CMD],
                          msgs.wrench_msg(ns, Command(log.isi_u_f[j] * th.surge_gain,
                                                   log.isi_u_s[j] * th.sway_gain, 0.0)), ns)
        end_ns = stamps[-1] + sp.period_ns
        bag.write(names[OUTCOME], msgs.string_msg(result.outcome), end_ns)
        return bag.finish()
