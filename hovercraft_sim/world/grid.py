"""A world whose walls are the occupied cells of an occupancy grid (:class:`GridWorld`),
like a nav2 ``map_server`` map or the 6000 x 6000, 1 mm binary matrix of Serres & Ruffier
(2015, section 2.1), and the grid traversal it and the rasteriser share (:func:`ray_cells`).

Ray casting is an exact grid traversal (Amanatides-Woo crossings, vectorised with numpy) on a
two-level grid of 16 x 16-cell blocks.  Units are SI (metres, radians), REP 103 world frame.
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
    format_value,
)
from hovercraft_sim.world.check import check_enclosed

# Block grid of a GridWorld.
_BLOCK = 16  # [cells] side of a block (distance bounds, hull and wall-distance queries)
_LOWER_BOUND_REACH = 0.6  # [m] the block clearance map is exact up to at least this distance
_BLOCKS_PER_PASS = 8  # occupied blocks whose cells are traversed at once

_NUDGE = 1e-9  # [cells] nudge along a ray that picks the cell a ray starts in
_STEPS = np.arange(1.0, 4097.0)  # boundary counters of a traversal (grown on demand)


def ray_cells(p: np.ndarray, d: np.ndarray, ta: np.ndarray, tb: np.ndarray, nmax: int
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
            fail(self.label, "image", f"occupancy must be a non-empty 2-D array, got shape "
                 f"{occ.shape}")
        r = float(resolution)
        if not (math.isfinite(r) and r > 0.0):
            fail(self.label, "resolution", f"must be > 0, got {format_value(r)}")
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
        Tb, Ib, Jb = ray_cells(p / B, d, lo / B, hi / B, nmax)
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
            T, I, J = ray_cells(p, d[:, ray], wa, wb, nfine)  # noqa: E741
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

    def wall_cells(self, ox: float, oy: float, cell: float, shape: tuple[int, int]
                   ) -> tuple[np.ndarray, list[tuple[float, float, int]]]:
        """See :meth:`World.wall_cells`: the coarse cells holding the centre of an occupied
        cell of the map; a map's walls have no open ends."""
        H, W = shape
        r = self.resolution
        rows, cols = np.nonzero(self.occupancy)
        x = self.origin[0] + (cols + 0.5) * r
        y = self.origin[1] + (rows + 0.5) * r
        ci = np.floor((y - oy) / cell).astype(int)
        cj = np.floor((x - ox) / cell).astype(int)
        ok = (ci >= 0) & (ci < H) & (cj >= 0) & (cj < W)
        mask = np.zeros(shape, dtype=bool)
        mask[ci[ok], cj[ok]] = True
        return mask, []

    def validate_start_sets(self) -> None:
        """:meth:`World.validate_start_sets`, then the enclosure of every start
        (:func:`~hovercraft_sim.world.check.check_enclosed`)."""
        super().validate_start_sets()
        check_enclosed(self)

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

