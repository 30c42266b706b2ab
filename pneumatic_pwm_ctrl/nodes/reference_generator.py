"""
reference_generator: y_d and its derivatives for each sample (core.experiments.references).

Publishes ``reference`` (JointTrajectory, one point: positions [y_d], velocities
[y_d'], accelerations [y_d''], effort [y_d''']) stamped like every joint_states it
receives (stale, future or out-of-order stamps are rejected), so the controller
gets the reference of exactly sample k.  The kind is
steps (a step series when there are many levels), sine, sawtooth or file; with a
``scenario`` parameter the defaults are that scenario's reference.  Changing a
reference.* parameter (core.params.ReferenceParams, validated) rebuilds the reference.
"""

from rclpy.node import Node

from .common import data_qos, NodeBase, SampleTime, unchecked
from .params import NodeParams
from .spin import run_node
from ..core.safety.guard import SensorBounds, StampGate


class ReferenceGenerator(NodeBase, Node):
    """The reference_generator node."""

    def __init__(self, **node_kwargs):
        super().__init__('reference_generator', **node_kwargs)
        self.setup_common()
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        self.p = NodeParams(self, 'reference_generator')
        self.block = self.p.block()
        self.p.on_change = self.block.set_params
        note = getattr(self.block.reference, 'note', None)
        if note is not None:
            self.get_logger().info(f'reference file: {note()}')
        mode = self.p['clock_mode']
        self.clock = SampleTime(self.p.groups['sampling'].period, mode == 'lockstep')
        safety = self.p.groups['safety']
        self.bounds = SensorBounds(safety)
        self.gate = StampGate('joint_states', self.clock.dt_ns, mode == 'lockstep',
                              safety.max_input_age, safety.max_input_lead)
        qos = data_qos(mode)
        self.pub = self.sample_publisher(JointTrajectory, 'reference', qos)
        self.msg = JointTrajectory(joint_names=['piston'])
        self.msg.points = [JointTrajectoryPoint(positions=[0.0], velocities=[0.0],
                                                accelerations=[0.0], effort=[0.0])]
        unchecked(self.msg)
        self.point = self.msg.points[0]
        self.sample_subscription(JointState, 'joint_states', self._on_js, qos)

    def _on_js(self, msg):
        _, reason = self.bounds.joint_state_msg(msg)
        if reason:
            self.reject(reason)
            return
        t_ns = self.checked_stamp(self.gate, msg.header.stamp)
        if t_ns is None:
            return
        r = self.block.step(self.clock.seconds(t_ns))
        self.msg.header.stamp = msg.header.stamp
        pt = self.point
        pt.positions[0], pt.velocities[0], pt.accelerations[0], pt.effort[0] = r
        self.pub.publish(self.msg)
        self.counters['samples'] += 1


def main(argv=None):
    """Run the reference_generator node."""
    return run_node(ReferenceGenerator, 'reference_generator',
                    __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
