"""Vector worlds as occupancy grids: :func:`rasterize` and :func:`save_map` (a nav2
``map_server`` map that :func:`~hovercraft_sim.world.loading.load_world` reads back as a
:class:`~hovercraft_sim.world.grid.GridWorld`).  Units are SI (metres), REP 103 world frame.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hovercraft_sim.errors import WorldError
from hovercraft_sim.world.base import World, format_value
from hovercraft_sim.world.grid import ray_cells
from hovercraft_sim.world.vector import VectorWorld


def _off_line(i: np.ndarray, j: np.ndarray, line: tuple[float, float, float, float]
              ) -> np.ndarray:
    """Distance [cells] of the centres of cells (i, j) from the line (px, py) + t (dx, dy)
    (grid units, unit direction)."""
    px, py, dx, dy = line
    return np.abs((j + 0.5 - px) * dy - (i + 0.5 - py) * dx)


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
        raise WorldError(f"{world.label}: resolution: must be > 0 m/cell, got {format_value(r)}")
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
        T, ci, cj = ray_cells(np.array([[(x1 - ox) / r], [(y1 - oy) / r]]),
                              np.array([d[0], d[1]]), np.array([0.0]), np.array([tb]), nmax)
        ok = np.isfinite(T) & (ci >= -1) & (ci <= H) & (cj >= -1) & (cj <= W)
        order = np.argsort(T[ok], kind="stable")
        i, j = ci[ok][order], cj[ok][order]
        # Where the segment passes through or within rounding of a cell corner (a 45 deg
        # wall on the lattice), consecutive cells can touch at that corner only; of the two
        # cells beside the corner, the one on the segment's side of it (either, through the
        # corner itself) touches the segment and closes the gap.
        diag = (i[1:] != i[:-1]) & (j[1:] != j[:-1])
        if diag.any():
            ia, ja, ib, jb = i[:-1][diag], j[:-1][diag], i[1:][diag], j[1:][diag]
            line = ((x1 - ox) / r, (y1 - oy) / r, d[0][0], d[1][0])
            first = _off_line(ia, jb, line) <= _off_line(ib, ja, line)
            i = np.concatenate([i, np.where(first, ia, ib)])
            j = np.concatenate([j, np.where(first, jb, ja)])
        occ[np.clip(i, 0, H - 1), np.clip(j, 0, W - 1)] = True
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

