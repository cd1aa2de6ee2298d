"""Replay a recorded flight's sensor readings through the autopilot and compare its commands.

``hovercraft bag replay-autopilot DIR`` is how an autopilot change is checked against
recorded flights, simulated or flown on hardware: the recorded optic flow (the 8 ``eye/*``
Range readings of one refresh carry one stamp), gyro (``imu``) and compass go into
:class:`hovercraft_autopilot.autopilot.Autopilot` -- the cores of the four autopilot nodes,
composed with the node graph's visibility rules -- one control tick per compass reading, in
stamp order, deterministically.  What it computes is compared with what was recorded:

===========================  =============================================  ==============
topic                        compared fields                                matched by
===========================  =============================================  ==============
``heading_setpoint``         ``vector.z`` [rad]                             stamp
``heading_lock/heading``     ``vector.z`` [rad] (with ``fused_heading``)    stamp
``saccade/active``           ``data`` (0 or 1)                              order, with
                                                                            heading_setpoint
``heading_lock/cmd``         ``wrench.torque.z`` [N m]                      stamp
``intersaccadic/cmd``        ``wrench.force.x``, ``wrench.force.y`` [N]     stamp (OF set)
``cmd_wrench``               ``wrench.force.x``, ``.force.y``, ``.torque.z``  stamp
``lift_fan``                 ``data`` [-]                                   order, with
                                                                            cmd_wrench
===========================  =============================================  ==============

For each topic: how many messages were compared, the largest absolute difference (and in
which field), and the first stamp at which a difference exceeds the tolerance.  Messages
stamped outside the replayed ticks (a command published at shutdown, a recording started
late) are counted but not compared.

The fused heading (``heading_lock/heading``) is compared when the parameters fuse it
(``heading_lock.fused_heading``): the gyro-bias observer stepped once a tick on the
recorded compass and gyro readings, as the heading lock node and the batch tick step it; a
bag that holds it replayed with parameters that do not fuse has its messages counted as
recorded only (a divergence: the flight was not flown with these parameters); a bag
without it, with parameters that do not fuse, leaves the topic out of the report.

The battery's readings (``battery``, sensor_msgs/BatteryState ``voltage``), when the bag
has them, go to the arbiter's cut-off as the thrust_arbiter node takes them: at each tick
the newest reading stamped at or before it.  A bag without the topic (recorded before the
simulator published it, or of an ideal battery) gives the cut-off no reading: no cut-off,
as in the graph.

The readings enter the cores as recorded, which is how the batch runner feeds them, so a
bag of ``hovercraft run`` replays with zero difference, bit for bit.  A reading that the
nodes' input checks would drop (NaN, out of band) is dropped here too.  The initial heading
set-point is the first recorded ``heading_setpoint``; the parameters are the defaults or a
parameter file's (:func:`hovercraft_sim.data.config.load_params`).

Timing on a bag whose optic-flow stamps are not tick stamps (a real eye's driver that
stamps its own time): a set is handed to the autopilot at the last tick stamped at or
before it, so the saccade generator and the arbiter see it at the next tick as the nodes
would; the intersaccadic layer then sees the set-point and heading of that tick's
predecessor instead of that tick's.  The report counts such sets.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hovercraft_autopilot.autopilot import Autopilot, AutopilotParams
from hovercraft_autopilot.conventions import (
    BATTERY,
    CMD_WRENCH,
    COMPASS,
    FUSED_HEADING,
    HEADING_LOCK_CMD,
    HEADING_SETPOINT,
    IMU,
    INTERSACCADIC_CMD,
    LIFT_FAN,
    NAMESPACE,
    SACCADE_ACTIVE,
    facet_topic,
    full_name,
)
from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_autopilot.heading_lock import HeadingLock
from hovercraft_autopilot.messages import read_battery, read_imu, read_range, read_yaw, time_ns
from hovercraft_autopilot.thrusters import to_command
from hovercraft_autopilot.timing import NS_PER_S, eye_period, ns_to_seconds
from hovercraft_sim.bag.reader import BagReader
from hovercraft_sim.errors import BagError

#: Default tolerance on every compared field [N, N m, rad, -].
DEFAULT_TOLERANCE = 1e-9

#: Outputs compared, in report order: (relative topic, field names).
OUTPUTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (HEADING_SETPOINT, ("vector.z",)),
    (FUSED_HEADING, ("vector.z",)),
    (SACCADE_ACTIVE, ("data",)),
    (HEADING_LOCK_CMD, ("wrench.torque.z",)),
    (INTERSACCADIC_CMD, ("wrench.force.x", "wrench.force.y")),
    (CMD_WRENCH, ("wrench.force.x", "wrench.force.y", "wrench.torque.z")),
    (LIFT_FAN, ("data",)),
)


@dataclass
class TopicDiff:
    """How one output topic compares: recorded vs replayed.

    Attributes:
        topic: full topic name.
        fields: compared fields.
        compared: messages compared (present on both sides).
        max_abs_diff: largest absolute difference over every field [field unit].
        max_field: the field of that difference ("" when none).
        first_divergence_ns: stamp [ns] of the first message whose difference exceeds the
            tolerance, None if none does.
        first_divergence_field: its field.
        recorded_only: recorded messages within the replayed ticks with no replayed value.
        replayed_only: replayed values with no recorded message.
        outside: recorded messages stamped outside the replayed ticks (not compared).
        note: why the topic was not compared, if it was not.
    """

    topic: str
    fields: tuple[str, ...]
    compared: int = 0
    max_abs_diff: float = 0.0
    max_field: str = ""
    first_divergence_ns: int | None = None
    first_divergence_field: str = ""
    recorded_only: int = 0
    replayed_only: int = 0
    outside: int = 0
    note: str = ""

    def diverged(self) -> bool:
        """Beyond the tolerance somewhere, or a tick answered on one side only."""
        return (self.first_divergence_ns is not None or self.recorded_only > 0
                or self.replayed_only > 0)


@dataclass
class ReplayReport:
    """Result of :func:`replay_autopilot`."""

    bag: Path
    tolerance: float
    ticks: int = 0
    of_sets: int = 0
    of_unaligned: int = 0
    start_ns: int = 0
    end_ns: int = 0
    initial_setpoint: float = 0.0
    dropped: dict[str, int] = field(default_factory=dict)
    topics: list[TopicDiff] = field(default_factory=list)

    def diverged(self) -> bool:
        """True when any compared output differs beyond the tolerance."""
        return any(t.diverged() for t in self.topics)

    def first_divergence(self) -> tuple[int, str, str] | None:
        """(stamp [ns], topic, field) of the earliest divergence, or None."""
        found = [(t.first_divergence_ns, t.topic, t.first_divergence_field) for t in self.topics
                 if t.first_divergence_ns is not None]
        return min(found) if found else None

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form (times in seconds from the first tick and stamps in ns)."""
        return {
            "bag": str(self.bag), "tolerance": self.tolerance, "ticks": self.ticks,
            "of_sets": self.of_sets, "of_unaligned": self.of_unaligned,
            "start_ns": self.start_ns, "end_ns": self.end_ns,
            "initial_setpoint": self.initial_setpoint, "dropped": dict(self.dropped),
            "diverged": self.diverged(),
            "topics": [{
                "topic": t.topic, "fields": list(t.fields), "compared": t.compared,
                "max_abs_diff": t.max_abs_diff, "max_field": t.max_field,
                "first_divergence_ns": t.first_divergence_ns,
                "first_divergence_s": (None if t.first_divergence_ns is None
                                       else (t.first_divergence_ns - self.start_ns) / NS_PER_S),
                "first_divergence_field": t.first_divergence_field,
                "recorded_only": t.recorded_only, "replayed_only": t.replayed_only,
                "outside": t.outside, "note": t.note,
            } for t in self.topics],
        }

    def text(self) -> str:
        """A table like the module docstring describes, and a verdict line."""
        span = (self.end_ns - self.start_ns) / NS_PER_S
        lines = [f"replayed {self.bag}: {self.ticks} ticks ({span:.2f} s), {self.of_sets} "
                 f"optic-flow sets, initial set-point {math.degrees(self.initial_setpoint):.2f}"
                 f" deg, tolerance {self.tolerance:g}"]
        if self.of_unaligned:
            lines.append(f"  {self.of_unaligned} optic-flow sets not stamped at a tick: "
                         "handed over at the preceding tick")
        for reason, n in sorted(self.dropped.items()):
            lines.append(f"  dropped {n}: {reason}")
        lines.append(f"  {'topic':34s} {'compared':>8s} {'max |diff|':>11s}  first divergence")
        for t in self.topics:
            if t.note:
                lines.append(f"  {t.topic:34s} {'-':>8s} {'-':>11s}  not compared: {t.note}")
                continue
            first = "-"
            if t.first_divergence_ns is not None:
                first = (f"t = {(t.first_divergence_ns - self.start_ns) / NS_PER_S:.3f} s "
                         f"({t.first_divergence_field})")
            extra = []
            if t.recorded_only:
                extra.append(f"{t.recorded_only} recorded only")
            if t.replayed_only:
                extra.append(f"{t.replayed_only} replayed only")
            if t.outside:
                extra.append(f"{t.outside} stamped outside the ticks, not compared")
            if extra:
                first += f" ({', '.join(extra)})"
            lines.append(f"  {t.topic:34s} {t.compared:8d} {t.max_abs_diff:11.3g}  {first}")
        first = self.first_divergence()
        if self.diverged():
            if first is not None:
                lines.append(f"DIVERGED: first at t = {(first[0] - self.start_ns) / NS_PER_S:.3f}"
                             f" s (stamp {ns_to_seconds(first[0]):.3f} s) on {first[1]} "
                             f"{first[2]}")
            else:
                lines.append("DIVERGED: ticks answered on one side only")
        else:
            lines.append(f"same behaviour: every difference <= {self.tolerance:g}")
        return "\n".join(lines)


