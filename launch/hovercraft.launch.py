"""Bring up the hovercraft graph with a full ROS 2 install: ``ros2 launch saccadic_hovercraft
hovercraft.launch.py`` (after ``colcon build`` and sourcing ``install/setup.bash``).

Starts the simulator and the four autopilot nodes, each as its own process, in the
namespace ``namespace`` (default ``hovercraft``, as ``hovercraft graph`` does), every one
with the shipped parameter file ``config/hovercraft.yaml`` (or ``params_file``: one file
or a comma-separated list, ``params_file:=config/robust.yaml,config/realistic_craft.yaml``,
loaded in order so that a later file's value replaces an earlier one's, as ``hovercraft
graph --params A --params B`` merges them; the merged files are checked first).  The
flight is ``world:=NAME`` (a shipped world or a world file; default ``s_turn``) from
``start:=x,y,psi_deg[,setpoint_deg]`` (metres and degrees as ``hovercraft graph --start``;
default: the S-turn's start), checked against the world as ``hovercraft graph`` checks it.
The simulator runs in realtime, waits until the graph is connected before tick 0, and is
the clock (it publishes ``/clock`` and does not follow it); the autopilot nodes use
simulated time.  Add ``live:=true`` to start the Foxglove live view (``live_view``, port
8765; needs foxglove-sdk).  The thrust arbiter and the simulator are managed (lifecycle)
nodes: with ``autostart:=true`` (the default) they configure and activate themselves;
with ``autostart:=false`` they wait, unconfigured, and nothing is commanded until a
lifecycle manager or ``ros2 lifecycle set /hovercraft/<node> configure`` then ``activate``
brings them up (msg_conventions.md, "Bring-up").  ``hovercraft graph`` is the same
bring-up without ``launch`` (which is not on PyPI), with lockstep runs and a summary.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "saccadic_hovercraft"
#: the autopilot's executables (setup.py's console scripts), each with its node's name
AUTOPILOT = ("saccade_generator", "intersaccadic", "heading_lock", "thrust_arbiter")
SIMULATOR = "simulator"
LIVE_VIEW = "live_view"
#: the managed (lifecycle) nodes, which take the ``autostart`` argument
MANAGED = ("thrust_arbiter", SIMULATOR)
#: the shipped parameter file, relative to the package's share directory
PARAMS_FILE = "config/hovercraft.yaml"


def params_list(text: str) -> list[str]:
    """The parameter files of ``params_file:=`` (comma-separated, in layering order)."""
    return [f.strip() for f in text.split(",") if f.strip()]


def _graph(context: object, namespace: object) -> list[Node]:
    """The five nodes, with the flight's world, start and parameter files resolved at launch
    time (the files merged and checked as ``hovercraft graph`` checks them)."""
    from hovercraft_sim.commands.graph.plan import fused_heading_readers, launch_parameters
    from hovercraft_sim.data.config import read_params

    flight = launch_parameters(LaunchConfiguration("world").perform(context),
                               LaunchConfiguration("start").perform(context))
    autostart = LaunchConfiguration("autostart").perform(context).lower()
    if autostart not in ("true", "false"):
        raise ValueError(f"autostart: {autostart!r} is not true or false")
    managed = {"autostart": autostart == "true"}
    files = params_list(LaunchConfiguration("params_file").perform(context))
    # the nodes that read the heading read the heading lock's fused one when it fuses
    readers = fused_heading_readers(read_params(files)[0])
    simulator = Node(package=PACKAGE, executable=SIMULATOR, name=SIMULATOR,
                     namespace=namespace, output="screen",
                     parameters=[*files, {"use_sim_time": False, "wait_for_graph": True,
                                          **managed, **flight["simulator"]}])
    autopilot = [Node(package=PACKAGE, executable=exe, name=exe, namespace=namespace,
                      output="screen",
                      parameters=[*files, {"use_sim_time": True, **flight.get(exe, {}),
                                           **(managed if exe in MANAGED else {}),
                                           **({"fused_heading": readers[exe]["fused_heading"]}
                                              if exe in readers else {})}])
                 for exe in AUTOPILOT]
    return [*autopilot, simulator]


def generate_launch_description() -> LaunchDescription:
    """The simulator, the four autopilot nodes and (optionally) the live view."""
    default_params = os.path.join(get_package_share_directory(PACKAGE), PARAMS_FILE)
    namespace = LaunchConfiguration("namespace")
    arguments = [
        DeclareLaunchArgument("world", default_value="s_turn",
                              description="a shipped world's name or a world file"),
        DeclareLaunchArgument("start", default_value="",
                              description="x,y,psi_deg[,setpoint_deg] (m, m, deg, deg); "
                              "empty: the S-turn's start"),
        DeclareLaunchArgument("namespace", default_value="hovercraft",
                              description="namespace of every node and topic"),
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="parameter file (ROS 2 --params-file format), or "
                              "several comma-separated, a later one's values over an "
                              "earlier one's"),
        DeclareLaunchArgument("live", default_value="false",
                              description="start the Foxglove live view (port 8765)"),
        DeclareLaunchArgument("autostart", default_value="true",
                              description="configure and activate the managed nodes "
                              "(thrust_arbiter, simulator) at start; false: leave them to a "
                              "lifecycle manager"),
    ]
    live = Node(package=PACKAGE, executable=LIVE_VIEW, name=LIVE_VIEW, namespace=namespace,
                output="screen", parameters=[{"use_sim_time": True}],
                condition=IfCondition(LaunchConfiguration("live")))
    return LaunchDescription([*arguments, live,
                              OpaqueFunction(function=_graph, args=[namespace])])
