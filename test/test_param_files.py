"""One validator for parameter files: ``hovercraft run``, ``hovercraft graph`` and the nodes
give the same verdict and the same message for the same file."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.parameter import Parameter
from ros_harness import ros_harness

from hovercraft_autopilot import schemas
from hovercraft_autopilot.conventions import NODE_NAMES
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_autopilot.nodes.common import _check_params_files
from hovercraft_autopilot.nodes.intersaccadic_node import IntersaccadicNode
from hovercraft_autopilot.param_files import read_sections
from hovercraft_autopilot.params import flatten, param
from hovercraft_sim.commands import cli
from hovercraft_sim.data.config import load_params, node_declarations
from hovercraft_sim.data.config import read_node_sections as check_file
from hovercraft_sim.sim.schemas import SCHEMAS

ROOT = Path(__file__).resolve().parents[1]


def params_file(tmp_path: Path, body: str, node: str = "/**/intersaccadic") -> Path:
    path = tmp_path / "p.yaml"
    path.write_text(f"{node}:\n  ros__parameters:\n{body}")
    return path


def node_error(path: Path) -> str:
    """The message of the intersaccadic node started with ``--params-file path``."""
    with ros_harness() as h, pytest.raises(ParameterError) as info:
        IntersaccadicNode(context=h.context, cli_args=["--ros-args", "--params-file", str(path)])
    return str(info.value)


def run_error(path: Path, capsys) -> str:
    code = cli.main(["run", "--start", "0.5,0.35,45", "--no-record", "--duration", "0.1",
                     "--params", str(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    return err


def test_yaml_scalars_are_typed_as_ros_reads_them(tmp_path: Path) -> None:
    path = params_file(tmp_path, "    k2: 1e300\n    k3: 1\n    inhibit: '1.0'\n")
    assert read_sections(path)["intersaccadic"] == {"k2": 1e300, "k3": 1, "inhibit": "1.0"}


def test_an_integer_where_a_double_is_declared_flies_everywhere(tmp_path: Path) -> None:
    path = params_file(tmp_path, "    k2: 1\n")
    assert check_file(path)["intersaccadic"]["k2"] == 1.0
    _, autopilot = load_params(path)
    assert autopilot.intersaccadic.k2 == 1.0
    with ros_harness() as h:
        node = h.add(IntersaccadicNode(context=h.context,
                                       cli_args=["--ros-args", "--params-file", str(path)]))
        value = node.get_parameter("k2").value
        assert value == 1.0 and isinstance(value, float)
        assert node.config.intersaccadic.k2 == 1.0
        result = node.set_parameters([Parameter("k2", value=2)])[0]     # ros2 param set k2 2
        assert result.successful, result.reason
        assert isinstance(node.get_parameter("k2").value, float)


@pytest.mark.parametrize("text", ["1.0e300", "1e300", "-inf", "abc", "true"])
def test_a_bad_value_has_one_message(text: str, tmp_path: Path, capsys) -> None:
    path = params_file(tmp_path, f"    k2: {text}\n")
    with pytest.raises(ParameterError) as info:
        check_file(path)
    from_file = str(info.value)
    assert from_file.startswith(f"{path}: intersaccadic.k2: ")
    from_node = node_error(path)
    assert from_file == f"{path}: {from_node}"
    assert run_error(path, capsys) == f"hovercraft run: error: {from_file}"
    # and at run time, over the parameter service
    value = read_sections(path)["intersaccadic"]["k2"]
    with ros_harness() as h:
        node = h.add(IntersaccadicNode(context=h.context))
        result = node.set_parameters([Parameter("k2", value=value)])[0]
        assert not result.successful and result.reason == from_node


def test_an_unknown_parameter_is_refused_everywhere(tmp_path: Path, capsys) -> None:
    path = params_file(tmp_path, "    k22: 0.1\n")
    with pytest.raises(ParameterError, match="unknown parameter 'k22'"):
        check_file(path)
    assert "'k22'" in run_error(path, capsys)
    assert "unknown parameter 'k22'" in node_error(path)


def test_a_misspelt_node_is_refused_everywhere(tmp_path: Path, capsys) -> None:
    path = params_file(tmp_path, "    k2: 0.1\n", node="/**/intersacadic")
    with pytest.raises(ParameterError, match="unknown node 'intersacadic'"):
        check_file(path)
    assert "unknown node 'intersacadic'" in run_error(path, capsys)
    with pytest.raises(ParameterError, match="unknown node 'intersacadic'"):
        _check_params_files(["intersaccadic", "--ros-args", "--params-file", str(path)])
    exe = Path(sys.executable).parent / "heading_lock"
    proc = subprocess.run([str(exe), "--ros-args", "--params-file", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1] == f"heading_lock: error: {path}: unknown node " \
        "'intersacadic' (the nodes are simulator, saccade_generator, intersaccadic, " \
        "heading_lock, thrust_arbiter, recorder, player, live_view, fault_relay)"


def test_the_parameters_come_from_the_dataclasses(monkeypatch, tmp_path: Path) -> None:
    table = node_declarations("intersaccadic")
    assert {n for n, _, _ in flatten(IntersaccadicParams)} <= set(table)
    # a field the model gains is a parameter of the node and of every file at once
    extended = dataclasses.make_dataclass(
        "IntersaccadicParams", [("k9", float, param(0.5, "a new gain", "", 0.0, 1.0))],
        bases=(IntersaccadicParams,), frozen=True)
    monkeypatch.setattr(schemas, "IntersaccadicParams", extended)
    assert check_file(params_file(tmp_path, "    k9: 1\n"))["intersaccadic"]["k9"] == 1.0
    with pytest.raises(ParameterError, match=r"intersaccadic\.k9: 2\.0 is above its maximum"):
        check_file(params_file(tmp_path, "    k9: 2\n"))


def test_the_arbiter_declares_the_parameters_of_its_inputs(tmp_path: Path) -> None:
    path = tmp_path / "a.yaml"
    path.write_text("thrust_arbiter:\n  ros__parameters:\n"
                    "    input_names: [heading_lock, joystick]\n"
                    "    topics.joystick.topic: joy/cmd\n    topics.joystick.priority: 250\n")
    misspelt = tmp_path / "b.yaml"
    misspelt.write_text(path.read_text().replace("topics.joystick.priority",
                                                 "topics.joystik.priority"))
    with pytest.raises(ParameterError, match=r"unknown parameter 'topics\.joystik\.priority'"):
        check_file(misspelt)
    checked = check_file(path)["thrust_arbiter"]
    assert checked["topics.joystick.priority"] == 250
    path.write_text(path.read_text().replace("250", "2.5"))
    with pytest.raises(ParameterError, match=r"thrust_arbiter\.topics\.joystick\.priority: "
                                             r"expected an integer, got 2\.5"):
        check_file(path)


def test_the_shipped_file_passes() -> None:
    checked = check_file(ROOT / "config" / "hovercraft.yaml")
    assert checked["heading_lock"]["sensor_tolerance"] == 0.005


def test_every_node_has_a_schema_and_declares_what_it_says() -> None:
    """The schemas are the nodes' declarations: one per node name, and a node started
    declares exactly its schema's parameters, with its defaults and descriptions."""
    assert tuple(SCHEMAS) == NODE_NAMES
    with ros_harness() as h:
        node = IntersaccadicNode(context=h.context)
        try:
            table = node_declarations("intersaccadic")
            assert set(node._parameters) == set(table)
            for name, d in table.items():
                if name in ("use_sim_time", "start_type_description_service"):
                    continue
                assert node.get_parameter(name).value == d.default, name
                described = node.describe_parameter(name).description
                assert described.startswith(d.spec.description), name
        finally:
            node.destroy_node()
