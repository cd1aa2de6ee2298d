"""How a flight ended, and why: the failure kinds of robustness maps and reproductions.

A flight is classified from its own end (its outcome, its final hull pose, the path it
covered over its last :data:`STUCK_WINDOW`, the age of its saccades), never from what the
paper says should happen.  :class:`FlightTail` is the observer (see
:class:`hovercraft_sim.sim.flight.FlightObserver`) that keeps that end for a flight flown
without its log; the fleet engine keeps the same tail for each of its flights.

Units are SI (m, rad, s).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hovercraft_sim.errors import RobustnessError
from hovercraft_sim.world.base import HULL_LENGTH, HULL_WIDTH
from hovercraft_sim.world.vector import VectorWorld

#: Every kind a flight is classified into, in the order the rules are tried, with its meaning.
FAILURE_KINDS: dict[str, str] = {
    "exited": "exit reached, no collision (success)",
    "salient_corner": "collision at a salient corner: a convex wall corner (the tip of an "
                      "L-junction's inner corner, a baffle or a divider) within 2 cm of the hull",
    "after_saccade": "collision after a saccade (misjudged incidence or turn): a saccade "
                     "fired in the 3 s before contact",
    "no_trigger": "collision without a saccade (no trigger): no saccade in the 3 s before "
                  "contact",
    "stuck": "stuck: timed out having moved less than 0.5 m in its last 10 s",
    "timed_out": "timed out while still moving (slow or circling)",
    "left_world": "left the world's bounds",
}

CORNER_TOLERANCE = 0.02
"""[m] a salient corner this close to the hull at contact makes a 'salient_corner' collision:
a collision is detected at the first control tick (10 ms) with the hull overlapping a wall,
by then the hull has moved at most ~6 mm past first contact at 0.6 m/s; 2 cm also takes in a
hull that brushed a wall next to the tip."""
RECENT_SACCADE = 3.0
"""[s] a saccade fired this long before a collision counts as its cause: longer than the
minimum ISI (2.25 s) and than the heading lock's response time (Tr = 2.2 s, section 3.2.2),
so the whole turn the saccade ordered, and the straight it launched, lie in the window."""
STUCK_WINDOW = 10.0
"""[s] window at the end of a timed-out flight over which 'stuck' is judged."""
STUCK_PATH = 0.5
"""[m] path shorter than this over :data:`STUCK_WINDOW` is 'stuck' (mean speed under
0.05 m/s, a tenth of the steady 0.48 m/s of Eq. 6)."""
SALIENT_EPS = 1e-6
"""[rad] an angular sector must exceed pi by this much to make its corner salient."""


@dataclass(frozen=True)
class Corner:
    """A wall vertex and the directions [rad] of the walls that leave it (sorted)."""

    x: float
    y: float
    directions: tuple[float, ...]

    def salient_from(self, px: float, py: float) -> bool:
        """True if, seen from (px, py) [m], the walls around this vertex span less than 180
        degrees, i.e. the corner points into the free space the point is in (a wall's free
        end, an L-junction's inner corner seen from the corridor), not a concave corner."""
        a = math.atan2(py - self.y, px - self.x)
        dirs = self.directions
        if len(dirs) == 0:
            return False
        if len(dirs) == 1:
            return True
        two_pi = 2.0 * math.pi
        for k, lo in enumerate(dirs):
            hi = dirs[(k + 1) % len(dirs)]
            width = (hi - lo) % two_pi or two_pi
            if (a - lo) % two_pi < width:
                return width > math.pi + SALIENT_EPS
        return False


def wall_corners(world) -> list[Corner]:
    """The vertices of a vector world's walls with the directions of every wall segment that
    leaves them, including segments of other walls passing through them (so a baffle's root
    on the tunnel wall is a T, not a free end).  A grid world has none (empty list)."""
    if not isinstance(world, VectorWorld):
        return []
    segments, walls = world.segments, world.walls
    vertices: dict[tuple[float, float], None] = {}
    for pts, _closed in walls:
        for x, y in np.asarray(pts, dtype=float):
            vertices[(round(float(x), 9), round(float(y), 9))] = None
    seg = np.asarray(segments, dtype=float)
    corners = []
    for vx, vy in vertices:
        dirs: list[float] = []
        for x1, y1, x2, y2 in seg:
            ex, ey = x2 - x1, y2 - y1
            length2 = ex * ex + ey * ey
            at1 = math.hypot(x1 - vx, y1 - vy) < 1e-9
            at2 = math.hypot(x2 - vx, y2 - vy) < 1e-9
            if at1:
                dirs.append(math.atan2(ey, ex))
            elif at2:
                dirs.append(math.atan2(-ey, -ex))
            else:
                s = ((vx - x1) * ex + (vy - y1) * ey) / length2
                if 0.0 < s < 1.0 and abs((vx - x1) * ey - (vy - y1) * ex) < 1e-9 * math.sqrt(
                        length2):
                    dirs.append(math.atan2(ey, ex))
                    dirs.append(math.atan2(-ey, -ex))
        uniq = sorted({round(d % (2.0 * math.pi), 12) for d in dirs})
        corners.append(Corner(vx, vy, tuple(uniq)))
    return corners


def point_hull_distance(px: float, py: float, x: float, y: float, psi: float,
                        length: float, width: float) -> float:
    """Distance [m] from point (px, py) to the hull rectangle centred on (x, y), long axis
    along ``psi`` [rad] (0 inside)."""
    c, s = math.cos(psi), math.sin(psi)
    dx, dy = px - x, py - y
    u = c * dx + s * dy
    v = -s * dx + c * dy
    return math.hypot(max(abs(u) - 0.5 * length, 0.0), max(abs(v) - 0.5 * width, 0.0))


def salient_corner_at(world, x: float, y: float, psi: float, length: float, width: float,
                      corners: Sequence[Corner] | None = None) -> Corner | None:
    """The salient corner (seen from the hull's centre) within :data:`CORNER_TOLERANCE` of
    the hull at pose (x, y, psi), or None."""
    for c in wall_corners(world) if corners is None else corners:
        if point_hull_distance(c.x, c.y, x, y, psi, length, width) <= CORNER_TOLERANCE \
                and c.salient_from(x, y):
            return c
    return None


def classify_end(outcome: str, world, end_pose: tuple[float, float, float] | None,
                 saccade_ages: Sequence[float], recent_path: float | None,
                 hull: tuple[float, float] = (HULL_LENGTH, HULL_WIDTH),
                 corners: Sequence[Corner] | None = None) -> str:
    """The :data:`FAILURE_KINDS` key of a flight from how it ended: its ``outcome``, its final
    pose (x, y, psi) [m, m, rad], the time [s] from each of its saccades to its end, and the
    path length [m] it covered over its last :data:`STUCK_WINDOW` (None if unknown).

    Rules, in order: exited; left the world; timed out: 'stuck' if that path is under
    :data:`STUCK_PATH`, else 'timed_out'; collided: 'salient_corner' if a salient corner is
    within :data:`CORNER_TOLERANCE` of the final hull, else 'after_saccade' if a saccade fired
    within :data:`RECENT_SACCADE` of the end, else 'no_trigger'."""
    if outcome in ("exited", "left_world"):
        return outcome
    if outcome == "timed_out":
        if recent_path is None:
            raise RobustnessError("classify: a timed-out flight needs its recent path")
        return "stuck" if recent_path < STUCK_PATH else "timed_out"
    if outcome != "collided":
        raise RobustnessError(f"classify: unknown outcome {outcome!r}")
    if end_pose is None:
        raise RobustnessError("classify: a collided flight needs its final pose")
    x, y, psi = end_pose
    if salient_corner_at(world, x, y, psi, hull[0], hull[1], corners) is not None:
        return "salient_corner"
    if any(age <= RECENT_SACCADE for age in saccade_ages):
        return "after_saccade"
    return "no_trigger"


def classify(result, world, clock_origin: float = 1.0,
             hull: tuple[float, float] = (HULL_LENGTH, HULL_WIDTH),
             corners: Sequence[Corner] | None = None) -> str:
    """:func:`classify_end` of a FlightResult from its log (a flight that did not exit needs
    one): the final pose is the log's last row, one control period (a few mm) before the
    end; ``clock_origin`` [s] is the simulated time of the first tick, on whose clock saccade
    times are stamped."""
    if result.outcome in ("exited", "left_world"):
        return result.outcome
    log = result.log
    if log is None:
        raise RobustnessError(f"classify: the {result.outcome} flight of {result.world} has no "
                              "log")
    t = np.asarray(log.t)
    m = t >= t[-1] - STUCK_WINDOW if len(t) else np.zeros(0, bool)
    path = float(np.sum(np.hypot(np.diff(np.asarray(log.x)[m]), np.diff(np.asarray(log.y)[m]))))
    end = (float(log.x[-1]), float(log.y[-1]), float(log.psi[-1])) if len(t) else None
    ages = [result.duration - (e.t - clock_origin) for e in result.saccades]
    return classify_end(result.outcome, world, end, ages, path, hull, corners)


def tail_length(control_rate: float) -> int:
    """How many poses cover :data:`STUCK_WINDOW` at ``control_rate`` [Hz] (both ends)."""
    return math.ceil(STUCK_WINDOW * control_rate) + 1


class FlightTail:
    """The hull poses (x, y, psi) [m, m, rad] after each of a flight's last ``keep`` control
    ticks (the poses the simulator checks for contact): where the flight ended and how far
    it went at the end, which is all :func:`classify_end` needs of a flight without a log."""

    def __init__(self, keep: int) -> None:
        self.poses: deque[tuple[float, float, float]] = deque(maxlen=max(2, keep))

    @classmethod
    def for_rate(cls, control_rate: float) -> FlightTail:
        """A tail long enough for :data:`STUCK_WINDOW` at ``control_rate`` [Hz]."""
        return cls(tail_length(control_rate))

    def after_step(self, frame, out, state) -> None:
        """Remember the pose after the step."""
        self.poses.append((state.x, state.y, state.psi))

    @property
    def end_pose(self) -> tuple[float, float, float] | None:
        """The last pose checked: the craft's pose at the end of the flight."""
        return self.poses[-1] if self.poses else None

    def recent_path(self) -> float:
        """Path length [m] over the remembered poses (:func:`path_length`)."""
        return path_length(self.poses)

    def end_speed(self, period: float) -> float:
        """Ground speed [m/s] over the last control ``period`` [s] (:func:`track_end`)."""
        return track_end(list(self.poses)[-2:], period)[1]


def track_end(poses: Sequence[tuple[float, float, float]],
              period: float) -> tuple[tuple[float, float, float] | None, float]:
    """Where a flight ended and how fast, from the last poses it was checked at for
    contact (x, y, psi) [m, m, rad], in time order (only the last two are read), one
    control ``period`` [s] apart: the last pose (None without one) and the ground speed
    [m/s] between the last two (NaN without two).  The one rule of the end of a track, for
    :class:`FlightTail` and the fleet engine's flights."""
    if len(poses) == 0:
        return None, math.nan
    end = tuple(float(v) for v in poses[-1])
    if len(poses) < 2:
        return end, math.nan
    (x0, y0, _), (x1, y1, _) = poses[-2], poses[-1]
    return end, math.hypot(x1 - x0, y1 - y0) / period


def path_length(poses: Sequence[tuple[float, float, float]]) -> float:
    """Path length [m] through ``poses`` (x, y, psi) [m, m, rad] in time order: the sum of
    the straight steps between them (0 for fewer than two)."""
    if len(poses) < 2:
        return 0.0
    xy = np.asarray(poses, dtype=float)[:, :2]
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def saccade_ages(result, clock_origin: float) -> list[float]:
    """Time [s] from each saccade of ``result`` (stamped on the simulated clock, whose first
    tick is at ``clock_origin`` [s]) to the end of the flight."""
    return [result.duration - (e.t - clock_origin) for e in result.saccades]