def _field(msg: Any, path: str) -> float:
    value = msg
    for part in path.split("."):
        value = getattr(value, part)
    return float(value)


@dataclass
class _Recorded:
    """What the bag holds, as plain values."""

    compass: dict[int, float] = field(default_factory=dict)
    imu: dict[int, float] = field(default_factory=dict)
    of: dict[int, list[float | None]] = field(default_factory=dict)
    #: the battery's readings [V] by stamp (none: a bag without the topic)
    battery: dict[int, float] = field(default_factory=dict)
    #: {topic: [(stamp, values)]} in log order; a stamp repeats when a node answered a
    #: repeated input again.
    stamped: dict[str, list[tuple[int, tuple[float, ...]]]] = field(default_factory=dict)
    ordered: dict[str, list[tuple[float, ...]]] = field(default_factory=dict)


def _read(reader: BagReader, namespace: str, report: ReplayReport) -> _Recorded:
    name = {t: full_name(t, namespace) for t in (COMPASS, IMU)}
    facets = {full_name(facet_topic(n), namespace): i for i, n in enumerate(FACET_NAMES)}
    outputs = {full_name(t, namespace): (t, fields) for t, fields in OUTPUTS}
    missing = [t for t in (*name.values(), *facets) if t not in reader.topics]
    if missing:
        raise BagError(f"{reader.path}: no {missing[0]!r} in bag: the autopilot's sensor "
                       f"topics are {name[COMPASS]}, {name[IMU]} and "
                       f"{full_name('eye', namespace)}/* (see --namespace)")
    battery = full_name(BATTERY, namespace)
    wanted = [*name.values(), *facets, *(t for t in outputs if t in reader.topics),
              *([battery] if battery in reader.topics else [])]
    rec = _Recorded()

    def drop(topic: str, reason: str) -> None:
        key = f"{topic}: {reason}"
        report.dropped[key] = report.dropped.get(key, 0) + 1

    for topic, _log_ns, msg in reader.messages(wanted):
        if topic in facets:
            value, _ = read_range(msg)
            if value is None:
                drop(topic, "invalid reading")
                continue
            row = rec.of.setdefault(time_ns(msg.header.stamp), [None] * len(FACET_NAMES))
            row[facets[topic]] = float(msg.range)
        elif topic == name[COMPASS]:
            value, _ = read_yaw(msg)
            if value is None:
                drop(topic, "invalid reading")
                continue
            rec.compass[time_ns(msg.header.stamp)] = float(msg.vector.z)
        elif topic == battery:
            value, _ = read_battery(msg)
            if value is None:
                drop(topic, "invalid reading")
                continue
            rec.battery[time_ns(msg.header.stamp)] = value
        elif topic == name[IMU]:
            value, _ = read_imu(msg)
            if value is None:
                drop(topic, "invalid reading")
                continue
            rec.imu[time_ns(msg.header.stamp)] = value
        else:
            rel, fields = outputs[topic]
            values = tuple(_field(msg, f) for f in fields)
            if rel in (SACCADE_ACTIVE, LIFT_FAN):
                rec.ordered.setdefault(rel, []).append(values)
            else:
                rec.stamped.setdefault(rel, []).append((time_ns(msg.header.stamp), values))
    return rec


