"""The world of the simulated hovercraft: corridor walls, exit gates and start poses.

Two kinds of world share one interface (:class:`World`):

* :class:`VectorWorld` -- walls are polylines and polygons of zero thickness, read from a
  world YAML file (format in ``docs/worlds.md``).  Ray casting is exact against every wall
  segment; hull and distance queries use a uniform bucket grid built at load time.
* :class:`GridWorld` -- walls are the occupied cells of a nav2 ``map_server`` occupancy map
  (YAML + PGM/PNG image), like the 6000 x 6000, 1 mm binary matrix of Serres & Ruffier
  (2015, section 2.1).  Ray casting is an exact grid traversal (Amanatides-Woo crossings,
  vectorised with numpy) on a two-level grid of 16 x 16-cell blocks.

Units are SI throughout (metres, radians); the world frame follows REP 103 (x east, y north,
yaw counter-clockwise from +x).  Degrees appear only in the YAML files (keys ending in
``_deg``) and are converted once, at load.  Every error is a :class:`WorldError` whose one-line
message names the file, the field and the bad value.

This module is plain Python + numpy (+ PyYAML, Pillow for maps); it never imports rclpy.
"""

from __future__ import annotations

import math
import sys
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import yaml

from hovercraft_sim.errors import WorldError

__all__ = [
    "HULL_LENGTH",
    "HULL_WIDTH",
    "GridWorld",
    "StartPose",
    "StartSet",
    "VectorWorld",
    "World",
    "load_world",
    "rasterize",
    "save_map",
    "shipped_worlds",
    "world_from_dict",
    "worlds_dir",
]

PACKAGE = "saccadic_hovercraft"

HULL_LENGTH = 0.36
"""Length of the hovercraft's hull [m] (Serres & Ruffier 2015, Fig. 1a: 0.36 x 0.21 x 0.14 m)."""
HULL_WIDTH = 0.21
"""Width of the hovercraft's hull [m]."""

CONTACT_TOLERANCE = 1e-9
"""A wall closer than this to the hull [m] counts as touching it, i.e. as a collision."""

DEFAULT_CORRIDOR_AXIS_DEG = 90.0
"""Corridor axis used when a world file gives no ``corridor_axis_deg`` (north, the paper's
corridor Y axis)."""

# Bucket grid of a VectorWorld.
_BUCKET_CELL = 0.05  # [m] side of a bucket cell
_BUCKET_MARGIN = 0.5  # [m] the bucket grid covers the bounds grown by this margin
_BUCKET_MAX_CELLS = 250_000  # the cell grows until the grid has at most this many cells
_NEAR_RADIUS = 0.25  # [m] hulls whose circumscribed radius is below this use the buckets

# Block grid of a GridWorld.
_BLOCK = 16  # [cells] side of a block (distance bounds, hull and wall-distance queries)
_LOWER_BOUND_REACH = 0.6  # [m] the block clearance map is exact up to at least this distance
_BLOCKS_PER_PASS = 8  # occupied blocks whose cells are traversed at once

_RAY_EPS = 1e-9  # relative tolerance on the wall parameter of a ray hit (corners are hit)
_NUDGE = 1e-9  # [cells] nudge along a ray that picks the cell a ray starts in
_STEPS = np.arange(1.0, 4097.0)  # boundary counters of a traversal (grown on demand)

# Keys of the two YAML formats.
_VECTOR_KEYS = ("name", "description", "bounds", "walls", "exits", "corridor_axis_deg",
                "start_sets", "geometry")
_VECTOR_REQUIRED = ("name", "bounds", "walls")
_MAP_KEYS = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate",
             "mode")
_MAP_EXTENSION_KEYS = ("name", "description", "exits", "corridor_axis_deg", "start_sets",
                       "geometry")
_MAP_REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate")
_WALL_KEYS = ("points", "closed", "polygon")
_START_SET_KEYS = ("description", "poses")
_POSE_KEYS = ("x", "y", "psi_deg", "psi_set_deg")


@dataclass(frozen=True)
class StartPose:
    """Initial pose of a flight: position ``x``, ``y`` [m], heading ``psi`` [rad] and initial
    heading set-point ``psi_set`` [rad] (world frame, yaw counter-clockwise from +x)."""

    x: float
    y: float
    psi: float
    psi_set: float


@dataclass(frozen=True)
class StartSet:
    """A named set of start poses, e.g. the 7 starts of Fig. 3a."""

    name: str
    description: str
    poses: tuple[StartPose, ...]


# ---------------------------------------------------------------------------------------------
# Error helpers


def _fmt(value: Any) -> str:
    """A short one-line rendering of a bad value for an error message."""
    if isinstance(value, float):
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    text = repr(value).replace("\n", " ")
    return text if len(text) <= 60 else text[:57] + "..."


def _fail(src: str, where: str, problem: str) -> NoReturn:
    """Raise the WorldError ``<src>: <where>: <problem>`` (one line)."""
    prefix = f"{src}: {where}: " if where else f"{src}: "
    raise WorldError((prefix + problem).replace("\n", " "))


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _check_keys(obj: Any, src: str, where: str, allowed: Sequence[str],
                required: Sequence[str] = ()) -> Mapping[str, Any]:
    """``obj`` must be a mapping with string keys from ``allowed`` holding every ``required``."""
    if not isinstance(obj, Mapping):
        _fail(src, where or "(top level)", f"must be a mapping, got {_fmt(obj)}")
    for key in obj:
        if key not in allowed:
            _fail(src, _join(where, str(key)),
                  f"unknown key {str(key)!r} (allowed keys: {', '.join(allowed)})")
    for key in required:
        if key not in obj:
            _fail(src, _join(where, key), "missing required key")
    return obj


def _number(value: Any, src: str, where: str, what: str = "value") -> float:
    """A finite float from a YAML scalar (bools are rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(src, where, f"{what} must be a number, got {_fmt(value)}")
    number = float(value)
    if not math.isfinite(number):
        _fail(src, where, f"{what} is {_fmt(number)}")
    return number


def _point(value: Any, src: str, where: str) -> tuple[float, float]:
    """An (x, y) pair [m]."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        _fail(src, where, f"a point must be a pair [x, y], got {_fmt(value)}")
    return (_number(value[0], src, where, "x coordinate"),
            _number(value[1], src, where, "y coordinate"))


def _text(value: Any, src: str, where: str) -> str:
    if not isinstance(value, str):
        _fail(src, where, f"must be a string, got {_fmt(value)}")
    return value


# ---------------------------------------------------------------------------------------------
# World base class


