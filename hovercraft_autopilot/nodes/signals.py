"""The one signal policy of every process that spins a node: :class:`StopRequest` and the
stop deadline."""

from __future__ import annotations

import signal
from typing import Any

#: [s] once asked to stop, a node has this long to shut down cleanly; then SIGALRM (whose
#: default action ends the process) ends it, so that a shutdown stuck in the middleware
#: (seen under load, after its parent died) cannot leave it running.  A recorder cut this way
#: leaves a bag that ``hovercraft bag repair`` closes.
STOP_GRACE = 20


def arm_stop_deadline(seconds: int = STOP_GRACE) -> None:
    """Make sure the process ends within ``seconds`` [s] of the first stop request (later
    requests do not move the deadline)."""
    if signal.getitimer(signal.ITIMER_REAL)[0] == 0.0:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.alarm(seconds)


#: The signals that stop a node's process (SIGHUP: its terminal closed).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StopRequest:
    """The one signal policy of every process that spins a node, ``hovercraft graph``'s
    included: SIGINT, SIGTERM and SIGHUP ask the process's loop to stop (the loop looks
    between two callbacks: a handler never raises into rclpy's C++ code, where an
    exception would surface as an unrelated error, nor into the middle of a write), and the
    first one arms the stop deadline (``grace`` [s], :func:`arm_stop_deadline`; None: the
    process escalates by itself, as the graph of separate processes does).  Later signals
    change nothing.  ``signum`` is the first signal's number."""

    def __init__(self, grace: int | None = STOP_GRACE) -> None:
        self.grace = grace
        self.signum: int | None = None

    def __call__(self, signum: int, _frame: Any) -> None:
        if self.signum is None:
            self.signum = signum
            if self.grace is not None:
                arm_stop_deadline(self.grace)

    def is_set(self) -> bool:
        """Whether a stop signal has arrived."""
        return self.signum is not None

    def install(self) -> dict[int, Any]:
        """Handle the stop signals with this request; returns the former handlers."""
        return {sig: signal.signal(sig, self) for sig in STOP_SIGNALS}
