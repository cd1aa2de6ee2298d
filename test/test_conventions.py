"""One home for each convention: the topic table, the angle wrap, the saccade lock and its
priority (the import graph's rules are test_architecture.py's)."""

from __future__ import annotations

import ast
import math
import re
from pathlib import Path

import numpy as np
import pytest

from hovercraft_autopilot.arbiter import saccade_lock_priority
from hovercraft_autopilot.autopilot import Autopilot, AutopilotParams
from hovercraft_autopilot.conventions import GRAPH_TOPICS, NAMESPACE, full_name
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.filters import wrap_angle
from hovercraft_autopilot.intersaccadic import INHIBIT_MODES, IntersaccadicParams
from hovercraft_autopilot.timing import inhibition, saccade_lock

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hovercraft_autopilot", "hovercraft_sim")


def modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


# --- the topic table ----------------------------------------------------------------------

def documented_topics() -> dict[str, tuple[str, str]]:
    """{topic: (type, rate column)} of msg_conventions.md's topic table, the 8 facets of
    its eye row expanded."""
    text = (ROOT / "msg_conventions.md").read_text()
    table = text.split("## Topics", 1)[1].split("\n## ", 1)[0]
    out: dict[str, tuple[str, str]] = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 6 or not cells[0].startswith("`"):
            continue
        names = re.findall(r"`([^`]+)`", cells[0])
        if names[0].startswith("eye/"):
            names = [f"eye/{n}" for n in re.findall(r"`(\w+_\d+)`", cells[0])]
        for name in names:
            out[name] = (cells[1], cells[4])
    return out


def test_the_topic_table_is_msg_conventions_table() -> None:
    documented = documented_topics()
    documented.pop("/diagnostics")        # published by diagnostics, not recorded
    assert [t.name for t in GRAPH_TOPICS] == list(documented)
    for topic in GRAPH_TOPICS:
        msg_type, rate = documented[topic.name]
        assert topic.type == msg_type, topic.name
        assert topic.latched == ("latched" in rate), topic.name
        depth = re.search(r"keep last (\d+)", rate)
        assert topic.depth == (int(depth.group(1)) if depth else 1 if topic.latched else 10)


def test_full_names_put_relative_topics_in_the_namespace() -> None:
    assert NAMESPACE == "/hovercraft"
    assert full_name("eye/left_15") == "/hovercraft/eye/left_15"
    assert full_name("/clock") == "/clock"
    assert full_name("imu", "/craft_2") == "/craft_2/imu"


CREATE = {"create_publisher", "create_subscription", "create_sensor_subscription"}


def test_nodes_name_their_topics_from_the_table() -> None:
    """No publisher or subscription of the package is created on a topic written as a
    string: each takes its name from hovercraft_autopilot.conventions (or a table built
    from it), so a renamed topic is renamed everywhere."""
    found = set()
    for path in modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr in CREATE and len(node.args) >= 2 \
                    and isinstance(node.args[1], (ast.Constant, ast.JoinedStr)):
                found.add(str(path.relative_to(ROOT)))
    assert found == set()


# --- one angle wrap -----------------------------------------------------------------------

ANGLES = [0.0, math.pi, -math.pi, 3.0 * math.pi, -3.0 * math.pi, 1e-300, -1e-300,
          math.pi - 1e-15, -math.pi + 1e-15, 7.5, -7.5, 123.456, -1e6, 2.0 * math.pi]


def test_wrap_angle_of_an_array_is_the_wrap_of_each_element_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    angles = np.concatenate([ANGLES, rng.uniform(-50.0, 50.0, 1000)])
    wrapped = wrap_angle(angles)
    assert [float(w) for w in wrapped] == [wrap_angle(float(a)) for a in angles]
    assert np.all((wrapped >= -math.pi) & (wrapped < math.pi))


