"""The node spawner of a ``hovercraft graph`` run: one process that imports NumPy, numba
and the autopilot's and simulator's cores and loads a first kernel from numba's cache, once,
and then forks every node of the graph from that state (a "zygote", as Android starts its
apps and Python's ``multiprocessing`` forkserver its workers).

Why: a node started as ``python -m module`` spends about 1.5 s of CPU before it can answer
a tick (imports 0.6 s; numba's CPU target, its registries and a first kernel from the cache
0.6 s; the node's own kernels), and a graph starts six or seven of them on the same cores at
once; a node forked from the spawner spends about 0.2-0.35 s (rclpy, its node module, its
own kernels from the cache: docs/benchmarks.md, "A node's start").  A node restarted during
a flight (``--faults``) is not forked: forked restarts were not found to rejoin sooner, and a
warm restart's standby has joined the graph before it is needed
(:func:`~hovercraft_sim.commands.graph.faults.scheduler_for`).

What a forked node runs is what ``python -m module`` runs: the module's ``main()`` with
``sys.argv`` set to its ROS arguments, in the graph's environment, with its output in its
log, in the nodes' process group, with a parent-death signal and, if asked, SCHED_FIFO.  The
spawner imports no rclpy (its middleware libraries start tracing threads when loaded, which
a fork would not carry over): each node imports rclpy itself after the fork.  A node's
kernels are the same machine code as ``python -m``'s (numba's cache), so the flight is the
same bit for bit (test_graph's forked lockstep flight against the batch runner).

``HOVERCRAFT_NODE_START=fork`` starts the nodes this way; the default is still
``exec``, every node as ``python -m module`` (:data:`DEFAULT_NODE_START` says why).

The protocol, JSON lines: requests on the spawner's stdin ``{"module", "args", "log",
"group", "priority"}``; on its stdout ``{"ready": pid}`` once, then ``{"pid": n}`` or
``{"error": text}`` per request, and ``{"exit": pid, "code": c}`` when a node it forked
ends (``c`` as :attr:`subprocess.Popen.returncode`: negative for a signal).
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: How nodes are started: ``fork`` (from the spawner) or ``exec`` (``python -m module``).
NODE_START_ENV = "HOVERCRAFT_NODE_START"
#: The default: ``exec``.  Forked, a graph starts about 3 s sooner after its nodes do, and
#: two start-up races of discovery that the slower start hid came out in fresh-clone suite
#: runs: a fault relay's reader matched by the simulator's or the heading lock's writer
#: after the first messages were sent (the relay missed tick 0, or the heading lock's first
#: 20 commands), and an outside probe that saw the flight 7.4 s late.  ``fork`` is for
#: those who want the faster start (docs/benchmarks.md, "A node's start") until those
#: races are closed.
DEFAULT_NODE_START = "exec"
#: the values of :data:`NODE_START_ENV`, the default first
NODE_STARTS = (DEFAULT_NODE_START, "fork")
#: Imported by the spawner before it forks: no rclpy, no message package (see above).
PRELOAD = ("numpy", "numba", "hovercraft_autopilot.compiled", "hovercraft_autopilot.heading_lock",
           "hovercraft_autopilot.intersaccadic", "hovercraft_autopilot.saccade",
           "hovercraft_autopilot.arbiter", "hovercraft_autopilot.autopilot",
           "hovercraft_autopilot.schemas", "hovercraft_autopilot.thrusters",
           "hovercraft_sim.sim.simulator", "hovercraft_sim.world")
#: How long the graph waits for the spawner's ``ready`` (a cold kernel cache compiles the
#: first kernel) and for each node's pid [s].
SPAWN_WAIT = 120.0
#: The spawner's wait between two looks for ended nodes [s].
_REAP_PERIOD = 0.02


def node_start() -> str:
    """``exec`` or ``fork`` (:data:`NODE_START_ENV`; unset or empty:
    :data:`DEFAULT_NODE_START`; an unknown value is refused)."""
    from hovercraft_autopilot.environment import env_choice
    from hovercraft_sim.errors import UsageError

    return env_choice(NODE_START_ENV, NODE_STARTS, UsageError)


# --- the graph's side ----------------------------------------------------------------------

class SpawnedProcess:
    """A node forked by the spawner, seen from the graph: the part of
    :class:`subprocess.Popen` the graph uses (``pid``, ``returncode``, ``poll``, ``wait``,
    ``send_signal``, ``kill``, ``terminate``).  Its exit code comes from the spawner, its
    parent, which reaps it."""

    def __init__(self, spawner: Spawner, pid: int) -> None:
        self._spawner = spawner
        self.pid = pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        """Its exit code, None while it runs."""
        if self.returncode is None:
            self.returncode = self._spawner.exit_code(self.pid)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        """Wait until it ends (subprocess.TimeoutExpired after ``timeout`` seconds)."""
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if end is not None and time.monotonic() > end:
                raise subprocess.TimeoutExpired(f"pid {self.pid}", timeout)
            self._spawner.read(0.01)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        """Send ``sig``, unless it has ended."""
        if self.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, sig)

    def kill(self) -> None:
        """SIGKILL."""
        self.send_signal(signal.SIGKILL)

    def terminate(self) -> None:
        """SIGTERM."""
        self.send_signal(signal.SIGTERM)


class Spawner:
    """The spawner process of one graph run, started in ``env`` (the graph's environment,
    which every node it forks shares), leading a new process group that the nodes join,
    with its own output in ``log_dir/spawner.log``."""

    def __init__(self, env: dict[str, str], log_dir: Path, child_setup: Any) -> None:
        """``child_setup``: what its process does between fork and exec (the graph's
        :func:`~hovercraft_sim.commands.graph.processes._child_setup` for a new group)."""
        from hovercraft_sim.errors import GraphError

        self.env = dict(env)
        self.log_path = log_dir / "spawner.log"
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in close()
        self.process = subprocess.Popen(
            [sys.executable, "-c", "from hovercraft_sim.commands.graph.spawner import main; "
             "raise SystemExit(main())"], env=self.env,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log,
            preexec_fn=child_setup)
        self.group = self.process.pid
        self._buffer = b""
        self._replies: list[dict[str, Any]] = []
        self._exits: dict[int, int] = {}
        reply = self._reply("ready")
        if reply is None:
            said = self.tail()
            self.close()                    # not left running until the graph exits
            raise GraphError(f"the node spawner did not start within {SPAWN_WAIT:g} s or "
                             f"exited (code {self.process.returncode}):\n{said}")

    def tail(self, lines: int = 5) -> str:
        """The last lines of its output."""
        self._log.flush()
        text = self.log_path.read_text(errors="replace").strip().splitlines()
        return "\n".join(text[-lines:])

    def spawn(self, module: str, args: Sequence[str], log_path: Path,
              group: int, rt_priority: int) -> SpawnedProcess:
        """Fork a node running ``module``'s ``main()`` with ``sys.argv[1:] = args``, its
        output appended to ``log_path``, in process group ``group``, under SCHED_FIFO at
        ``rt_priority`` if > 0 and permitted."""
        from hovercraft_sim.errors import GraphError

        request = {"module": module, "args": list(args), "log": str(log_path),
                   "group": group, "priority": rt_priority}
        try:
            self.process.stdin.write((json.dumps(request) + "\n").encode())
            self.process.stdin.flush()
        except (BrokenPipeError, OSError) as e:
            raise GraphError(f"the node spawner is gone (code {self.process.poll()}): {e}:\n"
                             f"{self.tail()}") from e
        reply = self._reply("pid", "error")
        if reply is None or "error" in reply:
            why = "no answer" if reply is None else reply["error"]
            raise GraphError(f"the node spawner could not start {module}: {why}:\n"
                             f"{self.tail()}")
        return SpawnedProcess(self, int(reply["pid"]))

    def exit_code(self, pid: int) -> int | None:
        """The exit code of the node ``pid`` if it has ended, else None.  Should the spawner
        itself have died, its nodes got their parent-death signal (SIGTERM): a node whose
        process is gone then reads as ended by it."""
        self.read(0.0)
        if pid in self._exits:
            return self._exits[pid]
        if self.process.poll() is not None and not _alive(pid):
            self._exits[pid] = -signal.SIGTERM
            return self._exits[pid]
        return None

    def read(self, timeout: float) -> None:
        """Take in what the spawner has written, waiting at most ``timeout`` seconds."""
        out = self.process.stdout
        if out is None or out.closed:
            return
        ready, _, _ = select.select([out], [], [], max(timeout, 0.0))
        if not ready:
            return
        data = os.read(out.fileno(), 65536)
        if not data:
            out.close()
            return
        self._buffer += data
        *lines, self._buffer = self._buffer.split(b"\n")
        for line in lines:
            message = json.loads(line)
            if "exit" in message:
                self._exits[int(message["exit"])] = int(message["code"])
            else:
                self._replies.append(message)

    def _reply(self, *keys: str) -> dict[str, Any] | None:
        end = time.monotonic() + SPAWN_WAIT
        while time.monotonic() < end:
            for k, message in enumerate(self._replies):
                if any(key in message for key in keys):
                    return self._replies.pop(k)
            if self.process.stdout.closed:
                return None
            self.read(0.05)
        return None

    def close(self) -> None:
        """End the spawner (after its nodes: a node whose parent ends gets SIGTERM)."""
        with contextlib.suppress(OSError):
            self.process.stdin.close()
        try:
            self.process.wait(2.0)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        with contextlib.suppress(OSError):
            self.process.stdout.close()
        self._log.close()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# --- the spawner's side --------------------------------------------------------------------

def _preload() -> None:
    """Import :data:`PRELOAD` and load a first kernel (numba's CPU target and its registries,
    about 0.45 s of a node's start, come with it), then move the heap out of the garbage
    collector's reach, so that the forked nodes share its pages."""
    import gc

    from hovercraft_autopilot.heading_lock import load_first_kernel

    for name in PRELOAD:
        importlib.import_module(name)
    load_first_kernel()
    gc.collect()
    gc.freeze()


def _write(fd: int, message: dict[str, Any]) -> None:
    os.write(fd, (json.dumps(message) + "\n").encode())


def serve() -> int:
    """The spawner's loop: fork a node per request, report every node that ends; returns
    (0) when the graph closes its stdin."""
    _preload()
    reply = os.dup(1)
    os.dup2(2, 1)               # a stray print goes to the log, not into the replies
    _write(reply, {"ready": os.getpid()})
    buffer = b""
    children: set[int] = set()
    while True:
        readable, _, _ = select.select([0], [], [], _REAP_PERIOD)
        if readable:
            data = os.read(0, 65536)
            if not data:
                return 0
            buffer += data
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                request = json.loads(line)
                pid, error = _fork_node(request, reply)
                if pid:
                    children.add(pid)
                    _write(reply, {"pid": pid})
                else:
                    _write(reply, {"error": error})
        while children:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            children.discard(pid)
            _write(reply, {"exit": pid, "code": os.waitstatus_to_exitcode(status)})


def _fork_node(request: dict[str, Any], reply: int) -> tuple[int, str]:
    """Fork the node of ``request``: (its pid, "") once it has set itself up, or (0, why)."""
    sys.stdout.flush()
    sys.stderr.flush()
    readable, writable = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(readable)
        os.close(reply)
        _become_node(request, writable)         # does not return
    os.close(writable)
    answer = b""
    while chunk := os.read(readable, 4096):
        answer += chunk
    os.close(readable)
    if answer == b"ok":
        return pid, ""
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, 0)
    return 0, answer.decode(errors="replace") or "it ended before it was set up"


