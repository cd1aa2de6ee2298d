"""A node that has said it is ready answers its first tick without loading a kernel.

Each autopilot node compiles or loads its kernels while it starts (msg_conventions.md,
"Bring-up"); a kernel first called in a callback is loaded there instead, 2-30 ms of
numba's cache and LLVM in the middle of the flight's first ticks (the realtime start's
missed deadlines: docs/benchmarks.md, "A clean realtime start").  Checked in a fresh
process, where nothing else has loaded them: each node alone (the four autopilot nodes and
the simulator) is made, then gets three ticks' messages through its own callbacks, and
every kernel of the package whose signatures grew meanwhile is named.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(os.environ.get("HOVERCRAFT_NO_JIT") == "1",
                                reason="kernels are plain Python: nothing to load")

SCRIPT = textwrap.dedent('''
    import json, sys
    sys.path.insert(0, {test_dir!r})
    from geometry_msgs.msg import WrenchStamped
    from numba.core.registry import CPUDispatcher
    from ros_harness import ros_harness
    from sensor_msgs.msg import Imu, Range
    from hovercraft_autopilot.facets import FACET_NAMES
    from hovercraft_autopilot.messages import to_time, yaw_msg

    S = 1_000_000_000
    def stamped(m, ns):
        m.header.stamp = to_time(ns)
        return m
    def facet(ns):
        m = stamped(Range(), ns)
        m.range, m.min_range, m.max_range, m.field_of_view = 3.0, 0.0, 1e6, 0.1
        return m
    def imu(ns):
        m = stamped(Imu(), ns)
        m.angular_velocity.z = 0.01
        m.orientation_covariance[0] = m.linear_acceleration_covariance[0] = -1.0
        return m
    def wrench(ns, tz):
        m = stamped(WrenchStamped(), ns)
        m.wrench.torque.z = tz
        return m
    def kernels():
        """Every kernel of the package's modules loaded so far: name -> signatures."""
        return {{f"{{m}}.{{k}}": len(v.signatures) for m, mod in list(sys.modules.items())
                if m.startswith(("hovercraft_autopilot", "hovercraft_sim"))
                for k, v in list(vars(mod).items()) if isinstance(v, CPUDispatcher)}}

    name = sys.argv[1]
    with ros_harness() as h:
        if name == "saccade_generator":
            from hovercraft_autopilot.nodes.saccade_generator_node import SaccadeGeneratorNode
            node = SaccadeGeneratorNode(context=h.context)
            tick = lambda ns: node._on_compass(yaw_msg(ns, 1.3))
        elif name == "intersaccadic":
            from hovercraft_autopilot.nodes.intersaccadic_node import IntersaccadicNode
            node = IntersaccadicNode(context=h.context)
            def tick(ns):
                for i, n in enumerate(FACET_NAMES):
                    node.eye._callback(i, n)(facet(ns))
                node._on_compass(yaw_msg(ns, 1.3))
                node._on_setpoint(yaw_msg(ns, 1.57))
        elif name == "heading_lock":
            from hovercraft_autopilot.nodes.heading_lock_node import HeadingLockNode
            node = HeadingLockNode(context=h.context)
            def tick(ns):
                node._on_imu(imu(ns))
                node._on_compass(yaw_msg(ns, 1.3))
                node._on_setpoint(yaw_msg(ns, 1.57))
        elif name == "simulator":
            from rclpy.parameter import Parameter
            from hovercraft_autopilot.thrusters import Command
            from hovercraft_sim.nodes.simulator_node import SimulatorNode
            node = SimulatorNode(context=h.context,
                                 parameter_overrides=[Parameter("paused", value=True)])
            def tick(ns):
                node._publish_tick()
                node._on_cmd(wrench(node.sim.stamp_ns(), 0.01))
                node._step(Command(0.1, 0.0, 0.01), None)
        else:
            from hovercraft_autopilot.nodes.thrust_arbiter_node import ThrustArbiterNode
            node = ThrustArbiterNode(context=h.context)
            def tick(ns):
                for spec in node.config.inputs:
                    node._input_callback(spec)(wrench(ns, 0.01))
                node._on_period()
        before = kernels()
        for k in range(3):
            tick(S + k * 10_000_000)
        after = kernels()
    print("LOADED " + json.dumps(sorted(k for k, n in after.items() if n > before.get(k, 0))))
''')


@pytest.mark.parametrize("node", ["saccade_generator", "intersaccadic", "heading_lock",
                                  "thrust_arbiter", "simulator"])
def test_a_ready_node_loads_no_kernel_at_its_first_ticks(node: str) -> None:
    """The node alone in a fresh process (a kernel another node loaded would hide it)."""
    script = SCRIPT.format(test_dir=str(Path(__file__).parent))
    proc = subprocess.run([sys.executable, "-c", script, node], capture_output=True,
                          text=True, timeout=300)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("LOADED ")), None)
    assert line is not None, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert json.loads(line[len("LOADED "):]) == [], f"kernels loaded in {node}'s first ticks"
