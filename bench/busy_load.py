"""An external CPU load: N busy processes for a given time, stopped on exit or signal.

For the "suite under load" runs and the tests that fly under load (two busy processes on
a 2-core machine, as the issue's measurements were taken)::

    python bench/busy_load.py --procs 2 --seconds 600 &
    .venv/bin/python -m pytest -q test/test_graph.py

or, from Python (a test)::

    from busy_load import busy_load
    with busy_load(2):
        ...                       # the two processes spin until the block ends

Each process spins in a tight loop of integer arithmetic (no memory traffic, no I/O) at
the normal priority, in a process group of its own; leaving the block, SIGINT, SIGTERM or
SIGHUP of the command, or the time running out stops every one of them (SIGTERM, then
SIGKILL), and with a parent-death signal on Linux they also stop when the process that
started them is killed.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator

#: the busy loop, run by ``python -c``: it ends by itself after its time
_SPIN = ("import time\nend = time.monotonic() + {seconds}\nx = 0\n"
         "while time.monotonic() < end:\n"
         "    for _ in range(100000):\n"
         "        x = (x * 7 + 1) % 1000003\n")

_PR_SET_PDEATHSIG = 1       #: prctl(2) option (linux/prctl.h)


def _child_setup() -> None:
    os.setpgid(0, 0)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM),
                                                    0, 0, 0)


def start(procs: int, seconds: float) -> list[subprocess.Popen]:
    """Start ``procs`` busy processes that end by themselves after ``seconds`` [s]."""
    if procs < 1:
        raise ValueError(f"procs: {procs!r} is not a positive number of processes")
    if not seconds > 0:
        raise ValueError(f"seconds: {seconds!r} is not a positive duration")
    code = _SPIN.format(seconds=float(seconds))
    return [subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             preexec_fn=_child_setup)
            for _ in range(procs)]


def stop(processes: list[subprocess.Popen]) -> None:
    """Stop every busy process (SIGTERM, then SIGKILL after 2 s)."""
    for p in processes:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                p.terminate()
    for p in processes:
        try:
            p.wait(2.0)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@contextlib.contextmanager
def busy_load(procs: int = 2, seconds: float = 3600.0) -> Iterator[list[subprocess.Popen]]:
    """``procs`` busy processes for the block (at most ``seconds`` [s]); yields them."""
    processes = start(procs, seconds)
    try:
        yield processes
    finally:
        stop(processes)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--procs", type=int, default=os.cpu_count() or 2,
                        help="busy processes (default: one per core)")
    parser.add_argument("--seconds", type=float, default=600.0,
                        help="how long they spin [s] (default 600)")
    args = parser.parse_args(argv)
    if args.procs < 1:
        print(f"busy_load: error: --procs: {args.procs!r} is not positive", file=sys.stderr)
        return 2
    if not args.seconds > 0:
        print(f"busy_load: error: --seconds: {args.seconds!r} is not positive", file=sys.stderr)
        return 2
    stopped: list[int] = []

    def on_signal(signum: int, _frame: object) -> None:
        stopped.append(signum)

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_signal)
    with busy_load(args.procs, args.seconds) as processes:
        print(f"busy_load: {len(processes)} busy processes for {args.seconds:g} s "
              f"(pids {', '.join(str(p.pid) for p in processes)})", flush=True)
        end = time.monotonic() + args.seconds
        while not stopped and time.monotonic() < end and \
                any(p.poll() is None for p in processes):
            time.sleep(0.1)
    return 128 + stopped[0] if stopped else 0


if __name__ == "__main__":
    sys.exit(main())
