"""The ``hovercraft`` command at the user's edge: flags, files, exit codes."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from hovercraft_sim.commands.cli import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_run_prints_summary_and_writes_bag(tmp_path: Path, capsys) -> None:
    code, out, _ = run(capsys, "run", "--world", "bend45", "--start", "4.6,0.35,75",
                       "--duration", "3", "--out", str(tmp_path))
    assert code == 1                                # timed out after 3 s: not an exit
    assert "outcome: timed_out after 3.00 s" in out
    assert "mean speed:" in out and "saccades:" in out and "minimum wall distance" in out
    bags = list(tmp_path.iterdir())
    assert len(bags) == 1 and bags[0].name.endswith("_bend45")
    assert (bags[0] / "metadata.yaml").is_file()


def test_start_set_flies_the_whole_start_set_in_parallel(tmp_path: Path, capsys) -> None:
    code, out, _ = run(capsys, "run", "--world", "bend45", "--start-set", "fig3a",
                       "--duration", "60", "--no-record", "--jobs", "2", "--json", "--quiet")
    results = json.loads(out)
    assert len(results) == 7 and code == 0
    assert {r["outcome"] for r in results} == {"exited"}
    assert [r["start"][0] for r in results] == pytest.approx([4.2, 4.3, 4.4, 4.5, 4.6, 4.7, 4.8])


@pytest.mark.parametrize("argv,needle", [
    (["--start", "1,2"], "--start: expected x,y,psi_deg"),
    (["--start", "a,b,c"], "--start: 'a,b,c' is not a list of numbers"),
    (["--start", "nan,0.35,45"], "non-finite"),
    (["--start", "0.0,0.35,45"], "touches a wall of world s_turn"),
    (["--start", "9,9,0"], "outside world s_turn's bounds"),
    (["--start", "0.5,0.35,45", "--duration", "-1"], "--duration: -1.0"),
    (["--start-set", "nope"], "--start-set: world s_turn has no start set 'nope'"),
    (["--start", "0.5,0.35,45", "--set", "zeta=1"], "--set: 'zeta=1' is not NODE.NAME=VALUE"),
    (["--start", "0.5,0.35,45", "--set", "simulator.hovercraft.zeta=-1"],
     "--set: simulator.hovercraft.zeta: -1.0 is below its minimum"),
    (["--start", "0.5,0.35,45", "--set", "simulatr.k=1"], "--set: unknown node 'simulatr'"),
    (["--start", "0.5,0.35,45", "--bogus"], "hovercraft: error: unrecognized arguments: --bogus"),
    (["--start", "0.5,0.35,45", "--seed", "x"], "argument --seed: invalid int value: 'x'"),
], ids=["too-few", "not-numbers", "nan", "inside-wall", "outside", "duration", "start-set",
        "set-form", "set-range", "set-node", "unknown-flag", "not-an-int"])
def test_bad_flags_exit_2_with_one_line(capsys, argv: list[str], needle: str) -> None:
    try:
        code, _, err = run(capsys, "run", "--world", "s_turn", "--no-record", *argv)
    except SystemExit as e:                   # argparse's own errors
        code, err = e.code, capsys.readouterr().err
    assert code == 2
    assert needle in err
    assert len(err.strip().splitlines()) == 1


def test_bad_world_file_is_named(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nbounds: [0, 0, 1, 1]\nwalls:\n  - points: [[0, 0], [nan, 1]]\n"
                   "exits: []\n")
    code, _, err = run(capsys, "run", "--world", str(bad), "--start", "0.5,0.5,0", "--no-record")
    assert code == 2 and "bad.yaml" in err


def test_bad_parameter_file_is_named(tmp_path: Path, capsys) -> None:
    params = tmp_path / "p.yaml"
    params.write_text("intersaccadic:\n  ros__parameters:\n    omega_set_fwd: -3.0\n")
    code, _, err = run(capsys, "run", "--start", "0.5,0.35,45", "--no-record",
                       "--params", str(params))
    assert code == 2 and "omega_set_fwd" in err and "-3.0" in err
    params.write_text("intersaccadic:\n  ros__parameters:\n    no_such_gain: 1.0\n")
    code, _, err = run(capsys, "run", "--start", "0.5,0.35,45", "--no-record",
                       "--params", str(params))
    assert code == 2 and "no_such_gain" in err


def test_unwritable_output_is_reported_before_flying(tmp_path: Path, capsys) -> None:
    afile = tmp_path / "afile"
    afile.write_text("")
    code, out, err = run(capsys, "run", "--start", "0.5,0.35,45", "--out", str(afile / "bags"))
    assert code == 2 and "--out" in err and out == ""


def test_parameter_file_changes_the_flight(tmp_path: Path, capsys) -> None:
    params = tmp_path / "p.yaml"
    params.write_text("simulator:\n  ros__parameters:\n    hovercraft.zeta: 0.3\n")
    _, out_a, _ = run(capsys, "run", "--world", "bend45", "--start", "4.6,0.35,75",
                      "--duration", "4", "--no-record", "--json")
    _, out_b, _ = run(capsys, "run", "--world", "bend45", "--start", "4.6,0.35,75",
                      "--duration", "4", "--no-record", "--json", "--params", str(params))
    assert json.loads(out_a)[0]["mean_speed"] != json.loads(out_b)[0]["mean_speed"]


def test_console_script_is_installed_beside_the_interpreter() -> None:
    script = Path(sys.executable).parent / "hovercraft"
    assert script.exists(), f"{script} missing: install the package (pip install -e .)"


def test_scenario_is_a_deprecated_alias_of_start_set(capsys) -> None:
    code, out, err = run(capsys, "run", "--world", "bend45", "--scenario", "fig3a",
                         "--duration", "1", "--no-record", "--jobs", "1", "--json", "--quiet")
    assert code == 1 and len(json.loads(out)) == 7
    assert err.strip() == "hovercraft: warning: --scenario is deprecated, use --start-set"


def test_set_is_the_parameter_file_s_value(tmp_path: Path, capsys) -> None:
    """``--set simulator.hovercraft.zeta=0.5`` flies as a parameter file with that value."""
    params = tmp_path / "p.yaml"
    params.write_text("simulator:\n  ros__parameters:\n    hovercraft.zeta: 0.5\n")
    argv = ["run", "--world", "bend45", "--start", "4.6,0.35,75", "--duration", "4",
            "--no-record", "--json"]
    by_file = run(capsys, *argv, "--params", str(params))[1]
    by_flag = run(capsys, *argv, "--set", "simulator.hovercraft.zeta=0.5")[1]
    default = run(capsys, *argv)[1]
    assert json.loads(by_flag) == json.loads(by_file) != json.loads(default)


def test_every_command_registers_one_way(monkeypatch) -> None:
    """Each module of COMMAND_MODULES registers its commands; a missing one is an error,
    not a command silently left out."""
    from hovercraft_sim.commands import cli

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == {"run", "demo", "worlds", "graph", "bag", "reproduce",
                                "robustness", "calibrate", "generalise", "tolerance"}
    monkeypatch.setattr(cli, "COMMAND_MODULES", (*cli.COMMAND_MODULES, "hovercraft_sim.nope"))
    with pytest.raises(ModuleNotFoundError):
        cli.build_parser()


@pytest.mark.parametrize("argv,needle", [
    (["bag", "play", "x", "--rate", "0"], "hovercraft bag: error: --rate: 0.0 is not a positive"),
    (["bag", "play", "x", "--delay", "-1"], "--delay: -1.0 is not a number >= 0"),
    (["bag", "play", "x", "--rate", "fast"], "argument --rate: invalid float value: 'fast'"),
    (["bag", "replay-autopilot", "x", "--tolerance", "nan"], "--tolerance: nan is not"),
], ids=["rate", "delay", "rate-not-a-number", "tolerance"])
def test_the_bag_commands_check_flags_as_every_command(capsys, argv, needle) -> None:
    try:
        code, _, err = run(capsys, *argv)
    except SystemExit as e:
        code, err = e.code, capsys.readouterr().err
    assert code == 2
    assert needle in err
    assert len(err.strip().splitlines()) == 1
