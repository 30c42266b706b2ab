"""
sensor_driver: the rig's LVDT, chamber pressures and load cell through a Linux IIO ADC.

Publishes what plant_sim publishes, with the same types, stamps and order each
sample: pressure_p, pressure_n (sensor_msgs/FluidPressure, Pa absolute, variance
= the sensor's noise std squared), load_cell (geometry_msgs/WrenchStamped,
force.x = external force along +y, N), then joint_states (sensor_msgs/JointState
'piston': position m in the centred frame, velocity m/s from a filtered
difference, effort = actuator force from the pressures with the model's areas);
frame_id '' as plant_sim.  So controllers, recorder and bag report work unchanged.

Sample clock (``sample_clock``): 'auto' samples on a steady (wall) timer at
``sampling.period`` stamped with the node clock in realtime, and at each /clock
t_k stamped t_k in lockstep; 'external' samples only when the process calls
:meth:`SensorDriver.sample_once` (``t_ns``): one sample clock for sensing and valve
output in a composed rig stack.

Faults (hardware/plausibility.py): a channel that cannot be read, a value outside
its sensor's span or a stuck channel (bit-identical codes for
``sensors.stuck_window`` samples where its noise makes that improbable) is an ERROR
on /diagnostics (``<sensor>_unreadable``, ``<sensor>_out_of_span``,
``<sensor>_stuck``; buffered: ``adc_no_scan``) and the sample is not published at
all, so the controllers see no sample rather than a wrong one (their watchdog holds
M1); the fault clears at the next plausible sample.  Without the IIO device the
node refuses to start with one line (exit status 2).

Lifecycle (rclpy.lifecycle.LifecycleNode): the node configures itself at start and is
inactive: it samples and checks but publishes nothing.  It activates (publishes)
only from a sample that passed its fault rules and core.safety.arming.arm_check (supply
pressure present in a chamber, position inside the stroke): by itself at the first
such sample with ``auto_arm`` (default), or on ``ros2 lifecycle set NODE
activate``, which fails while the latest sample is not plausible (the reason in
the log and on /diagnostics, ``arming_reason``).  ``deactivate`` stops publishing.
"""

import sys

from rclpy.lifecycle import LifecycleNode

from .common import data_qos, NodeBase, SampleTime, set_stamp, stamp_to_ns, unchecked
from .description import DescriptionPublisher
from .params import NodeParams
from .spin import run_node
from ..core.loop.assembly import model_rig
from ..core.safety.arming import Arming
from ..core.safety.guard import protocol_sample
from ..hardware.sensors import open_reader, SensorFrontEnd