class World(ABC):
    """What the simulator, the eye and the tools need to know about a world.

    Attributes: ``name``, ``description``, ``source`` (the file read, or None), ``bounds``
    ``(xmin, ymin, xmax, ymax)`` [m] (leaving them ends a flight), ``exits`` ``(M, 4)``
    ``x1, y1, x2, y2`` [m] (gates; crossing one is "exiting the corridor"), ``start_sets``,
    ``corridor_axis`` [rad] (default initial heading set-point) and ``geometry`` (the named
    parameters the world was generated from, informative only).
    """

    def __init__(self, *, name: str, description: str,
                 bounds: tuple[float, float, float, float],
                 exits: Iterable[Sequence[float]] = (),
                 start_sets: Mapping[str, StartSet] | None = None,
                 corridor_axis: float = math.radians(DEFAULT_CORRIDOR_AXIS_DEG),
                 source: Path | None = None,
                 geometry: Mapping[str, Any] | None = None) -> None:
        self.name = str(name)
        self.description = str(description)
        self.source = Path(source) if source is not None else None
        xmin, ymin, xmax, ymax = (float(b) for b in bounds)
        if not (math.isfinite(xmin + ymin + xmax + ymax) and xmin < xmax and ymin < ymax):
            _fail(self._label, "bounds", f"need xmin < xmax and ymin < ymax, got "
                  f"{_fmt([xmin, ymin, xmax, ymax])}")
        self.bounds = (xmin, ymin, xmax, ymax)
        gates = np.asarray(list(exits), dtype=float).reshape(-1, 4)
        self.exits = gates
        self._gates = [tuple(float(v) for v in g) for g in gates]
        self.start_sets: dict[str, StartSet] = dict(start_sets or {})
        self.corridor_axis = float(corridor_axis)
        self.geometry: dict[str, Any] = dict(geometry or {})

    @property
    def _label(self) -> str:
        """How error messages name this world: its file, or its name."""
        source = getattr(self, "source", None)
        return str(source) if source is not None else f"world {getattr(self, 'name', '?')!r}"

    # -- queries every world answers ------------------------------------------------------

    @abstractmethod
    def raycast(self, x: float, y: float, angles: np.ndarray,
                max_range: float = 20.0) -> np.ndarray:
        """Distance [m] from (x, y) [m] to the first wall along each absolute world angle
        ``angles`` [rad] (any shape; the result has the same shape); ``np.inf`` where no wall
        lies within ``max_range`` [m].  A ray from a point on a wall returns 0."""

    @abstractmethod
    def hull_collides(self, x: float, y: float, psi: float, length: float = HULL_LENGTH,
                      width: float = HULL_WIDTH) -> bool:
        """True if the hull -- a ``length`` x ``width`` [m] rectangle centred on (x, y) [m],
        long axis along ``psi`` [rad] -- touches or overlaps a wall (contact counts, within
        :data:`CONTACT_TOLERANCE`).  A non-finite pose collides (fail safe)."""

    @abstractmethod
    def wall_distance(self, x: float, y: float) -> float:
        """Euclidean distance [m] from (x, y) [m] to the nearest wall (0 on a wall, inf in a
        world without walls, NaN for a non-finite point)."""

    @abstractmethod
    def wall_polylines(self) -> list[np.ndarray]:
        """The walls for drawing (matplotlib, ROS markers): a list of (K, 2) arrays [m]."""

    def in_bounds(self, x: float, y: float) -> bool:
        """True if (x, y) [m] lies inside the closed bounds rectangle."""
        xmin, ymin, xmax, ymax = self.bounds
        return xmin <= x <= xmax and ymin <= y <= ymax

    def crossed_exit(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """True if the motion segment (x0, y0) -> (x1, y1) [m] crosses an exit gate.

        The segment is half-open: ending on a gate counts, starting on one does not (so one
        crossing is reported once); the direction of the crossing does not matter, and a
        motion along the gate's own line does not cross it."""
        mx = x1 - x0
        my = y1 - y0
        for gx1, gy1, gx2, gy2 in self._gates:
            ex = gx2 - gx1
            ey = gy2 - gy1
            den = mx * ey - my * ex
            if den == 0.0:
                continue
            wx = gx1 - x0
            wy = gy1 - y0
            u = (wx * ey - wy * ex) / den
            s = (wx * my - wy * mx) / den
            if 0.0 < u <= 1.0 and -_RAY_EPS <= s <= 1.0 + _RAY_EPS:
                return True
        return False

    def start_poses(self, set_name: str) -> tuple[StartPose, ...]:
        """The poses of start set ``set_name`` (WorldError naming the known sets if absent)."""
        try:
            return self.start_sets[set_name].poses
        except KeyError:
            known = ", ".join(sorted(self.start_sets)) or "none"
            _fail(self._label, "start_sets", f"no start set {set_name!r} (known: {known})")

    def validate_start_sets(self) -> None:
        """Raise WorldError unless every start pose lies in the bounds with its hull clear of
        the walls, enclosed by walls that only an exit lets the craft out of
        (:func:`hovercraft_sim.world_check.check_enclosed`); the error names the start set and
        the pose index."""
        for set_name, start_set in self.start_sets.items():
            for i, pose in enumerate(start_set.poses):
                where = f"start_sets.{set_name}.poses[{i}]"
                if not self.in_bounds(pose.x, pose.y):
                    _fail(self._label, where,
                          f"start (x, y) = ({pose.x:g}, {pose.y:g}) m is outside the bounds "
                          f"{list(self.bounds)}")
                if self.hull_collides(pose.x, pose.y, pose.psi):
                    _fail(self._label, where,
                          f"hull at (x, y, psi) = ({pose.x:g} m, {pose.y:g} m, "
                          f"{math.degrees(pose.psi):g} deg) intersects a wall (wall "
                          f"{self.wall_distance(pose.x, pose.y):.4f} m from its centre)")
        from hovercraft_sim.world_check import check_enclosed

        check_enclosed(self)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(name={self.name!r}, bounds={self.bounds}, "
                f"exits={len(self._gates)}, start_sets={sorted(self.start_sets)})")


# ---------------------------------------------------------------------------------------------
# Vector world


def _hull_hits_segment(x: float, y: float, c: float, s: float, a: float, b: float,
                       seg: tuple[float, float, float, float, float]) -> bool:
    """Liang-Barsky clip of one wall segment against the hull box |u| <= a, |v| <= b in the
    hull frame (centre (x, y), axes (c, s) and (-s, c)); True if any part of it is inside."""
    ax, ay, ex, ey, _ = seg
    wx = ax - x
    wy = ay - y
    u0 = wx * c + wy * s
    v0 = wy * c - wx * s
    du = ex * c + ey * s
    dv = ey * c - ex * s
    t0 = 0.0
    t1 = 1.0
    for p, q in ((-du, u0 + a), (du, a - u0), (-dv, v0 + b), (dv, b - v0)):
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            r = q / p
            if p < 0.0:
                if r > t0:
                    t0 = r
            elif r < t1:
                t1 = r
            if t0 > t1:
                return False
    return True


def ray_segment_hits(wx: np.ndarray, wy: np.ndarray, c: np.ndarray, s: np.ndarray,
                     ex: np.ndarray, ey: np.ndarray, length: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Distances [m] along rays of direction (c, s) to wall segments starting at (wx, wy)
    from the ray's origin with edge vector (ex, ey) and ``length``, broadcast over any leading
    axes: inf where a ray misses a segment (a corner within ``_RAY_EPS`` is hit), and
    cross(w, e), |e| times the origin's distance to each wall's line (for collinear rays)."""
    cross_we = wx * ey - wy * ex  # |e| x distance of (x, y) to the wall's line
    den = c * ey - s * ex  # cross(d, e)
    snum = wx * s - wy * c  # cross(w, d)
    sign = np.sign(den)
    den = den * sign
    tnum = cross_we * sign
    snum = snum * sign
    tol = den * _RAY_EPS
    hit = (den > 1e-12 * length) & (tnum >= -tol) & (snum >= -tol) & (snum <= den + tol)
    return np.divide(tnum, den, out=np.full(den.shape, np.inf), where=hit), cross_we


class VectorWorld(World):
    """A world whose walls are zero-thickness polylines and polygons.

    ``walls``: a sequence of (K, 2) arrays of vertices [m]; ``closed[i]`` says whether wall i
    is a polygon (an edge joins its last vertex to its first).  Other keyword arguments are
    the :class:`World` attributes (``bounds`` defaults to the walls' bounding box).  When
    ``validate`` is true the start sets are checked (:meth:`World.validate_start_sets`).
    """

    def __init__(self, walls: Sequence[Any], *, closed: Sequence[bool] | None = None,
                 name: str = "world", description: str = "",
                 bounds: Sequence[float] | None = None,
                 exits: Iterable[Sequence[float]] = (),
                 start_sets: Mapping[str, StartSet] | None = None,
                 corridor_axis: float = math.radians(DEFAULT_CORRIDOR_AXIS_DEG),
                 source: Path | None = None, geometry: Mapping[str, Any] | None = None,
                 validate: bool = True) -> None:
        self.name = str(name)
        self.source = Path(source) if source is not None else None
        arrays = [np.asarray(w, dtype=float).reshape(-1, 2) for w in walls]
        flags = [False] * len(arrays) if closed is None else [bool(f) for f in closed]
        if len(flags) != len(arrays):
            _fail(self._label, "walls", f"{len(arrays)} walls but {len(flags)} closed flags")
        if not arrays:
            _fail(self._label, "walls", "must hold at least one wall")
        segments = []
        for i, (pts, is_closed) in enumerate(zip(arrays, flags, strict=True)):
            if not np.all(np.isfinite(pts)):
                _fail(self._label, f"walls[{i}]", "a coordinate is not finite")
            need = 3 if is_closed else 2
            if len(pts) < need:
                _fail(self._label, f"walls[{i}]",
                      f"needs at least {need} points, got {len(pts)}")
            ring = np.vstack([pts, pts[:1]]) if is_closed else pts
            segments.append(np.hstack([ring[:-1], ring[1:]]))
        seg = np.vstack(segments)
        lengths = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
        keep = lengths > 0.0
        seg = seg[keep]
        if len(seg) == 0:
            _fail(self._label, "walls", "no wall segment has a non-zero length")
        if bounds is None:
            corners = seg.reshape(-1, 2)
            bounds = (*corners.min(axis=0).tolist(), *corners.max(axis=0).tolist())
        super().__init__(name=name, description=description, bounds=tuple(bounds),
                         exits=exits, start_sets=start_sets, corridor_axis=corridor_axis,
                         source=source, geometry=geometry)
        self._walls = [(pts.copy(), f) for pts, f in zip(arrays, flags, strict=True)]
        self.segments = seg
        """(N, 4) wall segments x1, y1, x2, y2 [m]."""
        self._ax = np.ascontiguousarray(seg[:, 0])
        self._ay = np.ascontiguousarray(seg[:, 1])
        self._ex = np.ascontiguousarray(seg[:, 2] - seg[:, 0])
        self._ey = np.ascontiguousarray(seg[:, 3] - seg[:, 1])
        self._len = np.hypot(self._ex, self._ey)
        self._inv_ee = 1.0 / (self._len * self._len)
        self._seg_py = [tuple(v) for v in np.column_stack(
            [self._ax, self._ay, self._ex, self._ey, self._inv_ee]).tolist()]
        self._build_buckets()
        if validate:
            self.validate_start_sets()

    # -- bucket grid ----------------------------------------------------------------------

    def _build_buckets(self) -> None:
        """Uniform grid of square cells over the bounds (grown by a margin).  For each cell
        with centre c it stores: a lower bound of the wall distance over the whole cell,
        ``D(c) - h / sqrt 2``; the segments that can be nearest to a point of the cell
        (``dist(c, s) <= D(c) + h sqrt 2``); and the segments within ``_NEAR_RADIUS`` of any
        point of the cell (``dist(c, s) <= _NEAR_RADIUS + h / sqrt 2``)."""
        xmin, ymin, xmax, ymax = self.bounds
        h = _BUCKET_CELL
        width = xmax - xmin + 2.0 * _BUCKET_MARGIN
        height = ymax - ymin + 2.0 * _BUCKET_MARGIN
        while math.ceil(width / h) * math.ceil(height / h) > _BUCKET_MAX_CELLS:
            h *= 1.25
        nx = math.ceil(width / h)
        ny = math.ceil(height / h)
        self._gx0 = xmin - _BUCKET_MARGIN
        self._gy0 = ymin - _BUCKET_MARGIN
        self._h = h
        self._inv_h = 1.0 / h
        self._nx = nx
        self._ny = ny
        jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
        cx = (self._gx0 + (jj.ravel() + 0.5) * h)[:, None]
        cy = (self._gy0 + (ii.ravel() + 0.5) * h)[:, None]
        ncell = nx * ny
        n_seg = len(self._ax)
        chunk = max(1, 2_000_000 // max(n_seg, 1))
        half_diag = h / math.sqrt(2.0)
        dmin = np.concatenate([self._distances(cx[k:k + chunk], cy[k:k + chunk]).min(axis=1)
                               for k in range(0, ncell, chunk)])
        self._dmin = dmin
        self._lower = (dmin - half_diag).tolist()
        # Candidate lists are filled on first use (a flight visits few cells).
        self._nearest: list[tuple | None] = [None] * ncell
        self._near: list[tuple | None] = [None] * ncell

    def _fill(self, k: int) -> None:
        """Compute the two candidate lists of bucket cell ``k``."""
        h = self._h
        half_diag = h / math.sqrt(2.0)
        cx = self._gx0 + (k % self._nx + 0.5) * h
        cy = self._gy0 + (k // self._nx + 0.5) * h
        d = self._distances(np.array([[cx]]), np.array([[cy]]))[0]
        segs = self._seg_py
        self._nearest[k] = tuple(segs[i] for i in np.flatnonzero(
            d <= self._dmin[k] + 2.0 * half_diag + 1e-12))
        self._near[k] = tuple(segs[i] for i in np.flatnonzero(
            d <= _NEAR_RADIUS + half_diag + 1e-12))

    def _distances(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Point-to-segment distances [m]: points (M, 1) against all N segments -> (M, N)."""
        wx = px - self._ax
        wy = py - self._ay
        t = np.clip((wx * self._ex + wy * self._ey) * self._inv_ee, 0.0, 1.0)
        return np.hypot(wx - t * self._ex, wy - t * self._ey)

    def _cell(self, x: float, y: float) -> int:
        """Index of the bucket cell holding (x, y), or -1 outside the bucket grid."""
        fx = (x - self._gx0) * self._inv_h
        fy = (y - self._gy0) * self._inv_h
        if 0.0 <= fx < self._nx and 0.0 <= fy < self._ny:
            return int(fy) * self._nx + int(fx)
        return -1

    # -- queries --------------------------------------------------------------------------

    def raycast(self, x: float, y: float, angles: np.ndarray,
                max_range: float = 20.0) -> np.ndarray:
        """Exact ray casting against every segment (all rays x all segments in one numpy
        pass).  See :meth:`World.raycast`."""
        ang = np.asarray(angles, dtype=float)
        c = np.cos(ang).reshape(-1, 1)
        s = np.sin(ang).reshape(-1, 1)
        wx = self._ax - x
        wy = self._ay - y
        t, cross_we = ray_segment_hits(wx, wy, c, s, self._ex, self._ey, self._len)
        dist = t.min(axis=1)
        collinear = np.abs(cross_we) <= 1e-9 * self._len
        if collinear.any():
            dist = np.minimum(dist, self._collinear_hits(wx, wy, c, s, collinear))
        dist = np.maximum(dist, 0.0)
        dist[dist > max_range] = np.inf
        return dist.reshape(ang.shape)

    def _collinear_hits(self, wx: np.ndarray, wy: np.ndarray, c: np.ndarray, s: np.ndarray,
                        collinear: np.ndarray) -> np.ndarray:
        """Hits of rays running along the line of a wall whose line holds the ray origin."""
        idx = np.flatnonzero(collinear)
        ex = self._ex[idx]
        ey = self._ey[idx]
        parallel = np.abs(c * ey - s * ex) <= 1e-9 * self._len[idx]
        ta = wx[idx] * c + wy[idx] * s  # (n, k) projections of the two ends on the ray
        tb = (wx[idx] + ex) * c + (wy[idx] + ey) * s
        lo = np.minimum(ta, tb)
        hi = np.maximum(ta, tb)
        t = np.where(parallel & (hi >= 0.0), np.maximum(lo, 0.0), np.inf)
        return t.min(axis=1)

    def hull_collides(self, x: float, y: float, psi: float, length: float = HULL_LENGTH,
                      width: float = HULL_WIDTH) -> bool:
        """See :meth:`World.hull_collides`.  Early out on the bucket's distance lower bound;
        otherwise an exact Liang-Barsky clip of each nearby segment against the hull."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)):
            return True
        radius = 0.5 * math.hypot(length, width)
        k = self._cell(x, y)
        if k >= 0:
            if self._lower[k] > radius + CONTACT_TOLERANCE:
                return False
            if radius <= _NEAR_RADIUS:
                if self._near[k] is None:
                    self._fill(k)
                candidates = self._near[k]
            else:
                candidates = self._within(x, y, radius)
        else:
            candidates = self._within(x, y, radius)
        c = math.cos(psi)
        s = math.sin(psi)
        a = 0.5 * length + CONTACT_TOLERANCE
        b = 0.5 * width + CONTACT_TOLERANCE
        return any(_hull_hits_segment(x, y, c, s, a, b, seg) for seg in candidates)

    def _within(self, x: float, y: float, radius: float) -> list[tuple]:
        """Segments closer than ``radius`` [m] to (x, y) (numpy over all segments)."""
        d = self._distances(np.array([[x]]), np.array([[y]]))[0]
        return [self._seg_py[k] for k in np.flatnonzero(d <= radius + CONTACT_TOLERANCE)]

    def wall_distance(self, x: float, y: float) -> float:
        """See :meth:`World.wall_distance` (exact; pure Python over the bucket's few
        candidate segments, numpy over all segments outside the bucket grid)."""
        k = self._cell(x, y)
        if k < 0:
            if not (math.isfinite(x) and math.isfinite(y)):
                return math.nan
            return float(self._distances(np.array([[x]]), np.array([[y]])).min())
        if self._nearest[k] is None:
            self._fill(k)
        best = math.inf
        for ax, ay, ex, ey, inv_ee in self._nearest[k]:
            wx = x - ax
            wy = y - ay
            t = (wx * ex + wy * ey) * inv_ee
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
            dx = wx - t * ex
            dy = wy - t * ey
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
        return math.sqrt(best)

    def wall_polylines(self) -> list[np.ndarray]:
        """Each wall as a (K, 2) array [m]; a polygon repeats its first vertex at the end."""
        return [np.vstack([p, p[:1]]) if closed else p.copy() for p, closed in self._walls]

    @property
    def walls(self) -> list[tuple[np.ndarray, bool]]:
        """The walls as given: (vertices (K, 2) [m], closed) pairs."""
        return [(p.copy(), closed) for p, closed in self._walls]


# ---------------------------------------------------------------------------------------------
# Grid traversal


def _ray_cells(p: np.ndarray, d: np.ndarray, ta: np.ndarray, tb: np.ndarray, nmax: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every cell that the rays p + t d enter for t in [ta, tb] (Amanatides-Woo crossings).

    Units are cells of the grid traversed (cell (i, j) covers [j, j+1] x [i, i+1]); ``p`` and
    the unit directions ``d`` have shape (2, n) (x row, y row), ``ta`` and ``tb`` shape (n,).
    Returns (T, I, J), each (n, 1 + 2 nmax): column 0 is the cell holding p(ta) (t = ta), the
    others the cells entered across vertical, then horizontal cell boundaries, at most
    ``nmax`` of each; T is inf in unused columns (their I, J are finite but meaningless).
    The columns are not sorted by T."""
    pa = p + ta * d
    start = np.floor(pa + d * _NUDGE)
    sgn = np.where(d >= 0.0, 1.0, -1.0)
    safe = np.where(d == 0.0, 1e-300, d)  # a zero component never reaches a boundary
    base = np.where(d >= 0.0, np.floor(pa), np.ceil(pa))
    steps = _STEPS[:nmax] if nmax <= _STEPS.size else np.arange(1.0, nmax + 1.0)
    bnd = base[..., None] + sgn[..., None] * steps  # (2, n, nmax), in crossing order
    t = (bnd - p[..., None]) / safe[..., None]
    t = np.where(t <= tb[:, None], t, np.inf)
    entered = bnd - (sgn < 0.0)[..., None]
    across = np.floor(p[::-1, :, None] + np.minimum(t, tb[:, None]) * d[::-1, :, None])
    T = np.concatenate([ta[:, None], t[0], t[1]], axis=1)
    I = np.concatenate([start[1][:, None], across[0], entered[1]], axis=1)  # noqa: E741
    J = np.concatenate([start[0][:, None], entered[0], across[1]], axis=1)
    return T, I.astype(np.int64), J.astype(np.int64)


def _slab(px: float, py: float, dx: np.ndarray, dy: np.ndarray, width: float,
          height: float) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval [t_in, t_out] of the rays inside the box [0, width] x [0, height]
    (empty when t_in > t_out)."""
    t_in = np.full(dx.shape, -np.inf)
    t_out = np.full(dx.shape, np.inf)
    for p, d, size in ((px, dx, width), (py, dy, height)):
        nz = d != 0.0
        inv = np.divide(1.0, d, out=np.zeros_like(d), where=nz)
        t1 = (0.0 - p) * inv
        t2 = (size - p) * inv
        lo = np.where(nz, np.minimum(t1, t2), -np.inf if 0.0 <= p <= size else np.inf)
        hi = np.where(nz, np.maximum(t1, t2), np.inf if 0.0 <= p <= size else -np.inf)
        t_in = np.maximum(t_in, lo)
        t_out = np.minimum(t_out, hi)
    return t_in, t_out


def _chebyshev_blocks(blocks: np.ndarray, cap: int) -> np.ndarray:
    """Chessboard distance [blocks] from each block to the nearest occupied block, capped at
    ``cap + 1`` (occupied blocks: 0)."""
    dist = np.full(blocks.shape, cap + 1, dtype=np.int32)
    cur = blocks.copy()
    dist[cur] = 0
    for k in range(1, cap + 1):
        if cur.all() or not cur.any():
            break
        grown = cur.copy()
        grown[1:, :] |= cur[:-1, :]
        grown[:-1, :] |= cur[1:, :]
        row = grown.copy()
        grown[:, 1:] |= row[:, :-1]
        grown[:, :-1] |= row[:, 1:]
        dist[grown & ~cur] = k
        cur = grown
    return dist


def _squares_hit_hull(cx: np.ndarray, cy: np.ndarray, half: float, x: float, y: float,
                      c: float, s: float, a: float, b: float) -> np.ndarray:
    """Separating-axis test of axis-aligned squares (centres cx, cy, half side ``half``)
    against the hull box (centre (x, y), axes (c, s), (-s, c), half extents a, b)."""
    ac = abs(c)
    as_ = abs(s)
    rx = cx - x
    ry = cy - y
    reach = half * (ac + as_)
    return ((np.abs(rx) <= half + a * ac + b * as_)
            & (np.abs(ry) <= half + a * as_ + b * ac)
            & (np.abs(rx * c + ry * s) <= a + reach)
            & (np.abs(ry * c - rx * s) <= b + reach))


class GridWorld(World):
    """A world whose walls are the occupied cells of a binary occupancy grid.

    ``occupancy``: (H, W) bool array, **row 0 at the bottom** (cell (i, j) covers
    x in [ox + j r, ox + (j + 1) r], y in [oy + i r, oy + (i + 1) r]); ``resolution`` r [m/cell];
    ``origin`` (ox, oy) [m], the lower-left corner of cell (0, 0).  The bounds are the grid's
    extent.  Walls are the closed cell squares: ray casting returns the distance to the first
    occupied cell's boundary (exact on the grid), wall_distance the exact distance to the
    nearest occupied square, hull_collides tests the occupied squares under the hull.
    """

    def __init__(self, occupancy: np.ndarray, resolution: float,
                 origin: Sequence[float] = (0.0, 0.0), *, name: str = "map",
                 description: str = "", exits: Iterable[Sequence[float]] = (),
                 start_sets: Mapping[str, StartSet] | None = None,
                 corridor_axis: float = math.radians(DEFAULT_CORRIDOR_AXIS_DEG),
                 source: Path | None = None, geometry: Mapping[str, Any] | None = None,
                 validate: bool = True) -> None:
        self.name = str(name)
        self.source = Path(source) if source is not None else None
        occ = np.ascontiguousarray(occupancy, dtype=bool)
        if occ.ndim != 2 or occ.size == 0:
            _fail(self._label, "image", f"occupancy must be a non-empty 2-D array, got shape "
                  f"{occ.shape}")
        r = float(resolution)
        if not (math.isfinite(r) and r > 0.0):
            _fail(self._label, "resolution", f"must be > 0, got {_fmt(r)}")
        ox, oy = (float(v) for v in origin[:2])
        H, W = occ.shape
        super().__init__(name=name, description=description,
                         bounds=(ox, oy, ox + W * r, oy + H * r), exits=exits,
                         start_sets=start_sets, corridor_axis=corridor_axis, source=source,
                         geometry=geometry)
        self.occupancy = occ
        """(H, W) bool, row 0 at y = oy (the bottom)."""
        self.resolution = r
        self.origin = (ox, oy)
        B = _BLOCK
        Hb = -(-H // B)
        Wb = -(-W // B)
        if H % B or W % B:
            padded = np.zeros((Hb * B, Wb * B), dtype=bool)
            padded[:H, :W] = occ
        else:
            padded = occ
        self._H, self._W, self._Hb, self._Wb = H, W, Hb, Wb
        self._cells = padded.reshape(Hb, B, Wb, B)
        self._blocks = self._cells.any(axis=(1, 3))
        # Copies with a one-cell free border: clipped indices of rays leaving the grid land
        # on the border, so a traversal needs no bounds test.
        self._occ_b = np.pad(occ, 1)
        self._blocks_b = np.pad(self._blocks, 1)
        self._size = np.array([float(W), float(H)])
        self._occ_blocks = np.argwhere(self._blocks)
        # Occupied cells grouped by block (CSR): lower-left corners [m] of the cells of block
        # k = bi * Wb + bj are _cell_x0/_cell_y0[_block_start[k]:_block_start[k + 1]].
        ci, cj = np.nonzero(occ)
        block_id = (ci // B) * Wb + cj // B
        order = np.argsort(block_id, kind="stable")
        self._cell_x0 = ox + cj[order] * r
        self._cell_y0 = oy + ci[order] * r
        self._block_start = np.searchsorted(block_id[order], np.arange(Hb * Wb + 1))
        self._bs = B * r  # block side [m]
        cap = max(2, math.ceil(_LOWER_BOUND_REACH / self._bs)) + 1
        self._cheb = _chebyshev_blocks(self._blocks, cap)
        self._cap = cap
        if validate:
            self.validate_start_sets()

    # -- helpers --------------------------------------------------------------------------

    def _lower_bound(self, x: float, y: float) -> float:
        """A lower bound [m] of the distance from (x, y) to the nearest occupied cell, from
        the blocks' chessboard clearance map (O(1))."""
        if len(self._occ_blocks) == 0:
            return math.inf
        xmin, ymin, xmax, ymax = self.bounds
        qx = min(max(x, xmin), xmax)
        qy = min(max(y, ymin), ymax)
        bj = min(int((qx - xmin) / self._bs), self._Wb - 1)
        bi = min(int((qy - ymin) / self._bs), self._Hb - 1)
        bound = max(int(self._cheb[bi, bj]) - 1, 0) * self._bs
        # (x, y) outside the grid: its projection q on the grid is nearer every cell.
        return math.hypot(bound, x - qx, y - qy)

    # -- queries --------------------------------------------------------------------------

    def raycast(self, x: float, y: float, angles: np.ndarray,
                max_range: float = 20.0) -> np.ndarray:
        """Exact traversal of the grid: first the blocks along each ray, then the cells of the
        first occupied blocks met.  See :meth:`World.raycast`."""
        ang = np.asarray(angles, dtype=float)
        flat = ang.reshape(-1)
        n = flat.size
        if n == 0 or len(self._occ_blocks) == 0:
            return np.full(ang.shape, np.inf)
        if not (math.isfinite(x) and math.isfinite(y)):
            return np.full(ang.shape, np.nan)
        r = self.resolution
        ox, oy = self.origin
        d = np.array([np.cos(flat), np.sin(flat)])
        px = (x - ox) / r
        py = (y - oy) / r
        limit = max_range / r
        if 0.0 <= px <= self._W and 0.0 <= py <= self._H:
            safe = np.where(d == 0.0, 1.0, d)
            edge = np.where(d > 0.0, self._size[:, None], 0.0)
            t_exit = np.where(d == 0.0, np.inf, (edge - np.array([[px], [py]])) / safe)
            t_lo = np.zeros(n)
            t_hi = np.minimum(t_exit.min(axis=0), limit)
            rows = None
        else:
            t_in, t_out = _slab(px, py, d[0], d[1], float(self._W), float(self._H))
            t_lo = np.maximum(t_in, 0.0)
            t_hi = np.minimum(t_out, limit)
            rows = np.flatnonzero(t_lo <= t_hi)
            if rows.size == 0:
                return np.full(ang.shape, np.inf)
            d, t_lo, t_hi = d[:, rows], t_lo[rows], t_hi[rows]
        hits = self._first_hits(np.array([[px], [py]]), d, t_lo, t_hi) * r
        hits[hits > max_range] = np.inf
        if rows is None:
            return hits.reshape(ang.shape)
        result = np.full(n, np.inf)
        result[rows] = hits
        return result.reshape(ang.shape)

    def _first_hits(self, p: np.ndarray, d: np.ndarray, lo: np.ndarray,
                    hi: np.ndarray) -> np.ndarray:
        """Parameter t [cells] at which each ray (origin p (2, 1) [cells], unit directions
        d (2, n)) enters its first occupied cell within [lo, hi] [cells]; inf if none.

        One traversal of the blocks finds the entry t of every occupied block met; the cells
        are then traversed from the entry of each of the first few occupied blocks over the
        longest chord of a block, which reaches every cell of that block the ray crosses.  The
        first occupied cell lies in an occupied block, and no cell before the first occupied
        block is occupied, so the smallest hit over these windows is exact."""
        B = _BLOCK
        n = d.shape[1]
        span = float(np.max((hi - lo) * np.abs(d).max(axis=0))) / B
        nmax = min(math.ceil(span) + 2, self._Wb + self._Hb + 2)
        Tb, Ib, Jb = _ray_cells(p / B, d, lo / B, hi / B, nmax)
        occ = self._blocks_b[np.clip(Ib, -1, self._Hb) + 1, np.clip(Jb, -1, self._Wb) + 1]
        entries = np.sort(np.where(occ, Tb, np.inf), axis=1) * B  # [cells], inf = none
        hits = np.full(n, np.inf)
        chord = B * math.sqrt(2.0) + 1.0
        nfine = math.ceil(chord) + 2
        first = 0
        todo = np.arange(n)
        while todo.size and first < entries.shape[1]:
            te = entries[todo, first:first + _BLOCKS_PER_PASS]  # (m, k)
            k = te.shape[1]
            use = np.isfinite(te).ravel()
            if not use.any():
                break
            ray = np.repeat(todo, k)[use]
            wa = te.ravel()[use]
            wb = np.minimum(wa + chord, hi[ray])
            T, I, J = _ray_cells(p, d[:, ray], wa, wb, nfine)  # noqa: E741
            occ = self._occ_b[np.clip(I, -1, self._H) + 1, np.clip(J, -1, self._W) + 1]
            tf = np.where(occ, T, np.inf).min(axis=1)
            best = np.full(n, np.inf)
            np.minimum.at(best, ray, tf)
            hits = np.minimum(hits, best)
            first += _BLOCKS_PER_PASS
            todo = todo[~np.isfinite(hits[todo])]
        return hits

    def hull_collides(self, x: float, y: float, psi: float, length: float = HULL_LENGTH,
                      width: float = HULL_WIDTH) -> bool:
        """See :meth:`World.hull_collides`: early out on the block clearance map, then a
        separating-axis test of the occupied blocks and cells under the hull."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)):
            return True
        radius = 0.5 * math.hypot(length, width)
        if self._lower_bound(x, y) > radius + CONTACT_TOLERANCE:
            return False
        c = math.cos(psi)
        s = math.sin(psi)
        a = 0.5 * length + CONTACT_TOLERANCE
        b = 0.5 * width + CONTACT_TOLERANCE
        ext_x = a * abs(c) + b * abs(s)
        ext_y = a * abs(s) + b * abs(c)
        r = self.resolution
        ox, oy = self.origin
        j0 = max(math.floor((x - ext_x - ox) / r), 0)
        j1 = min(math.floor((x + ext_x - ox) / r), self._W - 1)
        i0 = max(math.floor((y - ext_y - oy) / r), 0)
        i1 = min(math.floor((y + ext_y - oy) / r), self._H - 1)
        if j0 > j1 or i0 > i1:
            return False
        B = _BLOCK
        bi0, bi1, bj0, bj1 = i0 // B, i1 // B, j0 // B, j1 // B
        bi, bj = np.nonzero(self._blocks[bi0:bi1 + 1, bj0:bj1 + 1])
        if bi.size == 0:
            return False
        bi = bi + bi0
        bj = bj + bj0
        bs = self._bs
        keep = _squares_hit_hull(ox + (bj + 0.5) * bs, oy + (bi + 0.5) * bs, 0.5 * bs,
                                 x, y, c, s, a, b)
        if not keep.any():
            return False
        bi = bi[keep]
        bj = bj[keep]
        q, ci, cj = np.nonzero(self._cells[bi, :, bj, :])
        if q.size == 0:
            return False
        gi = bi[q] * B + ci
        gj = bj[q] * B + cj
        return bool(_squares_hit_hull(ox + (gj + 0.5) * r, oy + (gi + 0.5) * r, 0.5 * r,
                                      x, y, c, s, a, b).any())

    def wall_distance(self, x: float, y: float) -> float:
        """See :meth:`World.wall_distance`: exact distance to the nearest occupied cell
        square, searched among the occupied blocks that can hold it."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return math.nan
        if len(self._occ_blocks) == 0:
            return math.inf
        ox, oy = self.origin
        bs = self._bs
        bj = math.floor((x - ox) / bs)
        bi = math.floor((y - oy) / bs)
        if 0 <= bi < self._Hb and 0 <= bj < self._Wb and self._cheb[bi, bj] <= self._cap:
            # An occupied block lies at chessboard distance c: the nearest occupied cell is
            # within (c + 1) sqrt(2) blocks, so only blocks up to that far need a look.
            m = math.ceil((int(self._cheb[bi, bj]) + 1) * math.sqrt(2.0)) + 1
            i0 = max(bi - m, 0)
            j0 = max(bj - m, 0)
            oi, oj = np.nonzero(self._blocks[i0:bi + m + 1, j0:bj + m + 1])
            oi += i0
            oj += j0
        else:
            oi = self._occ_blocks[:, 0]
            oj = self._occ_blocks[:, 1]
        dxl = (ox - x) + oj * bs  # x gap to the left edge of each block
        dxr = -dxl - bs
        dyl = (oy - y) + oi * bs
        dyr = -dyl - bs
        gx = np.maximum(np.maximum(dxl, dxr), 0.0)
        gy = np.maximum(np.maximum(dyl, dyr), 0.0)
        near = gx * gx + gy * gy
        fx = np.maximum(np.abs(dxl), np.abs(dxr))
        fy = np.maximum(np.abs(dyl), np.abs(dyr))
        keep = near <= (fx * fx + fy * fy).min()
        idx = self._cells_of(oi[keep] * self._Wb + oj[keep])
        cx0 = self._cell_x0[idx]
        cy0 = self._cell_y0[idx]
        r = self.resolution
        gx = np.maximum(np.maximum(cx0 - x, x - cx0 - r), 0.0)
        gy = np.maximum(np.maximum(cy0 - y, y - cy0 - r), 0.0)
        return float(np.sqrt((gx * gx + gy * gy).min()))

    def _cells_of(self, blocks: np.ndarray) -> np.ndarray:
        """Indices into _cell_x0/_cell_y0 of the occupied cells of the given block ids."""
        starts = self._block_start[blocks]
        lens = self._block_start[blocks + 1] - starts
        ends = np.cumsum(lens)
        return np.arange(int(ends[-1]) if ends.size else 0) + np.repeat(starts - ends + lens,
                                                                         lens)

    def wall_polylines(self) -> list[np.ndarray]:
        """The boundary between occupied and free cells, as (2, 2) segments [m] (maximal
        horizontal and vertical runs of cell edges; the grid's outer edge counts as free)."""
        occ = np.pad(self.occupancy, 1)
        r = self.resolution
        ox, oy = self.origin
        out: list[np.ndarray] = []
        # Horizontal edges at y = oy + i r between rows i-1 and i, runs along j.
        horiz = occ[1:, 1:-1] != occ[:-1, 1:-1]  # (H + 1, W)
        vert = (occ[1:-1, 1:] != occ[1:-1, :-1]).T  # (W + 1, H): edge at x = ox + j r
        for edges, is_h in ((horiz, True), (vert, False)):
            padded = np.pad(edges, ((0, 0), (1, 1)))
            diff = np.diff(padded.astype(np.int8), axis=1)
            si, sj = np.nonzero(diff == 1)
            _, ej = np.nonzero(diff == -1)
            for line, a, b in zip(si.tolist(), sj.tolist(), ej.tolist(), strict=True):
                if is_h:
                    yy = oy + line * r
                    out.append(np.array([[ox + a * r, yy], [ox + b * r, yy]]))
                else:
                    xx = ox + line * r
                    out.append(np.array([[xx, oy + a * r], [xx, oy + b * r]]))
        return out


# ---------------------------------------------------------------------------------------------
# Loading


def worlds_dir() -> Path:
    """The directory of the shipped worlds: ``<sys.prefix>/share/saccadic_hovercraft/worlds``
    if it exists, else the source tree's ``worlds/``, else the ament index's share directory
    of the package (when ament_index_python is available)."""
    candidates = [Path(sys.prefix) / "share" / PACKAGE / "worlds",
                  Path(__file__).resolve().parents[1] / "worlds"]
    for path in candidates:
        if path.is_dir():
            return path
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory(PACKAGE)) / "worlds"
        if path.is_dir():
            return path
    except (ImportError, LookupError):
        pass
    return candidates[1]


def shipped_worlds() -> list[str]:
    """Names of the shipped worlds (the YAML files in :func:`worlds_dir`), sorted."""
    directory = worlds_dir()
    return sorted(p.stem for p in directory.glob("*.yaml")) if directory.is_dir() else []


def _resolve(name_or_path: str | Path) -> Path:
    if isinstance(name_or_path, Path):
        return name_or_path
    text = str(name_or_path)
    if "/" in text or "\\" in text or text.endswith((".yaml", ".yml")):
        return Path(text)
    path = worlds_dir() / f"{text}.yaml"
    if not path.is_file():
        known = ", ".join(shipped_worlds()) or "none"
        shown = text if text and text.isprintable() and text.strip() == text else repr(text)
        raise WorldError(f"{shown}: no shipped world of that name in {worlds_dir()} "
                         f"(shipped: {known})")
    return path


def load_world(name_or_path: str | Path) -> World:
    """Load a world: a bare name like ``"s_turn"`` is the shipped ``worlds/s_turn.yaml``;
    anything else is a path to a world YAML (-> :class:`VectorWorld`) or a nav2 map YAML
    (it has an ``image`` key; -> :class:`GridWorld`)."""
    path = _resolve(name_or_path)
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise WorldError(f"{src}: no such world file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise WorldError(f"{src}: cannot read: {_fmt(str(e))}") from e
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or type(e).__name__
        raise WorldError(f"{src}: not valid YAML{at}: {problem}") from e
    return world_from_dict(data, source=path)


def world_from_dict(data: Any, source: str | Path | None = None) -> World:
    """Build a world from the parsed content of a world or map YAML (``source``: the file it
    came from, used in error messages and to find a map's image)."""
    src = str(source) if source is not None else "<world>"
    if not isinstance(data, Mapping):
        _fail(src, "", f"a world file must hold a mapping, got {_fmt(data)}")
    if "image" in data:
        return _map_from_dict(data, src, Path(source) if source is not None else None)
    return _vector_from_dict(data, src, Path(source) if source is not None else None)


def _walls_from(value: Any, src: str) -> tuple[list[np.ndarray], list[bool]]:
    """Parse ``walls``.  Rules: ``points`` + ``closed: false`` (the default) is a polyline of
    at least 2 points; ``points`` + ``closed: true`` a polygon closed implicitly (a last point
    equal to the first is dropped) of at least 3 distinct points; ``polygon`` an explicitly
    closed ring whose last point must equal its first (else it is an unclosed polygon), with
    at least 3 distinct points.  Consecutive repeated points are an error."""
    if not isinstance(value, list) or not value:
        _fail(src, "walls", f"must be a non-empty list of walls, got {_fmt(value)}")
    walls: list[np.ndarray] = []
    flags: list[bool] = []
    for i, wall in enumerate(value):
        where = f"walls[{i}]"
        _check_keys(wall, src, where, _WALL_KEYS)
        if ("points" in wall) == ("polygon" in wall):
            _fail(src, where, "give exactly one of 'points' or 'polygon'")
        key = "points" if "points" in wall else "polygon"
        if key == "polygon" and "closed" in wall:
            _fail(src, f"{where}.closed", "'closed' goes with 'points'; a polygon is closed")
        raw = wall[key]
        if not isinstance(raw, list):
            _fail(src, f"{where}.{key}", f"must be a list of [x, y] points, got {_fmt(raw)}")
        pts = [_point(p, src, f"{where}.{key}[{k}]") for k, p in enumerate(raw)]
        closed = key == "polygon"
        if key == "points":
            flag = wall.get("closed", False)
            if not isinstance(flag, bool):
                _fail(src, f"{where}.closed", f"must be true or false, got {_fmt(flag)}")
            closed = flag
        for k in range(1, len(pts)):
            if pts[k] == pts[k - 1]:
                _fail(src, f"{where}.{key}[{k}]",
                      f"point {list(pts[k])} repeats the previous one (zero-length segment)")
        if key == "polygon":
            if len(pts) < 2 or pts[0] != pts[-1]:
                first = list(pts[0]) if pts else None
                last = list(pts[-1]) if pts else None
                _fail(src, f"{where}.polygon", f"unclosed polygon: last point {last} differs "
                      f"from first point {first} (use points + closed: true to close it "
                      "implicitly)")
            pts = pts[:-1]
            if len(pts) < 3:
                _fail(src, f"{where}.polygon",
                      f"a polygon needs at least 3 distinct points, got {len(pts)}")
        elif closed:
            if len(pts) >= 2 and pts[0] == pts[-1]:
                pts = pts[:-1]
            if len(pts) < 3:
                _fail(src, f"{where}.points", f"unclosed polygon: closed: true needs at least "
                      f"3 distinct points, got {len(pts)}")
        elif len(pts) < 2:
            _fail(src, f"{where}.points",
                  f"a polyline needs at least 2 points, got {len(pts)}")
        walls.append(np.array(pts, dtype=float))
        flags.append(closed)
    return walls, flags


def _bounds_from(value: Any, src: str) -> tuple[float, float, float, float]:
    if not isinstance(value, list) or len(value) != 4:
        _fail(src, "bounds", f"must be [xmin, ymin, xmax, ymax], got {_fmt(value)}")
    b = [_number(v, src, f"bounds[{k}]") for k, v in enumerate(value)]
    if not (b[0] < b[2] and b[1] < b[3]):
        _fail(src, "bounds", f"need xmin < xmax and ymin < ymax, got {b}")
    return b[0], b[1], b[2], b[3]


def _exits_from(value: Any, src: str,
                bounds: tuple[float, float, float, float] | None) -> list[tuple[float, ...]]:
    if value is None:
        return []
    if not isinstance(value, list):
        _fail(src, "exits", f"must be a list of gates [[x1, y1], [x2, y2]], got {_fmt(value)}")
    gates = []
    for i, gate in enumerate(value):
        where = f"exits[{i}]"
        if not isinstance(gate, list) or len(gate) != 2:
            _fail(src, where, f"a gate must be [[x1, y1], [x2, y2]], got {_fmt(gate)}")
        (x1, y1), (x2, y2) = (_point(p, src, f"{where}[{k}]") for k, p in enumerate(gate))
        if (x1, y1) == (x2, y2):
            _fail(src, where, f"gate has zero length: both ends at {[x1, y1]}")
        if bounds is not None:
            xmin, ymin, xmax, ymax = bounds
            for k, (px, py) in enumerate(((x1, y1), (x2, y2))):
                if not (xmin - 1e-9 <= px <= xmax + 1e-9 and ymin - 1e-9 <= py <= ymax + 1e-9):
                    _fail(src, f"{where}[{k}]", f"gate end {[px, py]} is outside the bounds "
                          f"{list(bounds)}")
        gates.append((x1, y1, x2, y2))
    return gates


def _axis_from(data: Mapping[str, Any], src: str) -> float:
    if data.get("corridor_axis_deg") is None:
        return math.radians(DEFAULT_CORRIDOR_AXIS_DEG)
    return math.radians(_number(data["corridor_axis_deg"], src, "corridor_axis_deg"))


def _start_sets_from(value: Any, src: str, axis: float) -> dict[str, StartSet]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        _fail(src, "start_sets", f"must map set names to sets, got {_fmt(value)}")
    sets: dict[str, StartSet] = {}
    for name, entry in value.items():
        where = f"start_sets.{name}"
        _check_keys(entry, src, where, _START_SET_KEYS, ("poses",))
        description = _text(entry.get("description", ""), src, f"{where}.description")
        poses_raw = entry["poses"]
        if not isinstance(poses_raw, list) or not poses_raw:
            _fail(src, f"{where}.poses", f"must be a non-empty list, got {_fmt(poses_raw)}")
        poses = []
        for i, pose in enumerate(poses_raw):
            pw = f"{where}.poses[{i}]"
            _check_keys(pose, src, pw, _POSE_KEYS, ("x", "y", "psi_deg"))
            x = _number(pose["x"], src, f"{pw}.x")
            y = _number(pose["y"], src, f"{pw}.y")
            psi = math.radians(_number(pose["psi_deg"], src, f"{pw}.psi_deg"))
            if pose.get("psi_set_deg") is None:
                psi_set = axis
            else:
                psi_set = math.radians(_number(pose["psi_set_deg"], src, f"{pw}.psi_set_deg"))
            poses.append(StartPose(x, y, psi, psi_set))
        sets[str(name)] = StartSet(str(name), description, tuple(poses))
    return sets


def _geometry_from(value: Any, src: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        _fail(src, "geometry", f"must be a mapping of named parameters, got {_fmt(value)}")
    return dict(value)


def _vector_from_dict(data: Mapping[str, Any], src: str, source: Path | None) -> VectorWorld:
    _check_keys(data, src, "", _VECTOR_KEYS, _VECTOR_REQUIRED)
    name = _text(data["name"], src, "name")
    description = _text(data.get("description", "") or "", src, "description")
    bounds = _bounds_from(data["bounds"], src)
    walls, flags = _walls_from(data["walls"], src)
    exits = _exits_from(data.get("exits"), src, bounds)
    axis = _axis_from(data, src)
    start_sets = _start_sets_from(data.get("start_sets"), src, axis)
    geometry = _geometry_from(data.get("geometry"), src)
    world = VectorWorld(walls, closed=flags, name=name, description=description,
                        bounds=bounds, exits=exits, start_sets=start_sets,
                        corridor_axis=axis, source=source, geometry=geometry, validate=False)
    _validate_with_label(world, src)
    return world


def _validate_with_label(world: World, src: str) -> None:
    """Validate the start sets, naming ``src`` in the error even for a world from a dict."""
    try:
        world.validate_start_sets()
    except WorldError as e:
        text = str(e)
        label = world._label
        if text.startswith(label + ": ") and label != src:
            text = src + text[len(label):]
        raise WorldError(text) from None


def _image_grey(path: Path, src: str) -> tuple[np.ndarray, int, np.ndarray | None]:
    """Pixel levels (H, W) integers, their divisor (the grey value in [0, 255] is level /
    divisor: colour channels are averaged, as nav2 does) and the alpha channel (or None);
    row 0 at the top of the image."""
    try:
        from PIL import Image
    except ImportError as e:  # pragma: no cover - Pillow is a dependency
        raise WorldError(f"{src}: image: Pillow is needed to read maps "
                         "(pip install pillow)") from e
    try:
        with Image.open(path) as img:
            img.load()
            mode = img.mode
            if mode == "P":
                img = img.convert("RGBA")
                mode = "RGBA"
            elif mode == "1":
                img = img.convert("L")
                mode = "L"
            arr = np.asarray(img)
    except FileNotFoundError:
        raise WorldError(f"{src}: image: file {path} not found") from None
    except OSError as e:
        raise WorldError(f"{src}: image: cannot read {path}: {_fmt(str(e))}") from e
    if mode == "L":
        return arr, 1, None
    if mode == "LA":
        return arr[..., 0], 1, arr[..., 1]
    if mode in ("RGB", "RGBA"):
        levels = arr[..., :3].sum(axis=2, dtype=np.uint16)
        return levels, 3, (arr[..., 3] if mode == "RGBA" else None)
    _fail(src, "image", f"unsupported image mode {mode!r} of {path} (use 8-bit grey or colour)")


def _map_from_dict(data: Mapping[str, Any], src: str, source: Path | None) -> GridWorld:
    _check_keys(data, src, "", _MAP_KEYS + _MAP_EXTENSION_KEYS, _MAP_REQUIRED)
    image = _text(data["image"], src, "image")
    resolution = _number(data["resolution"], src, "resolution")
    if resolution <= 0.0:
        _fail(src, "resolution", f"must be > 0 m/cell, got {resolution!r}")
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        _fail(src, "origin", f"must be [x, y, yaw], got {_fmt(origin)}")
    ox, oy, oyaw = (_number(v, src, f"origin[{k}]") for k, v in enumerate(origin))
    if abs(oyaw) > 1e-12:
        _fail(src, "origin[2]", f"a rotated map (yaw {oyaw!r} rad) is not supported; use 0")
    occ_t = _number(data["occupied_thresh"], src, "occupied_thresh")
    free_t = _number(data["free_thresh"], src, "free_thresh")
    for key, v in (("occupied_thresh", occ_t), ("free_thresh", free_t)):
        if not 0.0 <= v <= 1.0:
            _fail(src, key, f"must be in [0, 1], got {v!r}")
    if free_t > occ_t:
        _fail(src, "free_thresh", f"{free_t!r} exceeds occupied_thresh {occ_t!r}")
    negate = data["negate"]
    if isinstance(negate, bool) or negate in (0, 1):
        negate = bool(negate)
    else:
        _fail(src, "negate", f"must be 0 or 1, got {_fmt(negate)}")
    mode = data.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        _fail(src, "mode", f"must be trinary, scale or raw, got {_fmt(mode)}")
    base = source.parent if source is not None else Path.cwd()
    img_path = Path(image) if Path(image).is_absolute() else base / image
    if not img_path.is_file():
        _fail(src, "image", f"file {img_path} not found")
    levels, divisor, alpha = _image_grey(img_path, src)
    grey = np.arange(256 * divisor) / divisor  # every possible grey value
    if mode == "raw":
        table = (grey <= 100.0) & (grey > 100.0 * occ_t)
    else:
        shade = grey / 255.0
        table = (shade if negate else 1.0 - shade) > occ_t
    occupied = table[levels]
    if alpha is not None:
        occupied &= alpha != 0  # transparent pixels are unknown, i.e. not walls
    occupancy = np.ascontiguousarray(occupied[::-1])
    H, W = occupancy.shape
    bounds = (ox, oy, ox + W * resolution, oy + H * resolution)
    name = _text(data.get("name", source.stem if source is not None else "map"), src, "name")
    description = _text(data.get("description", "") or "", src, "description")
    exits = _exits_from(data.get("exits"), src, bounds)
    axis = _axis_from(data, src)
    start_sets = _start_sets_from(data.get("start_sets"), src, axis)
    geometry = _geometry_from(data.get("geometry"), src)
    world = GridWorld(occupancy, resolution, (ox, oy), name=name, description=description,
                      exits=exits, start_sets=start_sets, corridor_axis=axis, source=source,
                      geometry=geometry, validate=False)
    _validate_with_label(world, src)
    return world


# ---------------------------------------------------------------------------------------------
# Rasterising


def rasterize(world: VectorWorld, resolution: float,
              margin: float = 0.0) -> tuple[np.ndarray, tuple[float, float]]:
    """Occupancy grid of a vector world: every cell that a wall segment passes through is
    occupied (a 4-connected "supercover", so a ray cannot slip through a wall).

    The grid covers the world's bounds grown by ``margin`` [m] at ``resolution`` [m/cell].
    Returns (occupancy (H, W) bool with row 0 at the bottom, origin (ox, oy) [m] of the
    lower-left corner).  Walls outside the grid are cut, except that a wall less than one
    cell outside it (e.g. on the upper edge of the bounds) is drawn on the border cells.
    The paper's environment, a 6 m arena at 1 mm, gives 6000 x 6000 cells (36 MB)."""
    r = float(resolution)
    if not (math.isfinite(r) and r > 0.0):
        raise WorldError(f"{world._label}: resolution: must be > 0 m/cell, got {_fmt(r)}")
    xmin, ymin, xmax, ymax = world.bounds
    ox = xmin - margin
    oy = ymin - margin
    W = max(1, math.ceil((xmax - xmin + 2.0 * margin) / r - 1e-9))
    H = max(1, math.ceil((ymax - ymin + 2.0 * margin) / r - 1e-9))
    occ = np.zeros((H, W), dtype=bool)
    for x1, y1, x2, y2 in world.segments.tolist():
        length = math.hypot(x2 - x1, y2 - y1)
        d = np.array([(x2 - x1) / length]), np.array([(y2 - y1) / length])
        tb = length / r
        nmax = math.ceil(tb * max(abs(d[0][0]), abs(d[1][0]))) + 2
        T, ci, cj = _ray_cells(np.array([[(x1 - ox) / r], [(y1 - oy) / r]]),
                              np.array([d[0], d[1]]), np.array([0.0]), np.array([tb]), nmax)
        ok = np.isfinite(T) & (ci >= -1) & (ci <= H) & (cj >= -1) & (cj <= W)
        occ[np.clip(ci[ok], 0, H - 1), np.clip(cj[ok], 0, W - 1)] = True
    return occ, (ox, oy)


def _degrees_start_sets(world: World) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, start_set in world.start_sets.items():
        out[name] = {
            "description": start_set.description,
            "poses": [{"x": p.x, "y": p.y, "psi_deg": round(math.degrees(p.psi), 9),
                       "psi_set_deg": round(math.degrees(p.psi_set), 9)}
                      for p in start_set.poses],
        }
    return out


def save_map(world: VectorWorld, yaml_path: str | Path, resolution: float = 0.001,
             margin: float = 0.0, image_suffix: str = ".pgm") -> Path:
    """Rasterise ``world`` (:func:`rasterize`) and write it as a nav2 map: ``yaml_path`` and
    an image beside it (same stem, ``image_suffix`` ``.pgm`` or ``.png``; walls black (0),
    free white (254)).  The YAML also carries the world's ``name``, ``description``,
    ``corridor_axis_deg``, ``exits``, ``start_sets`` and ``geometry`` (extension keys that
    :func:`load_world` reads back).  Returns the YAML path."""
    from PIL import Image

    if image_suffix not in (".pgm", ".png"):
        raise WorldError(f"{yaml_path}: image: suffix must be .pgm or .png, got "
                         f"{image_suffix!r}")
    yaml_path = Path(yaml_path)
    occ, (ox, oy) = rasterize(world, resolution, margin)
    pixels = np.where(occ[::-1], np.uint8(0), np.uint8(254))
    image_path = yaml_path.with_suffix(image_suffix)
    Image.fromarray(pixels, mode="L").save(image_path)
    doc: dict[str, Any] = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": float(resolution),
        "origin": [float(ox), float(oy), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.25,
        "name": world.name,
        "description": world.description,
        "corridor_axis_deg": round(math.degrees(world.corridor_axis), 9),
        "exits": [[[g[0], g[1]], [g[2], g[3]]] for g in world.exits.tolist()],
        "start_sets": _degrees_start_sets(world),
    }
    if world.geometry:
        doc["geometry"] = world.geometry
    yaml_path.write_text(
        f"# nav2 map_server map of world {world.name!r} at {resolution} m/cell, written by "
        "hovercraft_sim.world.save_map\n"
        + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100),
        encoding="utf-8")
    return yaml_path

