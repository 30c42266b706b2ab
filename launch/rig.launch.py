"""
ros2 launch pneumatic_pwm_ctrl rig.launch.py: the rig stack.

pneumatic_graph loop --rig (docs/rig.md).

Launch arguments are the script's options, with its defaults (`ros2 launch
pneumatic_pwm_ctrl rig.launch.py --show-args`); the processes and parameters are
pneumatic_graph's own plan (pneumatic_pwm_ctrl/launcher/launch_files.py).
"""

from pneumatic_pwm_ctrl.launcher.launch_files import generate_launch_description as _generate


def generate_launch_description():
    """Return the launch description (launcher/launch_files.py)."""
    return _generate('rig.launch.py')