def replay_autopilot(bag: str | Path, params: AutopilotParams | None = None,
                     control_period: float = 0.01, namespace: str = NAMESPACE,
                     tolerance: float = DEFAULT_TOLERANCE,
                     initial_setpoint: float | None = None,
                     of_period: float = eye_period()) -> ReplayReport:
    """Feed a bag's sensor readings into the autopilot and compare its outputs.

    Args:
        bag: bag directory or .mcap file.
        params: autopilot parameters (default: the paper's).
        control_period: the heading lock's sample time [s].
        namespace: namespace of the recorded graph topics.
        tolerance: largest accepted absolute difference of any field [N, N m, rad, -].
        initial_setpoint: heading set-point before the first saccade [rad]; default: the
            first recorded ``heading_setpoint``.
        of_period: the recording eye's refresh period [s] (the regulators' first step and
            the arbiter's intersaccadic timeout), 1 / the simulator's ``eye.refresh_rate``.

    Raises:
        BagError: unreadable bag, missing sensor topics, no tick, no set-point.
    """
    if not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise BagError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
    if not (math.isfinite(of_period) and of_period > 0.0):
        raise BagError(f"of_period must be a finite number > 0 s, got {of_period!r}")
    reader = BagReader(bag)
    report = ReplayReport(Path(bag), tolerance)
    rec = _read(reader, namespace, report)
    ticks = sorted(set(rec.compass) & set(rec.imu))
    for stamp in set(rec.compass) ^ set(rec.imu):
        which = IMU if stamp in rec.compass else COMPASS
        key = f"tick at {ns_to_seconds(stamp):.3f} s: no {which} reading with its stamp"
        report.dropped[key] = report.dropped.get(key, 0) + 1
    if not ticks:
        raise BagError(f"{reader.path}: no compass and imu readings with the same stamp: "
                       "nothing to replay")
    if initial_setpoint is None:
        recorded = rec.stamped.get(HEADING_SETPOINT)
        if not recorded:
            raise BagError(f"{reader.path}: no {full_name(HEADING_SETPOINT, namespace)} to take "
                           "the initial set-point from (give one)")
        initial_setpoint = min(recorded)[1][0]
    report.initial_setpoint = initial_setpoint
    report.start_ns, report.end_ns, report.ticks = ticks[0], ticks[-1], len(ticks)

    # Optic-flow sets: complete ones only, each handed over at its tick (or the one before).
    of_at: dict[int, tuple[int, tuple[float, ...]]] = {}
    for stamp in sorted(rec.of):
        row = rec.of[stamp]
        if any(v is None for v in row):
            key = "optic-flow set with a facet missing or invalid"
            report.dropped[key] = report.dropped.get(key, 0) + 1
            continue
        i = bisect_right(ticks, stamp) - 1
        if i < 0:
            continue
        if ticks[i] != stamp:
            report.of_unaligned += 1
        of_at[ticks[i]] = (stamp, tuple(v for v in row if v is not None))
        report.of_sets += 1

    pilot = Autopilot(initial_setpoint, params, control_period, t0=ns_to_seconds(ticks[0]),
                      of_period=of_period)
    thrusters = pilot.params.thrusters
    # the heading lock node's fusion: the observer on the readings the autopilot takes
    fusing = pilot.params.heading_lock.fused_heading
    observer = HeadingLock(pilot.params.heading_lock) if fusing else None
    replayed: dict[str, dict[int, tuple[float, ...]]] = {t: {} for t, _ in OUTPUTS}
    readings = sorted(rec.battery)        # the battery's, as the arbiter node takes them
    used = 0
    for stamp in ticks:
        if used < len(readings) and readings[used] <= stamp:
            while used < len(readings) and readings[used] <= stamp:
                used += 1
            pilot.battery(rec.battery[readings[used - 1]])
        of = of_at.get(stamp)
        out = pilot.tick(ns_to_seconds(stamp), rec.imu[stamp], rec.compass[stamp],
                         None if of is None else of[1])
        replayed[HEADING_SETPOINT][stamp] = (out.setpoint,)
        if observer is not None:
            replayed[FUSED_HEADING][stamp] = (observer.fuse(rec.compass[stamp], rec.imu[stamp],
                                                            control_period)[0],)
        replayed[SACCADE_ACTIVE][stamp] = (float(out.saccade_lock),)
        replayed[HEADING_LOCK_CMD][stamp] = (out.heading_lock_tz,)
        replayed[CMD_WRENCH][stamp] = (out.command.fx, out.command.fy, out.command.tz)
        replayed[LIFT_FAN][stamp] = (out.lift_fan,)
        if of is not None and out.intersaccadic is not None:
            isi = to_command(out.intersaccadic.u_f, out.intersaccadic.u_s, 0.0, thrusters)
            replayed[INTERSACCADIC_CMD][of[0]] = (isi.fx, isi.fy)

    # Unstamped outputs take the stamps of the stamped topic published with them.
    partner = {SACCADE_ACTIVE: HEADING_SETPOINT, LIFT_FAN: CMD_WRENCH}
    for rel, fields in OUTPUTS:
        if rel == FUSED_HEADING and not fusing and full_name(rel, namespace) not in reader.topics:
            continue        # neither flown nor replayed with the fused heading
        diff = TopicDiff(full_name(rel, namespace), fields)
        report.topics.append(diff)
        if rel in partner:
            values = rec.ordered.get(rel, [])
            stamps = [stamp for stamp, _ in rec.stamped.get(partner[rel], [])]
            if not values:
                diff.note = "not in the bag"
                continue
            if len(values) != len(stamps):
                diff.note = (f"{len(values)} messages but {len(stamps)} on "
                             f"{full_name(partner[rel], namespace)}: cannot pair them")
                continue
            recorded = list(zip(stamps, values, strict=True))
        else:
            if full_name(rel, namespace) not in reader.topics:
                diff.note = "not in the bag"
                continue
            recorded = rec.stamped.get(rel, [])
        _compare(diff, recorded, replayed[rel], ticks[0], ticks[-1], tolerance)
    return report


