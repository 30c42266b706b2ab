"""
plant_sim: one simulated actuator (core.plant.PneumaticPlant) as a ROS node.

Publishes pressure_p, pressure_n, load_cell and then joint_states each sample;
takes valve_command (U1..U4) and external_force (N along +y).

Lockstep protocol (clock_mode lockstep, every node use_sim_time):

1. The clock owner (``clock_owner: true``, one per run) publishes /clock t_k,
   then its sensors stamped t_k; a follower publishes its sensors stamped t_k
   when /clock t_k arrives.
2. Controllers wait for all their inputs stamped t_k, publish duty_cycle; the
   scheduler publishes valve_command (one per sample, so the n-th valve_command
   is sample n: reliable, keep-all delivery keeps the order).
3. A plant steps ``command(t_k, valves); advance(t_{k+1}, f_ext)`` once it holds
   the valve_command of sample k (and external_force stamped t_k when
   ``wait_for_external_force``); a follower then publishes lockstep_ready t_{k+1}.
4. The owner publishes /clock t_{k+1} only when it has stepped and every peer in
   ``lockstep_peers`` reported lockstep_ready t_{k+1}.

Before sample 0 the owner waits until the nodes in ``wait_for_nodes`` are in the
graph, its own endpoints are matched and (``wait_for_recorder``) the bag recorder
reported that it matched every publisher, then ``startup_delay``.  Every plant
stops after ``duration`` (the sample count of the offline runner).

Realtime: a wall timer at the sample rate steps the plant with the latest valve
command and force, after the same startup wait.  Watchdog: no valid valve_command
for ``safety.valve_timeout`` -> the plant's valves close (0000), fault
``no_valve_command``, until the next valid command.  external_force must carry a
fresh stamp (core.safety.StampGate) and a plausible force (``safety.max_force``).
Reported on /diagnostics: late ticks (more than 1.5 samples after the previous
tick), skipped ticks (samples the plant advanced beyond one per tick to stay on the
wall clock), missed samples (no fresh valve_command since the previous tick), the
sensor-to-valve latency and the applied valves (``valves``).
"""

from collections import deque
import time

import numpy as np
from rclpy.node import Node

from .common import (check_valves, data_qos, NodeBase, run_node, SampleTime,
                     set_stamp, stamp_to_ns)
from .params import NodeParams
from ..core.plant import PneumaticPlant
from ..core.safety import CLOSED_VALVES, protocol_sample, SensorBounds, StampGate

LATENCY_BUFFER = 1 << 16
#: A valve_command matched to a sample older than this many samples means a loss.
RESYNC_SAMPLES = 10
#: Lockstep: no valve_command of the current sample for this long (s) -> lockstep_stalled.
STALL_AFTER = 5.0


