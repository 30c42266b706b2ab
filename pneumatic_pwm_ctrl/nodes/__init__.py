"""ROS 2 nodes, one rclpy node per executable."""
