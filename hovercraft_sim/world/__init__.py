"""The world of the simulated hovercraft: corridor walls, exit gates and start poses.

Two kinds of world share one interface (:class:`World`):

* :class:`VectorWorld` -- walls are polylines and polygons of zero thickness, read from a
  world YAML file (format in ``docs/worlds.md``).  Ray casting is exact against every wall
  segment; hull and distance queries use a uniform bucket grid built at load time.
* :class:`GridWorld` -- walls are the occupied cells of a nav2 ``map_server`` occupancy map
  (YAML + PGM/PNG image), like the 6000 x 6000, 1 mm binary matrix of Serres & Ruffier
  (2015, section 2.1).  Ray casting is an exact grid traversal on a two-level grid.

One concern per module:

* :mod:`.base` -- the hull's size, :class:`StartPose`, :class:`StartSet`, the :class:`World`
  interface, error messages and the ray-segment kernel;
* :mod:`.vector`, :mod:`.grid` -- the two kinds of world;
* :mod:`.check` -- is every start enclosed by walls that only an exit lets the craft out of;
* :mod:`.loading` -- world YAML files, nav2 maps, the shipped worlds (:func:`load_world`);
* :mod:`.raster` -- vector worlds as occupancy grids and nav2 maps (:func:`save_map`);
* :mod:`.generator` -- the shipped worlds built from named geometric parameters.

Units are SI throughout (metres, radians); the world frame follows REP 103 (x east, y north,
yaw counter-clockwise from +x).  Every error is a :class:`~hovercraft_sim.errors.WorldError`
whose one-line message names the file, the field and the bad value.  Plain Python + numpy
(+ PyYAML, Pillow for maps); no rclpy.
"""

from __future__ import annotations

from hovercraft_sim.world.base import (
    CONTACT_TOLERANCE,
    HULL_LENGTH,
    HULL_WIDTH,
    RAY_EPS,
    StartPose,
    StartSet,
    World,
)
from hovercraft_sim.world.grid import GridWorld
from hovercraft_sim.world.loading import load_world, shipped_worlds, world_from_dict, worlds_dir
from hovercraft_sim.world.raster import rasterize, save_map
from hovercraft_sim.world.vector import VectorWorld

__all__ = [
    "CONTACT_TOLERANCE",
    "HULL_LENGTH",
    "HULL_WIDTH",
    "RAY_EPS",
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
