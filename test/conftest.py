"""Shared fixtures: small worlds built in code, independent of the shipped files."""

from __future__ import annotations

import math
import os

import pytest

from hovercraft_sim.world import StartPose, World, world_from_dict

# A graph started without --domain-id joins the exported ROS_DOMAIN_ID: a developer's own
# would put every test's graph in one domain.  Tests that want one export it themselves,
# a domain reserved for them (reserve_domain), so they stay apart from each other.
os.environ.pop("ROS_DOMAIN_ID", None)


def straight_corridor(width: float = 1.0, length: float = 40.0) -> World:
    """A closed straight corridor running north, x in [4, 4 + width], exit at the far end."""
    x0, x1 = 4.0, 4.0 + width
    return world_from_dict({
        "name": f"straight_{width:g}",
        "description": "straight corridor for tests",
        "bounds": [0.0, -1.0, 10.0, length + 1.0],
        "walls": [{"points": [[x0, length], [x0, 0.0], [x1, 0.0], [x1, length]]}],
        "exits": [[[x0, length - 0.5], [x1, length - 0.5]]],
        "corridor_axis_deg": 90.0,
        "start_sets": {"default": {"description": "Fig. 3-like start",
                                   "poses": [{"x": 4.6, "y": 0.35, "psi_deg": 75.0}]}},
    }, "straight.yaml")


@pytest.fixture(scope="session")
def corridor_1m() -> World:
    """A straight 1 m corridor, 40 m long."""
    return straight_corridor(1.0)


@pytest.fixture()
def fig3_start() -> StartPose:
    """Fig. 3b's start: (4.60 m, 0.35 m), psi0 = 75 deg, set-point 90 deg."""
    return StartPose(4.6, 0.35, math.radians(75.0), math.radians(90.0))


#: Test modules that start rclpy nodes or ROS graphs: under pytest-xdist (``make test``)
#: they run one after the other on one worker, as in a serial run, while the other workers
#: fly the batch and fleet tests.
ROS_MODULES = {"test_bad_input", "test_bag_tools", "test_diagnostics", "test_driver",
               "test_graph", "test_graph_signals", "test_launch", "test_live", "test_nodes",
               "test_param_files", "test_recorder", "test_ros_run", "test_tf"}


def pytest_collection_modifyitems(config, items) -> None:
    """Under pytest-xdist with ``--dist loadgroup``: every ROS module in one group, every
    other module a group of its own (its module- and session-scoped flights are flown once,
    on one worker)."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        item.add_marker(pytest.mark.xdist_group("ros" if module in ROS_MODULES else module))
