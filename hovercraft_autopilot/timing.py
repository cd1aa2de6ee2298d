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
from hovercraft_autopilot.records import ring_dtype

V = TypeVar("V")

#: [Hz] the LMS refresh rate (section 2.2: "a refresh rate of 12 Hz"): the simulated eye's
#: default (``eye.refresh_rate``) and the optic-flow rate the autopilot assumes unless it is
#: given its eye's.
EYE_RATE = 12.0


def eye_period(rate: float = EYE_RATE) -> float:
    """[s] the interval between two optic-flow sets of an eye refreshing at ``rate`` [Hz]."""
    return 1.0 / rate


@kernel
def regulator_dt(known: bool, last: float, t: float, period: float, max_dt: float) -> float:
    """[s] the interval the intersaccadic regulators integrate over at the set stamped
    ``t``, the previous one stamped ``last`` (``known`` False: none, the first set): the
    actual interval; one eye ``period`` for the first set (or a stamp that did not
    advance); ``max_dt`` for a longer gap (the regulators' sampling restarts)."""
    if not known:
        return period
    dt = t - last
    if not dt > 0.0:
        return period
    return max_dt if dt > max_dt else dt


@kernel
def flow_is_fresh(stamp: float, used: float, t: float) -> bool:
    """Whether the saccade generator takes the newest optic-flow set, stamped ``stamp``,
    at the tick stamped ``t``: a set stamped strictly before the tick (never one of the
    same tick) and newer than the last set it took, stamped ``used`` (-inf: none)."""
    return used < stamp < t


@kernel
def isi_holds(t: float, last_trigger: float, min_isi: float) -> bool:
    """Whether a trigger at ``t`` [s] falls within the minimum inter-saccadic interval
    ``min_isi`` [s] of the last one, at ``last_trigger`` (NaN: no saccade yet, the ISI does
    not hold)."""
    return t - last_trigger < min_isi


@kernel
def lock_holds(setpoint: float, heading: float, threshold: float, braking: bool) -> bool:
    """The saccade generator's lock from a compass reading: :func:`saccade_lock` of the
    set-point [rad] and heading [rad], or held while a braking saccade waits to turn
    (``braking``, beyond the paper: ``SaccadeParams.brake_time``)."""
    return abs(wrap_angle(setpoint - heading)) > threshold or braking


@kernel
def inhibition(known: bool, setpoint: float, heading: float, threshold: float) -> bool:
    """Whether the saccadic system holds the intersaccadic layer off, from the newest
    set-point and compass heading [rad] it knows (stamped before the optic-flow set): the
    lock, :func:`saccade_lock`, and held while either is still unknown (``known`` False:
    before the first set-point)."""
    if not known:
        return True
    return abs(wrap_angle(setpoint - heading)) > threshold


def saccade_lock(setpoint: Angle, heading: Angle, threshold: float) -> bool | np.ndarray:
    """The saccadic lock (section 4.2): |psi_set - psi| > ``threshold`` [rad], the heading
    error wrapped to [-pi, pi).  Elementwise on NumPy arrays of set-points and headings."""
    return abs(wrap_angle(setpoint - heading)) > threshold


# -- a stamped buffer as a record (the compiled autopilot's) --------------------------------
#
# A ring (:func:`~hovercraft_autopilot.records.ring_dtype`) holds the newest ``depth``
# (stamp, value) pairs with exactly :class:`StampedBuffer`'s rules, which the class applies
# through the same kernels: ``head`` (the next slot), ``count``, ``stamp`` (depth,) and the
# caller's ``value`` (depth, ...), written at the slot :func:`ring_push` gives.


@kernel(borrowed=True)
def ring_push(ring: np.void, stamp: float) -> int:
    """Where (slot index) a value stamped ``stamp`` goes in ``ring``; -1: refused (older
    than the newest held).  A stamp equal to the newest replaces it."""
    depth = ring["stamp"].shape[0]
    head = ring["head"]
    count = ring["count"]
    if count > 0:
        last = (head - 1) % depth
        if stamp < ring["stamp"][last]:
            return -1
        if stamp == ring["stamp"][last]:
            return last
    ring["stamp"][head] = stamp
    ring["head"] = (head + 1) % depth
    ring["count"] = min(count + 1, depth)
    return head


@kernel(borrowed=True)
def ring_before(ring: np.void, stamp: float) -> int:
    """The slot of the newest value stamped strictly before ``stamp`` in ``ring``, or -1."""
    depth = ring["stamp"].shape[0]
    head = ring["head"]
    for j in range(ring["count"]):
        slot = (head - 1 - j) % depth
        if ring["stamp"][slot] < stamp:
            return slot
    return -1


