"""The autopilot's timing rules, in one place: which message a node may use, the eye
period, the regulators' step, the ISI, the saccade lock and the inhibition.

The batch autopilot (:mod:`hovercraft_autopilot.autopilot`, whose compiled tick the fleet
engine runs too), the nodes (``saccade_generator_node``, ``intersaccadic_node``,
``thrust_arbiter_node``) all apply these functions, so that they cannot disagree on a
rule; the rules are kernels (the stamped buffer's as rings over an array), which the
compiled tick calls.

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

from typing import Generic, TypeVar

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.filters import Angle, wrap_angle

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
    return regulator_dt(last is not None, 0.0 if last is None else last, t, period, max_dt)


@kernel
def regulator_dt(known: bool, last: float, t: float, period: float, max_dt: float) -> float:
    """:func:`regulator_step` in the kernels' form: ``known`` False for the first set."""
    if not known:
        return period
    dt = t - last
    if not dt > 0.0:
        return period
    return max_dt if dt > max_dt else dt


def fresh_flow(stamp: float | None, used: float, t: float) -> bool:
    """Whether the saccade generator takes the newest optic-flow set, stamped ``stamp``
    (None: none yet), at the tick stamped ``t``: a set stamped strictly before the tick
    (never one of the same tick) and newer than the last set it took, stamped ``used``."""
    return stamp is not None and flow_is_fresh(stamp, used, t)


@kernel
def flow_is_fresh(stamp: float, used: float, t: float) -> bool:
    """:func:`fresh_flow` of a set that exists (the kernels' form)."""
    return used < stamp < t


def within_isi(t: float, last_trigger: float | None, min_isi: float) -> bool:
    """Whether a trigger at ``t`` [s] falls within the minimum inter-saccadic interval of
    the last one, at ``last_trigger`` (None: no saccade yet, the ISI does not hold):
    :func:`isi_holds`."""
    return last_trigger is not None and bool(isi_holds(t, last_trigger, min_isi))


@kernel
def isi_holds(t: float, last_trigger: float, min_isi: float) -> bool:
    """:func:`within_isi` with NaN for "no saccade yet" (the kernels' form)."""
    return t - last_trigger < min_isi


@kernel
def lock_holds(setpoint: float, heading: float, threshold: float, braking: bool) -> bool:
    """The saccade generator's lock from a compass reading: :func:`saccade_lock` of the
    set-point [rad] and heading [rad], or held while a braking saccade waits to turn
    (``braking``, beyond the paper: ``SaccadeParams.brake_time``)."""
    return abs(wrap_angle(setpoint - heading)) > threshold or braking


@kernel
def inhibition(known: bool, setpoint: float, heading: float, threshold: float) -> bool:
    """:func:`inhibited` in the kernels' form: ``known`` False while the set-point or the
    heading stamped before the optic-flow set is still unknown."""
    if not known:
        return True
    return abs(wrap_angle(setpoint - heading)) > threshold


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


# -- a stamped buffer as an array (the compiled autopilot's) ---------------------------------
#
# ``buf`` is a float array [head, count, stamps (depth), values (depth x width)]: a ring of
# the newest ``depth`` (stamp, value) pairs with exactly :class:`StampedBuffer`'s rules, which
# the class applies through the same two kernels.


@kernel(borrowed=True)
def ring_push(buf: np.ndarray, depth: int, stamp: float) -> int:
    """Where (slot index) a value stamped ``stamp`` goes in ring ``buf``; -1: refused
    (older than the newest held).  A stamp equal to the newest replaces it."""
    head = int(buf[0])
    count = int(buf[1])
    if count > 0:
        last = (head - 1) % depth
        if stamp < buf[2 + last]:
            return -1
        if stamp == buf[2 + last]:
            return last
    buf[2 + head] = stamp
    buf[0] = (head + 1) % depth
    buf[1] = min(count + 1, depth)
    return head


