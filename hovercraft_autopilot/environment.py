"""Environment variables that choose between a few named ways of running, read and checked
in one place (no rclpy: the graph's spawner reads them before it forks), and the realtime
scheduling a node process enters once it has started."""

from __future__ import annotations

import os
from collections.abc import Sequence

from hovercraft_autopilot.errors import ParameterError


def env_choice(name: str, choices: Sequence[str],
               error: type[Exception] = ParameterError) -> str:
    """The value of the environment variable ``name``, one of ``choices`` (unset, empty or
    blank: the first); another value raises ``error`` naming the variable, the value and
    the choices in one line."""
    value = os.environ.get(name, "").strip() or choices[0]
    if value not in choices:
        raise error(f"{name}: {value!r} is not one of {', '.join(repr(v) for v in choices)}")
    return value


#: The SCHED_FIFO priority a node process enters once its node has started (1-99; unset,
#: empty or 0: normal scheduling throughout).  ``hovercraft graph --mode realtime`` sets it
#: for each process of its control loop (docs/architecture.md, "One node lifecycle").
RT_PRIORITY_VARIABLE = "HOVERCRAFT_RT_PRIORITY"


def env_rt_priority(error: type[Exception] = ParameterError) -> int:
    """The value of :data:`RT_PRIORITY_VARIABLE`: 0 (unset, empty or blank) or a priority
    1-99; another value raises ``error`` naming the variable and the value in one line."""
    value = os.environ.get(RT_PRIORITY_VARIABLE, "").strip() or "0"
    try:
        priority = int(value)
    except ValueError:
        priority = -1
    if not 0 <= priority <= 99:
        raise error(f"{RT_PRIORITY_VARIABLE}: {value!r} is not a SCHED_FIFO priority "
                    "(1-99, or 0 for none)")
    return priority


#: A node process started as a standby (a warm spare of a node a supervisor will restart:
#: ``hovercraft graph --faults``): the number of an inherited file descriptor, one end of a
#: socket pair.  The process starts, joins the DDS graph with a hidden placeholder node,
#: loads its first kernel, writes one byte (``s``: on standby), and makes its node only when
#: it reads one (``g``: go); an end of the socket without it ends the process (exit 0).
#: Unset or empty: the node is made at once (docs/faults.md, "A restart's start-up").
STANDBY_VARIABLE = "HOVERCRAFT_STANDBY_FD"
#: A standby's byte on its socket once it stands by, and the byte that has it make its node.
STANDING_BY, GO = b"s", b"g"


def env_standby_fd(error: type[Exception] = ParameterError) -> int | None:
    """The descriptor :data:`STANDBY_VARIABLE` names (None: unset, empty or blank); a value
    that is not an open descriptor's number raises ``error`` naming the variable and the
    value in one line."""
    value = os.environ.get(STANDBY_VARIABLE, "").strip()
    if not value:
        return None
    try:
        fd = int(value)
        os.fstat(fd)
    except (ValueError, OSError):
        raise error(f"{STANDBY_VARIABLE}: {value!r} is not an open file descriptor "
                    "(a standby's socket, given by the process that started it)") from None
    return fd


def enter_realtime(priority: int) -> str:
    """Put every thread of this process under SCHED_FIFO at ``priority`` (> 0), the
    middleware's threads included; threads started later inherit it.  Entered only once
    the node has started: a node that compiles its kernels, or waits for discovery, under
    SCHED_FIFO can keep the cores from every normally scheduled process, and two such
    processes' middleware threads spinning on a lock whose holder cannot run (a known busy
    loop of Fast DDS's asynchronous writer thread) held both cores of a 2-core machine for
    minutes.  Returns the policy entered (``SCHED_FIFO 10``), or why not (refused: normal
    scheduling, as the graph reports)."""
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return "SCHED_OTHER"
    param = os.sched_param(priority)
    try:
        threads = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        threads = [0]
    entered = 0
    for tid in threads:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            entered += 1
        except OSError:         # refused (no CAP_SYS_NICE, no rtprio limit), or it ended
            continue
    return f"SCHED_FIFO {priority}" if entered else "SCHED_OTHER (SCHED_FIFO refused)"
