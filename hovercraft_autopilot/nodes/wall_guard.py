"""A wall-clock silence that does not count the time its own process was not run.

The thrust arbiter's stall guard zeroes the thrust once no command has gone out for
``stall_timeout`` of wall time (a dead simulator, a real craft's inputs gone).  On a loaded
machine the arbiter's process itself may not be run for seconds: a realtime graph's nodes
under SCHED_FIFO beside it, with the kernel's realtime throttling off, took both cores
while one of them started up, and every normally scheduled process, this one and its
inputs', stood still for about 2 s.  A lockstep graph beside it then counted a stall
("stalls: 1 during the flight") although nothing had gone silent: its clock had stopped
with it.  :class:`WallSilence` measures the silence on a wall clock sampled by a periodic
check, and leaves out of it the time between two checks beyond ``starved`` check
periods, when the process was not run at all: the inputs could not be heard then, so
their silence is not known.  A process that runs and hears nothing counts every second.
"""

from __future__ import annotations

#: checks further apart than this many periods: the process was not run in between
STARVED_PERIODS = 5.0


class WallSilence:
    """Seconds of wall time since the last :meth:`heard`, less the time the process was not
    run (all times in seconds of one monotonic clock)."""

    def __init__(self, now: float, period: float, starved: float = STARVED_PERIODS) -> None:
        """``period``: the check's period [s]; ``starved``: checks more than ``starved``
        periods apart mean the process was not run, and all but one period of the gap is
        left out."""
        if not period > 0.0 or not starved > 1.0:
            raise ValueError(f"WallSilence: period {period!r} must be > 0 and starved "
                             f"{starved!r} > 1")
        self.period = period
        self.starved = starved
        self._since = now
        self._checked = now
        #: seconds left out so far, for a report [s]
        self.left_out = 0.0
        #: seconds left out of the silence now running (since the last :meth:`heard`) [s]
        self.left_out_of_silence = 0.0

    def heard(self, now: float) -> None:
        """Something was heard (a command went out) at ``now``: the silence starts anew."""
        self._since = now
        self.left_out_of_silence = 0.0

    def check(self, now: float) -> float:
        """The silence at ``now`` [s], called every ``period``."""
        gap = now - self._checked
        self._checked = now
        if gap > self.starved * self.period:
            skipped = gap - self.period
            since = min(now, self._since + skipped)
            self.left_out_of_silence += since - self._since
            self._since = since
            self.left_out += skipped
        return max(now - self._since, 0.0)
