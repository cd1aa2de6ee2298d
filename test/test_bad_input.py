"""Bad input at every edge: world files and maps, parameter files, CLI flags, incoming
messages.

Fixed cases first (a world with a gap in its walls, a start outside the corridor, the flags
of the issue), then property-based tests (hypothesis): whatever the input, a parser either
returns a valid value or raises its one-line error naming the file or flag, never anything
else; a message reader either returns a finite value in band or a reason, never raises.
``bench/fuzz.py`` runs the same properties with 10,000 cases each.
"""

from __future__ import annotations

import argparse
import json
import math
import string
from pathlib import Path
from typing import Any

import pytest
import yaml
from fuzzing import fuzz_settings
from hypothesis import example, given
from hypothesis import strategies as st

from hovercraft_autopilot.errors import HovercraftError
from hovercraft_sim.commands import cli
from hovercraft_sim.errors import WorldError
from hovercraft_sim.world import load_world, world_from_dict


def corridor(**changes: Any) -> dict[str, Any]:
    """A closed straight corridor 1 m wide running north, its exit gate at y = 9.5 m."""
    doc = {"name": "straight", "bounds": [0.0, -1.0, 10.0, 11.0],
           "walls": [{"points": [[4.0, 10.0], [4.0, 0.0], [5.0, 0.0], [5.0, 10.0]]}],
           "exits": [[[4.0, 9.5], [5.0, 9.5]]], "corridor_axis_deg": 90.0,
           "start_sets": {"a": {"poses": [{"x": 4.5, "y": 0.5, "psi_deg": 90.0}]}}}
    doc.update(changes)
    return doc


# --- worlds: gaps and starts ---------------------------------------------------------------

def test_a_closed_corridor_loads() -> None:
    assert world_from_dict(corridor(), "straight.yaml").name == "straight"


def test_a_gap_in_the_walls_is_refused_naming_the_start_and_the_gap() -> None:
    walls = [{"points": [[4.0, 10.0], [4.0, 5.0]]},           # the left wall has a hole
             {"points": [[4.0, 4.4], [4.0, 0.0], [5.0, 0.0], [5.0, 10.0]]}]
    with pytest.raises(WorldError, match=r"^straight\.yaml: start_sets\.a\.poses\[0\]: from "
                       r"\(x, y\) = \(4\.5, 0\.5\) m the craft can leave the world .* a gap "
                       r"in the walls near \(4, (5|4\.4)\) m"):
        world_from_dict(corridor(walls=walls), "straight.yaml")


def test_a_slit_narrower_than_the_hull_is_not_a_gap() -> None:
    walls = [{"points": [[4.0, 10.0], [4.0, 5.0]]},
             {"points": [[4.0, 4.95], [4.0, 0.0], [5.0, 0.0], [5.0, 10.0]]}]
    world_from_dict(corridor(walls=walls), "straight.yaml")


def test_a_start_outside_every_corridor_is_refused() -> None:
    starts = {"a": {"poses": [{"x": 4.5, "y": 0.5, "psi_deg": 90.0}]},
              "b": {"poses": [{"x": 4.5, "y": 0.5, "psi_deg": 90.0},
                              {"x": 2.0, "y": 5.0, "psi_deg": 90.0}]}}
    with pytest.raises(WorldError, match=r"start_sets\.b\.poses\[1\]: from \(x, y\) = \(2, 5\)"):
        world_from_dict(corridor(start_sets=starts), "straight.yaml")


def test_a_corridor_without_exit_gate_is_refused() -> None:
    with pytest.raises(WorldError, match="without crossing an exit"):
        world_from_dict(corridor(exits=[]), "straight.yaml")


def test_every_shipped_world_is_enclosed() -> None:
    from hovercraft_sim.world import shipped_worlds
    from hovercraft_sim.world.check import check_enclosed

    for name in shipped_worlds():
        check_enclosed(load_world(name))


def test_a_map_with_a_gap_is_refused(tmp_path: Path) -> None:
    from hovercraft_sim.world import rasterize, save_map

    walls = [{"points": [[4.0, 10.0], [4.0, 5.0]]},
             {"points": [[4.0, 4.4], [4.0, 0.0], [5.0, 0.0], [5.0, 10.0]]}]
    world = world_from_dict(corridor(walls=walls, start_sets={}), "gap.yaml")
    assert rasterize(world, 0.02)[0].any()
    save_map(world, tmp_path / "gap_map.yaml", resolution=0.02)
    doc = yaml.safe_load((tmp_path / "gap_map.yaml").read_text())
    doc["start_sets"] = corridor()["start_sets"]
    (tmp_path / "gap_map.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(WorldError, match=r"gap_map\.yaml: start_sets\.a\.poses\[0\]: .* a gap "
                       r"in the walls near"):
        load_world(tmp_path / "gap_map.yaml")


