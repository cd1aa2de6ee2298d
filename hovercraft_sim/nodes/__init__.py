"""ROS 2 nodes of the simulator (rclpy adapters over hovercraft_sim)."""
