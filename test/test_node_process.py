"""The executor a node's process spins on (hovercraft_autopilot/nodes/process.py): rclpy's
events executor by default, its single-threaded one with ``HOVERCRAFT_EXECUTOR=single``,
an unknown value refused with one line naming it, by a node and by ``hovercraft graph``."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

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
