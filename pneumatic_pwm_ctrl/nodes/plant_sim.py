"""
plant_sim: one simulated actuator (core.loop.assembly.PlantBlock) as a ROS node.

Publishes pressure_p, pressure_n, load_cell and then joint_states each sample;
takes valve_command (U1..U4) and external_force (N along +y).

Lockstep (clock_mode lockstep, every node use_sim_time): the protocol of
core/loop/lockstep.py (the clock owner, ``clock_owner: true``, publishes /clock and
advances it when every plant in ``lockstep_peers`` stepped); this node is its port.
Before sample 0 the owner (and a realtime plant) waits for the graph
(nodes/startup.py: ``wait_for_nodes``, ``wait_for_recorder``, ``startup_delay``).
Every plant stops after ``duration`` (the sample count of the offline runner).  A
plant that is not the clock owner ends with status 1 and one ERROR line when the
owner's /clock, once seen, has left the graph for OWNER_GONE_AFTER s (nodes/plant_clocks.py,
as the two clocks' other rules): a split pair's
slave side whose master side died ends instead of waiting for ever.

Realtime: a wall timer at the sample rate steps the plant with the latest valve
command and force (core/loop/realtime.py: late and skipped ticks, sensor-to-valve
latency).  Watchdog: no valid valve_command for ``safety.valve_timeout`` -> the
plant's valves close (0000), fault ``no_valve_command``, until the next valid
command.  external_force must carry a fresh stamp (core.safety.guard.StampGate) and a
plausible force (``safety.max_force``).  Reported on /diagnostics: late ticks,
skipped ticks, missed samples (no fresh valve_command since the previous tick), the
sensor-to-valve latency and the applied valves (``valves``).

Arming (core/safety/arming.py, nodes/arming_node.py), as on the rig: a lifecycle node that
starts inactive with its valves closed; every valve command passes
core.safety.arming.Arming.gate, so only an armed plant opens a valve.  ``auto_arm`` (default
true) arms it at its first plausible sample (t = 0 in lockstep, before the valve
command of sample 0 is applied, so a lockstep run is unchanged); ``~/emergency_stop``
or ``/emergency_stop`` latches 0000 until ``~/clear_emergency_stop``, then
``activate`` arms it again.
"""

import time

from rclpy.lifecycle import LifecycleNode

from .arming_node import ArmingNode
from .command_guard import CommandSourceGuard
from .common import (check_valves, data_qos, LockstepSlices, NodeBase, SampleTime, set_stamp,
                     stamp_to_ns, unchecked)
from .description import DescriptionPublisher
from .params import NodeParams
from .plant_clocks import LockstepDrive, RealtimeDrive
from .spin import run_node
from .startup import StartupGate
from ..core.plant.cylinder import warm_up
from ..core.safety.arming import Arming
from ..core.safety.guard import CLOSED_VALVES, SensorBounds, StampGate


