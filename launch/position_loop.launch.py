"""
ros2 launch pneumatic_pwm_ctrl position_loop.launch.py: the loop.

The position loop of pneumatic_graph loop (scripts/position_loop.sh).

Launch arguments are the script's options, with its defaults (`ros2 launch
pneumatic_pwm_ctrl position_loop.launch.py --show-args`); the processes and parameters are
pneumatic_graph's own plan (pneumatic_pwm_ctrl/launcher/launch_files.py).
"""

from pneumatic_pwm_ctrl.launcher.launch_files import generate_launch_description as _generate


def generate_launch_description():
    """Return the launch description (launcher/launch_files.py)."""
    return _generate('position_loop.launch.py')
