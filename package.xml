<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>saccadic_hovercraft</name>
  <version>0.1.0</version>
  <description>
    Simulated fully actuated hovercraft with the insect-inspired saccadic autopilot of
    Serres and Ruffier (2015): a dual optic-flow regulator, a heading lock and a saccade
    generator driven by 8 local optic-flow sensors, a rate gyro and a compass.
  </description>
  <maintainer email="maintainers@saccadic-hovercraft.org">saccadic_hovercraft maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- /tf and /tf_static where it is installed (not among the PyPI wheels) -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- mcap, zstandard, lz4 (bags) and foxglove-sdk (the live view) have no rosdep key:
       on a full ROS 2 install they come from pip (README, "On a full ROS 2 install");
       test/test_dependencies.py keeps this file, setup.py and the README in step. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