# --- CLI flags -----------------------------------------------------------------------------

@pytest.mark.parametrize(("argv", "needle"), [
    (["--seed", "-1"], "--seed: -1 is not in 0..2147483647"),
    (["--seed", str(2**31)], "--seed: 2147483648"),
    (["--start", "4.6,0.35,1e308"], "--start: psi_deg 1e+308 is not in [-360, 360] deg"),
    (["--start", "4.6,0.35,75,-400"], "--start: setpoint_deg -400"),
    (["--duration", "1e308"], "--duration: 1e+308 must be a number of seconds in (0, 3600]"),
    (["--plot", "--no-record"], "--plot: needs the recording"),
    (["--jobs", "0"], "--jobs: 0 must be at least 1"),
], ids=["seed-negative", "seed-huge", "heading-huge", "setpoint", "duration-huge",
        "plot-no-record", "jobs"])
def test_bad_run_flags_exit_2_with_one_line(capsys: pytest.CaptureFixture[str],
                                             argv: list[str], needle: str) -> None:
    base = ["run", "--world", "bend45", "--quiet"]
    if not any(a.startswith("--start") for a in argv):
        base += ["--start", "4.6,0.35,75"]
    if "--no-record" not in argv and "--plot" not in argv:
        base.append("--no-record")
    assert cli.main([*base, *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_a_heading_beyond_180_flies_as_its_wrapped_equivalent(
        capsys: pytest.CaptureFixture[str]) -> None:
    results = []
    for heading in ("75", "-285"):
        assert cli.main(["run", "--world", "bend45", "--start", f"4.6,0.35,{heading}",
                         "--duration", "1", "--no-record", "--json"]) == 1
        results.append(json.loads(capsys.readouterr().out)[0])
    assert results[0]["start"][2] == pytest.approx(results[1]["start"][2], abs=1e-12)
    assert results[0]["summary"] == results[1]["summary"]


def test_the_graph_refuses_bad_flags_before_starting_a_node(tmp_path: Path) -> None:
    from hovercraft_sim.commands.graph import add_arguments, plan_run

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    afile = tmp_path / "afile"
    afile.write_text("")
    for argv, needle in ((["--seed", "-1"], "--seed"),
                         (["--out", str(afile / "run")], "--out"),
                         (["--start", "4.6,0.35,1e308"], "psi_deg"),
                         (["--rt-priority", "120"], "--rt-priority")):
        args = parser.parse_args(["--world", "bend45", "--start", "4.6,0.35,75", *argv])
        with pytest.raises(HovercraftError, match=needle):
            plan_run(args)


# --- fuzz: parsers -------------------------------------------------------------------------

SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                    st.floats(allow_nan=True, allow_infinity=True),
                    st.text(string.printable, max_size=8))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(string.ascii_lowercase, max_size=6),
                                                 inner, max_size=4)), max_leaves=12)


def _mutate(doc: Any, path: list[Any], value: Any) -> Any:
    """``doc`` with the item at ``path`` (indices taken modulo the container) replaced."""
    if not path or not isinstance(doc, (dict, list)) or not doc:
        return value
    keys = list(doc) if isinstance(doc, dict) else list(range(len(doc)))
    key = keys[path[0] % len(keys)]
    out = dict(doc) if isinstance(doc, dict) else list(doc)
    out[key] = _mutate(doc[key], path[1:], value)
    return out


def assert_one_line(error: BaseException, name: str) -> None:
    text = str(error)
    assert "\n" not in text and name in text, text


@fuzz_settings(300)
@given(path=st.lists(st.integers(0, 50), max_size=5), value=VALUES)
def test_fuzzed_world_documents_load_or_fail_with_one_line(path: list[int], value: Any) -> None:
    doc = _mutate(corridor(), path, value)
    try:
        world = world_from_dict(doc, "fuzzed.yaml")
    except WorldError as e:
        assert_one_line(e, "fuzzed.yaml")
        return
    for s in world.start_sets.values():
        for p in s.poses:
            assert world.in_bounds(p.x, p.y) and math.isfinite(p.psi)


@fuzz_settings(100)
@given(text=st.text(max_size=200) | st.binary(max_size=200).map(
    lambda b: b.decode("latin-1")))
