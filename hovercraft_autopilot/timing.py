"""The autopilot's timing rules, in one place: which message a node may use, the eye
period, the regulators' step, the ISI, the saccade lock and the inhibition.

The batch autopilot (:mod:`hovercraft_autopilot.autopilot`), the nodes
(``saccade_generator_node``, ``intersaccadic_node``) and the fleet's NumPy mirror
(:mod:`hovercraft_sim.sim.fleet.autopilot`) all apply these functions, so that they cannot
disagree on a rule; the ones a fleet applies to arrays take arrays too.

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
from typing import TYPE_CHECKING, Generic, TypeVar

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.filters import Angle, wrap_angle

if TYPE_CHECKING:
    import numpy as np

V = TypeVar("V")

#: [Hz] the LMS refresh rate (section 2.2: "a refresh rate of 12 Hz"): the simulated eye's
#: default (``eye.refresh_rate``) and the optic-flow rate the autopilot assumes unless it is
#: given its eye's.
EYE_RATE = 12.0


def eye_period(rate: float = EYE_RATE) -> float:
    """[s] the interval between two optic-flow sets of an eye refreshing at ``rate`` [Hz]."""
    return 1.0 / rate


def regulator_step(last: float | None, t: float, period: float, max_dt: float) -> float:
    """[s] the interval the intersaccadic regulators integrate over at the set stamped
    ``t``, the previous one stamped ``last`` (None: the first): the actual interval; one
    eye ``period`` for the first set (or a stamp that did not advance); ``max_dt`` for a
    longer gap (the regulators' sampling restarts)."""
    dt = None if last is None else t - last
    if dt is None or dt <= 0.0:
        return period
    return max_dt if dt > max_dt else dt


def fresh_flow(stamp: float | None, used: float, t: float) -> bool:
    """Whether the saccade generator takes the newest optic-flow set, stamped ``stamp``
    (None: none yet), at the tick stamped ``t``: a set stamped strictly before the tick
    (never one of the same tick) and newer than the last set it took, stamped ``used``."""
    return stamp is not None and used < stamp < t


def within_isi(t: float, last_trigger: float | None, min_isi: float) -> bool:
    """Whether a trigger at ``t`` [s] falls within the minimum inter-saccadic interval of
    the last one, at ``last_trigger`` (None: no saccade yet, the ISI does not hold):
    :func:`isi_holds`."""
    return last_trigger is not None and bool(isi_holds(t, last_trigger, min_isi))


@kernel
def isi_holds(t: float, last_trigger: float, min_isi: float) -> bool:
    """:func:`within_isi` with NaN for "no saccade yet" (the kernels' form)."""
    return t - last_trigger < min_isi


def saccade_lock(setpoint: Angle, heading: Angle, threshold: float) -> bool | np.ndarray:
    """The saccadic lock (section 4.2): |psi_set - psi| > ``threshold`` [rad], the heading
    error wrapped to [-pi, pi).  Elementwise on NumPy arrays of set-points and headings."""
    return abs(wrap_angle(setpoint - heading)) > threshold


def inhibited(setpoint: Angle | None, heading: Angle | None,
              threshold: float) -> bool | np.ndarray:
    """Whether the saccadic system holds the intersaccadic layer off, from the newest
    set-point and compass heading [rad] it knows (stamped before the optic-flow set): the
    lock, :func:`saccade_lock`, and held while either is still unknown (before the first
    set-point).  Elementwise on NumPy arrays (a fleet's); True when either is None."""
    if setpoint is None or heading is None:
        return True
    lock = saccade_lock(setpoint, heading, threshold)
    return lock if getattr(lock, "ndim", 0) > 0 else bool(lock)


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