def test_wrap_angle_of_a_float_is_the_floor_modulo_bit_for_bit() -> None:
    """The float path (no ``fmod`` within (-2 pi, 2 pi) of angle + pi) gives the floats of
    ``(angle + pi) % (2 pi) - pi`` everywhere: around every multiple of pi up to 8 pi, at
    the edges of the fast path, at signed zeros and the non-finite floats."""
    rng = np.random.default_rng(1)
    edges = [k * math.pi for k in range(-8, 9)] + [2.0 * math.pi - math.pi,
                                                  -2.0 * math.pi - math.pi, -math.pi]
    near = [float(v) for e in edges for v in np.nextafter(e, [-np.inf, np.inf])]
    ulps = [float(e + d * 1e-15) for e in edges for d in range(-8, 9)]
    angles = (ANGLES + edges + near + ulps + [-0.0, math.inf, -math.inf, math.nan, 1e300]
              + rng.uniform(-30.0, 30.0, 200_000).tolist()
              + rng.uniform(-1e-3, 1e-3, 10_000).tolist())
    got = np.array([wrap_angle(a) for a in angles])
    want = np.array([(a + math.pi) % (2.0 * math.pi) - math.pi for a in angles])
    assert got.tobytes() == want.tobytes()


#: ``% 2 pi`` outside filters.wrap_angle that is not an angle wrap: the classification's set
#: of wall directions modulo 2 pi, in [0, 2 pi).
KNOWN_WRAPS = {"hovercraft_sim/sim/classify.py"}


def test_no_other_angle_wrap_in_the_package() -> None:
    """``% (2 pi)`` written anywhere but filters.wrap_angle is a second wrap."""
    pattern = re.compile(r"%\s*\(?\s*2(\.0)?\s*\*\s*(math|np)\.pi|%\s*math\.tau")
    found = [str(p.relative_to(ROOT)) for p in modules()
             for line in p.read_text().splitlines()
             if pattern.search(line) and not line.lstrip().startswith("#")]
    assert [f for f in found if f not in KNOWN_WRAPS] == ["hovercraft_autopilot/filters.py"]


# --- the saccade lock and its priority ------------------------------------------------------

def test_saccade_lock_priority_per_inhibition_mode() -> None:
    assert saccade_lock_priority("outputs") == 150        # masks intersaccadic (100)
    assert saccade_lock_priority("setpoints") == 50
    assert saccade_lock_priority("forward_setpoint") == 50
    with pytest.raises(ParameterError, match="'sometimes' is not one of"):
        saccade_lock_priority("sometimes")


@pytest.mark.parametrize("mode", INHIBIT_MODES)
def test_every_autopilot_takes_the_one_lock_priority(mode: str) -> None:
    from hovercraft_autopilot.nodes.thrust_arbiter_node import declarations

    params = AutopilotParams(intersaccadic=IntersaccadicParams(inhibit=mode))
    scalar = Autopilot(0.0, params).arbiter
    assert scalar.locks["saccade"].priority == saccade_lock_priority(mode)
    default = {d.name: d.default for d in declarations()}["locks.saccade.priority"]
    assert default == saccade_lock_priority()


def test_inhibition_is_the_saccade_lock_held_while_unknown() -> None:
    end = math.radians(2.0)
    assert inhibition(False, 0.0, 0.0, end)                  # set-point or heading unknown
    assert not inhibition(True, 0.0, 0.9 * end, end)
    assert inhibition(True, 0.0, 1.1 * end, end)
    assert not inhibition(True, math.pi - 0.1 * end, -math.pi + 0.1 * end, end)   # across +-pi
    setpoints = np.array([0.0, 0.0, math.pi - 0.1 * end, 1.0])
    headings = np.array([0.9 * end, 1.1 * end, -math.pi + 0.1 * end, 1.0 + 3.0 * end])
    assert saccade_lock(setpoints, headings, end).tolist() == [
        inhibition(True, float(s), float(h), end)
        for s, h in zip(setpoints, headings, strict=True)]
