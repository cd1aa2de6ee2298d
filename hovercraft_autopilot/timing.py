"""Which message a node may use: the visibility rules of the node graph, as a tiny core.

The autopilot is a graph of nodes that exchange stamped messages.  To give the same result
in the batch runner, in a lockstep simulation and (as closely as the network allows) on a
real robot, every node follows fixed rules about which input it uses at a tick stamped t:

* a node waits for the inputs that trigger it and that are published every control period
  (gyro, compass, heading set-point): the one stamped exactly t;
* for an input published at another rate (the 12 Hz optic flow, the intersaccadic command),
  it uses the newest one stamped strictly before t, never one of the same tick, so that the
  result does not depend on which of two messages of one tick arrives first.

:class:`StampedBuffer` keeps the last few values of one input and answers both questions.
"""

from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

V = TypeVar("V")


class StampedBuffer(Generic[V]):
    """The newest ``depth`` (stamp [s], value) pairs of one input, in stamp order."""

    def __init__(self, depth: int = 4) -> None:
        self._items: deque[tuple[float, V]] = deque(maxlen=depth)

    def push(self, stamp: float, value: V) -> bool:
        """Add a value; refused (False) when older than the newest one held."""
        if self._items and stamp < self._items[-1][0]:
            return False
        if self._items and stamp == self._items[-1][0]:
            self._items[-1] = (stamp, value)
            return True
        self._items.append((stamp, value))
        return True

    def at(self, stamp: float) -> V | None:
        """The value stamped exactly ``stamp``, or None."""
        for s, v in reversed(self._items):
            if s == stamp:
                return v
            if s < stamp:
                return None
        return None

    def before(self, stamp: float) -> tuple[float, V] | None:
        """The newest (stamp, value) stamped strictly before ``stamp``, or None."""
        for s, v in reversed(self._items):
            if s < stamp:
                return s, v
        return None

    def latest(self) -> tuple[float, V] | None:
        """The newest (stamp, value), or None."""
        return self._items[-1] if self._items else None

    def __len__(self) -> int:
        return len(self._items)


NS_PER_S = 1_000_000_000


def ns_to_seconds(ns: int) -> float:
    """Integer nanoseconds to seconds, computed one way everywhere (nodes, batch runner,
    replay) so that the same stamp always gives the same float."""
    sec, nsec = divmod(int(ns), NS_PER_S)
    return sec + nsec * 1e-9


def stamp_to_seconds(sec: int, nanosec: int) -> float:
    """A ROS ``builtin_interfaces/Time`` (sec, nanosec) to seconds, as :func:`ns_to_seconds`."""
    return ns_to_seconds(int(sec) * NS_PER_S + int(nanosec))
