"""ROS 2 nodes of the autopilot: thin rclpy adapters over the cores of hovercraft_autopilot."""
