"""The geometric kernels of a vector world: ray casts, wall distances, hull contacts and exit
crossings of one pose, compiled by :func:`hovercraft_autopilot.compiled.kernel`.

:class:`hovercraft_sim.world.vector.VectorWorld`'s queries and the flight loop
(:mod:`hovercraft_sim.sim.fleet.loop`) both call these, so each rule of the geometry is
written once.  Walls are :class:`Segments`, named arrays of one entry per segment
(``VectorWorld.segment_arrays``; a variable number of segments, so a tuple of arrays
rather than a structured record, which numba cannot give variable-length fields); gates
are :data:`GATE` records (:func:`gate_records` of a world's ``exits``).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from hovercraft_autopilot.compiled import kernel

CONTACT_TOLERANCE = 1e-9
"""A wall closer than this to the hull [m] counts as touching it, i.e. as a collision."""

#: A vector world's wall segments, one entry per segment of each (N,) array: start ``ax``,
#: ``ay`` [m], edge vector ``ex``, ``ey`` [m] (end - start), ``length`` [m] and ``inv_ee``,
#: 1 / length^2 [1/m^2].  Built in one place, :class:`~hovercraft_sim.world.vector.VectorWorld`.
Segments = namedtuple("Segments", ["ax", "ay", "ex", "ey", "length", "inv_ee"])

#: an exit gate, the segment (x1, y1) -> (x2, y2) [m]: a row of a world's ``exits``
GATE = np.dtype([("x1", np.float64), ("y1", np.float64), ("x2", np.float64),
                 ("y2", np.float64)])


def gate_records(exits: np.ndarray) -> np.ndarray:
    """A world's ``exits`` (G, 4) x1, y1, x2, y2 [m] as (G,) :data:`GATE` records (a
    view where ``exits`` is contiguous float64 already)."""
    rows = np.ascontiguousarray(np.asarray(exits, dtype=np.float64).reshape(-1, 4))
    return rows.view(GATE).reshape(-1)


RAY_EPS = 1e-9
"""Relative tolerance on the wall parameter of a ray hit and of an exit crossing (a ray
through a wall's corner hits it; a motion through a gate's end crosses it)."""


@kernel(borrowed=True)
def ray_distance(x: float, y: float, c: float, s: float, walls: Segments,
                 max_range: float) -> float:
    """Distance [m] from (x, y) along the direction (c, s) = (cos, sin) of the ray's world
    angle to the first of the ``walls`` it meets (a corner within ``RAY_EPS`` is hit), inf
    beyond ``max_range`` [m] or when it meets none.  A ray along the line of a wall that
    holds its origin meets that wall at its nearest end ahead (or at once if inside it)."""
    ax, ay, ex, ey, length = walls.ax, walls.ay, walls.ex, walls.ey, walls.length
    best = math.inf
    for j in range(ax.shape[0]):
        wx = ax[j] - x
        wy = ay[j] - y
        cross_we = wx * ey[j] - wy * ex[j]     # |e| x distance of (x, y) to the wall's line
        den = c * ey[j] - s * ex[j]            # cross(d, e)
        snum = wx * s - wy * c                 # cross(w, d)
        if den < 0.0:
            den = -den
            tnum = -cross_we
            snum = -snum
        elif den > 0.0:
            tnum = cross_we
        else:
            den = 0.0
            tnum = 0.0
            snum = 0.0
        tol = den * RAY_EPS
        if den > 1e-12 * length[j] and tnum >= -tol and snum >= -tol and snum <= den + tol:
            t = tnum / den
            if t < best:
                best = t
        # the origin on the wall's line, and the ray along it
        if abs(cross_we) <= 1e-9 * length[j] and abs(c * ey[j] - s * ex[j]) <= 1e-9 * length[j]:
            ta = wx * c + wy * s
            tb = (wx + ex[j]) * c + (wy + ey[j]) * s
            if max(ta, tb) >= 0.0:
                t = max(min(ta, tb), 0.0)
                if t < best:
                    best = t
    best = max(best, 0.0)
    if best > max_range:
        return math.inf
    return best


@kernel
def raycast(x: float, y: float, angles: np.ndarray, walls: Segments,
            max_range: float) -> np.ndarray:
    """:func:`ray_distance` along each world angle [rad] of ``angles`` (K,) -> (K,) [m]."""
    out = np.empty(angles.shape[0])
    for k in range(angles.shape[0]):
        out[k] = ray_distance(x, y, math.cos(angles[k]), math.sin(angles[k]), walls,
                              max_range)
    return out



@kernel(borrowed=True)
def wall_distance2(x: float, y: float, walls: Segments, candidates: np.ndarray) -> float:
    """Squared distance [m^2] from (x, y) to the nearest of the ``walls`` ``candidates``
    (indices)."""
    ax, ay, ex, ey, inv_ee = walls.ax, walls.ay, walls.ex, walls.ey, walls.inv_ee
    best = math.inf
    for q in range(candidates.shape[0]):
        j = candidates[q]
        wx = x - ax[j]
        wy = y - ay[j]
        t = (wx * ex[j] + wy * ey[j]) * inv_ee[j]
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
        dx = wx - t * ex[j]
        dy = wy - t * ey[j]
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
    return best


@kernel(borrowed=True)
def wall_distance_every(x: float, y: float, walls: Segments) -> float:
    """Distance [m] from (x, y) to the nearest of every one of the ``walls``, each by the
    hypot of its offset (the wall distance outside a vector world's bucket grid: the
    scalar world's and the flight loop's one rule)."""
    ax, ay, ex, ey, inv_ee = walls.ax, walls.ay, walls.ex, walls.ey, walls.inv_ee
    best = math.inf
    for j in range(ax.shape[0]):
        wx = x - ax[j]
        wy = y - ay[j]
        t = min(max((wx * ex[j] + wy * ey[j]) * inv_ee[j], 0.0), 1.0)
        d = math.hypot(wx - t * ex[j], wy - t * ey[j])
        if d < best:
            best = d
    return best



@kernel
def hull_hits_segment(x: float, y: float, c: float, s: float, a: float, b: float,
                      walls: Segments, j: int) -> bool:
    """Liang-Barsky clip of wall segment ``j`` of ``walls`` against the hull box |u| <= a,
    |v| <= b [m] in the hull frame (centre (x, y) [m], axes (c, s) and (-s, c)); True if
    any part of it is inside.  Eight parameters: the hull's frame and half sizes are the
    clip's six numbers, passed as they are computed once per pose."""
    ex = walls.ex[j]
    ey = walls.ey[j]
    wx = walls.ax[j] - x
    wy = walls.ay[j] - y
    u0 = wx * c + wy * s
    v0 = wy * c - wx * s
    du = ex * c + ey * s
    dv = ey * c - ex * s
    t0 = 0.0
    t1 = 1.0
    for side in range(4):
        if side == 0:
            p, q = -du, u0 + a
        elif side == 1:
            p, q = du, a - u0
        elif side == 2:
            p, q = -dv, v0 + b
        else:
            p, q = dv, b - v0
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


