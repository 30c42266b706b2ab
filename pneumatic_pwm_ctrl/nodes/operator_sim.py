"""
operator_sim: the simulated hand on the master (core.teleop.operator.HandImpedance).

On each master joint_states (t_k) it computes the hand force from the measured
position and the velocity field, F_h = k_h (x_i - y_m) + b_h (x_i' - y_m'), toward
the OperatorIntent of a run of ``duration`` seconds, and publishes it on
external_force stamped t_k: the master plant applies it during [t_k, t_{k+1}].
operator.stiffness / damping / amplitude / frequency change live.
"""

from rclpy.node import Node

from .common import data_qos, NodeBase, SampleTime, unchecked
from .params import NodeParams
from .spin import run_node
from ..core.plant.measurement import Measurement
from ..core.safety.guard import SensorBounds, StampGate


def _operator_overrides(scenario):
    return {'duration': float(scenario.duration)} if scenario is not None else {}


class OperatorSim(NodeBase, Node):
    """The operator_sim node."""

    def __init__(self, **node_kwargs):
        super().__init__('operator_sim', **node_kwargs)
        self.setup_common(hardware_id='simulated operator')
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import JointState
        self.p = NodeParams(self, 'operator_sim', overrides=_operator_overrides)
        mode = self.p['clock_mode']
        self.clock = SampleTime(self.p.groups['sampling'].period, mode == 'lockstep')
        self.block = self.p.block()
        self.p.on_change = self.block.set_params
        safety = self.p.groups['safety']
        self.bounds = SensorBounds(safety)
        self.gate = StampGate('joint_states', self.clock.dt_ns, mode == 'lockstep',
                              safety.max_input_age, safety.max_input_lead)
        qos = data_qos(mode)
        self.pub = self.sample_publisher(WrenchStamped, 'external_force', qos)
        self.msg = unchecked(WrenchStamped())
        self.sample_subscription(JointState, 'joint_states', self._on_js, qos)

    def _on_js(self, msg):
        values, reason = self.bounds.joint_state_msg(msg)
        if reason:
            self.reject(reason)
            return
        y, v, _ = values
        t_ns = self.checked_stamp(self.gate, msg.header.stamp)
        if t_ns is None:
            return
        t = self.clock.seconds(t_ns)
        self.msg.header.stamp = msg.header.stamp
        self.msg.wrench.force.x = self.block.step(t, Measurement(t, y, 0.0, 0.0, 0.0, 0.0, v))
        self.pub.publish(self.msg)
        self.counters['samples'] += 1


def main(argv=None):
    """Run the operator_sim node."""
    return run_node(OperatorSim, 'operator_sim', __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
