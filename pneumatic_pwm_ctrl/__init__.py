"""Pneumatic cylinder simulation and sliding-mode PWM control."""
