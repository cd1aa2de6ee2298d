"""Insect-inspired saccadic autopilot of Serres & Ruffier (2015), as plain Python.

Nothing in this package imports rclpy except ``hovercraft_autopilot.nodes``: the cores
(intersaccadic dual optic-flow regulator, saccade generator, heading lock, thrust
arbitration) are used unchanged by the batch runner and by the ROS 2 nodes.  Units are SI
inside (rad, rad/s, s, N, N m); degrees appear only at the user's edge.
"""