class PlantSim(ArmingNode, LockstepSlices, NodeBase, LifecycleNode):
    """The plant_sim node (see the module docstring)."""

    #: Ends by itself after its duration (spin.spin_nodes: the run's end rule).
    finite_run = True

    def __init__(self, **node_kwargs):
        super().__init__('plant_sim', **node_kwargs)
        self.setup_common(hardware_id='simulated actuator')
        self.p = NodeParams(self, 'plant_sim')
        self.p.on_change = self._on_params
        self.lockstep = self.p.lockstep
        self.runs_sample_clock = not self.lockstep     # the loop thread's clock (realtime)
        g = self.p.groups
        self.dt = g['sampling'].period
        self.clock = SampleTime(self.dt, self.lockstep)
        scenario = self.p.scenario
        warm_up()
        arming = Arming(g['rig'], g['arming'], self.p['auto_arm'])
        self.block = self.p.block(arming=arming)
        self.plant = self.block.plant
        duration = self.p['duration']
        if duration <= 0 and scenario is not None:
            duration = scenario.duration
        self.n_total = int(round(duration / self.dt)) if duration > 0 else None
        self.bounds = SensorBounds(g['safety'], g['rig'].stroke)
        self.force_gate = StampGate('external_force', self.clock.dt_ns, self.lockstep,
                                    g['safety'].max_input_age, g['safety'].max_input_lead)
        self.applied = CLOSED_VALVES
        self.counters.update(late_ticks=0, skipped_ticks=0, missed_samples=0, valve_switches=0,
                             stalled_waits=0)
        self._make_endpoints()
        self._run_started = None
        self._tick_handle = None
        self._last_progress = time.monotonic()
        self.drive = (LockstepDrive if self.lockstep else RealtimeDrive)(self)
        needs = self.drive.startup_needs()
        if needs is not None:
            self.startup = StartupGate(self, self.p['wait_for_nodes'],
                                       self.p['wait_for_recorder'], self.p['startup_delay'],
                                       [self.pub_js], needs, self._start, [self.guard])
        self._last_meas = None
        self.setup_arming(arming, lambda: self._last_meas, self._close_valves)

    def _close_valves(self):
        """Apply 0000 from now on (the next step or tick integrates with it)."""
        self.applied = CLOSED_VALVES

    def _make_endpoints(self):
        from geometry_msgs.msg import WrenchStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import FluidPressure, JointState
        from std_msgs.msg import UInt8MultiArray
        qos = data_qos(self.p['clock_mode'])
        self.pub_js = self.sample_publisher(JointState, 'joint_states', qos)
        self.pub_pp = self.sample_publisher(FluidPressure, 'pressure_p', qos)
        self.pub_pn = self.sample_publisher(FluidPressure, 'pressure_n', qos)
        self.pub_lc = self.sample_publisher(WrenchStamped, 'load_cell', qos)
        self.guard = CommandSourceGuard(self, 'valve_command', self.p['command_source'])
        self.sub_valves = self.sample_subscription(
            UInt8MultiArray, 'valve_command', self._on_valves, qos,
            event_callbacks=self.guard.event_callbacks())
        self.guard.subscription = self.sub_valves
        self.sample_subscription(WrenchStamped, 'external_force', self._on_force, qos)
        var = self.block.groups['plant'].pressure_noise ** 2
        self.m_js = unchecked(JointState(name=['piston'], position=[0.0], velocity=[0.0],
                                         effort=[0.0]))
        self.m_pp = unchecked(FluidPressure(variance=var))
        self.m_pn = unchecked(FluidPressure(variance=var))
        self.m_lc = unchecked(WrenchStamped())
        self.m_clock = unchecked(Clock())
        self.description = DescriptionPublisher(self, self.block.groups['rig'])
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Empty
        self._run_end = self.create_publisher(
            Empty, '/run_end', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))

    def _on_params(self, changes):
        self.block.set_params(changes)
        if 'rig' in changes:
            self.description.publish(changes['rig'])
        if 'plant' in changes:
            self.m_pp.variance = self.m_pn.variance = changes['plant'].pressure_noise ** 2

    def finish(self, code=0):
        """Log the real-time factor of the run, say /run_end if it ended as planned, stop."""
        if self._run_started is not None and not self.stop_future.done():
            wall = time.monotonic() - self._run_started
            sim = self.k * self.dt
            self.rtf = sim / wall if wall > 0 else float('nan')
            self.get_logger().info(f'done: {self.k} samples, {sim:.3f} s simulated in '
                                   f'{wall:.3f} s wall (real-time factor {self.rtf:.2f})')
        run_end = getattr(self, '_run_end', None)
        if code == 0 and run_end is not None and not self.stop_future.done():
            from std_msgs.msg import Empty
            run_end.publish(Empty())
        super().finish(code)

    @property
    def k(self):
        """Return the plant's sample index (its time is k T_s)."""
        return self.drive.k

    # --- the lockstep port (core.loop.lockstep.LockstepPlant calls these) ------------------
    def step(self, k, valves, f_ext):
        """Command the valves of sample k (M1 unless armed) and integrate to t_{k+1}."""
        self.applied = self.block.apply(k * self.dt, (k + 1) * self.dt, valves, f_ext)
        self._last_progress = time.monotonic()
        if self.faults:
            self.clear_fault('lockstep_stalled')

    def publish_sensors(self, k, stamp_ns=None):
        """Measure at t_k and publish pressures, load cell, then joint_states."""
        m = self.block.sample(self.drive.sample_time(k))
        self._last_meas = m
        self.observe_sample(m)
        stamp_ns = self.clock.stamp_ns(k) if stamp_ns is None else stamp_ns
        # Counted before it goes out: in one process the valve command answering it
        # comes back (the latency meter) while joint_states is being handed over.
        self.counters['samples'] += 1
        for msg in (self.m_pp, self.m_pn, self.m_lc, self.m_js):
            set_stamp(msg.header.stamp, stamp_ns)
        self.m_pp.fluid_pressure = m.p_p
        self.m_pn.fluid_pressure = m.p_n
        self.m_lc.wrench.force.x = m.force
        js = self.m_js
        js.position[0] = m.y
        js.velocity[0] = m.velocity
        js.effort[0] = m.tau
        self.pub_pp.publish(self.m_pp)
        self.pub_pn.publish(self.m_pn)
        self.pub_lc.publish(self.m_lc)
        self.pub_js.publish(js)

    def publish_clock(self, k):
        """Owner: publish /clock t_k."""
        set_stamp(self.m_clock.clock, self.clock.stamp_ns(k))
        self.drive.publish_clock(self.m_clock)

    def publish_ready(self, k):
        """Follower: report that this plant stepped to sample k."""
        set_stamp(self.m_clock.clock, self.clock.stamp_ns(k))
        self.drive.publish_ready(self.m_clock)

    # --- inputs ----------------------------------------------------------------------
    def _on_valves(self, msg):
        reason = check_valves(msg.data)
        if reason:
            self.reject(reason)
            return
        valves = tuple(msg.data)
        if not self.guard.ok:            # a foreign publisher: act on no command
            valves = CLOSED_VALVES
            self.counters.inc('foreign_commands_ignored')
        self.drive.on_valves(valves)

    def _on_force(self, msg):
        f = msg.wrench.force.x
        reason = self.bounds.force('external_force', f)
        if reason:
            self.reject(reason)
            return
        t_ns = stamp_to_ns(msg.header.stamp)
        reason = self.drive.check_force(t_ns)
        if reason:
            self.reject(reason)
            return
        self.force_gate.accept(t_ns)
        self.drive.on_force(t_ns, f)

    def _start(self):
        """Start sample 0 (the graph is up)."""
        self.get_logger().info(f'{self.p["clock_mode"]}: graph up, starting at t = 0')
        self._last_progress = self._run_started = time.monotonic()
        self.drive.start()

    # --- diagnostics -----------------------------------------------------------------
    def diagnostic_values(self):
        """Counters plus the valve switches, simulated time, applied valves and latency."""
        self.counters['valve_switches'] = self.plant.valve_switches
        clock_values = self.drive.diagnostic_values()    # also updates its counters
        out = super().diagnostic_values()
        out['sim_time'] = f'{self.k * self.dt if self._run_started else 0.0:.3f}'
        out['valves'] = ''.join(str(v) for v in self.applied)
        out.update(self.arming_values())
        out.update(clock_values)
        out.update(self.loop_values())
        return out

    def close(self):
        """Report the final counters once more."""
        try:
            self.publish_diagnostics()
        except Exception:  # noqa: B902 - context may already be down
            pass


def main(argv=None):
    """Run the plant_sim node."""
    return run_node(PlantSim, 'plant_sim', __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
