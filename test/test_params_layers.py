"""``--params`` given more than once: parameter files layered in order, a later file's value
over an earlier one's, section by section and parameter by parameter, the merged result
checked by the one validator, a bad value named by the file that brought it."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from hovercraft_autopilot.errors import ParameterError
from hovercraft_sim.commands.cli import main
from hovercraft_sim.data.config import load_params, read_params


def write(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


@pytest.fixture
def files(tmp_path: Path) -> dict[str, str]:
    """A: zeta, mass and an intersaccadic gain; B: only the mass; C: a bad gain."""
    return {
        "A": write(tmp_path / "a.yaml",
                   "simulator:\n  ros__parameters:\n    hovercraft:\n      zeta: 0.5\n"
                   "      mass: 0.9\n/**/intersaccadic:\n  ros__parameters:\n"
                   "    forward_scale: 0.31\n"),
        "B": write(tmp_path / "b.yaml",
                   "/**/simulator:\n  ros__parameters:\n    hovercraft:\n      mass: 0.95\n"),
        "Z": write(tmp_path / "z.yaml",
                   "simulator:\n  ros__parameters:\n    hovercraft.zeta: 0.6\n"),
        "bad": write(tmp_path / "bad.yaml",
                     "intersaccadic:\n  ros__parameters:\n    omega_set_fwd: -3.0\n"),
        "unknown": write(tmp_path / "unknown.yaml",
                         "intersaccadic:\n  ros__parameters:\n    no_such_gain: 1.0\n"),
        "node": write(tmp_path / "node.yaml",
                      "intersacadic:\n  ros__parameters:\n    k2: 1.0\n"),
    }


def test_a_later_file_overrides_an_earlier_one(files: dict[str, str]) -> None:
    sim_az, _ = load_params([files["A"], files["Z"]])
    sim_za, _ = load_params([files["Z"], files["A"]])
    assert sim_az.hovercraft.zeta == 0.6
    assert sim_za.hovercraft.zeta == 0.5


def test_nested_sections_merge_parameter_by_parameter(files: dict[str, str]) -> None:
    sim, ap = load_params([files["A"], files["B"]])
    assert sim.hovercraft.mass == 0.95          # B's
    assert sim.hovercraft.zeta == 0.5           # A's, kept beside B's mass
    assert ap.intersaccadic.forward_scale == 0.31
    default, _ = load_params(None)
    assert sim.hovercraft.inertia == default.hovercraft.inertia     # neither file's


def test_layering_equals_one_file_holding_the_merge(tmp_path: Path,
                                                    files: dict[str, str]) -> None:
    """The oracle: a single file written by hand with what the layers mean."""
    merged = write(tmp_path / "merged.yaml",
                   "simulator:\n  ros__parameters:\n    hovercraft.zeta: 0.6\n"
                   "    hovercraft.mass: 0.95\nintersaccadic:\n  ros__parameters:\n"
                   "    forward_scale: 0.31\n")
    assert load_params([files["A"], files["B"], files["Z"]]) == load_params(merged)


def test_a_later_wildcard_value_replaces_an_earlier_node_value(tmp_path: Path) -> None:
    a = write(tmp_path / "a.yaml", "intersaccadic:\n  ros__parameters:\n"
                                   "    use_sim_time: true\n")
    b = write(tmp_path / "b.yaml", "/**:\n  ros__parameters:\n    use_sim_time: false\n")
    assert read_params([a, b])[0]["intersaccadic"]["use_sim_time"] is False
    assert read_params([b, a])[0]["intersaccadic"]["use_sim_time"] is True


def test_set_lies_over_every_file(files: dict[str, str]) -> None:
    sim, _ = load_params([files["A"], files["Z"]], (("simulator.hovercraft.zeta", 0.7),))
    assert sim.hovercraft.zeta == 0.7


@pytest.mark.parametrize("bad,needle", [("bad", "omega_set_fwd"),
                                        ("unknown", "no_such_gain"),
                                        ("node", "intersacadic")],
                         ids=["bad-value", "unknown-parameter", "unknown-node"])
def test_the_error_names_the_file_that_brought_the_bad_value(files: dict[str, str], bad: str,
                                                             needle: str) -> None:
    for order in ([files["A"], files[bad]], [files[bad], files["A"]]):
        with pytest.raises(ParameterError, match=needle) as e:
            load_params(order)
        assert str(e.value).startswith(files[bad] + ":"), str(e.value)
        assert files["A"] not in str(e.value)


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_run_flies_the_layered_files_as_their_merge(tmp_path: Path, capsys,
                                                    files: dict[str, str]) -> None:
    merged = write(tmp_path / "merged.yaml",
                   "simulator:\n  ros__parameters:\n    hovercraft.zeta: 0.5\n"
                   "    hovercraft.mass: 0.95\nintersaccadic:\n  ros__parameters:\n"
                   "    forward_scale: 0.31\n")
    argv = ["run", "--world", "bend45", "--start", "4.6,0.35,75", "--duration", "3",
            "--no-record", "--json"]
    layered = run(capsys, *argv, "--params", files["A"], "--params", files["B"])[1]
    single = run(capsys, *argv, "--params", merged)[1]
    only_a = run(capsys, *argv, "--params", files["A"])[1]
    assert json.loads(layered) == json.loads(single) != json.loads(only_a)


@pytest.mark.parametrize("command", [
    ["run", "--start", "0.5,0.35,45", "--no-record"],
    ["graph", "--start", "0.5,0.35,45", "--no-record", "--isolate"],
    ["robustness", "--world", "s_turn", "--n", "4"],
    ["generalise", "--count", "1", "--families", "polyline"],
    ["tolerance", "--parameter", "simulator.hovercraft.zeta", "--magnitudes", "0.45",
     "--count", "1", "--family", "polyline"],
], ids=lambda c: c[0])
def test_every_command_takes_the_repeated_flag_and_names_the_bad_file(
        tmp_path: Path, capsys, files: dict[str, str], command: list[str]) -> None:
    code, _, err = run(capsys, *command, "--out", str(tmp_path / "out"),
                         "--params", files["A"], "--params", files["bad"])
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert files["bad"] in err and "omega_set_fwd" in err and files["A"] not in err


def test_graph_gives_the_nodes_the_merged_parameters(files: dict[str, str]) -> None:
    from hovercraft_sim.commands.graph.plan import add_arguments, node_parameters, plan_run

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--start", "0.5,0.35,45", "--no-record", "--isolate",
                              "--params", files["A"], "--params", files["B"],
                              "--params", files["Z"]])
    params = node_parameters(plan_run(args))
    assert params["simulator"]["hovercraft.zeta"] == 0.6
    assert params["simulator"]["hovercraft.mass"] == 0.95
    assert params["intersaccadic"]["forward_scale"] == 0.31


def test_generalise_compares_each_params_and_layers_each_craft(files: dict[str, str]) -> None:
    from hovercraft_sim.commands.generalise import compared_params, register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["generalise", "--params", files["A"], "--params", files["Z"],
                              "--craft", files["B"]])
    assert compared_params(args) == [("a+b", (files["A"], files["B"])),
                                     ("z+b", (files["Z"], files["B"]))]
    args = parser.parse_args(["generalise", "--params", files["A"], files["Z"]])
    assert compared_params(args) == [("a", files["A"]), ("z", files["Z"])]
