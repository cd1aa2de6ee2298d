"""The executor a node's process spins on (hovercraft_autopilot/nodes/process.py): rclpy's
events executor by default, its single-threaded one with ``HOVERCRAFT_EXECUTOR=single``,
an unknown value refused with one line naming it, by a node and by ``hovercraft graph``;
the realtime scheduling it enters once its node has started; and a standby, which makes
its node only when released (a warm restart's spare)."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap

import pytest

from hovercraft_autopilot.environment import RT_PRIORITY_VARIABLE, env_rt_priority
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.nodes.process import EXECUTOR_ENV, executor_kind
from hovercraft_sim.commands.graph import reserve_domain

#: run_node with a probe node whose body prints the executor's class, for each value of the
#: variable given on the command line ("-" for unset), in one process
PROBE = textwrap.dedent("""
    import os, sys
    from rclpy.node import Node
    from hovercraft_autopilot.nodes.process import EXECUTOR_ENV, run_node

    def body(node, executor, stopped):
        print(node.get_name(), type(executor).__name__, flush=True)

    for value in sys.argv[1:]:
        os.environ.pop(EXECUTOR_ENV, None)
        if value != "-":
            os.environ[EXECUTOR_ENV] = value
        code = run_node(lambda: Node("probe"), [], name="probe", body=body)
        print("exit", code, flush=True)
""")


@pytest.mark.parametrize("value,kind", [(None, "events"), ("", "events"), (" events ", "events"),
                                        ("single", "single")])
def test_the_environment_chooses_the_executor(monkeypatch: pytest.MonkeyPatch,
                                              value: str | None, kind: str) -> None:
    if value is None:
        monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    else:
        monkeypatch.setenv(EXECUTOR_ENV, value)
    assert executor_kind() == kind


@pytest.mark.parametrize("value", ["multi", "Events", "1"])
def test_an_unknown_executor_is_refused_by_name(monkeypatch: pytest.MonkeyPatch,
                                                value: str) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, value)
    with pytest.raises(ParameterError, match=f"^{EXECUTOR_ENV}: '{value}' is not one of "
                                             "'events', 'single'$"):
        executor_kind()


def test_a_node_spins_on_the_executor_the_environment_names() -> None:
    """In a node's process: unset, ``events`` and ``single`` spin on the executor they name;
    an unknown value ends the process's run with exit code 1 and one error line, before
    rclpy starts."""
    with reserve_domain(None) as domain:
        proc = subprocess.run([sys.executable, "-c", PROBE, "-", "events", "single", "bogus"],
                              capture_output=True, text=True, timeout=120,
                              env={**os.environ, "ROS_DOMAIN_ID": str(domain)})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [
        "probe EventsExecutor", "exit 0", "probe EventsExecutor", "exit 0",
        "probe SingleThreadedExecutor", "exit 0", "exit 1"]
    assert proc.stderr.strip().splitlines() == [
        f"probe: error: {EXECUTOR_ENV}: 'bogus' is not one of 'events', 'single'"]


def test_the_graph_refuses_an_unknown_executor_before_any_node_starts(tmp_path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", "bend45",
         "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=120,
        env={**os.environ, EXECUTOR_ENV: "multi"})
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"hovercraft graph: error: {EXECUTOR_ENV}: 'multi' is not one of 'events', 'single'"]
    assert not (tmp_path / "run" / "logs").exists()


# --- realtime scheduling, entered once the node has started -------------------------------

#: run_node with HOVERCRAFT_RT_PRIORITY set: the probe node's constructor prints the main
#: thread's policy (and the threads the middleware has started by then), its body every
#: thread's policy once the node has started
RT_PROBE = textwrap.dedent("""
    import os
    from rclpy.node import Node
    from hovercraft_autopilot.nodes.process import run_node

    def policies():
        names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO"}
        out = set()
        for tid in os.listdir("/proc/self/task"):
            try:
                policy = os.sched_getscheduler(int(tid))
                priority = os.sched_getparam(int(tid)).sched_priority
            except OSError:
                continue
            out.add(f"{names.get(policy, policy)} {priority}")
        return sorted(out)

    def make():
        node = Node("probe")
        print("starting", policies(), len(os.listdir("/proc/self/task")), flush=True)
        return node

    def body(node, executor, stopped):
        print("started", policies(), len(os.listdir("/proc/self/task")), flush=True)

    raise SystemExit(run_node(make, [], name="probe", body=body))
