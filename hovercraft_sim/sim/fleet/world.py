"""World queries for N poses at once: :mod:`hovercraft_sim.world` on arrays.

:func:`fleet_world` wraps a loaded world.  For a :class:`~hovercraft_sim.world.VectorWorld`
the ray casts, wall distances, hull checks and exit crossings of every craft are the
scalar methods' own kernels (:mod:`hovercraft_sim.world.kernels`) run over the crafts in
one compiled loop; a wall distance outside the world's bucket grid is the scalar method's.
Any other world (e.g. a :class:`~hovercraft_sim.world.GridWorld`) is queried craft by
craft through its scalar methods: exact, but without the fleet's speed-up.
"""

from __future__ import annotations

import numpy as np

from hovercraft_sim.world.kernels import (
    contact_radius,
    crosses_gate_all,
    hull_collides_all,
    raycast_all,
    wall_distance_all,
)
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
            ~(near > contact_radius(length, width)))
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
        """(N,) bool: :meth:`World.crossed_exit` of each motion segment (its kernel)."""
        f64 = [np.ascontiguousarray(v, dtype=float) for v in (x0, y0, x1, y1)]
        return crosses_gate_all(*f64, self.world.exits)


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
        """:meth:`VectorWorld.raycast` of every craft (its kernel): (N, K) distances [m]."""
        return raycast_all(np.ascontiguousarray(x, dtype=float),
                           np.ascontiguousarray(y, dtype=float),
                           np.ascontiguousarray(angles, dtype=float), self._ax, self._ay,
                           self._ex, self._ey, self._len, float(max_range))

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
        """:meth:`VectorWorld.wall_distance` of every craft: (N,) [m] (the kernel over every
        segment inside the bucket grid, where the scalar method takes the bucket's
        candidates, which hold the nearest segment; the hypot of every segment outside)."""
        x = np.ascontiguousarray(x, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        d = wall_distance_all(x, y, self._ax, self._ay, self._ex, self._ey, self._inv_ee)
        outside = ~self._inside_grid(x, y)
        if outside.any():
            d[outside] = [self.world.wall_distance(float(a), float(b))
                          for a, b in zip(x[outside], y[outside], strict=True)]
        return d

    def hull_collides(self, x: np.ndarray, y: np.ndarray, psi: np.ndarray, length: float,
                      width: float, near: np.ndarray | None = None) -> np.ndarray:
        """:meth:`VectorWorld.hull_collides` of every craft (its kernel against every
        segment; crafts farther than the hull's circumradius from every wall, by ``near``,
        are skipped)."""
        f64 = [np.ascontiguousarray(v, dtype=float) for v in (x, y, psi)]
        near = np.zeros(len(f64[0])) if near is None else np.ascontiguousarray(near,
                                                                                dtype=float)
        return hull_collides_all(*f64, float(length), float(width), near, self._ax,
                                 self._ay, self._ex, self._ey)


def fleet_world(world) -> FleetWorld:
    """The fleet's view of ``world``: vectorised for a VectorWorld, craft by craft else."""
    if isinstance(world, VectorWorld):
        return FleetVectorWorld(world)
    return FleetWorld(world)