def test_fuzzed_world_files_load_or_fail_with_one_line(tmp_path_factory: pytest.TempPathFactory,
                                                      text: str) -> None:
    path = tmp_path_factory.mktemp("w") / "fuzzed.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    try:
        load_world(path)
    except WorldError as e:
        assert_one_line(e, "fuzzed.yaml")


@fuzz_settings(60)
@given(header=st.sampled_from([b"P5\n", b"P2\n", b"P6\n", b"", b"P5 "]),
       size=st.tuples(st.integers(-2, 40), st.integers(-2, 40)),
       maxval=st.integers(-1, 70000), body=st.binary(max_size=400),
       resolution=st.one_of(st.floats(allow_nan=True, allow_infinity=True), SCALARS),
       origin=VALUES, thresholds=st.tuples(SCALARS, SCALARS))
def test_fuzzed_maps_load_or_fail_with_one_line(tmp_path_factory: pytest.TempPathFactory,
                                               header: bytes, size: tuple[int, int],
                                               maxval: int, body: bytes, resolution: Any,
                                               origin: Any, thresholds: tuple) -> None:
    folder = tmp_path_factory.mktemp("m")
    (folder / "map.pgm").write_bytes(header + f"{size[0]} {size[1]}\n{maxval}\n".encode() + body)
    doc = {"image": "map.pgm", "resolution": resolution, "origin": origin,
           "occupied_thresh": thresholds[0], "free_thresh": thresholds[1], "negate": 0,
           "name": "fuzzmap", "exits": [[[0.0, 0.0], [0.1, 0.0]]]}
    (folder / "fuzzmap.yaml").write_text(yaml.safe_dump(doc))
    try:
        load_world(folder / "fuzzmap.yaml")
    except WorldError as e:
        assert_one_line(e, "fuzzmap.yaml")


PARAM_NAMES = st.sampled_from([
    "omega_set_fwd", "k1", "hovercraft.zeta", "control_rate", "inhibit", "saccade_end_error",
    "thrusters.surge_gain", "no_such", "hovercraft.thrusters.lift_fan_nominal", "seed", ""])
NODES = st.sampled_from(["intersaccadic", "heading_lock", "simulator", "saccade_generator",
                         "thrust_arbiter", "/**", "/**/heading_lock", "nobody", ""])


@fuzz_settings(300)
@given(doc=st.one_of(
    st.dictionaries(NODES, st.one_of(
        st.fixed_dictionaries({"ros__parameters": st.dictionaries(PARAM_NAMES, VALUES,
                                                                  max_size=3)}), VALUES),
        max_size=3),
    VALUES))
def test_fuzzed_parameter_files_load_or_fail_with_one_line(
        tmp_path_factory: pytest.TempPathFactory, doc: Any) -> None:
    from hovercraft_sim.data.config import load_params

    path = tmp_path_factory.mktemp("p") / "fuzzed_params.yaml"
    path.write_text(yaml.safe_dump(doc))
    try:
        load_params(path)
    except HovercraftError as e:
        assert_one_line(e, "fuzzed_params.yaml")


FLAG_TEXT = st.one_of(st.text(string.printable, max_size=12),
                      st.floats().map(repr), st.integers(-10**12, 10**12).map(str),
                      st.lists(st.floats().map(repr), min_size=2, max_size=5).map(",".join))


@fuzz_settings(300)
@example(flags={"--start": "", "--world": "\n"})     # a world name that breaks the line
@given(flags=st.dictionaries(st.sampled_from(
    ["--start", "--seed", "--duration", "--rtf", "--domain-id", "--index", "--wall-timeout",
     "--rt-priority", "--mode", "--start-set", "--world"]), FLAG_TEXT, max_size=4))
def test_fuzzed_graph_flags_plan_or_fail_with_one_line(flags: dict[str, str]) -> None:
    from hovercraft_sim.commands.graph import add_arguments, plan_run

    parser = argparse.ArgumentParser(exit_on_error=False)
    add_arguments(parser)
    argv = ["--world", "bend45", "--no-record"]
    if "--start" not in flags and "--start-set" not in flags:
        argv += ["--start", "4.6,0.35,75"]
    for flag, value in flags.items():
        argv += [f"{flag}={value}"]
    try:
        args = parser.parse_args(argv)
    except (argparse.ArgumentError, SystemExit):
        return                               # argparse's own usage error (exit 2)
    try:
        plan = plan_run(args)
    except HovercraftError as e:
        assert "\n" not in str(e)
        return
    s = plan.start
    assert all(math.isfinite(v) for v in (s.x, s.y, s.psi, s.psi_set, plan.duration))
    assert -math.pi <= s.psi <= math.pi and -math.pi <= s.psi_set <= math.pi
    assert 0 <= plan.seed <= cli.MAX_SEED and 0 < plan.duration <= cli.MAX_DURATION
    assert plan.world.in_bounds(s.x, s.y)


