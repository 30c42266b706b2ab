"""
teleop_coordinator: the force-position coupling of the pair across the master-slave link.

Subscribes master/joint_states and slave/load_cell, publishes slave/reference (the
master's measured position with filtered derivatives) and master/force_reference
(the force the environment exerts on the slave), through the link of
core.teleop.link.TeleopLink: the ``teleop`` group's one-way delay, jitter and loss on the
run's clock, and the optional time-domain passivity controller (teleop.passivity).

Lockstep: both outputs of sample k come from one link step with both inputs of
sample k (core.loop.assembly.CoordinatorBlock, as the offline runner), so the node waits
for master/joint_states and slave/load_cell of the same stamp.  Realtime: the two
sides' samples do not arrive together, and each output is made once per sample of
the stream it carries: each master sample is sent into the link and makes the
slave's reference from what the master-to-slave channel delivers at that sample
(with the latest slave force for the slave's passivity controller); each slave
sample is sent and makes the master's force reference (with the latest master
velocity).  Without delay, loss or TDPA that is the single-site coupling.  Runs
in the root namespace; its topics name the master and slave namespaces.
/diagnostics also reports the link's sent, dropped and delivered messages and the
energy its passivity controllers dissipated (mJ).
"""

from rclpy.node import Node

from .common import data_qos, NodeBase, SampleTime, set_stamp, unchecked
from .params import NodeParams
from .spin import run_node
from ..core.plant.measurement import Measurement
from ..core.safety.guard import SensorBounds, StampGate


class TeleopCoordinator(NodeBase, Node):
    """The teleop_coordinator node."""

    def __init__(self, **node_kwargs):
        super().__init__('teleop_coordinator', **node_kwargs)
        self.setup_common()
        from builtin_interfaces.msg import Time
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        self.p = NodeParams(self, 'teleop_coordinator')
        mode = self.p['clock_mode']
        dt = self.p.groups['sampling'].period
        self.lockstep = mode == 'lockstep'
        self.clock = SampleTime(dt, self.lockstep)
        self.block = self.p.block()
        self.link = self.block.link
        safety = self.p.groups['safety']
        self.bounds = SensorBounds(safety)
        self.gate_master = StampGate('master/joint_states', self.clock.dt_ns, self.lockstep,
                                     safety.max_input_age, safety.max_input_lead)
        self.gate_slave = StampGate('slave/load_cell', self.clock.dt_ns, self.lockstep,
                                    safety.max_input_age, safety.max_input_lead)
        qos = data_qos(mode)
        self.pub_ref = self.sample_publisher(JointTrajectory, 'slave/reference', qos)
        self.pub_force = self.sample_publisher(WrenchStamped, 'master/force_reference', qos)
        self.m_ref = JointTrajectory(joint_names=['piston'])
        self.m_ref.points = [JointTrajectoryPoint(positions=[0.0], velocities=[0.0],
                                                  accelerations=[0.0], effort=[0.0])]
        unchecked(self.m_ref)
        self.point = self.m_ref.points[0]
        self.m_force = unchecked(WrenchStamped())
        self._pending = {}            # lockstep: stamp -> {'master': y_m, 'slave': F_e}
        self._stamp = unchecked(Time())
        self.sample_subscription(JointState, 'master/joint_states', self._on_master, qos)
        self.sample_subscription(WrenchStamped, 'slave/load_cell', self._on_slave, qos)
        self.counters.update(references=0, force_references=0, link_sent=0, link_dropped=0,
                             link_delivered=0, pc_dissipated_mj=0)

    def _on_master(self, msg):
        _, reason = self.bounds.joint_state_msg(msg, 'master/joint_states')
        if reason:
            self.reject(reason)
            return
        t_ns = self.checked_stamp(self.gate_master, msg.header.stamp)
        if t_ns is None:
            return
        self.counters['samples'] += 1
        if self.lockstep:
            self._join(t_ns, 'master', msg.position[0])
            return
        t = self.clock.seconds(t_ns)
        self.link.send_master(t, msg.position[0])
        r = self.link.slave_reference(t)
        if r is not None:
            self._publish_reference(msg.header.stamp, r)

    def _on_slave(self, msg):
        f = msg.wrench.force.x
        reason = self.bounds.force('slave load_cell', f)
        if reason:
            self.reject(reason)
            return
        t_ns = self.checked_stamp(self.gate_slave, msg.header.stamp)
        if t_ns is None:
            return
        if self.lockstep:
            self._join(t_ns, 'slave', f)
            return
        t = self.clock.seconds(t_ns)
        self.link.send_slave(t, f)
        self._publish_force(msg.header.stamp, self.link.master_force_reference(t))

    def _join(self, t_ns, side, value):
        """Lockstep: run the link for a stamp once both sides' inputs of it are here."""
        entry = self._pending.setdefault(t_ns, {})
        entry[side] = value
        if len(entry) < 2:
            return
        for stale in [s for s in self._pending if s <= t_ns]:
            del self._pending[stale]
        t = self.clock.seconds(t_ns)
        master = Measurement(t, entry['master'], 0.0, 0.0, 0.0, 0.0, 0.0)
        slave = Measurement(t, 0.0, 0.0, 0.0, entry['slave'], 0.0, 0.0)
        reference, tau_d = self.block.step(t, master, slave)
        set_stamp(self._stamp, t_ns)
        self._publish_reference(self._stamp, reference)
        self._publish_force(self._stamp, tau_d)

    def _publish_reference(self, stamp, r):
        self.m_ref.header.stamp = stamp
        pt = self.point
        pt.positions[0], pt.velocities[0], pt.accelerations[0], pt.effort[0] = r
        self.pub_ref.publish(self.m_ref)
        self.counters['references'] += 1

    def _publish_force(self, stamp, tau_d):
        self.m_force.header.stamp = stamp
        self.m_force.wrench.force.x = tau_d
        self.pub_force.publish(self.m_force)
        self.counters['force_references'] += 1
        link = self.link
        c = self.counters
        c['link_sent'] = link.m2s.sent + link.s2m.sent
        c['link_dropped'] = link.m2s.dropped + link.s2m.dropped
        c['link_delivered'] = link.m2s.delivered + link.s2m.delivered
        dissipated = link.master_port.dissipated + link.slave_port.dissipated
        c['pc_dissipated_mj'] = int(round(1e3 * dissipated))


def main(argv=None):
    """Run the teleop_coordinator node."""
    return run_node(TeleopCoordinator, 'teleop_coordinator',
                    __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