""")


def _fifo_permitted() -> bool:
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler") or not os.path.isdir("/proc/self/task"),
                    reason="Linux scheduling only")
def test_a_node_process_enters_sched_fifo_only_once_its_node_has_started() -> None:
    """With HOVERCRAFT_RT_PRIORITY=10 a node's process makes its node (imports, kernels,
    the middleware's threads, discovery) under normal scheduling, then puts every thread,
    the middleware's included, under SCHED_FIFO 10 and says so in its log; unset, nothing
    changes."""
    if not _fifo_permitted():
        pytest.skip("SCHED_FIFO is not permitted here")
    with reserve_domain(None) as domain:
        env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
        rt = subprocess.run([sys.executable, "-c", RT_PROBE], capture_output=True, text=True,
                            timeout=120, env={**env, RT_PRIORITY_VARIABLE: "10"})
        plain = subprocess.run([sys.executable, "-c", RT_PROBE], capture_output=True,
                               text=True, timeout=120,
                               env={k: v for k, v in env.items() if k != RT_PRIORITY_VARIABLE})
    assert rt.returncode == 0, rt.stderr
    starting, started = rt.stdout.splitlines()
    assert starting.startswith("starting ['SCHED_OTHER 0']"), starting
    assert int(starting.rsplit(" ", 1)[1]) > 1, "the middleware's threads exist at the start"
    assert started.startswith("started ['SCHED_FIFO 10']"), started
    assert "scheduling: SCHED_FIFO 10" in rt.stderr
    assert plain.returncode == 0, plain.stderr
    assert [line.split("]")[0] for line in plain.stdout.splitlines()] == [
        "starting ['SCHED_OTHER 0'", "started ['SCHED_OTHER 0'"]
    assert "scheduling:" not in plain.stderr


@pytest.mark.parametrize("value,priority", [(None, 0), ("", 0), (" 0 ", 0), ("10", 10),
                                            ("99", 99)])
def test_the_environment_gives_the_realtime_priority(monkeypatch: pytest.MonkeyPatch,
                                                     value: str | None, priority: int) -> None:
    if value is None:
        monkeypatch.delenv(RT_PRIORITY_VARIABLE, raising=False)
    else:
        monkeypatch.setenv(RT_PRIORITY_VARIABLE, value)
    assert env_rt_priority() == priority


@pytest.mark.parametrize("value", ["x", "100", "-1", "1.5"])
def test_a_bad_realtime_priority_is_refused_by_name(monkeypatch: pytest.MonkeyPatch,
                                                    value: str) -> None:
    monkeypatch.setenv(RT_PRIORITY_VARIABLE, value)
    with pytest.raises(ParameterError, match=f"^{RT_PRIORITY_VARIABLE}: '{value}' is not a "
                                             r"SCHED_FIFO priority \(1-99, or 0 for none\)$"):
        env_rt_priority()


def test_the_graph_gives_a_node_its_priority_in_its_environment(monkeypatch, tmp_path) -> None:
    """``start_node`` with a priority starts the process under normal scheduling and names
    the priority in its environment (the node enters it once started); without, neither;
    ``fifo_at_once`` (a restart during a flight) takes SCHED_FIFO between fork and exec and
    names none."""
    import hovercraft_sim.commands.graph.processes as processes

    seen = []

    class FakePopen:
        def __init__(self, args, env, preexec_fn, **kwargs):
            seen.append((env, preexec_fn))
            self.pid = os.getpid()

    monkeypatch.setattr(processes.subprocess, "Popen", FakePopen)
    set_up = []
    monkeypatch.setattr(processes, "set_up_node_process",
                        lambda group, priority, parent, fifo_at_once=False:
                        set_up.append((priority, fifo_at_once)))
    for priority, at_once in ((10, False), (0, False), (10, True)):
        processes.start_node("probe", "some.module", tmp_path / "p.yaml", {"A": "1"},
                             tmp_path, rt_priority=priority, fifo_at_once=at_once)
    for _, preexec in seen:
        preexec()
    assert [env for env, _ in seen] == [{"A": "1", RT_PRIORITY_VARIABLE: "10"}, {"A": "1"},
                                        {"A": "1"}]
    assert set_up == [(0, True), (0, True), (10, True)]


# --- a standby (a warm spare for a restart) ------------------------------------------------

#: run_node as a standby: a probe node whose factory prints the nodes the graph shows of
#: this process (the placeholder's) and whose body prints them again, the placeholder gone
STANDBY_PROBE = textwrap.dedent("""
    import sys
    from rclpy.node import Node
    from hovercraft_autopilot.nodes.process import run_node

    def make():
        node = Node("probe", namespace="/hovercraft")
        print("made", sorted(node.get_node_names()), flush=True)
        return node

    def body(node, executor, stopped):
        print("spun", sorted(node.get_node_names()), flush=True)

    raise SystemExit(run_node(make, [], name="probe", body=body))