# --- fuzz: incoming messages ---------------------------------------------------------------

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)


@fuzz_settings(500)
@given(values=st.lists(ANY_FLOAT, min_size=8, max_size=8), frame=st.text(max_size=12),
       sec=st.integers(-2**31, 2**31 - 1))
def test_message_readers_return_a_value_in_band_or_a_reason(values: list[float], frame: str,
                                                           sec: int) -> None:
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from sensor_msgs.msg import Imu, Range
    from std_msgs.msg import Float64

    from hovercraft_autopilot import messages as m

    r = Range(range=values[0], max_range=values[1])
    imu = Imu()
    imu.angular_velocity.z = values[2]
    yaw = Vector3Stamped()
    yaw.vector.z = values[3]
    yaw.header.frame_id = frame
    yaw.header.stamp.sec = sec
    w = WrenchStamped()
    w.wrench.force.x, w.wrench.force.y, w.wrench.torque.z = values[4:7]
    for value, reason in (m.read_range(r), m.read_imu(imu), m.read_yaw(yaw),
                          m.read_float(Float64(data=values[7]), 0.0, 1.0)):
        assert (value is None) == bool(reason)
        assert value is None or math.isfinite(value)
    value, reason = m.read_yaw(yaw)
    assert value is None or -math.pi <= value < math.pi
    cmd, reason = m.read_wrench(w)
    assert (cmd is None) == bool(reason)
    assert cmd is None or all(math.isfinite(v) and abs(v) <= 1e3 for v in (cmd.fx, cmd.fy, cmd.tz))


# --- fuzz: messages into a node ------------------------------------------------------------

SEQUENCE = st.lists(st.tuples(
    st.sampled_from(["imu", "compass", "heading_setpoint"]),
    st.integers(-3, 40),                                   # tick: out of order, repeated, negative
    st.one_of(ANY_FLOAT, st.floats(-4.0, 4.0)),
    st.sampled_from(["base_link", "world", "", "map", "\u00e9"])), max_size=40)


@pytest.fixture(scope="module")
def heading_lock_node() -> Any:
    from ros_harness import ros_harness

    from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode

    with ros_harness() as h:
        yield h.add(HeadingLockNode(context=h.context))


@fuzz_settings(150)
@given(sequence=SEQUENCE)
def test_fuzzed_message_sequences_never_crash_the_heading_lock(heading_lock_node: Any,
                                                               sequence: list) -> None:
    """NaN, inf, huge values, any frame, stamps out of order: the node's callbacks never
    raise, and every command it publishes is finite, with non-decreasing stamps."""
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import Imu

    from hovercraft_autopilot.messages import time_ns, to_time

    node = heading_lock_node
    node.last_ns, node._inputs, node._last_msg = None, {}, None
    published: list = []
    publish = node.pub.publish
    node.pub.publish = published.append
    try:
        for topic, tick, value, frame in sequence:
            ns = 10**9 + tick * 10_000_000
            if topic == "imu":
                m = Imu()
                m.angular_velocity.z = value
                m.header.stamp, m.header.frame_id = to_time(max(ns, 0)), frame
                node._on_imu(m)
            else:
                m = Vector3Stamped()
                m.vector.z = value
                m.header.stamp, m.header.frame_id = to_time(max(ns, 0)), frame
                (node._on_compass if topic == "compass" else node._on_setpoint)(m)
    finally:
        node.pub.publish = publish
    stamps = [time_ns(m.header.stamp) for m in published]
    assert stamps == sorted(stamps)
    assert all(math.isfinite(m.wrench.torque.z) for m in published)


def test_a_wall_reaching_far_outside_the_bounds_is_checked_on_the_grid_only() -> None:
    """The enclosure check samples each wall within the grid only (a wall 10^9 m long once
    made it allocate tens of GB)."""
    walls = [{"points": [[4.0, 1e9], [4.0, 0.0], [5.0, 0.0], [5.0, 1e9]]}]
    world = world_from_dict(corridor(walls=walls), "long.yaml")
    assert world.name == "straight"
