"""Plain numpy core: plant simulator, control laws, PWM, metrics, experiments (no ROS)."""
