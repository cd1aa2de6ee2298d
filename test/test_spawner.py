"""The graph's node spawner (hovercraft_sim/commands/graph/spawner.py): a forked node runs
its module's main() as ``python -m`` would, with its arguments, output, exit code and process
group, and ends when the spawner does.  Its flights are the batch runner's: test_graph's
lockstep comparisons start their nodes through it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from hovercraft_sim.commands.graph.processes import _child_setup, start_node
from hovercraft_sim.commands.graph.spawner import (
    NODE_START_ENV,
    PRELOAD,
    Spawner,
    node_start,
)
from hovercraft_sim.errors import UsageError

DUMMY = textwrap.dedent("""
    import os, sys, time

    def main():
        what = sys.argv[1]
        print("argv", sys.argv[1:], "pgid", os.getpgid(0), flush=True)
        if what == "return":
            return int(sys.argv[2])
        if what == "exit":
            raise SystemExit(sys.argv[2])
        if what == "raise":
            raise ValueError("a node that fails")
        if what == "sleep":
            time.sleep(60)
        return 0

    if __name__ == "__main__":
        raise SystemExit(main())
""")


@pytest.fixture()
def spawner(tmp_path: Path):
    (tmp_path / "dummy_node.py").write_text(DUMMY)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(tmp_path), *filter(None, [os.environ.get("PYTHONPATH")])])}
    logs = tmp_path / "logs"
    logs.mkdir()
    s = Spawner(env, logs, _child_setup(0))
    yield s
    if s.process.poll() is None:
        os.killpg(s.group, signal.SIGKILL)
    s.close()


def spawn(s: Spawner, tmp_path: Path, *args: str, name: str = "n"):
    log = tmp_path / "logs" / f"{name}.log"
    log.write_bytes(b"")
    return s.spawn("dummy_node", list(args), log, s.group, 0), log


def test_a_forked_node_runs_main_with_its_arguments_in_the_spawners_group(
        spawner: Spawner, tmp_path: Path) -> None:
    proc, log = spawn(spawner, tmp_path, "return", "3")
    assert proc.wait(30) == 3
    assert log.read_text().splitlines() == [f"argv ['return', '3'] pgid {spawner.group}"]


@pytest.mark.parametrize(("args", "code", "said"), [
    (("return", "0"), 0, None),
    (("exit", "no world"), 1, "no world"),
    (("raise",), 1, "ValueError: a node that fails"),
])
def test_a_forked_nodes_exit_code_and_last_words_are_pythons(
        spawner: Spawner, tmp_path: Path, args: tuple[str, ...], code: int,
        said: str | None) -> None:
    proc, log = spawn(spawner, tmp_path, *args)
    assert proc.wait(30) == code
    if said is not None:
        assert said in log.read_text()


def test_a_signal_is_a_negative_exit_code_and_a_missing_module_an_error_of_its_own(
        spawner: Spawner, tmp_path: Path) -> None:
    proc, _ = spawn(spawner, tmp_path, "sleep")
    assert proc.poll() is None
    with pytest.raises(subprocess.TimeoutExpired):
        proc.wait(0.2)
    proc.kill()
    assert proc.wait(30) == -signal.SIGKILL
    log = tmp_path / "logs" / "missing.log"
    log.write_bytes(b"")
    gone = spawner.spawn("no_such_node_module", [], log, spawner.group, 0)
    assert gone.wait(30) == 1
    assert "ModuleNotFoundError" in log.read_text()


def test_nodes_end_when_the_spawner_dies(spawner: Spawner, tmp_path: Path) -> None:
    procs = [spawn(spawner, tmp_path, "sleep", name=f"n{k}")[0] for k in range(2)]
    spawner.process.kill()
    spawner.process.wait()
    end = time.monotonic() + 30
    while any(p.poll() is None for p in procs) and time.monotonic() < end:
        time.sleep(0.05)
    assert [p.poll() for p in procs] == [-signal.SIGTERM] * 2


def test_start_node_forks_only_in_the_spawners_environment(
        spawner: Spawner, tmp_path: Path) -> None:
    """A node whose environment is not the spawner's is started as ``python -m``."""
    params = tmp_path / "p.yaml"
    params.write_text("{}\n")
    forked = start_node("a", "dummy_node", params, spawner.env, tmp_path / "logs",
                        spawner=spawner)
    other = start_node("b", "dummy_node", params, {**spawner.env, "X": "1"},
                       tmp_path / "logs", spawner=spawner)
    for child in (forked, other):
        assert child.process.wait(60) == 0, child.tail()
    assert isinstance(other.process, subprocess.Popen)
    assert not isinstance(forked.process, subprocess.Popen)
    assert forked.group == spawner.group
    assert "--ros-args" in forked.log_path.read_text()


def test_the_spawner_loads_no_ros_library() -> None:
    """Loading rclpy's middleware starts tracing threads, which a fork would not carry over:
    the spawner's preload leaves rclpy to each node."""
    code = ("import sys; from hovercraft_sim.commands.graph.spawner import _preload; "
            "_preload(); print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'rosidl_runtime_py', 'std_msgs', 'geometry_msgs'))); "
            "print('fastrtps' in open('/proc/self/maps').read())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out.splitlines() == ["[]", "False"], out
    assert "numba" in PRELOAD


@pytest.mark.parametrize("value", ["spawn", "FORK", "1"])
def test_a_bad_node_start_is_refused_naming_it(monkeypatch, value: str) -> None:
    monkeypatch.setenv(NODE_START_ENV, value)
    with pytest.raises(UsageError, match=f"^{NODE_START_ENV}: '{value}' is not one of "
                       "'exec', 'fork'$"):
        node_start()
    monkeypatch.setenv(NODE_START_ENV, "fork")
    assert node_start() == "fork"
    monkeypatch.delenv(NODE_START_ENV)
    assert node_start() == "exec", "the default (DEFAULT_NODE_START)"


def test_a_spawner_that_fails_to_start_is_said_and_not_left_running(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A spawner whose process ends before its ``ready``: a GraphError naming its exit code,
    and the process is reaped (its code is known), not left running."""
    from hovercraft_sim.errors import GraphError

    monkeypatch.setattr(sys, "executable", "/bin/false")
    logs = tmp_path / "logs"
    logs.mkdir()
    with pytest.raises(GraphError, match=r"^the node spawner did not start within 120 s or "
                       r"exited \(code 1\)"):
        Spawner(dict(os.environ), logs, _child_setup(0))