def _compare(diff: TopicDiff, recorded: list[tuple[int, tuple[float, ...]]],
             replayed: dict[int, tuple[float, ...]], first: int, last: int,
             tolerance: float) -> None:
    """Every recorded message against the replayed value of its stamp (a repeated stamp is
    compared each time)."""
    for stamp, values in sorted(recorded, key=lambda item: item[0]):
        if stamp not in replayed:
            if first <= stamp <= last:
                diff.recorded_only += 1
            else:
                diff.outside += 1
            continue
        diff.compared += 1
        for name, a, b in zip(diff.fields, values, replayed[stamp], strict=True):
            d = abs(a - b) if not (math.isnan(a) and math.isnan(b)) else 0.0
            if math.isnan(d):
                d = math.inf
            if d > diff.max_abs_diff:
                diff.max_abs_diff, diff.max_field = d, name
            if d > tolerance and diff.first_divergence_ns is None:
                diff.first_divergence_ns, diff.first_divergence_field = stamp, name
    diff.replayed_only = len(set(replayed) - {stamp for stamp, _ in recorded})


def replay_from_files(bag: str | Path, params_file: str | Path | None = None,
                      **kwargs: Any) -> ReplayReport:
    """:func:`replay_autopilot` with the parameters (and control period) of a parameter
    file as ``hovercraft run --params`` reads it (the eye's refresh period included)."""
    from hovercraft_sim.data.config import load_params

    sim, autopilot = load_params(params_file)
    return replay_autopilot(bag, autopilot, 1.0 / sim.control_rate,
                            of_period=eye_period(sim.eye.refresh_rate), **kwargs)

