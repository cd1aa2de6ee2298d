"""World queries for N poses at once: :mod:`hovercraft_sim.world` on arrays.

:func:`fleet_world` wraps a loaded world.  For a :class:`~hovercraft_sim.world.VectorWorld`
the ray casts, wall distances, hull checks and exit crossings of every craft run as one
NumPy pass over all wall segments, with the same arithmetic as the scalar methods (which
the equivalence tests check); the rare ray whose origin lies on the line of a wall, and
anything outside the world's bucket grid, falls back to the scalar method.  Any other
world (e.g. a :class:`~hovercraft_sim.world.GridWorld`) is queried craft by craft through
its scalar methods: exact, but without the fleet's speed-up on the eye and the contacts.
"""

from __future__ import annotations

import math

import numpy as np

from hovercraft_sim.world.base import CONTACT_TOLERANCE, RAY_EPS, ray_segment_hits
from hovercraft_sim.world.vector import VectorWorld


class FleetWorld:
    """The queries of :class:`hovercraft_sim.world.World` for arrays of poses, craft by
    craft through the scalar methods (the exact fallback for any world)."""

    def __init__(self, world) -> None:
        self.world = world
        self.bounds = world.bounds
        self._gates = [tuple(float(v) for v in g) for g in np.asarray(world.exits).reshape(-1, 4)]

    def raycast(self, x: np.ndarray, y: np.ndarray, angles: np.ndarray,
                max_range: float) -> np.ndarray:
        """(N, K) distances [m] from each (x, y) [m] along its K world angles [rad]."""
        return np.array([self.world.raycast(float(xi), float(yi), a, max_range)
                         for xi, yi, a in zip(x, y, angles, strict=True)]).reshape(angles.shape)

    def seen(self, x: np.ndarray, y: np.ndarray, angles: np.ndarray, dist: np.ndarray,
             max_range: float) -> np.ndarray | None:
        """(N, K) :meth:`World.seen` of each craft (None when every wall is textured)."""
        if self.world.seen(float(x[0]), float(y[0]), angles[0], dist[0], max_range) is None:
            return None
        return np.array([self.world.seen(float(xi), float(yi), a, d, max_range)
                         for xi, yi, a, d in zip(x, y, angles, dist, strict=True)]
                        ).reshape(dist.shape)

    def wall_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) distances [m] from each (x, y) to the nearest wall."""
        return np.array([self.world.wall_distance(float(xi), float(yi))
                         for xi, yi in zip(x, y, strict=True)], dtype=float)

    def hull_collides(self, x: np.ndarray, y: np.ndarray, psi: np.ndarray, length: float,
                      width: float, near: np.ndarray | None = None) -> np.ndarray:
        """(N,) bool: hull of each pose touches a wall.  ``near``: the distances of
        :meth:`wall_distance` at the same poses, to skip crafts far from every wall."""
        out = np.zeros(len(x), dtype=bool)
        todo = np.arange(len(x)) if near is None else np.flatnonzero(
            ~(near > 0.5 * math.hypot(length, width) + 1e-6))
        for i in todo:
            out[i] = self.world.hull_collides(float(x[i]), float(y[i]), float(psi[i]), length,
                                              width)
        return out

    def in_bounds(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) bool: (x, y) inside the closed bounds rectangle."""
        xmin, ymin, xmax, ymax = self.bounds
        return (xmin <= x) & (x <= xmax) & (ymin <= y) & (y <= ymax)

    def crossed_exit(self, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray,
                     y1: np.ndarray) -> np.ndarray:
        """(N,) bool: :meth:`World.crossed_exit` of each motion segment."""
        mx = x1 - x0
        my = y1 - y0
        out = np.zeros(len(x0), dtype=bool)
        for gx1, gy1, gx2, gy2 in self._gates:
            ex = gx2 - gx1
            ey = gy2 - gy1
            den = mx * ey - my * ex
            wx = gx1 - x0
            wy = gy1 - y0
            with np.errstate(divide="ignore", invalid="ignore"):
                u = (wx * ey - wy * ex) / den
                s = (wx * my - wy * mx) / den
            out |= (den != 0.0) & (u > 0.0) & (u <= 1.0) & (s >= -RAY_EPS) \
                & (s <= 1.0 + RAY_EPS)
        return out