""")


def _standby(env: dict[str, str]) -> tuple[subprocess.Popen, object]:
    import socket

    from hovercraft_autopilot.environment import STANDBY_VARIABLE

    ours, theirs = socket.socketpair()
    proc = subprocess.Popen([sys.executable, "-c", STANDBY_PROBE], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, pass_fds=(theirs.fileno(),),
                            env={**env, STANDBY_VARIABLE: str(theirs.fileno())})
    theirs.close()
    return proc, ours


@pytest.mark.ros
def test_a_standby_makes_its_node_only_when_released() -> None:
    """Started with HOVERCRAFT_STANDBY_FD, a node's process joins the graph with a hidden
    placeholder node (``_standby_probe``), says it stands by, and makes nothing more until
    it reads ``g``; then it makes its node and destroys the placeholder.  With
    HOVERCRAFT_RT_PRIORITY (where SCHED_FIFO is permitted) it stands by under SCHED_FIFO."""
    from hovercraft_autopilot.environment import GO, STANDING_BY

    fifo = hasattr(os, "sched_setscheduler") and _fifo_permitted()
    with reserve_domain(None) as domain:
        env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
        env.pop(RT_PRIORITY_VARIABLE, None)
        if fifo:
            env[RT_PRIORITY_VARIABLE] = "10"
        proc, sock = _standby(env)
        try:
            sock.settimeout(120)
            assert sock.recv(1) == STANDING_BY
            assert proc.poll() is None          # it waits
            sock.sendall(GO)
            out, err = proc.communicate(timeout=60)
        finally:
            sock.close()
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, err
    # this process's nodes (a domain id reused soon after another test's process ended may
    # still show that one's nodes until their lease runs out)
    made, spun = ({n for n in ast.literal_eval(line.split(" ", 1)[1])
                   if n in ("probe", "_standby_probe")} for line in out.splitlines())
    assert made == {"_standby_probe", "probe"}, out
    assert spun == {"probe"}, out
    assert "standing by to make probe: joined the graph, first kernel loaded" + \
        (", SCHED_FIFO 10" if fifo else "") in err, err
    assert err.index("standing by") < err.index("released: making probe")


@pytest.mark.ros
def test_a_standby_never_released_ends_without_a_node() -> None:
    """The socket closed before ``g`` (the graph ended first): it makes no node, exit 0;
    SIGINT while it stands by: the same."""
    import signal

    from hovercraft_autopilot.environment import STANDING_BY

    with reserve_domain(None) as domain:
        env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
        for how in ("close", "sigint"):
            proc, sock = _standby(env)
            try:
                sock.settimeout(120)
                assert sock.recv(1) == STANDING_BY
                if how == "close":
                    sock.close()
                else:
                    proc.send_signal(signal.SIGINT)
                out, err = proc.communicate(timeout=60)
            finally:
                sock.close()
                if proc.poll() is None:
                    proc.kill()
            assert proc.returncode == 0, (how, err)
            assert "made" not in out and "released" not in err, (how, out, err)


@pytest.mark.parametrize("value", ["x", "-1", "99999"])
def test_a_bad_standby_descriptor_is_refused_by_name(monkeypatch: pytest.MonkeyPatch,
                                                     value: str) -> None:
    from hovercraft_autopilot.environment import STANDBY_VARIABLE, env_standby_fd

    monkeypatch.setenv(STANDBY_VARIABLE, value)
    with pytest.raises(ParameterError, match=f"^{STANDBY_VARIABLE}: '{value}' is not an open "
                                             "file descriptor"):
        env_standby_fd()
    monkeypatch.setenv(STANDBY_VARIABLE, " ")
    assert env_standby_fd() is None