def _become_node(request: dict[str, Any], ready: int) -> None:
    """In the forked process: the node's group, parent-death signal, scheduling and output,
    then its module's ``main()``; exits with its code."""
    from hovercraft_sim.commands.graph.processes import set_up_node_process

    try:
        set_up_node_process(int(request["group"]), int(request["priority"]), os.getppid())
        log = os.open(request["log"], os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        devnull = os.open(os.devnull, os.O_RDONLY)
        os.dup2(devnull, 0)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        os.close(devnull)
    except BaseException as e:  # said to the graph, which fails the start
        os.write(ready, f"{type(e).__name__}: {e}".encode())
        os._exit(127)
    os.write(ready, b"ok")
    os.close(ready)
    sys.argv = [request["module"], *request["args"]]
    code: Any = 1
    try:
        code = importlib.import_module(request["module"]).main()
    except SystemExit as e:
        code = e.code
    except BaseException:  # as an uncaught exception ends ``python -m``
        import traceback

        traceback.print_exc()
        code = 1
    if code is None:
        code = 0
    elif not isinstance(code, int):
        print(code, file=sys.stderr)
        code = 1
    sys.exit(code)              # Python's own exit: atexit, the streams, the libraries


def main(argv: list[str] | None = None) -> int:
    """``python -m hovercraft_sim.commands.graph.spawner``: the spawner (started by the
    graph, which writes its requests)."""
    del argv
    return serve()


if __name__ == "__main__":
    raise SystemExit(main())
