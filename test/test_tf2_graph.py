"""``/tf`` and ``/tf_static`` on the ROS graph where tf2_msgs is importable.

tf2_msgs is not among the ROS 2 wheels on PyPI, so the test builds it from its message
definitions (``test/data/tf2_msgs``: ros2/geometry2's jazzy ``TFMessage.msg`` and
``TF2Error.msg``) with CMake, ament_cmake and the rosidl generators of the wheels, into a
temporary prefix, then runs the simulator node with that prefix on its paths and a tf2
subscriber in another process: the subscriber receives the tree, ``/tf_static`` latched
with the 8 facets of ``base_link`` in one message, and ``world -> base_link`` on ``/tf`` at
every tick, beside the TransformStamped topics.  Skipped, with the reason, where CMake, a
C compiler or the generators' CMake packages are missing.
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hovercraft_autopilot.facets import FACET_NAMES
from hovercraft_sim.commands.graph import reserve_domain, ros_environment

pytestmark = pytest.mark.ros
SOURCE = Path(__file__).parent / "data" / "tf2_msgs"
#: the CMake packages of the build that do not come with rclpy (setup.py's TF2_BUILD)
NEEDED = ("ament_cmake", "ament_cmake_ros", "rosidl_default_generators",
          "rosidl_core_generators", "python_cmake_module")


def _missing_tools() -> str | None:
    """Why the build cannot run here, or None."""
    tools = [t for t in ("cmake", "c++", "cc") if shutil.which(t) is None]
    if tools:
        return f"no {', '.join(tools)} on PATH"
    share = Path(sys.prefix) / "share"
    missing = [p for p in NEEDED if not (share / p / "cmake").is_dir()]
    if missing:
        return (f"the CMake packages {', '.join(missing)} are not installed in {sys.prefix} "
                "(pip install '.[test]': setup.py's TF2_BUILD)")
    return None


@pytest.fixture(scope="module")
def tf2_prefix(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """tf2_msgs built and installed into a temporary prefix; the environment that finds it."""
    reason = _missing_tools()
    if reason is not None:
        pytest.skip(reason)
    build = tmp_path_factory.mktemp("tf2_build")
    prefix = tmp_path_factory.mktemp("tf2_install")
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["AMENT_PREFIX_PATH"] = sys.prefix
    generator = ["-G", "Ninja"] if shutil.which("ninja") else []
    for cmd in (["cmake", str(SOURCE), *generator, f"-DCMAKE_PREFIX_PATH={sys.prefix}",
                 f"-DCMAKE_INSTALL_PREFIX={prefix}", f"-DPython3_EXECUTABLE={sys.executable}"],
                ["cmake", "--build", ".", "--target", "install"]):
        proc = subprocess.run(cmd, cwd=build, env=env, capture_output=True, text=True,
                              timeout=900)
        assert proc.returncode == 0, f"{' '.join(cmd)}:\n{proc.stdout[-3000:]}{proc.stderr}"
    site = next(prefix.glob("lib/python*/site-packages"))

    def first(path: Path, variable: str) -> str:
        return os.pathsep.join(p for p in (str(path), env.get(variable, "")) if p)

    return {"PYTHONPATH": first(site, "PYTHONPATH"),
            "LD_LIBRARY_PATH": first(prefix / "lib", "LD_LIBRARY_PATH"),
            "AMENT_PREFIX_PATH": os.pathsep.join([str(prefix), sys.prefix])}


#: a tf2 listener's two subscriptions, as tf2_ros sets them up; prints what it received
LISTENER = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    rclpy.init()
    node = rclpy.create_node("tf_listener")
    static, dynamic = [], []
    latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(TFMessage, "/tf_static", static.append, latched)
    node.create_subscription(TFMessage, "/tf", dynamic.append, 100)
    end = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < end and not (static and len(dynamic) >= 20):
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({
        "static": [[(t.header.frame_id, t.child_frame_id) for t in m.transforms]
                   for m in static],
        "dynamic": [[(t.header.frame_id, t.child_frame_id,
                      t.header.stamp.sec * 10**9 + t.header.stamp.nanosec)
                     for t in m.transforms] for m in dynamic]}))
""")


@pytest.mark.slow
def test_a_tf2_subscriber_receives_the_tree(tf2_prefix: dict[str, str], tmp_path: Path) -> None:
    with reserve_domain(None) as domain:
        env = {**ros_environment(domain, tmp_path), **tf2_prefix}
        simulator = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_sim.nodes.simulator_node"], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            listener = subprocess.run([sys.executable, "-c", LISTENER, "60"], env=env,
                                      capture_output=True, text=True, timeout=120)
        finally:
            simulator.terminate()
            _, err = simulator.communicate(timeout=30)
    assert listener.returncode == 0, listener.stderr
    got = json.loads(listener.stdout)
    # /tf_static: latched, one message with every facet of base_link (tf2's static rule)
    assert got["static"], "no /tf_static received"
    assert sorted(got["static"][-1]) == sorted(["base_link", f"facet_{n}"]
                                               for n in FACET_NAMES)
    # /tf: world -> base_link at every tick, stamps rising by the control period (10 ms)
    dynamic = got["dynamic"]
    assert len(dynamic) >= 20, err
    assert all([t[:2] for t in m] == [["world", "base_link"]] for m in dynamic)
    stamps = [m[0][2] for m in dynamic]
    assert all(b > a for a, b in itertools.pairwise(stamps))
    assert "Traceback" not in err, err
