"""``autostart``, the managed nodes' bring-up parameter, in their schemas: a parameter file
that sets it is checked like any other (msg_conventions.md, "Bring-up")."""

from __future__ import annotations

from pathlib import Path

import pytest
from lifecycle_msgs.srv import GetState
from ros_harness import ros_harness

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode
from hovercraft_autopilot.param_files import check_file
from hovercraft_sim.commands.graph import main as graph_main
from hovercraft_sim.sim.schemas import SCHEMAS

MANAGED = ("thrust_arbiter", "simulator")


def params_file(tmp_path: Path, value: str, nodes: tuple[str, ...] = MANAGED) -> Path:
    path = tmp_path / "bring_up.yaml"
    path.write_text("".join(f"/**/{n}:\n  ros__parameters:\n    autostart: {value}\n"
                            for n in nodes))
    return path


def state_of(h, node_name: str) -> str:
    """The node's lifecycle state through its standard service, as ``ros2 lifecycle get``."""
    client = h.probe.create_client(GetState, f"/{node_name}/get_state")
    try:
        assert h.spin_until(client.service_is_ready), f"no /{node_name}/get_state"
        future = client.call_async(GetState.Request())
        assert h.spin_until(future.done)
        return future.result().current_state.label
    finally:
        h.probe.destroy_client(client)


def test_autostart_is_declared_by_every_managed_node_and_no_other() -> None:
    for name, schema in SCHEMAS.items():
        names = {d.name for d in schema(None)}
        assert ("autostart" in names) == (name in MANAGED), name


def test_a_file_with_autostart_false_is_accepted(tmp_path: Path) -> None:
    checked = check_file(params_file(tmp_path, "false"), SCHEMAS)
    assert checked["thrust_arbiter"]["autostart"] is False
    assert checked["simulator"]["autostart"] is False


def test_autostart_false_from_the_file_leaves_the_arbiter_unconfigured(tmp_path: Path) -> None:
    path = params_file(tmp_path, "false", ("thrust_arbiter",))
    with ros_harness() as h:
        node = h.add(ThrustArbiterNode(context=h.context,
                                       cli_args=["--ros-args", "--params-file", str(path)]))
        assert node.autostart is False
        h.spin_for(0.3)
        assert state_of(h, "thrust_arbiter") == "unconfigured"
        assert node.is_active is False and node.ready_pub is None, "not even configured"
    # and the default, for the contrast: configured and active at once
    with ros_harness() as h:
        node = h.add(ThrustArbiterNode(context=h.context))
        assert state_of(h, "thrust_arbiter") == "active"


@pytest.mark.parametrize("value", ['"false"', "1", "[true]"], ids=["string", "int", "list"])
def test_a_bad_autostart_is_refused_in_one_line(tmp_path: Path, value: str) -> None:
    path = params_file(tmp_path, value)
    bad = r"thrust_arbiter\.autostart: expected true or false, got [^\n]+$"
    with pytest.raises(ParameterError, match=rf"^{path}: {bad}"):   # the file named
        check_file(path, SCHEMAS)
    with ros_harness() as h, pytest.raises(ParameterError, match=rf"^{bad}"):
        ThrustArbiterNode(context=h.context, cli_args=["--ros-args", "--params-file", str(path)])


def test_the_graph_refuses_autostart_false_naming_the_flag(tmp_path: Path, capsys) -> None:
    """hovercraft graph brings its managed nodes up itself: a file that leaves one
    unconfigured would have the flight wait for it, so the run refuses it before any node
    starts (exit 2, one line)."""
    path = params_file(tmp_path, "false", ("simulator",))
    code = graph_main(["--world", "bend45", "--start", "4.6,0.35,75", "--no-record",
                       "--params", str(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert err.startswith("hovercraft graph: error: --params: simulator.autostart: false ")
