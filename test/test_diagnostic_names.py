"""The /diagnostics status names msg_conventions.md lists are those the nodes publish in the
graph's namespace (``hovercraft/<node>: <concern>``), no more and no fewer."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from ros_harness import ros_harness

from hovercraft_autopilot.conventions import DIAGNOSTICS, NAMESPACE
from hovercraft_autopilot.nodes.diagnostics import QOS
from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode
from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode
from hovercraft_sim.nodes.simulator_node import SimulatorNode

pytestmark = pytest.mark.ros
CONVENTIONS = Path(__file__).resolve().parent.parent / "msg_conventions.md"


def documented_names() -> set[str]:
    row = next(line for line in CONVENTIONS.read_text().splitlines()
               if line.startswith("| `/diagnostics` |"))
    return set(re.findall(r"`(hovercraft/\w+: [a-z ]+)`", row))


def test_the_documented_diagnostic_names_are_the_published_ones() -> None:
    with ros_harness() as h:
        arrays = h.collect(DiagnosticArray, DIAGNOSTICS, QOS)
        nodes = [h.add(cls(context=h.context, namespace=NAMESPACE))
                 for cls in (SimulatorNode, ThrustArbiterNode, HeadingLockNode)]
        assert h.spin_until(lambda: h.probe.count_publishers(DIAGNOSTICS) >= 3)
        h.spin_for(0.2)
        for node in nodes:
            node.diagnostics.publish()
        assert h.spin_until(lambda: len(arrays) >= 3)
    published = {s.name for a in arrays for s in a.status}
    assert published == documented_names() == {
        "hovercraft/simulator: control deadlines", "hovercraft/simulator: optic flow range",
        "hovercraft/thrust_arbiter: watchdog", "hovercraft/heading_lock: inputs"}