@kernel(borrowed=True)
def ring_before(buf: np.ndarray, depth: int, stamp: float) -> int:
    """The slot of the newest value stamped strictly before ``stamp`` in ring ``buf``, or
    -1."""
    head = int(buf[0])
    for j in range(int(buf[1])):
        slot = (head - 1 - j) % depth
        if buf[2 + slot] < stamp:
            return slot
    return -1


@kernel(borrowed=True)
def ring_latest(buf: np.ndarray, depth: int) -> int:
    """The slot of the newest value in ring ``buf``, or -1."""
    return (int(buf[0]) - 1) % depth if buf[1] > 0 else -1


@kernel(borrowed=True)
def ring_usable(buf: np.ndarray, depth: int, strict: bool, now: float) -> int:
    """The slot of the value an input offers at ``now`` in ring ``buf`` (-1: none): the
    newest stamped strictly before ``now`` for a ``strict`` input (one published at
    another rate than the control period), else the newest, unless it is stamped after
    ``now`` (then the newest before ``now``)."""
    if strict:
        return ring_before(buf, depth, now)
    slot = ring_latest(buf, depth)
    if slot >= 0 and buf[2 + slot] > now:
        return ring_before(buf, depth, now)
    return slot


def ring_size(depth: int, width: int) -> int:
    """Length of the array of a ring of ``depth`` values of ``width`` floats."""
    return 2 + depth * (1 + width)


class StampedBuffer(Generic[V]):
    """The newest ``depth`` (stamp [s], value) pairs of one input, in stamp order."""

    def __init__(self, depth: int = 4) -> None:
        self._depth = depth
        self._ring = np.zeros(ring_size(depth, 0))
        self._values: list = [None] * depth

    def push(self, stamp: float, value: V) -> bool:
        """Add a value; refused (False) when older than the newest one held."""
        slot = ring_push(self._ring, self._depth, float(stamp))
        if slot < 0:
            return False
        self._values[slot] = value
        return True

    def _item(self, slot: int) -> tuple[float, V]:
        return float(self._ring[2 + slot]), self._values[slot]

    def at(self, stamp: float) -> V | None:
        """The value stamped exactly ``stamp``, or None."""
        latest = self.latest()
        if latest is not None and latest[0] == stamp:
            return latest[1]
        # the newest before the next float up is the one stamped exactly ``stamp``, if any
        slot = ring_before(self._ring, self._depth, float(np.nextafter(stamp, np.inf)))
        if slot >= 0 and self._ring[2 + slot] == stamp:
            return self._values[slot]
        return None

    def before(self, stamp: float) -> tuple[float, V] | None:
        """The newest (stamp, value) stamped strictly before ``stamp``, or None."""
        slot = ring_before(self._ring, self._depth, float(stamp))
        return None if slot < 0 else self._item(slot)

    def usable(self, now: float, strict: bool) -> tuple[float, V] | None:
        """The (stamp, value) an input offers at ``now`` (:func:`ring_usable`), or None."""
        slot = ring_usable(self._ring, self._depth, bool(strict), float(now))
        return None if slot < 0 else self._item(slot)

    def latest(self) -> tuple[float, V] | None:
        """The newest (stamp, value), or None."""
        slot = ring_latest(self._ring, self._depth)
        return None if slot < 0 else self._item(slot)

    def __len__(self) -> int:
        return int(self._ring[1])


NS_PER_S = 1_000_000_000


def ns_to_seconds(ns: int) -> float:
    """Integer nanoseconds to seconds, computed one way everywhere (nodes, batch runner,
    replay) so that the same stamp always gives the same float."""
    sec, nsec = divmod(int(ns), NS_PER_S)
    return sec + nsec * 1e-9


def stamp_to_seconds(sec: int, nanosec: int) -> float:
    """A ROS ``builtin_interfaces/Time`` (sec, nanosec) to seconds, as :func:`ns_to_seconds`."""
    return ns_to_seconds(int(sec) * NS_PER_S + int(nanosec))
