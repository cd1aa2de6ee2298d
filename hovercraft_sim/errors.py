"""Exceptions of the saccadic hovercraft, all under one root :class:`HovercraftError`.

Every message is one line that names the file (or object), the field and the bad value,
e.g. ``worlds/x.yaml: walls[3].points[2]: x coordinate is NaN``.
"""

from __future__ import annotations

__all__ = ["BagError", "HovercraftError", "ParameterError", "WorldError"]


class HovercraftError(Exception):
    """Root of every error raised on purpose by the hovercraft packages."""


class WorldError(HovercraftError, ValueError):
    """A world file, occupancy map or world geometry is invalid or cannot be read."""


class ParameterError(HovercraftError, ValueError):
    """A parameter (of the craft, its eye, its autopilot or a run) is out of range."""


class BagError(HovercraftError):
    """A flight recording cannot be written or read."""
