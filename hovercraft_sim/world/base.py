"""What every world shares: the hull's size, start poses, the :class:`World` interface and
the ray-segment kernel of the vector worlds (scalar and fleet).

Units are SI throughout (metres, radians); the world frame follows REP 103 (x east, y north,
yaw counter-clockwise from +x).  Every error is a :class:`~hovercraft_sim.errors.WorldError`
whose one-line message names the file, the field and the bad value (:func:`fail`).

This module is plain Python + numpy; it never imports rclpy.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from hovercraft_sim.errors import WorldError
from hovercraft_sim.world.kernels import CONTACT_TOLERANCE as CONTACT_TOLERANCE
from hovercraft_sim.world.kernels import RAY_EPS as RAY_EPS
from hovercraft_sim.world.kernels import crosses_gate, gate_records

HULL_LENGTH = 0.36
"""Length of the hovercraft's hull [m] (Serres & Ruffier 2015, Fig. 1a: 0.36 x 0.21 x 0.14 m)."""
HULL_WIDTH = 0.21
"""Width of the hovercraft's hull [m]."""

DEFAULT_CORRIDOR_AXIS_DEG = 90.0
"""Corridor axis used when a world file gives no ``corridor_axis_deg`` (north, the paper's
corridor Y axis)."""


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
# Error messages


def format_value(value: Any) -> str:
    """A short one-line rendering of a bad value for an error message (at most 60
    characters; NaN and infinities by name)."""
    if isinstance(value, float):
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    text = repr(value).replace("\n", " ")
    return text if len(text) <= 60 else text[:57] + "..."


def fail(src: str, where: str, problem: str) -> NoReturn:
    """Raise the WorldError ``<src>: <where>: <problem>`` (one line; ``where`` may be empty,
    e.g. for a problem with the whole file)."""
    prefix = f"{src}: {where}: " if where else f"{src}: "
    raise WorldError((prefix + problem).replace("\n", " "))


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
            fail(self.label, "bounds", f"need xmin < xmax and ymin < ymax, got "
                 f"{format_value([xmin, ymin, xmax, ymax])}")
        self.bounds = (xmin, ymin, xmax, ymax)
        gates = np.asarray(list(exits), dtype=float).reshape(-1, 4)
        self.exits = np.ascontiguousarray(gates)
        self._gate_records = gate_records(self.exits)
        self._gates = [tuple(float(v) for v in g) for g in gates]
        self.start_sets: dict[str, StartSet] = dict(start_sets or {})
        self.corridor_axis = float(corridor_axis)
        self.geometry: dict[str, Any] = dict(geometry or {})

    @property
    def label(self) -> str:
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

    def seen(self, x: float, y: float, angles: np.ndarray, dist: np.ndarray,
             max_range: float = 20.0) -> np.ndarray | None:
        """Whether the eye reads the first wall along each ray (bool, the shape of ``dist``)
        or None when every wall is textured (the default: a world without texture flags)."""
        return None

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

    def start_problem(self, x: float, y: float, psi: float, length: float = HULL_LENGTH,
                      width: float = HULL_WIDTH) -> str | None:
        """Why a flight cannot start at (x, y) [m], heading ``psi`` [rad] with a ``length``
        x ``width`` [m] hull: outside the bounds, or the hull touching a wall; None if it
        can.  One text for ``hovercraft run --start`` and the simulator node's start."""
        if not self.in_bounds(x, y):
            return f"({x:g}, {y:g}) m is outside world {self.name}'s bounds {list(self.bounds)}"
        if self.hull_collides(x, y, psi, length, width):
            return (f"the hull at ({x:g}, {y:g}) m, {math.degrees(psi):g} deg touches a wall "
                    f"of world {self.name}")
        return None

    def crossed_exit(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """True if the motion segment (x0, y0) -> (x1, y1) [m] crosses an exit gate.

        The segment is half-open: ending on a gate counts, starting on one does not (so one
        crossing is reported once); the direction of the crossing does not matter, and a
        motion along the gate's own line does not cross it."""
        return crosses_gate(float(x0), float(y0), float(x1), float(y1), self._gate_records)

    @abstractmethod
    def wall_cells(self, ox: float, oy: float, cell: float, shape: tuple[int, int]
                   ) -> tuple[np.ndarray, list[tuple[float, float, int]]]:
        """The walls on a grid of square cells of side ``cell`` [m] whose cell (0, 0) has its
        lower-left corner at (``ox``, ``oy``) [m]: an (H, W) = ``shape`` bool mask of the
        cells holding a wall (row 0 at the bottom), and the open ends (x [m], y [m], wall
        index) of the walls that have any (for naming the place of a gap)."""

    def validate_start_sets(self) -> None:
        """Raise WorldError unless every start pose lies in the bounds with its hull clear of
        the walls; the error names the start set and the pose index.  The concrete worlds
        also check that walls only an exit lets the craft out of enclose every start
        (:func:`hovercraft_sim.world.check.check_enclosed`)."""
        for set_name, start_set in self.start_sets.items():
            for i, pose in enumerate(start_set.poses):
                where = f"start_sets.{set_name}.poses[{i}]"
                if not self.in_bounds(pose.x, pose.y):
                    fail(self.label, where,
                         f"start (x, y) = ({pose.x:g}, {pose.y:g}) m is outside the bounds "
                         f"{list(self.bounds)}")
                if self.hull_collides(pose.x, pose.y, pose.psi):
                    fail(self.label, where,
                         f"hull at (x, y, psi) = ({pose.x:g} m, {pose.y:g} m, "
                         f"{math.degrees(pose.psi):g} deg) intersects a wall (wall "
                         f"{self.wall_distance(pose.x, pose.y):.4f} m from its centre)")

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(name={self.name!r}, bounds={self.bounds}, "
                f"exits={len(self._gates)}, start_sets={sorted(self.start_sets)})")
