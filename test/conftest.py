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
#: they run one after the other on one worker, as in a serial run, while the other worker
#: flies the batch and fleet tests.  The graph tests that fly in lockstep only (no wall-clock
#: deadline, every wait a wait for what the test observes) are a second group, which may run
#: beside the first: their graphs take no more of the cores than a batch test's pool does.
#: A test of a ROS module marked ``lockstep`` is such a test and joins that second group.
ROS_MODULES = {"test_bad_input", "test_bag_tools", "test_diagnostic_names", "test_diagnostics",
               "test_driver", "test_faults", "test_graph", "test_launch", "test_live", "test_nodes",
               "test_param_files", "test_realtime_start", "test_recorder", "test_ros_run",
               "test_simulator_start", "test_tf", "test_tf2_graph"}
LOCKSTEP_GRAPH_MODULES = {"test_graph_clock", "test_graph_domain", "test_graph_signals"}

#: The groups that take longest, longest first (docs/benchmarks.md, "The test suite"): under
#: xdist they are handed out first, so that no long module starts last while the other
#: worker has nothing left to do; every other module follows in collection order.
LONGEST_FIRST = ("ros", "ros_lockstep", "test_fleet", "test_robust", "test_failsafe",
                 "test_blind", "test_reproduce", "test_world", "test_tolerance", "test_ros_free",
                 "test_bag_damage", "test_disturbances", "test_records", "test_calibration",
                 "test_colcon", "test_generalise", "test_world_package", "test_golden")


def pytest_configure(config) -> None:
    """The marker that moves a test of a ROS module into the lockstep group."""
    config.addinivalue_line(
        "markers", "lockstep: a graph test that flies in lockstep only (no wall-clock "
        "deadline, no load of its own beyond its graph or one compiling process): under "
        "xdist it may run beside the other ROS tests (group ros_lockstep)")


def xdist_group(module: str, lockstep: bool = False) -> str:
    """The xdist group of a test of ``module``: ``ros`` or ``ros_lockstep`` for the ROS
    modules (``ros_lockstep`` for a test marked ``lockstep``), else the module's name."""
    if module in ROS_MODULES:
        return "ros_lockstep" if lockstep else "ros"
    return "ros_lockstep" if module in LOCKSTEP_GRAPH_MODULES else module


def pytest_collection_modifyitems(config, items) -> None:
    """Under pytest-xdist with ``--dist loadgroup``: the ROS modules in their two groups, every
    other module a group of its own (its module- and session-scoped flights are flown once,
    on one worker), the longest groups first (``--no-loadscope-reorder`` keeps this order;
    xdist would otherwise sort the groups by their number of tests)."""
    if not hasattr(config, "workerinput"):          # not an xdist worker: serial run
        return
    rank = {g: k for k, g in enumerate(LONGEST_FIRST)}
    groups = {}
    for item in items:
        group = xdist_group(item.module.__name__.rsplit(".", 1)[-1],
                            item.get_closest_marker("lockstep") is not None)
        groups[item.nodeid] = group
        item.add_marker(pytest.mark.xdist_group(group))
    items.sort(key=lambda item: rank.get(groups[item.nodeid], len(rank)))
