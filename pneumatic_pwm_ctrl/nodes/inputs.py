"""
Sensor and reference inputs of a controller node, checked and aligned by sample.

:class:`ActuatorInputs` subscribes joint_states, pressure_p, pressure_n and
load_cell (plus the node's reference topic).  Every message passes its content
check (lengths, finite, :class:`~pneumatic_pwm_ctrl.core.safety.guard.SensorBounds`) and
its stamp check (:class:`~pneumatic_pwm_ctrl.core.safety.guard.StampGate`) or is
rejected; the latest accepted value of each input is kept with its stamp.

Lockstep: ``on_sample(k_ns)`` runs once every input carries the same new stamp t_k
(nothing of sample k+1 exists before the controllers answered sample k).  After a
(re)start the node first waits until its inputs were quiet for
``safety.restart_settle`` s and answers only the newest complete sample: the
TRANSIENT_LOCAL history of a running graph replays up to 1000 old samples, and the
chain is waiting on exactly the newest one.  An input handed over by a node of the
same process (nodes/sample_path) is the live chain, never a replay: the first one
ends the settling at once.

Realtime: the law runs on every joint_states whose other sensor inputs are at most
``safety.max_input_age`` older (and once a reference was received); otherwise the
sample is counted incomplete.  The node's watchdog
(:class:`~pneumatic_pwm_ctrl.core.safety.validation.Watchdog`) is fed only by complete
samples.  The reference's own age (``ref_stamp``) is the controller's reference
watchdog's (core.safety.guard.ReferenceWatchdog): a silent link is not a sensor fault.
"""

import time

from .common import finite, stamp_to_ns
from .sample_path import bus as sample_bus
from ..core.plant.measurement import Measurement
from ..core.safety.guard import SensorBounds, StampGate

JS, PP, PN, LC, REF = range(5)
NAMES = ('joint_states', 'pressure_p', 'pressure_n', 'load_cell', 'reference')


