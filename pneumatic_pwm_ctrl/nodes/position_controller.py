"""
position_controller: the MBC3/5/7/9 or SC3/SC7 position law as a ROS node.

Inputs: joint_states, pressure_p, pressure_n, load_cell and reference (all stamped
t_k); output: duty_cycle (d_1..d_9) and controller_state [u, s, f, b6, b7, profile].
Lockstep: computes once all inputs of sample k are in; realtime: on every
joint_states with the latest other inputs.  Gains (mbc.*, sc.*, model.*) change
live without resetting the law's state.  MBC9 (9-mode stiffness holding) takes its
pressure-sum set point from ``stiffness.pressure_sum`` or the topic
``stiffness_setpoint`` (sensor_msgs/FluidPressure, Pa; other laws reject it).
Safety (soft limits, sensor watchdog, ``~/clear_fault``): nodes/controller_base.py.
"""

import math

from .common import run_node
from .controller_base import ControllerNode, DUTY_LABEL, multiarray, STATE_LABEL  # noqa: F401
from .inputs import parse_trajectory
from ..core.model import ActuatorModel
from ..core.position import make_position_controller


class PositionController(ControllerNode):
    """The position_controller node."""

    def __init__(self, **node_kwargs):
        from sensor_msgs.msg import FluidPressure
        from trajectory_msgs.msg import JointTrajectory
        self._pressure_sum = None      # set point from stiffness_setpoint (Pa), if any
        super().__init__('position_controller', JointTrajectory, 'reference',
                         parse_trajectory, **node_kwargs)
        self.create_subscription(FluidPressure, 'stiffness_setpoint', self._on_setpoint, 10)

    def make_law(self):
        """Return a fresh law of ``law`` from the current gains."""
        g = self.p.groups
        self.law_name = self.p['law']
        law = make_position_controller(self.law_name, 1.0 / g['pwm'].sample_period,
                                       g['mbc'], g['sc'], g['model'], g['estimator'],
                                       g['stiffness'])
        if self._pressure_sum is not None and getattr(law, 'stiffness', None) is not None:
            law.set_pressure_sum(self._pressure_sum)
        return law

    def _on_setpoint(self, msg):
        """Take a new P_P + P_N set point (Pa) for MBC9; reject bad values or laws."""
        value = msg.fluid_pressure
        if getattr(self.law, 'stiffness', None) is None:
            self.reject(f'stiffness_setpoint needs law MBC9, this node runs {self.law_name}')
            return
        if not math.isfinite(value):
            self.reject('stiffness_setpoint is not finite')
            return
        try:
            self.law.set_pressure_sum(float(value))
        except (TypeError, ValueError) as exc:
            self.reject(f'stiffness_setpoint {value!r}: {exc}')
            return
        self._pressure_sum = float(value)

    def on_params(self, group, new):
        """Swap in new gains; the law's integrator, filters and profile stay."""
        law = self.law
        if group in ('mbc', 'sc'):
            if group == 'mbc' and self.law_name.startswith('MBC'):
                law.params = new
                law.surface.w = new.omega
                law.selector.rule, law.selector.dwell = new.profile_rule, new.profile_dwell
            elif group == 'sc' and self.law_name.startswith('SC'):
                law.params = new
                law.surface.w = new.omega
                law.selector.dwell = new.dwell
        elif group == 'stiffness' and getattr(law, 'stiffness', None) is not None:
            self._pressure_sum = None
            law.set_pressure_sum(new.pressure_sum)
            law.stiffness.bandwidth = new.bandwidth
            law.stiffness.hysteresis = new.hysteresis
        elif group == 'model':
            model = ActuatorModel(new)
            law.surface.model = model
            law.surface.estimator.model = model


def main(argv=None):
    """Run the position_controller node."""
    return run_node(PositionController, 'position_controller',
                    __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