@kernel(borrowed=True)
def hull_collides(x: float, y: float, psi: float, length: float, width: float,
                  walls: Segments, candidates: np.ndarray) -> bool:
    """Whether the ``length`` x ``width`` [m] hull at (x, y, psi) [m, m, rad], grown by
    ``CONTACT_TOLERANCE``, touches one of the ``walls`` ``candidates`` (indices)."""
    c = math.cos(psi)
    s = math.sin(psi)
    a = 0.5 * length + CONTACT_TOLERANCE
    b = 0.5 * width + CONTACT_TOLERANCE
    for q in range(candidates.shape[0]):
        j = candidates[q]
        if hull_hits_segment(x, y, c, s, a, b, walls, j):
            return True
    return False


@kernel
def contact_radius(length: float, width: float) -> float:
    """[m] beyond which a hull ``length`` x ``width`` [m] cannot touch a wall: half its
    diagonal plus 1e-6 m (the contact tolerance with room to spare).  The flight loop's
    contact check is skipped for a pose farther than this from every wall."""
    return 0.5 * math.hypot(length, width) + 1e-6



@kernel(borrowed=True)
def crosses_gate(x0: float, y0: float, x1: float, y1: float, gates: np.ndarray) -> bool:
    """Whether the motion segment (x0, y0) -> (x1, y1) [m] crosses one of ``gates`` (G,)
    :data:`GATE` (:func:`gate_records`): half-open (ending on a gate counts, starting on
    one does not), either direction, never along the gate's own line."""
    mx = x1 - x0
    my = y1 - y0
    for g in range(gates.shape[0]):
        gate = gates[g]
        ex = gate["x2"] - gate["x1"]
        ey = gate["y2"] - gate["y1"]
        den = mx * ey - my * ex
        if den == 0.0:
            continue
        wx = gate["x1"] - x0
        wy = gate["y1"] - y0
        u = (wx * ey - wy * ex) / den
        s = (wx * my - wy * mx) / den
        if 0.0 < u <= 1.0 and -RAY_EPS <= s <= 1.0 + RAY_EPS:
            return True
    return False