class ActuatorInputs:
    """Latest validated inputs of one actuator; calls ``on_sample(k_ns)`` when complete."""

    def __init__(self, node, qos, reference_type, reference_topic, parse_reference,
                 on_sample, lockstep, safety, stroke, dt):
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import FluidPressure, JointState
        self.node = node
        self.lockstep = lockstep
        self.on_sample = on_sample
        self.parse_reference = parse_reference
        self.bounds = SensorBounds(safety, stroke)
        dt_ns = int(round(dt * 1e9))
        names = NAMES[:4] + (reference_topic,)
        self.gates = [StampGate(n, dt_ns, lockstep, safety.max_input_age,
                                safety.max_input_lead) for n in names]
        self.max_age_ns = int(safety.max_input_age * 1e9)
        self.stamps = [-1] * 5
        self.done = -1
        self.y = self.v = self.tau = 0.0
        self.p_p = self.p_n = self.force = 0.0
        self.ref = None
        self.settle = safety.restart_settle if lockstep else 0.0
        self.settling = self.settle > 0.0
        self._last_input = None
        self._settle_timer = None
        if self.settling:
            self._settle_timer = node.steady_timer(min(0.05, self.settle / 3),
                                                   self._settle_check)
        node.counters.update(incomplete_samples=0)
        node.sample_subscription(JointState, 'joint_states', self._on_js, qos)
        node.sample_subscription(FluidPressure, 'pressure_p', self._on_pp, qos)
        node.sample_subscription(FluidPressure, 'pressure_n', self._on_pn, qos)
        node.sample_subscription(WrenchStamped, 'load_cell', self._on_lc, qos)
        node.sample_subscription(reference_type, reference_topic, self._on_ref, qos)

    @property
    def ref_stamp(self):
        """Return the stamp (ns) of the newest accepted reference (-1: none yet)."""
        return self.stamps[REF]

    def measurement(self, t):
        """Return the core Measurement of the held sensor values at time t."""
        return Measurement(t, self.y, self.p_p, self.p_n, self.force, self.tau, self.v)

    # --- stamps and alignment ------------------------------------------------------
    def _stamp_ok(self, which, msg):
        """Return the stamp (ns) if the message's stamp may be used, else None."""
        t_ns = stamp_to_ns(msg.header.stamp)
        gate = self.gates[which]
        if self.lockstep:
            reason = gate.check(t_ns, floor_ns=self.done if self.done >= 0 else None)
        else:
            reason = gate.check(t_ns, self.node.wall_ns())
        if reason:
            self.node.reject(reason)
            return None
        return t_ns

    def _check(self, which, t_ns):
        self.gates[which].accept(t_ns)
        self.stamps[which] = t_ns
        if self.lockstep:
            if self.settling and _handed_over():
                self._stop_settling()       # the process's own chain: nothing replayed
            if self.settling:
                self._last_input = time.monotonic()
            elif t_ns > self.done and self.stamps.count(t_ns) == 5:
                self.done = t_ns
                self.on_sample(t_ns)
        elif which == JS:
            s = self.stamps
            sensors = min(s[JS], s[PP], s[PN], s[LC])     # no slice per sample
            if self.ref is None or sensors < 0 or t_ns - sensors > self.max_age_ns:
                self.node.counters.inc('incomplete_samples')
                return
            self.on_sample(t_ns)        # the reference's age: the controller's watchdog

    def _stop_settling(self):
        self.settling = False
        if self._settle_timer is not None:
            self._settle_timer.cancel()
            self.node.destroy_timer(self._settle_timer)
            self._settle_timer = None

    def _settle_check(self):
        """Lockstep start: once the inputs were quiet, answer the newest complete sample."""
        if not self.settling:
            return
        if self._last_input is None or time.monotonic() - self._last_input < self.settle:
            return
        self._stop_settling()
        t_ns = self.stamps[JS]
        if t_ns >= 0 and self.stamps.count(t_ns) == 5:
            if t_ns > 0:
                self.node.get_logger().info(
                    f'joined a running lockstep graph at sample {t_ns * 1e-9:.3f} s')
            self.done = t_ns
            self.on_sample(t_ns)

    # --- callbacks -----------------------------------------------------------------
    def _take(self, which, msg, reason):
        """Return the message's stamp if its content (``reason``) and stamp pass, else None."""
        if reason:
            self.node.reject(reason)
            return None
        return self._stamp_ok(which, msg)

    def _on_js(self, msg):
        values, reason = self.bounds.joint_state_msg(msg)
        t_ns = self._take(JS, msg, reason)
        if t_ns is not None:
            self.y, self.v, self.tau = values
            self._check(JS, t_ns)

    def _on_pp(self, msg):
        p = msg.fluid_pressure
        t_ns = self._take(PP, msg, self.bounds.pressure('pressure_p', p))
        if t_ns is not None:
            self.p_p = p
            self._check(PP, t_ns)

    def _on_pn(self, msg):
        p = msg.fluid_pressure
        t_ns = self._take(PN, msg, self.bounds.pressure('pressure_n', p))
        if t_ns is not None:
            self.p_n = p
            self._check(PN, t_ns)

    def _on_lc(self, msg):
        f = msg.wrench.force.x
        t_ns = self._take(LC, msg, self.bounds.force('load_cell', f))
        if t_ns is not None:
            self.force = f
            self._check(LC, t_ns)

    def _on_ref(self, msg):
        ref, reason = self.parse_reference(msg, self.bounds)
        t_ns = self._take(REF, msg, reason)
        if t_ns is not None:
            self.ref = ref
            self._check(REF, t_ns)


def _handed_over():
    """Tell whether the message being taken came by hand-over in this process."""
    path = sample_bus.current()
    return path is not None and path.depth > 0


def parse_trajectory(msg, bounds):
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
    if abs(r[0]) > bounds.y_max:
        return None, f'reference position {r[0]} m is outside +-{bounds.y_max} m'
    return r, ''


def parse_force(msg, bounds):
    """Return (tau_d, '') from a force_reference WrenchStamped, or (None, reason)."""
    f = msg.wrench.force.x
    reason = bounds.force('force_reference', f)
    return (None, reason) if reason else (f, '')