class SensorDriver(NodeBase, LifecycleNode):
    """The sensor_driver node; ``reader`` replaces the IIO reader of ``sensors.*``."""

    def __init__(self, reader=None, **node_kwargs):
        super().__init__('sensor_driver', **node_kwargs)
        self.setup_common(hardware_id='iio sensors')
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import FluidPressure, JointState

        self.p = NodeParams(self, 'sensor_driver')
        self.p.on_change = self._on_params
        mode = self.p['clock_mode']
        self.lockstep = mode == 'lockstep'
        self.runs_sample_clock = not self.lockstep and self.p['sample_clock'] == 'auto'
        self.dt = self.p.groups['sampling'].period
        self.clock = SampleTime(self.dt, self.lockstep)
        sensors = self.p.groups['sensors']
        self.reader = reader if reader is not None else open_reader(sensors)
        try:
            self.front = SensorFrontEnd(sensors, model_rig(self.p.groups), 1.0 / self.dt,
                                        self.reader)
        except ValueError:
            self.reader.close()
            raise
        qos = data_qos(mode)
        self.pub_js = self.sample_publisher(JointState, 'joint_states', qos)
        self.pub_pp = self.sample_publisher(FluidPressure, 'pressure_p', qos)
        self.pub_pn = self.sample_publisher(FluidPressure, 'pressure_n', qos)
        self.pub_lc = self.sample_publisher(WrenchStamped, 'load_cell', qos)
        self.m_js = unchecked(JointState(name=['piston'], position=[0.0], velocity=[0.0],
                                         effort=[0.0]))
        self.m_pp = unchecked(FluidPressure(variance=sensors.pressure_p_noise ** 2))
        self.m_pn = unchecked(FluidPressure(variance=sensors.pressure_n_noise ** 2))
        self.m_lc = unchecked(WrenchStamped())
        self._msgs = (self.m_pp, self.m_pn, self.m_lc, self.m_js)
        self.description = DescriptionPublisher(self, self.p.groups['rig'])
        self.counters.update(withheld_samples=0, no_new_scan=0, late_ticks=0,
                             inactive_samples=0)
        self.last_good = None
        self.on_sample = None       # the composed rig stack: called with each good sample
        self.arming = Arming(self.p.groups['rig'], self.p.groups['arming'], self.p['auto_arm'])
        self._own_faults = set(self.front.fault_names())
        self._last_k = -1
        self._prev_tick = None
        self._timer = None
        if self.p['sample_clock'] == 'auto':
            if self.lockstep:
                from rosgraph_msgs.msg import Clock
                self.sample_subscription(Clock, '/clock', self._on_clock, qos)
            else:
                self._timer = self.sample_timer(self.dt, self._tick)
        self.trigger_configure()
        self.get_logger().info(
            f'{self.reader.path} ({"buffered" if self.reader.buffered else "sysfs"}), '
            f'stuck check: ' + '; '.join(f'{k} {v}' for k, v in
                                         self.front.stuck_checks().items()))

    # --- sampling ------------------------------------------------------------------
    def sample_once(self, t_ns):
        """
        Sample every sensor now and publish it stamped t_ns (int ns); True if published.

        The composed rig stack calls this from its one sample clock (lockstep: t_k =
        k * sampling.period, as plant_sim's stamps); ``on_sample(measurement)`` (set by
        rig_clock) gets each plausible sample before it goes out.  A faulty sample publishes
        nothing and raises its ERROR; the next plausible one clears it.  While the
        node is inactive nothing is published (``last_good`` still holds the sample);
        with ``auto_arm`` the first sample that passes core.safety.arming.arm_check
        activates it and is published.
        """
        front = self.front
        ok = front.sample(t_ns)
        if front.changed:
            self._sync_faults()
        if not ok:
            if self.reader.stale:
                self.counters['no_new_scan'] += 1
            else:
                self.counters['withheld_samples'] += 1
            self.last_good = None
            return False
        self.last_good = meas = front.measurement()
        if self.on_sample is not None:
            # Before it is published: in one process the chain answers during the
            # publish, and the valve side's arming must have seen this sample first.
            self.on_sample(meas)
        if not self.arming.armed:
            if self.arming.observe(meas):
                self.trigger_activate()
            if not self.arming.armed:
                self.counters['inactive_samples'] += 1
                return False
        for msg in self._msgs:
            set_stamp(msg.header.stamp, t_ns)
        self.m_pp.fluid_pressure = front.p_p
        self.m_pn.fluid_pressure = front.p_n
        self.m_lc.wrench.force.x = front.force
        js = self.m_js
        js.position[0] = front.y
        js.velocity[0] = front.velocity
        js.effort[0] = front.tau
        self.pub_pp.publish(self.m_pp)
        self.pub_pn.publish(self.m_pn)
        self.pub_lc.publish(self.m_lc)
        self.pub_js.publish(js)
        self.counters['samples'] += 1
        return True

    def _tick(self):
        """Realtime: sample at the node clock's now."""
        now = self.wall_ns()
        prev = self._prev_tick
        if prev is not None and now - prev > self.clock.dt_ns + self.clock.dt_ns // 2:
            self.counters['late_ticks'] += 1
        self._prev_tick = now
        self.sample_once(now)

    def _on_clock(self, msg):
        """Lockstep, sample_clock auto: sample once per new /clock t_k, stamped t_k."""
        t_ns = stamp_to_ns(msg.clock)
        k, reason = protocol_sample('/clock', t_ns, self.clock.dt_ns, 0, 1 << 62)
        if reason:
            self.reject(reason)
            return
        if k > self._last_k:
            self._last_k = k
            self.sample_once(t_ns)

    def _sync_faults(self):
        now = self.front.faults()
        for name in [n for n in self.faults if n in self._own_faults and n not in now]:
            self.clear_fault(name)
        for name, reason in now.items():
            self.set_fault(name, reason)

    # --- lifecycle ------------------------------------------------------------------
    def on_activate(self, state):
        """Publish from now on if the latest sample is plausible; else fail (inactive)."""
        from rclpy.lifecycle import TransitionCallbackReturn
        reason = self.arming.arm(self.last_good)
        if reason:
            self.get_logger().warning(f'activate refused: {reason}')
            self.publish_diagnostics()
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info('sensors plausible: active, publishing')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state):
        """Stop publishing (the sensors are still sampled and checked)."""
        from rclpy.lifecycle import TransitionCallbackReturn
        self.arming.disarm()
        return TransitionCallbackReturn.SUCCESS

    # --- parameters and diagnostics -------------------------------------------------
    def _on_params(self, changes):
        if 'sensors' in changes:
            new = changes['sensors']
            self.front.configure(new)
            self.m_pp.variance = new.pressure_p_noise ** 2
            self.m_pn.variance = new.pressure_n_noise ** 2
        if 'rig' in changes or 'model' in changes:
            self.front.model.set_params(model_rig(self.p.groups))
        if 'rig' in changes:
            self.description.publish(changes['rig'])
        self.arming.set_params(changes.get('rig'), changes.get('arming'))

    def diagnostic_values(self):
        """Counters plus the device, its mode, the last codes and the stuck checks."""
        out = super().diagnostic_values()
        r = self.reader
        out['device'] = r.path
        out['mode'] = 'buffered' if r.buffered else 'sysfs'
        out['raw'] = ','.join(str(c) for c in r.raw)
        for name, text in self.front.stuck_checks().items():
            out[f'stuck_check: {name}'] = text
        out['lifecycle'] = self._state_machine.current_state[1]
        if not self.arming.armed:
            out['arming_reason'] = self.arming.check(self.last_good)
        return out

    def close(self):
        """Report the final counters, stop the capture and close the device files."""
        try:
            self.publish_diagnostics()
        except Exception:  # noqa: B902 - context may already be down
            pass
        self.reader.close()


def main(argv=None):
    """Run the sensor_driver node."""
    return run_node(SensorDriver, 'sensor_driver', __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    sys.exit(main())
