"""
position_controller: the MBC3/5/7/9 or SC3/SC7 position law as a ROS node.

Inputs: joint_states, pressure_p, pressure_n, load_cell and reference (all stamped
t_k); output: duty_cycle (d_1..d_9) and controller_state [u, s, f, b6, b7, profile].
Lockstep: computes once all inputs of sample k are in; realtime: on every
joint_states with the latest other inputs.  Gains (mbc.*, sc.*, model.*) change
live without resetting the law's state.  MBC9 (9-mode stiffness holding) takes its
pressure-sum set point from ``stiffness.pressure_sum`` or the topic
``stiffness_setpoint`` (sensor_msgs/FluidPressure, Pa; other laws reject it).
"""

from rclpy.node import Node

from .common import data_qos, NodeBase, run_node, SampleTime
from .inputs import ActuatorInputs, parse_trajectory
from .params import NodeParams
from ..core.model import ActuatorModel
from ..core.position import make_position_controller

DUTY_LABEL = 'mode:M1,M2,M3,M4,M5,M6,M7,M8,M9'
STATE_LABEL = 'state:u,s,f,b6,b7,profile'


def multiarray(label, size, cls):
    """Return a 1-D multi-array message of ``cls`` with a labelled layout."""
    from std_msgs.msg import MultiArrayDimension
    msg = cls()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=size)]
    return msg


class PositionController(Node, NodeBase):
    """The position_controller node."""

    def __init__(self):
        super().__init__('position_controller')
        self.setup_common()
        from std_msgs.msg import Float64MultiArray
        from trajectory_msgs.msg import JointTrajectory
        self.p = NodeParams(self, 'position_controller')
        self.p.on_change = self._on_params
        self.p.on_value = self._on_value
        g = self.p.groups
        mode = self.p['clock_mode']
        self.law_name = self.p['law']
        self.dt = g['pwm'].sample_period
        self.clock = SampleTime(self.dt, mode == 'lockstep')
        self.law = make_position_controller(self.law_name, 1.0 / self.dt, g['mbc'], g['sc'],
                                            g['model'], g['estimator'], g['stiffness'])
        qos = data_qos(mode)
        self.pub_duty = self.create_publisher(Float64MultiArray, 'duty_cycle', qos)
        self.pub_state = self.create_publisher(Float64MultiArray, 'controller_state', qos)
        self.m_duty = multiarray(DUTY_LABEL, 9, Float64MultiArray)
        self.m_state = multiarray(STATE_LABEL, 6, Float64MultiArray)
        self.publish_state = self.p['publish_state']
        self.inputs = ActuatorInputs(self, qos, JointTrajectory, 'reference', parse_trajectory,
                                     self._on_sample, mode == 'lockstep')
        from sensor_msgs.msg import FluidPressure
        self.create_subscription(FluidPressure, 'stiffness_setpoint', self._on_setpoint, 10)

    def _on_setpoint(self, msg):
        """Take a new P_P + P_N set point (Pa) for MBC9; reject bad values or laws."""
        value = msg.fluid_pressure
        if self.law.__class__.__name__ != 'MBCController' or self.law.stiffness is None:
            self.reject(f'stiffness_setpoint needs law MBC9, this node runs {self.law_name}')
            return
        try:
            self.law.set_pressure_sum(float(value))
        except (TypeError, ValueError) as exc:
            self.reject(f'stiffness_setpoint {value!r}: {exc}')

    def _on_params(self, group, new):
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
            law.set_pressure_sum(new.pressure_sum)
            law.stiffness.bandwidth = new.bandwidth
            law.stiffness.hysteresis = new.hysteresis
        elif group == 'model':
            model = ActuatorModel(new)
            law.surface.model = model
            law.surface.estimator.model = model

    def _on_value(self, name, value):
        if name == 'publish_state':
            self.publish_state = value

    def _on_sample(self, t_ns):
        t = self.clock.seconds(t_ns)
        out = self.law.step(t, self.inputs.measurement(t), self.inputs.ref)
        self.m_duty.data = out.duty
        self.pub_duty.publish(self.m_duty)
        if self.publish_state:
            self.m_state.data = [out.u, out.s, out.f, out.b6, out.b7, float(out.profile)]
            self.pub_state.publish(self.m_state)
        self.counters['samples'] += 1


def main(argv=None):
    """Run the position_controller node."""
    return run_node(PositionController, 'position_controller',
                    __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
