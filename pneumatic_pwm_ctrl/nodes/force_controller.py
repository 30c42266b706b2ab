"""
force_controller: the master's force switching law, 3 or 7 modes (core.force).

Inputs: joint_states, pressure_p, pressure_n, load_cell and force_reference (tau_d
in wrench.force.x), all stamped t_k; output: duty_cycle (one mode per sample) and
controller_state [u, s, f, b6, b7, profile] (here s = s_f, f = filtered e_f).
Thresholds and gains (force.*) change live; the filter and differentiators keep
their state.
"""

from rclpy.node import Node

from .common import data_qos, NodeBase, run_node, SampleTime
from .inputs import ActuatorInputs, parse_force
from .params import NodeParams
from .position_controller import DUTY_LABEL, multiarray, STATE_LABEL
from ..core.force import ForceController
from ..core.model import ActuatorModel


class ForceControllerNode(Node, NodeBase):
    """The force_controller node."""

    def __init__(self):
        super().__init__('force_controller')
        self.setup_common()
        from geometry_msgs.msg import WrenchStamped
        from std_msgs.msg import Float64MultiArray
        self.p = NodeParams(self, 'force_controller')
        self.p.on_change = self._on_params
        self.p.on_value = self._on_value
        g = self.p.groups
        modes = self.p['modes']
        if modes not in (3, 7):
            raise ValueError(f'modes must be 3 or 7, not {modes}')
        mode = self.p['clock_mode']
        self.dt = g['pwm'].sample_period
        self.clock = SampleTime(self.dt, mode == 'lockstep')
        self.law = ForceController(modes, g['force'], g['model'], 1.0 / self.dt)
        qos = data_qos(mode)
        self.pub_duty = self.create_publisher(Float64MultiArray, 'duty_cycle', qos)
        self.pub_state = self.create_publisher(Float64MultiArray, 'controller_state', qos)
        self.m_duty = multiarray(DUTY_LABEL, 9, Float64MultiArray)
        self.m_state = multiarray(STATE_LABEL, 6, Float64MultiArray)
        self.publish_state = self.p['publish_state']
        self.inputs = ActuatorInputs(self, qos, WrenchStamped, 'force_reference', parse_force,
                                     self._on_sample, mode == 'lockstep')

    def _on_params(self, group, new):
        if group == 'force':
            self.law.params = new
            self.law.selector.dwell = new.dwell
        elif group == 'model':
            self.law.model = ActuatorModel(new)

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
    """Run the force_controller node."""
    return run_node(ForceControllerNode, 'force_controller', __doc__.strip().splitlines()[0],
                    argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
