"""A world whose walls are polylines and polygons of zero thickness (:class:`VectorWorld`),
as read from a world YAML file (format in ``docs/worlds.md``).

Ray casting is exact against every wall segment; hull and distance queries use a uniform
bucket grid built at construction.  Units are SI (metres, radians), REP 103 world frame.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hovercraft_sim.world.base import (
    CONTACT_TOLERANCE,
    DEFAULT_CORRIDOR_AXIS_DEG,
    HULL_LENGTH,
    HULL_WIDTH,
    StartSet,
    World,
    fail,
)
from hovercraft_sim.world.check import check_enclosed, segments_cells
from hovercraft_sim.world.kernels import Segments, wall_distance2, wall_distance_every
from hovercraft_sim.world.kernels import hull_collides as hull_collides_kernel
from hovercraft_sim.world.kernels import raycast as raycast_kernel

# Bucket grid of a VectorWorld.
_BUCKET_CELL = 0.05  # [m] side of a bucket cell
_BUCKET_MARGIN = 0.5  # [m] the bucket grid covers the bounds grown by this margin
_BUCKET_MAX_CELLS = 250_000  # the cell grows until the grid has at most this many cells
_NEAR_RADIUS = 0.25  # [m] hulls whose circumscribed radius is below this use the buckets


class VectorWorld(World):
    """A world whose walls are zero-thickness polylines and polygons.

    ``walls``: a sequence of (K, 2) arrays of vertices [m]; ``closed[i]`` says whether wall i
    is a polygon (an edge joins its last vertex to its first); ``textured[i]`` (default
    True) whether wall i carries a texture the eye can read (a textureless wall hides what
    lies behind it but gives no optic flow, :meth:`seen`).  Other keyword arguments are
    the :class:`World` attributes (``bounds`` defaults to the walls' bounding box).  When
    ``validate`` is true the start sets are checked (:meth:`World.validate_start_sets`).
    """

    def __init__(self, walls: Sequence[Any], *, closed: Sequence[bool] | None = None,
                 textured: Sequence[bool] | None = None, name: str = "world",
                 description: str = "",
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
            fail(self.label, "walls", f"{len(arrays)} walls but {len(flags)} closed flags")
        texture = [True] * len(arrays) if textured is None else [bool(f) for f in textured]
        if len(texture) != len(arrays):
            fail(self.label, "walls", f"{len(arrays)} walls but {len(texture)} textured flags")
        if not arrays:
            fail(self.label, "walls", "must hold at least one wall")
        segments = []
        for i, (pts, is_closed) in enumerate(zip(arrays, flags, strict=True)):
            if not np.all(np.isfinite(pts)):
                fail(self.label, f"walls[{i}]", "a coordinate is not finite")
            need = 3 if is_closed else 2
            if len(pts) < need:
                fail(self.label, f"walls[{i}]",
                     f"needs at least {need} points, got {len(pts)}")
            ring = np.vstack([pts, pts[:1]]) if is_closed else pts
            segments.append(np.hstack([ring[:-1], ring[1:]]))
        seg = np.vstack(segments)
        lengths = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
        keep = lengths > 0.0
        seg = seg[keep]
        if len(seg) == 0:
            fail(self.label, "walls", "no wall segment has a non-zero length")
        if bounds is None:
            corners = seg.reshape(-1, 2)
            bounds = (*corners.min(axis=0).tolist(), *corners.max(axis=0).tolist())
        super().__init__(name=name, description=description, bounds=tuple(bounds),
                         exits=exits, start_sets=start_sets, corridor_axis=corridor_axis,
                         source=source, geometry=geometry)
        self._walls = [(pts.copy(), f) for pts, f in zip(arrays, flags, strict=True)]
        self._textured = tuple(texture)
        self.textured_world: VectorWorld | None = None
        """The world of the textured walls alone (None when every wall is textured: then
        the eye reads every wall, and :meth:`seen` is None)."""
        self._texture_free = False
        if not all(texture):
            kept = [(pts, f) for pts, f, t in zip(arrays, flags, texture, strict=True) if t]
            self._texture_free = not kept
            if kept:
                self.textured_world = VectorWorld([k for k, _ in kept],
                                                  closed=[f for _, f in kept],
                                                  name=f"{name} (textured walls)",
                                                  bounds=bounds, validate=False)
        self.segments = seg
        """(N, 4) wall segments x1, y1, x2, y2 [m]."""
        self._ax = np.ascontiguousarray(seg[:, 0])
        self._ay = np.ascontiguousarray(seg[:, 1])
        self._ex = np.ascontiguousarray(seg[:, 2] - seg[:, 0])
        self._ey = np.ascontiguousarray(seg[:, 3] - seg[:, 1])
        self._len = np.hypot(self._ex, self._ey)
        self._inv_ee = 1.0 / (self._len * self._len)
        self._segments = Segments(self._ax, self._ay, self._ex, self._ey, self._len,
                                  self._inv_ee)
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
        self._nearest: list[np.ndarray | None] = [None] * ncell   # segment indices
        self._near: list[np.ndarray | None] = [None] * ncell

    def _fill(self, k: int) -> None:
        """Compute the two candidate lists of bucket cell ``k``."""
        h = self._h
        half_diag = h / math.sqrt(2.0)
        cx = self._gx0 + (k % self._nx + 0.5) * h
        cy = self._gy0 + (k // self._nx + 0.5) * h
        d = self._distances(np.array([[cx]]), np.array([[cy]]))[0]
        self._nearest[k] = np.flatnonzero(d <= self._dmin[k] + 2.0 * half_diag + 1e-12)
        self._near[k] = np.flatnonzero(d <= _NEAR_RADIUS + half_diag + 1e-12)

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
        """Exact ray casting against every segment (:func:`.kernels.raycast`).  See
        :meth:`World.raycast`."""
        ang = np.asarray(angles, dtype=float)
        dist = raycast_kernel(float(x), float(y), np.ascontiguousarray(ang.reshape(-1)),
                              self._segments, float(max_range))
        return dist.reshape(ang.shape)

    def seen(self, x: float, y: float, angles: np.ndarray, dist: np.ndarray,
             max_range: float = 20.0) -> np.ndarray | None:
        """Whether the first wall along each ray is textured (bool, the shape of ``dist``,
        the :meth:`raycast` distances [m] of the same rays), so that the eye reads it; None
        when every wall is textured.  A ray whose first hit is a textureless wall sees no
        contrast: the eye reads no flow there.  Where a textured and a textureless wall meet
        at the hit point the ray counts as seeing texture."""
        if self.textured_world is None and not self._texture_free:
            return None
        if self._texture_free:
            return np.zeros(np.shape(dist), dtype=bool)
        d_tex = self.textured_world.raycast(x, y, angles, max_range)
        return d_tex <= dist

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
        return bool(hull_collides_kernel(float(x), float(y), float(psi), float(length),
                                         float(width), self._segments, candidates))

    def _within(self, x: float, y: float, radius: float) -> np.ndarray:
        """Indices of the segments closer than ``radius`` [m] to (x, y) (numpy over all)."""
        d = self._distances(np.array([[x]]), np.array([[y]]))[0]
        return np.flatnonzero(d <= radius + CONTACT_TOLERANCE)

    def wall_distance(self, x: float, y: float) -> float:
        """See :meth:`World.wall_distance` (exact; :func:`.kernels.wall_distance2` over the
        bucket's few candidate segments, :func:`.kernels.wall_distance_every` over all of
        them outside the bucket grid: the flight loop's kernels)."""
        k = self._cell(x, y)
        if k < 0:
            if not (math.isfinite(x) and math.isfinite(y)):
                return math.nan
            return wall_distance_every(float(x), float(y), self._segments)
        if self._nearest[k] is None:
            self._fill(k)
        return math.sqrt(wall_distance2(float(x), float(y), self._segments,
                                        self._nearest[k]))

    def wall_cells(self, ox: float, oy: float, cell: float, shape: tuple[int, int]
                   ) -> tuple[np.ndarray, list[tuple[float, float, int]]]:
        """See :meth:`World.wall_cells`: the cells the wall segments cross; the ends of the
        walls that are not closed are open."""
        ends: list[tuple[float, float, int]] = []
        for i, (pts, closed) in enumerate(self._walls):
            if not closed:
                ends += [(float(pts[0][0]), float(pts[0][1]), i),
                         (float(pts[-1][0]), float(pts[-1][1]), i)]
        return segments_cells(self.segments, ox, oy, cell, shape), ends

    def validate_start_sets(self) -> None:
        """:meth:`World.validate_start_sets`, then the enclosure of every start
        (:func:`~hovercraft_sim.world.check.check_enclosed`)."""
        super().validate_start_sets()
        check_enclosed(self)

    def wall_polylines(self) -> list[np.ndarray]:
        """Each wall as a (K, 2) array [m]; a polygon repeats its first vertex at the end."""
        return [np.vstack([p, p[:1]]) if closed else p.copy() for p, closed in self._walls]

    @property
    def segment_arrays(self) -> Segments:
        """The wall segments as the contiguous (N,) arrays the queries use (shared, not
        copies; do not modify), :class:`~hovercraft_sim.world.kernels.Segments`: start x,
        start y [m], edge x, edge y [m] (end - start), length [m] and 1 / length**2
        [1/m**2]."""
        return self._segments

    @property
    def bucket_grid(self) -> tuple[float, float, float, int, int]:
        """The bucket grid of the hull and distance queries: lower-left corner x, y [m],
        1 / cell side [1/m], number of columns and of rows."""
        return self._gx0, self._gy0, self._inv_h, self._nx, self._ny

    @property
    def textured(self) -> tuple[bool, ...]:
        """Each wall's texture flag, in the order of :attr:`walls`."""
        return self._textured

    @property
    def walls(self) -> list[tuple[np.ndarray, bool]]:
        """The walls as given: (vertices (K, 2) [m], closed) pairs (copies)."""
        return [(p.copy(), closed) for p, closed in self._walls]
