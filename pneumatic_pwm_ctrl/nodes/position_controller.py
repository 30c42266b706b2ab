"""
position_controller: the MBC3/5/7/9 or SC3/SC7 position law as a ROS node.

Inputs: joint_states, pressure_p, pressure_n, load_cell and reference (all stamped
t_k); output: duty_cycle (d_1..d_9) and controller_state [u, s, f, b6, b7, profile].
Lockstep: computes once all inputs of sample k are in; realtime: on every
joint_states with the latest other inputs.  Gains (mbc.*, sc.*, rig.*, model.*)
change live without resetting the law's state (core.loop.assembly.ControllerBlock).  MBC9
(9-mode stiffness holding) takes its pressure-sum set point from
``stiffness.pressure_sum`` or the topic ``stiffness_setpoint`` (sensor_msgs/FluidPressure,
Pa; other laws reject it).
Safety (soft limits, sensor and reference watchdogs, ``~/clear_fault``):
nodes/controller_base.py.
"""

import math

from .controller_base import ControllerNode, DUTY_LABEL, multiarray, STATE_LABEL  # noqa: F401
from .inputs import parse_trajectory
from .spin import run_node


class PositionController(ControllerNode):
    """The position_controller node."""

    def __init__(self, **node_kwargs):
        from sensor_msgs.msg import FluidPressure
        from trajectory_msgs.msg import JointTrajectory
        super().__init__('position_controller', JointTrajectory, 'reference',
                         parse_trajectory, **node_kwargs)
        self.create_subscription(FluidPressure, 'stiffness_setpoint', self._on_setpoint, 10)

    def hold_reference(self, meas):
        """Return the hold of a silent reference: the measured position, zero derivatives."""
        return (meas.y, 0.0, 0.0, 0.0)

    def _on_setpoint(self, msg):
        """Take a new P_P + P_N set point (Pa) for MBC9; reject bad values or laws."""
        value = msg.fluid_pressure
        if getattr(self.law, 'stiffness', None) is None:
            self.reject(f'stiffness_setpoint needs law MBC9, this node runs {self.law_name()}')
            return
        if not math.isfinite(value):
            self.reject('stiffness_setpoint is not finite')
            return
        try:
            self.block.set_pressure_sum(float(value))
        except (TypeError, ValueError) as exc:
            self.reject(f'stiffness_setpoint {value!r}: {exc}')


def main(argv=None):
    """Run the position_controller node."""
    return run_node(PositionController, 'position_controller',
                    __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
