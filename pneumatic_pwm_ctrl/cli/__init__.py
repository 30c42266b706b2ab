"""Offline console scripts (no ROS graph needed)."""