@kernel(borrowed=True)
def ring_latest(ring: np.void) -> int:
    """The slot of the newest value in ``ring``, or -1."""
    return (ring["head"] - 1) % ring["stamp"].shape[0] if ring["count"] > 0 else -1


@kernel(borrowed=True)
def ring_usable(ring: np.void, strict: bool, now: float) -> int:
    """The slot of the value an input offers at ``now`` in ``ring`` (-1: none): the newest
    stamped strictly before ``now`` for a ``strict`` input (one published at another rate
    than the control period), else the newest, unless it is stamped after ``now`` (then
    the newest before ``now``)."""
    if strict:
        return ring_before(ring, now)
    slot = ring_latest(ring)
    if slot >= 0 and ring["stamp"][slot] > now:
        return ring_before(ring, now)
    return slot


# the calls from Python: on the first ring of ``rings``, an array of one (numba takes an
# array of records in well under a microsecond, a record alone in tens of them)


@kernel(borrowed=True)
def ring_push_row(rings: np.ndarray, stamp: float) -> int:
    """:func:`ring_push` on ``rings[0]``."""
    return ring_push(rings[0], stamp)


@kernel(borrowed=True)
def ring_before_row(rings: np.ndarray, stamp: float) -> int:
    """:func:`ring_before` on ``rings[0]``."""
    return ring_before(rings[0], stamp)


@kernel(borrowed=True)
def ring_latest_row(rings: np.ndarray) -> int:
    """:func:`ring_latest` on ``rings[0]``."""
    return ring_latest(rings[0])


@kernel(borrowed=True)
def ring_usable_row(rings: np.ndarray, strict: bool, now: float) -> int:
    """:func:`ring_usable` on ``rings[0]``."""
    return ring_usable(rings[0], strict, now)


class StampedBuffer(Generic[V]):
    """The newest ``depth`` (stamp [s], value) pairs of one input, in stamp order."""

    def __init__(self, depth: int = 4) -> None:
        self._rings = np.zeros(1, ring_dtype(depth, None))
        self._stamps = self._rings[0]["stamp"]
        self._values: list = [None] * depth

    def push(self, stamp: float, value: V) -> bool:
        """Add a value; refused (False) when older than the newest one held."""
        slot = ring_push_row(self._rings, float(stamp))
        if slot < 0:
            return False
        self._values[slot] = value
        return True

    def _item(self, slot: int) -> tuple[float, V]:
        return float(self._stamps[slot]), self._values[slot]

    def at(self, stamp: float) -> V | None:
        """The value stamped exactly ``stamp``, or None."""
        latest = self.latest()
        if latest is not None and latest[0] == stamp:
            return latest[1]
        # the newest before the next float up is the one stamped exactly ``stamp``, if any
        slot = ring_before_row(self._rings, float(np.nextafter(stamp, np.inf)))
        if slot >= 0 and self._stamps[slot] == stamp:
            return self._values[slot]
        return None

    def before(self, stamp: float) -> tuple[float, V] | None:
        """The newest (stamp, value) stamped strictly before ``stamp``, or None."""
        slot = ring_before_row(self._rings, float(stamp))
        return None if slot < 0 else self._item(slot)

    def usable(self, now: float, strict: bool) -> tuple[float, V] | None:
        """The (stamp, value) an input offers at ``now`` (:func:`ring_usable`), or None."""
        slot = ring_usable_row(self._rings, bool(strict), float(now))
        return None if slot < 0 else self._item(slot)

    def latest(self) -> tuple[float, V] | None:
        """The newest (stamp, value), or None."""
        slot = ring_latest_row(self._rings)
        return None if slot < 0 else self._item(slot)

    def __len__(self) -> int:
        return int(self._rings[0]["count"])


NS_PER_S = 1_000_000_000


def ns_to_seconds(ns: int) -> float:
    """Integer nanoseconds to seconds, computed one way everywhere (nodes, batch runner,
    replay) so that the same stamp always gives the same float."""
    sec, nsec = divmod(int(ns), NS_PER_S)
    return sec + nsec * 1e-9


def stamp_to_seconds(sec: int, nanosec: int) -> float:
    """A ROS ``builtin_interfaces/Time`` (sec, nanosec) to seconds, as :func:`ns_to_seconds`."""
    return ns_to_seconds(int(sec) * NS_PER_S + int(nanosec))
