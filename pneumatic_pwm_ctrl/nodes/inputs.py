"""
Sensor and reference inputs of a controller node, aligned by sample.

:class:`ActuatorInputs` subscribes joint_states, pressure_p, pressure_n and
load_cell (plus the node's reference topic), validates each message and keeps the
latest value with its stamp.  In lockstep ``ready()`` is true once every input
carries the same new stamp t_k (nothing of sample k+1 can exist before the
controllers answered sample k, so latest-value-per-input is enough); in realtime
the law runs on every joint_states with the latest other inputs, and inputs older
than the joint_states are counted as stale.
"""

from .common import finite, stamp_to_ns
from ..core.plant import Measurement

JS, PP, PN, LC, REF = range(5)


class ActuatorInputs:
    """Latest validated inputs of one actuator; calls ``on_sample(k_ns)`` when complete."""

    def __init__(self, node, qos, reference_type, reference_topic, parse_reference,
                 on_sample, lockstep):
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import FluidPressure, JointState
        self.node = node
        self.lockstep = lockstep
        self.on_sample = on_sample
        self.parse_reference = parse_reference
        self.stamps = [-1] * 5
        self.done = -1
        self.y = self.v = self.tau = 0.0
        self.p_p = self.p_n = self.force = 0.0
        self.ref = None
        node.create_subscription(JointState, 'joint_states', self._on_js, qos)
        node.create_subscription(FluidPressure, 'pressure_p', self._on_pp, qos)
        node.create_subscription(FluidPressure, 'pressure_n', self._on_pn, qos)
        node.create_subscription(WrenchStamped, 'load_cell', self._on_lc, qos)
        node.create_subscription(reference_type, reference_topic, self._on_ref, qos)

    def measurement(self, t):
        """Return the core Measurement of the held sensor values at time t."""
        return Measurement(t, self.y, self.p_p, self.p_n, self.force, self.tau, self.v)

    def _check(self, which, t_ns):
        self.stamps[which] = t_ns
        if self.lockstep:
            if t_ns > self.done and self.stamps.count(t_ns) == 5:
                self.done = t_ns
                self.on_sample(t_ns)
        elif which == JS:
            stale = sum(1 for s in self.stamps if s < t_ns)
            if stale:
                self.node.counters.inc('stale_inputs', stale)
            if self.ref is not None and self.stamps[PP] >= 0:
                self.on_sample(t_ns)

    def _on_js(self, msg):
        if len(msg.position) != 1 or len(msg.velocity) != 1 or len(msg.effort) != 1:
            self.node.reject('joint_states needs one position, velocity and effort')
            return
        y, v, tau = msg.position[0], msg.velocity[0], msg.effort[0]
        if not finite(y, v, tau):
            self.node.reject('joint_states has a non-finite value')
            return
        self.y, self.v, self.tau = y, v, tau
        self._check(JS, stamp_to_ns(msg.header.stamp))

    def _on_pp(self, msg):
        p = msg.fluid_pressure
        if not finite(p) or p <= 0.0:
            self.node.reject(f'pressure_p {p} is not a positive finite pressure')
            return
        self.p_p = p
        self._check(PP, stamp_to_ns(msg.header.stamp))

    def _on_pn(self, msg):
        p = msg.fluid_pressure
        if not finite(p) or p <= 0.0:
            self.node.reject(f'pressure_n {p} is not a positive finite pressure')
            return
        self.p_n = p
        self._check(PN, stamp_to_ns(msg.header.stamp))

    def _on_lc(self, msg):
        f = msg.wrench.force.x
        if not finite(f):
            self.node.reject('load_cell is not finite')
            return
        self.force = f
        self._check(LC, stamp_to_ns(msg.header.stamp))

    def _on_ref(self, msg):
        ref, reason = self.parse_reference(msg)
        if reason:
            self.node.reject(reason)
            return
        self.ref = ref
        self._check(REF, stamp_to_ns(msg.header.stamp))


def parse_trajectory(msg):
    """Return ((y_d, y_d', y_d'', y_d'''), '') from a reference JointTrajectory, or reason."""
    if len(msg.points) != 1:
        return None, f'reference needs one point, got {len(msg.points)}'
    p = msg.points[0]
    if (len(p.positions) != 1 or len(p.velocities) != 1 or len(p.accelerations) != 1
            or len(p.effort) != 1):
        return None, 'reference point needs one position, velocity, acceleration, effort'
    r = (p.positions[0], p.velocities[0], p.accelerations[0], p.effort[0])
    if not finite(*r):
        return None, 'reference has a non-finite value'
    return r, ''


def parse_force(msg):
    """Return (tau_d, '') from a force_reference WrenchStamped, or (None, reason)."""
    f = msg.wrench.force.x
    if not finite(f):
        return None, 'force_reference is not finite'
    return f, ''
