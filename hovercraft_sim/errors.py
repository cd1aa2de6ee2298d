"""Exceptions of the saccadic hovercraft, all under one root :class:`HovercraftError`.

Every message is one line that names the file (or object), the field and the bad value,
e.g. ``worlds/x.yaml: walls[3].points[2]: x coordinate is NaN``.
"""

from __future__ import annotations

# The root and the parameter error live with the autopilot, which must run on a real
# hovercraft without the simulator; the simulator's errors derive from them.
from hovercraft_autopilot.errors import HovercraftError, ParameterError

__all__ = ["BagError", "CalibrationError", "ClusterError", "GraphError", "HovercraftError",
           "ParameterError", "RobustnessError", "UsageError", "WorldError"]


class WorldError(HovercraftError, ValueError):
    """A world file, occupancy map or world geometry is invalid or cannot be read."""


class BagError(HovercraftError):
    """A flight recording cannot be written or read."""


class UsageError(HovercraftError, ValueError):
    """A command-line flag has a bad value."""


class RobustnessError(HovercraftError, ValueError):
    """Bad input to a robustness map or a reproduction (the message names the flag)."""


class CalibrationError(HovercraftError, ValueError):
    """Bad calibration input (flags, base parameter file, missing optional dependency)."""


class ClusterError(HovercraftError, ValueError):
    """A bad ``--cluster`` value, or a cluster that cannot be reached."""


class GraphError(HovercraftError):
    """The graph could not be brought up or died before the flight ended."""
