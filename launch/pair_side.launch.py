"""
ros2 launch pneumatic_pwm_ctrl pair_side.launch.py: one side of a split pair.

pneumatic_graph pair --side master|slave --peer HOST (side:=, peer:=).

Launch arguments are the script's options, with its defaults (`ros2 launch
pneumatic_pwm_ctrl pair_side.launch.py --show-args`); the processes and parameters are
pneumatic_graph's own plan (pneumatic_pwm_ctrl/launcher/launch_files.py).
"""

from pneumatic_pwm_ctrl.launcher.launch_files import generate_launch_description as _generate


def generate_launch_description():
    """Return the launch description (launcher/launch_files.py)."""
    return _generate('pair_side.launch.py')