class FleetVectorWorld(FleetWorld):
    """:class:`FleetWorld` of a :class:`VectorWorld`: every query vectorised over the
    crafts and the wall segments, as the scalar methods compute them."""

    def __init__(self, world: VectorWorld) -> None:
        super().__init__(world)
        (self._ax, self._ay, self._ex, self._ey, self._len,
         self._inv_ee) = world.segment_arrays
        self._grid = world.bucket_grid
        self._textured: FleetVectorWorld | None = None

    def raycast(self, x: np.ndarray, y: np.ndarray, angles: np.ndarray,
                max_range: float) -> np.ndarray:
        """:meth:`VectorWorld.raycast` of every craft: (N, K) distances [m]."""
        c = np.cos(angles)[:, :, None]
        s = np.sin(angles)[:, :, None]
        wx = (self._ax - x[:, None])[:, None, :]       # (N, 1, S)
        wy = (self._ay - y[:, None])[:, None, :]
        t, cross_we = ray_segment_hits(wx, wy, c, s, self._ex, self._ey, self._len)
        dist = t.min(axis=2)
        collinear = (np.abs(cross_we) <= 1e-9 * self._len).any(axis=(1, 2))
        dist = np.maximum(dist, 0.0)
        dist[dist > max_range] = np.inf
        for i in np.flatnonzero(collinear):
            dist[i] = self.world.raycast(float(x[i]), float(y[i]), angles[i], max_range)
        return dist

    def seen(self, x: np.ndarray, y: np.ndarray, angles: np.ndarray, dist: np.ndarray,
             max_range: float) -> np.ndarray | None:
        """:meth:`VectorWorld.seen` of every craft: (N, K) bool, or None when every wall is
        textured (the textured walls' distances from the same vectorised ray cast)."""
        world = self.world
        if world.textured_world is None:
            return None if all(world.textured) else np.zeros(dist.shape, dtype=bool)
        if self._textured is None:
            self._textured = FleetVectorWorld(world.textured_world)
        return self._textured.raycast(x, y, angles, max_range) <= dist

    def _inside_grid(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        gx0, gy0, inv_h, nx, ny = self._grid
        fx = (x - gx0) * inv_h
        fy = (y - gy0) * inv_h
        return (fx >= 0.0) & (fx < nx) & (fy >= 0.0) & (fy < ny)

    def wall_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """:meth:`VectorWorld.wall_distance` of every craft: (N,) [m]."""
        wx = x[:, None] - self._ax
        wy = y[:, None] - self._ay
        with np.errstate(invalid="ignore"):
            t = np.clip((wx * self._ex + wy * self._ey) * self._inv_ee, 0.0, 1.0)
            dx = wx - t * self._ex
            dy = wy - t * self._ey
            d = np.sqrt((dx * dx + dy * dy).min(axis=1))
        outside = ~self._inside_grid(x, y)
        if outside.any():
            # outside the bucket grid the scalar method takes the hypot of every segment
            far = np.hypot(dx[outside], dy[outside]).min(axis=1)
            finite = np.isfinite(x[outside]) & np.isfinite(y[outside])
            d[outside] = np.where(finite, far, np.nan)
        return d

    def hull_collides(self, x: np.ndarray, y: np.ndarray, psi: np.ndarray, length: float,
                      width: float, near: np.ndarray | None = None) -> np.ndarray:
        """:meth:`VectorWorld.hull_collides` of every craft (exact Liang-Barsky clip of
        every segment against each hull; crafts farther than the hull's circumradius from
        every wall, by ``near``, are skipped)."""
        out = ~(np.isfinite(x) & np.isfinite(y) & np.isfinite(psi))
        radius = 0.5 * math.hypot(length, width)
        cand = ~out if near is None else ~out & ~(near > radius + 1e-6)
        idx = np.flatnonzero(cand)
        if idx.size == 0:
            return out
        c = np.cos(psi[idx])[:, None]
        s = np.sin(psi[idx])[:, None]
        a = 0.5 * length + CONTACT_TOLERANCE
        b = 0.5 * width + CONTACT_TOLERANCE
        wx = self._ax - x[idx, None]
        wy = self._ay - y[idx, None]
        u0 = wx * c + wy * s
        v0 = wy * c - wx * s
        du = self._ex * c + self._ey * s
        dv = self._ey * c - self._ex * s
        t0 = np.zeros(u0.shape)
        t1 = np.ones(u0.shape)
        rejected = np.zeros(u0.shape, dtype=bool)
        with np.errstate(divide="ignore", invalid="ignore"):
            for p, q in ((-du, u0 + a), (du, a - u0), (-dv, v0 + b), (dv, b - v0)):
                zero = p == 0.0
                rejected |= zero & (q < 0.0)
                r = q / p
                t0 = np.where(~zero & (p < 0.0) & (r > t0), r, t0)
                t1 = np.where(~zero & (p > 0.0) & (r < t1), r, t1)
        hits = ~rejected & ~(t0 > t1)
        out[idx] = hits.any(axis=1)
        return out


def fleet_world(world) -> FleetWorld:
    """The fleet's view of ``world``: vectorised for a VectorWorld, craft by craft else."""
    if isinstance(world, VectorWorld):
        return FleetVectorWorld(world)
    return FleetWorld(world)