class PlantSim(Node, NodeBase):
    """The plant_sim node (see the module docstring for the lockstep protocol)."""

    def __init__(self, **node_kwargs):
        super().__init__('plant_sim', **node_kwargs)
        self.setup_common(hardware_id='simulated actuator')
        from geometry_msgs.msg import WrenchStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import FluidPressure, JointState
        from std_msgs.msg import UInt8MultiArray

        self.p = NodeParams(self, 'plant_sim', {'plant': 'plant_group'})
        self.p.on_change = self._on_params
        mode = self.p['clock_mode']
        self.lockstep = mode == 'lockstep'
        self.owner = self.lockstep and self.p['clock_owner']
        pwm = self.p.groups['pwm']
        self.dt = pwm.sample_period
        self.clock = SampleTime(self.dt, self.lockstep)
        self.plant = PneumaticPlant(self.p.groups['plant'], self.p['seed'])
        duration = self.p['duration']
        if duration <= 0 and self.p.scenario is not None:
            duration = self.p.scenario.duration
        self.n_total = int(round(duration / self.dt)) if duration > 0 else None
        self.wait_ext = self.lockstep and self.p['wait_for_external_force']
        safety = self.p.groups['safety']
        self.valve_timeout = safety.valve_timeout
        self.bounds = SensorBounds(safety, self.plant.params.stroke)
        self.force_gate = StampGate('external_force', self.clock.dt_ns, self.lockstep,
                                    safety.max_input_age, safety.max_input_lead)
        self._last_cmd = None      # monotonic ns of the last valid valve_command (realtime)
        self.disturbance = None
        if self.p.scenario is not None:
            from ..core.scenarios import make_disturbance
            self.disturbance = make_disturbance(self.p.scenario.disturbance)

        qos = data_qos(mode)
        self.pub_js = self.create_publisher(JointState, 'joint_states', qos)
        self.pub_pp = self.create_publisher(FluidPressure, 'pressure_p', qos)
        self.pub_pn = self.create_publisher(FluidPressure, 'pressure_n', qos)
        self.pub_lc = self.create_publisher(WrenchStamped, 'load_cell', qos)
        self.create_subscription(UInt8MultiArray, 'valve_command', self._on_valves, qos)
        self.create_subscription(WrenchStamped, 'external_force', self._on_force, qos)

        var = self.plant.params.pressure_noise ** 2
        self.m_js = JointState(name=['piston'], position=[0.0], velocity=[0.0], effort=[0.0])
        self.m_pp = FluidPressure(variance=var)
        self.m_pn = FluidPressure(variance=var)
        self.m_lc = WrenchStamped()
        self.m_clock = Clock()

        self.k = 0                 # plant time is k * dt
        self.published = -1        # last sample whose sensors went out
        self.valves = deque()
        self.forces = {}           # lockstep: sample index -> f
        self.f_ext = 0.0
        self.latest_valves = CLOSED_VALVES
        self.applied = CLOSED_VALVES
        self.counters.update(late_ticks=0, skipped_ticks=0, missed_samples=0, valve_switches=0,
                             stalled_waits=0)
        self.wait_nodes = [n.strip() for n in self.p['wait_for_nodes'].split(',')
                           if n.strip()]
        self.peers = []
        self._graph_up_at = None
        self._start_timer = None
        self.wait_recorder = self.p['wait_for_recorder'].strip().rstrip('/')
        self._recorder_ready = not self.wait_recorder
        if self.wait_recorder:
            from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
            from std_msgs.msg import String
            self.create_subscription(
                String, f'{self.wait_recorder}/ready', self._on_recorder_ready,
                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL))
        if self.lockstep:
            if self.owner:
                self.pub_clock = self.create_publisher(Clock, '/clock', qos)
                self.peers = [p.strip().rstrip('/') for p in
                              self.p['lockstep_peers'].split(',') if p.strip()]
                self.peer_ready = {p: 0 for p in self.peers}
                for peer in self.peers:
                    self.create_subscription(
                        Clock, f'{peer}/lockstep_ready',
                        lambda msg, peer=peer: self._on_peer_ready(peer, msg), qos)
                self._start_timer = self.create_timer(0.1, self._startup_check,
                                                      clock=self._steady())
            else:
                self.pub_ready = self.create_publisher(Clock, 'lockstep_ready', qos)
                self.pending_clock = None
                self.create_subscription(Clock, '/clock', self._on_clock, qos)
        else:
            self._lat = np.zeros(LATENCY_BUFFER)
            self._pub_wall = np.zeros(LATENCY_BUFFER, dtype=np.int64)
            self._n_lat = 0
            self._n_cmd = 0
            self._lat_offset = None
            self._fresh = False
            self._t0 = None
            self._timer = None
            self._start_timer = self.create_timer(0.1, self._startup_check,
                                                  clock=self._steady())
        self._last_progress = time.monotonic()
        self._run_started = None
        if self.lockstep:
            self.steady_timer(1.0, self._check_lockstep_stall)

    def finish(self, code=0):
        """Log the real-time factor of the run, then stop."""
        if self._run_started is not None and not self.stop_future.done():
            wall = time.monotonic() - self._run_started
            sim = self.k * self.dt
            self.rtf = sim / wall if wall > 0 else float('nan')
            self.get_logger().info(f'done: {self.k} samples, {sim:.3f} s simulated in '
                                   f'{wall:.3f} s wall (real-time factor {self.rtf:.2f})')
        super().finish(code)

    @staticmethod
    def _steady():
        from rclpy.clock import Clock, ClockType
        return Clock(clock_type=ClockType.STEADY_TIME)

    def _on_params(self, group, new):
        if group == 'safety':
            self.valve_timeout = new.valve_timeout
            self.bounds = SensorBounds(new, self.plant.params.stroke)
        elif group == 'plant':
            self.plant.update_params(new)
            var = new.pressure_noise ** 2
            self.m_pp.variance = self.m_pn.variance = var

    # --- sensors ---------------------------------------------------------------
    def _publish_sensors(self, k, stamp_ns):
        """Measure at t_k and publish pressures, load cell, then joint_states."""
        m = self.plant.measure(k * self.dt if self.lockstep else None)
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
        self.published = k
        self.counters['samples'] += 1

    # --- inputs ----------------------------------------------------------------
    def _on_valves(self, msg):
        reason = check_valves(msg.data)
        if reason:
            self.reject(reason)
            return
        if self.lockstep:
            self.valves.append(tuple(msg.data))
            self._try_step()
        else:
            self.latest_valves = tuple(msg.data)
            self._fresh = True
            self._last_cmd = time.monotonic_ns()
            self.clear_fault('no_valve_command')
            published = self.counters['samples']
            if published == 0:
                return
            if self._lat_offset is None:
                # The first command answers the latest sample (sample 0 has no reference
                # at the controller yet); the n-th command after it answers sample n later.
                self._lat_offset = published - 1
            n = self._n_cmd + self._lat_offset
            self._n_cmd += 1
            if published - 1 - n > RESYNC_SAMPLES:
                # Older than RESYNC_SAMPLES: a command or sample was lost on the way
                # (keep-last queues); map this command to the newest sample again.
                self._lat_offset += published - 1 - n
                n = published - 1
                self.counters.inc('latency_resyncs')
            if n < published:
                i = self._n_lat % LATENCY_BUFFER
                self._lat[i] = (time.monotonic_ns() - self._pub_wall[n % LATENCY_BUFFER]) * 1e-9
                self._n_lat += 1

    def _on_force(self, msg):
        f = msg.wrench.force.x
        reason = self.bounds.force('external_force', f)
        if reason:
            self.reject(reason)
            return
        t_ns = stamp_to_ns(msg.header.stamp)
        if self.wait_ext:
            reason = self.force_gate.check(t_ns, floor_ns=(self.k - 1) * self.clock.dt_ns)
        elif self.lockstep:
            reason = self.force_gate.check(t_ns)
        else:
            reason = self.force_gate.check(t_ns, self.get_clock().now().nanoseconds)
        if reason:
            self.reject(reason)
            return
        self.force_gate.accept(t_ns)
        if self.wait_ext:
            self.forces[t_ns // self.clock.dt_ns] = f
            self._try_step()
        else:
            self.f_ext = f

    # --- lockstep --------------------------------------------------------------
    def _try_step(self):
        """Step once the valve command (and force) of the published sample are in."""
        while self.published == self.k and self.valves:
            if self.wait_ext:
                if self.k not in self.forces:
                    return
                f = self.forces.pop(self.k)
                for old in [i for i in self.forces if i < self.k]:
                    del self.forces[old]
            else:
                f = self.f_ext
            valves = self.valves.popleft()
            k = self.k
            if self.disturbance is not None:
                f = self.disturbance(k * self.dt) + f
            self.plant.command(k * self.dt, valves)
            self.applied = valves
            self.plant.advance((k + 1) * self.dt, f)
            self.k = k + 1
            self._last_progress = time.monotonic()
            if self.faults:
                self.clear_fault('lockstep_stalled')
            if self.owner:
                self._try_clock()
            else:
                set_stamp(self.m_clock.clock, self.clock.stamp_ns(self.k))
                self.pub_ready.publish(self.m_clock)
                if self.n_total is not None and self.k >= self.n_total:
                    self.finish()
                elif self.pending_clock == self.k:
                    self._publish_sensors(self.k, self.clock.stamp_ns(self.k))

    def _try_clock(self):
        """Owner: advance /clock once it and every peer stepped to sample k."""
        if self.k <= self.published:
            return
        for peer in self.peers:
            if self.peer_ready[peer] < self.k:
                return
        if self.n_total is not None and self.k >= self.n_total:
            self.finish()
            return
        self._publish_clock_and_sensors(self.k)

    def _publish_clock_and_sensors(self, k):
        t_ns = self.clock.stamp_ns(k)
        set_stamp(self.m_clock.clock, t_ns)
        self.pub_clock.publish(self.m_clock)
        self._publish_sensors(k, t_ns)

    def _protocol_sample(self, what, stamp, low, high):
        """
        Return the sample index of a lockstep protocol stamp, or None (rejected).

        A well-behaved graph only sends samples on the grid within [low, high]; a stray
        publisher (``ros2 topic pub`` on /clock or lockstep_ready) would otherwise let
        the owner step past a peer or a follower answer a sample early.
        """
        k, reason = protocol_sample(what, stamp_to_ns(stamp), self.clock.dt_ns, low, high)
        if reason:
            self.reject(reason)
        return k

    def _on_peer_ready(self, peer, msg):
        # A peer steps to k + 1 only after /clock k: never beyond published + 1, never back.
        k = self._protocol_sample(f'{peer}/lockstep_ready', msg.clock,
                                  self.peer_ready[peer], self.published + 1)
        if k is None:
            return
        self.peer_ready[peer] = k
        self._try_clock()

    def _on_clock(self, msg):
        # The owner publishes /clock k + 1 only after this follower reported k + 1.
        kc = self._protocol_sample('/clock', msg.clock, 0, self.k + 1)
        if kc is None:
            return
        if kc == self.k and self.published < kc:
            self._publish_sensors(kc, self.clock.stamp_ns(kc))
        elif kc > self.k:
            self.pending_clock = kc

    def _on_recorder_ready(self, msg):
        if not self._recorder_ready:
            self._recorder_ready = True
            self.get_logger().info(f'{self.wait_recorder}: {msg.data}')

    def _startup_check(self):
        """Start sample 0 once the graph is up and settled (lockstep owner, realtime)."""
        names = {f"{ns.rstrip('/')}/{n}" for n, ns in self.get_node_names_and_namespaces()}
        missing = [n for n in self.wait_nodes if n not in names]
        if not self._recorder_ready:
            missing.append(f'{self.wait_recorder}/ready')
        matched = (self.pub_js.get_subscription_count() > 0
                   and self.count_publishers(self.resolve_topic_name('valve_command')) > 0)
        if self.wait_ext:
            matched = matched and self.count_publishers(
                self.resolve_topic_name('external_force')) > 0
        for peer in self.peers:
            matched = matched and self.count_publishers(f'{peer}/lockstep_ready') > 0
        if missing or not matched:
            self._graph_up_at = None
            self.get_logger().info(
                f'waiting for {", ".join(missing) or "endpoint matching"}',
                throttle_duration_sec=5.0)
            return
        now = time.monotonic()
        if self._graph_up_at is None:
            self._graph_up_at = now
        if now - self._graph_up_at < self.p['startup_delay']:
            return
        self._start_timer.cancel()
        self.destroy_timer(self._start_timer)
        self.get_logger().info(f'{self.p["clock_mode"]}: graph up, starting at t = 0')
        self._last_progress = self._run_started = time.monotonic()
        if self.lockstep:
            self._publish_clock_and_sensors(0)
        else:
            self._timer = self.create_timer(self.dt, self._tick, clock=self._steady())

    # --- realtime --------------------------------------------------------------
    def _tick(self):
        now = time.monotonic_ns()
        dt_ns = self.clock.dt_ns
        if self._t0 is None:
            # The sample grid is offset half a sample before the first tick, so timer
            # jitter below dt/2 never moves a tick into another sample.
            self._t0 = now - dt_ns // 2
            self._prev_tick = now
            self._run_started = time.monotonic()
            self._stamp_and_publish(now)
            return
        if now - self._prev_tick > dt_ns + dt_ns // 2:
            self.counters['late_ticks'] += 1      # more than 1.5 samples since the last
        self._prev_tick = now
        due = (now - self._t0) // dt_ns
        steps = due - self.k
        if steps <= 0:
            return
        if steps > 1:
            self.counters['skipped_ticks'] += steps - 1
        if not self._fresh:
            self.counters['missed_samples'] += 1
        self._fresh = False
        k = self.k
        f = self.f_ext
        if self.disturbance is not None:
            f = self.disturbance(k * self.dt) + f
        # The valve watchdog acts at the sample where it expires, also inside an
        # interval the plant advances late (its own process stalled): the valves it
        # simulates closed then, whenever this tick happens to run.
        k_close = self._watchdog_sample()
        tripped = k_close is not None and k_close < k + steps
        if tripped:
            if k_close > k:
                self.plant.command(k * self.dt, self.latest_valves)
                self.plant.advance(k_close * self.dt, f)
                k = k_close
            self.latest_valves = CLOSED_VALVES
        self.plant.command(k * self.dt, self.latest_valves)
        self.applied = self.latest_valves
        if tripped:
            # Raised after the valves are applied: the ERROR status it publishes at
            # once must already report valves 0000.
            self._raise_valve_fault()
        self.plant.advance((self.k + steps) * self.dt, f)
        self.k = self.k + steps
        if self.n_total is not None and self.k >= self.n_total:
            self.finish()
            return
        self._stamp_and_publish(now)

    def _watchdog_sample(self):
        """Return the sample at which the valve watchdog expires (None: no command yet)."""
        if self._last_cmd is None:
            return None
        expire_ns = self._last_cmd + int(self.valve_timeout * 1e9) - self._t0
        return max(0, -(-expire_ns // self.clock.dt_ns))

    def _raise_valve_fault(self):
        """Report the valves closed for want of commands; raise the fault once."""
        if 'no_valve_command' not in self.faults:
            self.counters['watchdog_trips'] += 1
            self.set_fault('no_valve_command', f'no valid valve_command for more than '
                           f'{self.valve_timeout:.3f} s: valves 0000')

    def _stamp_and_publish(self, wall_ns):
        n = self.counters['samples']
        self._pub_wall[n % LATENCY_BUFFER] = wall_ns
        self._publish_sensors(self.k, self.get_clock().now().nanoseconds)

    # --- diagnostics -----------------------------------------------------------
    def _check_lockstep_stall(self):
        """Raise lockstep_stalled while no valve_command of the current sample came for 5 s."""
        waited = time.monotonic() - self._last_progress
        if self.published < 0 or waited <= STALL_AFTER or self.stop_future.done():
            return
        self.counters.inc('stalled_waits')
        self.get_logger().warning(
            f'lockstep: no valve_command for sample {self.k} for {waited:.0f} s',
            throttle_duration_sec=5.0)
        # The reason names the wait so far; set_fault publishes only when the fault is
        # new, the 1 Hz report carries the growing wait.
        self.set_fault('lockstep_stalled',
                       f'no valve_command for sample {self.k} for {waited:.0f} s')

    def diagnostic_values(self):
        """Counters plus the valve switches, simulated time, applied valves and latency."""
        self.counters['valve_switches'] = self.plant.valve_switches
        out = super().diagnostic_values()
        out['sim_time'] = f'{self.k * self.dt:.3f}'
        out['valves'] = ''.join(str(v) for v in self.applied)
        if not self.lockstep and self._n_lat:
            lat = self._lat[:min(self._n_lat, LATENCY_BUFFER)]
            p50, p99 = np.percentile(lat, [50, 99])
            out.update(latency_p50_us=f'{p50 * 1e6:.0f}', latency_p99_us=f'{p99 * 1e6:.0f}',
                       latency_max_us=f'{lat.max() * 1e6:.0f}', latency_n=self._n_lat)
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
