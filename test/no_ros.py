"""A process without ROS, for tests: rclpy and every message package made unimportable.

:func:`environment` gives the environment of such a process: a ``sitecustomize`` on
PYTHONPATH puts an import blocker first on ``sys.meta_path``, so that rclpy, rcl*, rosidl*,
rmw*, *_msgs and *_interfaces raise ModuleNotFoundError, as where ROS is not installed;
``ros_free_probe`` (on the same path) reports what such a process, or a worker it starts,
has imported.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

BLOCKER = '''
import importlib.abc
import sys


def blocked(name):
    """Whether ``name`` belongs to ROS: rclpy, rcl*, rosidl*, rmw*, *_msgs, *_interfaces."""
    top = name.split(".")[0]
    return (top.startswith(("rcl", "rosidl", "rmw"))
            or top.endswith(("_msgs", "_interfaces")))


class RosBlocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if blocked(name):
            raise ModuleNotFoundError(f"No module named {name!r} (ROS blocked)", name=name)
        return None


sys.meta_path.insert(0, RosBlocker())
'''

PROBE = '''
import sys


def ros_modules():
    """The ROS modules this process has imported (none, if the blocker held)."""
    from sitecustomize import blocked

    return sorted(m for m in sys.modules if blocked(m))


def reduce(flown):
    """The batch engine's reducer, run in the worker: the flight's outcome, the worker's
    ROS modules and whether it could import rclpy."""
    try:
        import rclpy  # noqa: F401
        importable = True
    except ImportError:
        importable = False
    return {"outcome": flown.result.outcome, "ros": ros_modules(), "rclpy": importable}
'''


def environment(directory: Path) -> dict[str, str]:
    """This process's environment with the blocker and the probe (written to
    ``directory``) first on PYTHONPATH, then the source tree."""
    (directory / "sitecustomize.py").write_text(BLOCKER)
    (directory / "ros_free_probe.py").write_text(PROBE)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(directory), str(ROOT), env.get("PYTHONPATH", "")])
    return env
