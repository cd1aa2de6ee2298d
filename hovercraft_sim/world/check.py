"""Is every start enclosed?  A flood fill from each start pose that only an exit lets out.

A world is refused when, from one of its start poses, the hovercraft could reach the edge
of the world's bounds without crossing an exit gate: the walls leave a gap between the
start set and the exit, or the start lies outside every corridor.  The check runs on a
grid of :data:`CELL` [m] over the bounds: a cell is blocked when a wall passes within the
hull's half width of it (so a slit the hull cannot pass through is not a gap), exit gates
block as thin lines, and the free cells reached from the start's cell (4-connected) must
not touch the bounds' border.  The error names the start pose and the place of the gap.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from hovercraft_sim.errors import WorldError
from hovercraft_sim.world.base import HULL_WIDTH, World

#: Grid cell of the check [m].
CELL = 0.05
#: Half the hull's width [m]: walls closer to a cell's centre block it.
HALF_WIDTH = 0.5 * HULL_WIDTH
#: Largest grid of the check [cells]; coarser cells above it.
MAX_CELLS = 400_000


def segments_cells(segments: np.ndarray, ox: float, oy: float, cell: float, shape:
                   tuple[int, int]) -> np.ndarray:
    """Cells crossed by the segments (N, 4) ``x1, y1, x2, y2`` [m] (a 4-connected
    supercover) on the grid of ``shape`` (H, W) cells of side ``cell`` [m] with its lower-left
    corner at (``ox``, ``oy``) [m]; a segment less than one cell outside the grid marks the
    border cells."""
    H, W = shape
    out = np.zeros(shape, dtype=bool)
    box = (ox - cell, oy - cell, ox + (W + 1) * cell, oy + (H + 1) * cell)
    for segment in segments.tolist():
        clipped = _clip(segment, box)
        if clipped is None:
            continue
        x1, y1, x2, y2 = clipped          # at most the grid's diagonal: bounded samples
        n = max(2, math.ceil(2.0 * math.hypot(x2 - x1, y2 - y1) / cell) + 2)
        t = np.linspace(0.0, 1.0, n)
        cx = (x1 + t * (x2 - x1) - ox) / cell
        cy = (y1 + t * (y2 - y1) - oy) / cell
        ci, cj = np.floor(cy).astype(int), np.floor(cx).astype(int)
        # join consecutive samples with a 4-connected step (no diagonal leak)
        ci2 = np.concatenate([ci, ci[1:]])
        cj2 = np.concatenate([cj, cj[:-1]])
        # a wall on the bounds' upper or right edge (one cell outside) is on the border
        ok = (ci2 >= -1) & (ci2 <= H) & (cj2 >= -1) & (cj2 <= W)
        out[np.clip(ci2[ok], 0, H - 1), np.clip(cj2[ok], 0, W - 1)] = True
    return out


def _clip(segment: list[float], box: tuple[float, float, float, float]
          ) -> tuple[float, float, float, float] | None:
    """The part of a segment inside ``box`` (xmin, ymin, xmax, ymax), Liang-Barsky; None
    when it misses the box."""
    x1, y1, x2, y2 = segment
    dx, dy = x2 - x1, y2 - y1
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, x1 - box[0]), (dx, box[2] - x1), (-dy, y1 - box[1]),
                 (dy, box[3] - y1)):
        if p == 0.0:
            if q < 0.0:
                return None
            continue
        t = q / p
        if p < 0.0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return None
    return x1 + t0 * dx, y1 + t0 * dy, x1 + t1 * dx, y1 + t1 * dy


def _dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    """Cells within ``radius`` cells (a disk) of a set cell."""
    out = mask.copy()
    H, W = mask.shape
    for di in range(-radius, radius + 1):
        for dj in range(-radius, radius + 1):
            if di * di + dj * dj > radius * radius or (di == 0 and dj == 0):
                continue
            src = mask[max(0, -di):H - max(0, di), max(0, -dj):W - max(0, dj)]
            out[max(0, di):H - max(0, -di), max(0, dj):W - max(0, -dj)] |= src
    return out


def check_enclosed(world: World) -> None:
    """WorldError unless every start pose of ``world`` is enclosed by walls and exits."""
    poses = [(name, i, p) for name, s in world.start_sets.items()
             for i, p in enumerate(s.poses)]
    if not poses:
        return
    xmin, ymin, xmax, ymax = world.bounds
    cell = CELL
    while math.ceil((xmax - xmin) / cell) * math.ceil((ymax - ymin) / cell) > MAX_CELLS:
        cell *= 1.25
    shape = (max(1, math.ceil((ymax - ymin) / cell)), max(1, math.ceil((xmax - xmin) / cell)))
    walls, ends = world.wall_cells(xmin, ymin, cell, shape)
    blocked = _dilate(walls, max(1, math.floor(HALF_WIDTH / cell)))
    gates = np.asarray(world.exits, dtype=float).reshape(-1, 4)
    blocked |= segments_cells(gates, xmin, ymin, cell, shape)
    checked: dict[int, tuple[int, int] | None] = {}
    for set_name, index, pose in poses:
        start = _free_cell_near(blocked, (pose.y - ymin) / cell, (pose.x - xmin) / cell)
        if start is None:
            continue                      # hugging a wall: validate_start_sets decides
        key = start[0] * shape[1] + start[1]
        if key not in checked:
            checked[key] = _escape(blocked, start)
        path_end = checked[key]
        if path_end is None:
            continue
        edge, path = path_end
        ex, ey = xmin + (edge[1] + 0.5) * cell, ymin + (edge[0] + 0.5) * cell
        gap = _gap_place(world, path, xmin, ymin, cell, ends)
        raise WorldError(
            f"{world.label}: start_sets.{set_name}.poses[{index}]: from (x, y) = "
            f"({pose.x:g}, {pose.y:g}) m the craft can leave the world at its edge near "
            f"({ex:.2f}, {ey:.2f}) m without crossing an exit: {gap}")


def _free_cell_near(blocked: np.ndarray, fi: float, fj: float) -> tuple[int, int] | None:
    H, W = blocked.shape
    i0, j0 = math.floor(fi), math.floor(fj)
    for r in range(0, 3):
        for di in range(-r, r + 1):
            for dj in range(-r, r + 1):
                i, j = i0 + di, j0 + dj
                if 0 <= i < H and 0 <= j < W and not blocked[i, j]:
                    return i, j
    return None


def _escape(blocked: np.ndarray, start: tuple[int, int]) -> Any:
    """None if the free region of ``start`` does not touch the border; else (border cell,
    path of cells from the start to it)."""
    H, W = blocked.shape
    free = ~blocked
    parent = np.full(H * W, -1, dtype=np.int64)
    s = start[0] * W + start[1]
    parent[s] = s
    queue = deque([s])
    flat = free.ravel()
    while queue:
        k = queue.popleft()
        i, j = divmod(k, W)
        if i == 0 or j == 0 or i == H - 1 or j == W - 1:
            path = [k]
            while parent[path[-1]] != path[-1]:
                path.append(int(parent[path[-1]]))
            return (i, j), [divmod(p, W) for p in reversed(path)]
        for n in (k - W if i > 0 else -1, k + W if i < H - 1 else -1,
                  k - 1 if j > 0 else -1, k + 1 if j < W - 1 else -1):
            if n >= 0 and flat[n] and parent[n] < 0:
                parent[n] = k
                queue.append(n)
    return None


def _gap_place(world: World, path: list[tuple[int, int]], ox: float, oy: float, cell: float,
               ends: list[tuple[float, float, int]]) -> str:
    """Where the escape path leaves the walls: the open wall end it passes closest to
    (vector worlds), else the last point of the path near a wall."""
    pts = np.array([(ox + (j + 0.5) * cell, oy + (i + 0.5) * cell) for i, j in path])
    if ends:
        best = min(ends, key=lambda e: float(np.min(np.hypot(pts[:, 0] - e[0],
                                                             pts[:, 1] - e[1]))))
        return (f"a gap in the walls near ({best[0]:g}, {best[1]:g}) m (an open end of "
                f"walls[{best[2]}]), or the start is outside every corridor")
    near = [p for p in pts if world.wall_distance(float(p[0]), float(p[1])) < 4 * cell]
    x, y = (near[-1] if near else pts[0])
    return (f"a gap in the walls near ({x:.2f}, {y:.2f}) m, or the start is outside every "
            "corridor")


# ---------------------------------------------------------------------------------------------
# Checks of a generated corridor (hovercraft_sim.world.families)


def wall_crossings(walls: list[np.ndarray], gates: np.ndarray | None = None
                   ) -> list[tuple[str, str, tuple[float, float]]]:
    """Where two wall segments (or a wall segment and an exit gate) cross: a list of
    (field of the one, field of the other, crossing point [m]).  ``walls``: the polylines
    (K, 2) [m]; ``gates``: (G, 4) x1, y1, x2, y2 [m].  Only proper crossings count (each
    segment's ends strictly on either side of the other's line): walls that meet at a
    shared end or at a T (a baffle's root on a tunnel wall) do not cross."""
    segs: list[tuple[np.ndarray, np.ndarray, str]] = []
    for i, w in enumerate(walls):
        pts = np.asarray(w, dtype=float)
        for k in range(len(pts) - 1):
            segs.append((pts[k], pts[k + 1], f"walls[{i}].points[{k}]-[{k + 1}]"))
    for g, gate in enumerate(np.asarray(gates if gates is not None else [], dtype=float)
                             .reshape(-1, 4)):
        segs.append((gate[:2], gate[2:], f"exits[{g}]"))
    if len(segs) < 2:
        return []
    a = np.array([s[0] for s in segs])
    b = np.array([s[1] for s in segs])
    d = b - a
    scale = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)

    def side(p: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        # cross(dq, p - q) for every pair: (N, N) [m^2]
        return (dq[None, :, 0] * (p[:, None, 1] - q[None, :, 1])
                - dq[None, :, 1] * (p[:, None, 0] - q[None, :, 0]))

    tol = 1e-9 * scale[None, :]
    sa, sb = side(a, a, d), side(b, a, d)      # ends of segment i against the line of j
    straddle = ((sa > tol) & (sb < -tol)) | ((sa < -tol) & (sb > tol))
    cross = straddle & straddle.T
    out = []
    for i, j in zip(*np.nonzero(np.triu(cross, 1)), strict=True):
        t = sa[i, j] / (sa[i, j] - sb[i, j])
        p = a[i] + t * d[i]
        out.append((segs[i][2], segs[j][2], (float(p[0]), float(p[1]))))
    return out


def check_no_crossings(world_label: str, walls: list[np.ndarray],
                       gates: np.ndarray | None = None) -> None:
    """WorldError naming the first two segments that cross (see :func:`wall_crossings`)."""
    found = wall_crossings(walls, gates)
    if found:
        one, other, (x, y) = found[0]
        raise WorldError(f"{world_label}: {one}: crosses {other} at ({x:.3f}, {y:.3f}) m "
                         "(a self-intersecting corridor)")


def check_passable(world: World, margin: float) -> None:
    """WorldError unless from every start pose of ``world`` a disk of the hull's half width
    plus ``margin`` [m] can reach an exit gate: a flood fill on a grid of :data:`CELL`
    [m] whose cells within that radius of a wall are blocked (the exit is then reachable
    through passages at least the hull's width plus twice the margin wide, to a cell)."""
    poses = [(name, i, p) for name, s in world.start_sets.items()
             for i, p in enumerate(s.poses)]
    if not poses:
        raise WorldError(f"{world.label}: start_sets: no start pose to check the passage from")
    gates = np.asarray(world.exits, dtype=float).reshape(-1, 4)
    if not len(gates):
        raise WorldError(f"{world.label}: exits: no exit gate to reach")
    xmin, ymin, xmax, ymax = world.bounds
    cell = CELL
    while math.ceil((xmax - xmin) / cell) * math.ceil((ymax - ymin) / cell) > MAX_CELLS:
        cell *= 1.25
    shape = (max(1, math.ceil((ymax - ymin) / cell)), max(1, math.ceil((xmax - xmin) / cell)))
    walls, _ = world.wall_cells(xmin, ymin, cell, shape)
    radius = (HALF_WIDTH + margin) / cell
    blocked = walls.copy()
    H, W = shape
    reach = math.floor(radius)
    for di in range(-reach, reach + 1):
        for dj in range(-reach, reach + 1):
            if di * di + dj * dj > radius * radius or (di == 0 and dj == 0):
                continue
            src = walls[max(0, -di):H - max(0, di), max(0, -dj):W - max(0, dj)]
            blocked[max(0, di):H - max(0, -di), max(0, dj):W - max(0, -dj)] |= src
    target = segments_cells(gates, xmin, ymin, cell, shape) & ~blocked
    for set_name, index, pose in poses:
        start = _free_cell_near(blocked, (pose.y - ymin) / cell, (pose.x - xmin) / cell)
        if start is not None and _reaches(blocked, target, start):
            continue
        raise WorldError(
            f"{world.label}: start_sets.{set_name}.poses[{index}]: no passage from (x, y) = "
            f"({pose.x:g}, {pose.y:g}) m to the exit is wider than the hull "
            f"({HULL_WIDTH:g} m) with a {margin:g} m margin on each side (too narrow)")


def _reaches(blocked: np.ndarray, target: np.ndarray, start: tuple[int, int]) -> bool:
    """Whether the free cells 4-connected to ``start`` include a ``target`` cell."""
    H, W = blocked.shape
    flat_free = (~blocked).ravel()
    flat_target = target.ravel()
    seen = np.zeros(H * W, dtype=bool)
    s = start[0] * W + start[1]
    seen[s] = True
    queue = deque([s])
    while queue:
        k = queue.popleft()
        if flat_target[k]:
            return True
        i, j = divmod(k, W)
        for n in (k - W if i > 0 else -1, k + W if i < H - 1 else -1,
                  k - 1 if j > 0 else -1, k + 1 if j < W - 1 else -1):
            if n >= 0 and flat_free[n] and not seen[n]:
                seen[n] = True
                queue.append(n)
    return False
