"""Rosbag2 (MCAP, metadata v9) writing and reading with rosbags, without rclpy."""
