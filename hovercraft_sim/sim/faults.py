"""Message faults as plain data: which fault a message of a relayed topic gets.

The fault relay (:mod:`hovercraft_sim.nodes.fault_relay_node`) sits between a topic's
publisher and its subscribers and gives each message one of five fates:

* ``pass``: published at once, as received;
* ``drop``: never published (a lost message);
* ``duplicate``: published twice at once (a retransmission);
* ``delay``: published ``delay`` seconds of wall time later (a late message);
* ``reorder``: held until the next message of the same topic has been published, then
  published (out of order), or published after :data:`REORDER_HOLD` if none comes.

The fate is drawn once per message from its own seeded generator, keyed by the fault seed,
the relay's stream (a name: ``eye`` for the eight facets, or the topic) and the message's
key (its header stamp in nanoseconds; the arrival index on topics without a header), so
that the same seed gives the same faults on the same messages whatever the timing of the
run, and the eight facets of one eye refresh share one fate (a lost refresh is lost on
every facet).  The rates are shares of the messages, one fate each (they add up to at most
1).  Plain Python, no ROS: the relay, ``hovercraft graph --faults`` and the tests use it.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.timing import ns_to_seconds

PASS, DROP, DUPLICATE, DELAY, REORDER = "pass", "drop", "duplicate", "delay", "reorder"
#: The fates in the order their rates are laid along [0, 1).
FAULTS = (DROP, DUPLICATE, DELAY, REORDER)
#: [s] of wall time a reordered message is held at most when no next message comes.
REORDER_HOLD = 1.0


@dataclass(frozen=True)
class FaultParams:
    """The faults one relay injects (all shares of the relayed messages, one fate each)."""

    drop_rate: float = param(0.0, "share of the messages dropped", "", 0.0, 1.0)
    duplicate_rate: float = param(0.0, "share of the messages published twice", "", 0.0, 1.0)
    delay_rate: float = param(0.0, "share of the messages published `delay` late", "", 0.0,
                              1.0)
    delay: float = param(0.05, "how late a delayed message is published (wall time)", "s",
                         0.0, 10.0)
    reorder_rate: float = param(0.0, "share of the messages published after the next one of "
                                "their topic", "", 0.0, 1.0)
    start: float = param(0.0, "faults only on messages stamped at or after this time "
                         "(simulated time, as on /clock)", "s", 0.0, 1e9)
    end: float = param(0.0, "faults only on messages stamped before this time (0: no end)",
                       "s", 0.0, 1e9)
    seed: int = param(0, "seed of the faults: the same seed, the same faults on the same "
                      "messages", "", 0, 2**31 - 1)

    def __post_init__(self) -> None:
        validate(self)
        total = self.drop_rate + self.duplicate_rate + self.delay_rate + self.reorder_rate
        if total > 1.0 + 1e-12:
            raise ParameterError(f"FaultParams.drop_rate + duplicate_rate + delay_rate + "
                                 f"reorder_rate: {total!r} is above 1 (one fate per message)")
        if self.end and self.end <= self.start:
            raise ParameterError(f"FaultParams.end: {self.end!r} s is not after start "
                                 f"{self.start!r} s")

    @property
    def rates(self) -> tuple[float, float, float, float]:
        """The rates in :data:`FAULTS` order."""
        return (self.drop_rate, self.duplicate_rate, self.delay_rate, self.reorder_rate)


def stream_id(name: str) -> int:
    """The number of a relay's stream (CRC-32 of its name): one seed, many streams."""
    return zlib.crc32(name.encode())


def in_window(p: FaultParams, stamp: float) -> bool:
    """Whether a message stamped ``stamp`` [s] is within the faults' time window."""
    return stamp >= p.start and (p.end == 0.0 or stamp < p.end)


def fate(p: FaultParams, stream: int, key: int, stamp: float | None = None) -> str:
    """The fate of the message ``key`` (a stamp [ns], or an arrival index, >= 0) of the
    stream ``stream`` (:func:`stream_id`), stamped ``stamp`` [s] (None: no time window).
    One uniform draw of a generator seeded by (seed, stream, key): the same arguments, the
    same fate."""
    if key < 0:
        raise ValueError(f"message key {key!r} must be >= 0")
    if (stamp is not None and not in_window(p, stamp)) or not any(p.rates):
        return PASS
    u = np.random.default_rng([p.seed, stream, key]).random()
    edge = 0.0
    for name, rate in zip(FAULTS, p.rates, strict=True):
        edge += rate
        if u < edge:
            return name
    return PASS


def fates(p: FaultParams, stream: str, stamps_ns: list[int]) -> dict[int, str]:
    """{stamp [ns]: fate} of messages stamped ``stamps_ns`` of the stream named ``stream``,
    as its relay decides them."""
    sid = stream_id(stream)
    return {ns: fate(p, sid, ns, ns_to_seconds(ns)) for ns in stamps_ns}


#: The namespace, relative to the graph's, of the topics a relay republishes on.
FAULTED_PREFIX = "faults/"


def faulted(topic: str) -> str:
    """The topic a relay of ``topic`` publishes on: ``eye/left_15`` -> ``faults/eye/left_15``."""
    return FAULTED_PREFIX + topic
