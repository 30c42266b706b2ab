"""
The two clocks of plant_sim: what a simulated plant does in lockstep and in realtime.

The node (nodes/plant_sim.py) checks its inputs, arms, measures and publishes; its
drive says *when*: :class:`LockstepDrive` is the node's side of the lockstep protocol
(core/loop/lockstep.py: /clock, lockstep_ready, the stall and owner checks),
:class:`RealtimeDrive` steps the plant on a wall timer (core/loop/realtime.py: late
and skipped ticks, the valve watchdog, the sensor-to-valve latency).  Both offer the
same methods, so the node holds no branch on its clock mode for them.
"""

import time

from . import recorder_progress
from .common import data_qos, stamp_to_ns
from ..core.loop.lockstep import LockstepPlant
from ..core.loop.realtime import LatencyMeter, RealtimeClock
from ..core.safety.guard import CLOSED_VALVES, protocol_sample

#: Lockstep: no valve_command of the current sample for this long (s) -> lockstep_stalled.
STALL_AFTER = 5.0
#: Lockstep, not the clock owner: the owner's /clock publisher, once seen, gone from the
#: graph this long (s) -> the plant ends with status 1 (a split pair's master side died).
OWNER_GONE_AFTER = 3.0


class LockstepDrive:
    """
    plant_sim in lockstep: the protocol's port is the node, this holds the protocol.

    The clock owner publishes /clock and waits for its ``lockstep_peers``'
    lockstep_ready; a follower steps on /clock and reports lockstep_ready.
    """

    def __init__(self, node):
        self.node = node
        p = node.p
        self.owner = bool(p['clock_owner'])
        self.peers = [x.strip().rstrip('/') for x in p['lockstep_peers'].split(',')
                      if x.strip()] if self.owner else []
        self.wait_force = bool(p['wait_for_external_force'])
        watch = recorder_progress.observers(node, p['wait_for_recorder'])
        self.protocol = LockstepPlant(node, self.owner, self.peers, self.wait_force,
                                      node.n_total, observers=watch,
                                      window=recorder_progress.WINDOW)
        self.progress = None
        if watch:
            self.progress = recorder_progress.RecorderProgress(
                node, watch[0], self.protocol, node.clock.dt_ns)
        self._owner_seen, self._owner_gone = False, None
        self._make_endpoints()
        node.steady_timer(1.0, self.check_stall)

    def _make_endpoints(self):
        from rosgraph_msgs.msg import Clock
        node = self.node
        qos = data_qos('lockstep')
        if self.owner:
            self.pub_clock = node.sample_publisher(Clock, '/clock', qos)
            for peer in self.peers:
                node.sample_subscription(Clock, f'{peer}/lockstep_ready',
                                         lambda msg, peer=peer: self.on_peer_ready(peer, msg),
                                         qos)
        else:
            self.pub_ready = node.sample_publisher(Clock, 'lockstep_ready', qos)
            node.sample_subscription(Clock, '/clock', self.on_clock, qos)

    @property
    def k(self):
        """Return the plant's sample index."""
        return self.protocol.k

    def startup_needs(self):
        """Return the endpoints the owner waits for before sample 0 (None: a follower)."""
        if not self.owner:
            return None
        node = self.node
        needs = [node.resolve_topic_name('valve_command')]
        if self.wait_force:
            needs.append(node.resolve_topic_name('external_force'))
        return needs + [f'{peer}/lockstep_ready' for peer in self.peers]

    def sample_time(self, k):
        """Return the simulated time of sample k (s)."""
        return k * self.node.dt

    def start(self):
        """Start sample 0."""
        self.protocol.start()

    def on_valves(self, valves):
        """Take a checked valve command: the protocol steps when the sample is complete."""
        self.protocol.on_valves(valves)

    def check_force(self, t_ns):
        """Return why an external_force stamp is refused ('' if taken)."""
        gate = self.node.force_gate
        if self.wait_force:
            return gate.check(t_ns, floor_ns=(self.k - 1) * self.node.clock.dt_ns)
        return gate.check(t_ns)

    def on_force(self, t_ns, f):
        """Take an accepted external force (N) for the sample of its stamp."""
        self.protocol.on_force(t_ns // self.node.clock.dt_ns, f)

    def _sample(self, what, stamp, window):
        """Return the sample of a protocol stamp inside ``window``, or None (rejected)."""
        k, reason = protocol_sample(what, stamp_to_ns(stamp), self.node.clock.dt_ns, *window)
        if reason:
            self.node.reject(reason)
        return k

    def on_peer_ready(self, peer, msg):
        """Owner: a peer's lockstep_ready."""
        k = self._sample(f'{peer}/lockstep_ready', msg.clock, self.protocol.peer_window(peer))
        if k is not None:
            self.protocol.on_peer_ready(peer, k)

    def on_clock(self, msg):
        """Follower: /clock t_k."""
        k = self._sample('/clock', msg.clock, self.protocol.clock_window())
        if k is not None:
            self.protocol.on_clock(k)

    def publish_clock(self, msg):
        """Owner: publish /clock (``msg`` stamped by the node)."""
        self.pub_clock.publish(msg)

    def publish_ready(self, msg):
        """Follower: publish lockstep_ready."""
        self.pub_ready.publish(msg)

    def check_owner(self):
        """
        End a follower (status 1) once the owner left the graph.

        Without its /clock nothing can advance: a slave side whose master side died
        would wait for ever.  The owner counts as gone OWNER_GONE_AFTER s after its
        /clock publisher, seen before, left the graph.
        """
        node = self.node
        now = time.monotonic()
        if node.count_publishers('/clock') > 0:
            self._owner_seen, self._owner_gone = True, None
            return
        if not self._owner_seen or node.stop_future.done():
            return
        self._owner_gone = self._owner_gone or now
        if now - self._owner_gone >= OWNER_GONE_AFTER:
            node.get_logger().error(
                f'the clock owner (/clock, the master side of a pair) left the graph '
                f'{OWNER_GONE_AFTER:g} s ago at sample {self.k}: nothing can advance, '
                f'ending this side (status 1)')
            node.finish(1)

    def check_stall(self):
        """Raise lockstep_stalled while no valve_command of the current sample came for 5 s."""
        node = self.node
        if not self.owner:
            self.check_owner()
        if self.progress is not None:
            self.progress.check()
            if self.protocol.waiting_for():
                node._last_progress = time.monotonic()    # waiting for the recorder
                return
        waited = time.monotonic() - node._last_progress
        if self.protocol.published < 0 or waited <= STALL_AFTER or node.stop_future.done():
            return
        node.counters.inc('stalled_waits')
        # set_fault logs when the fault is new; the 1 Hz report carries the growing wait.
        node.set_fault('lockstep_stalled',
                       f'no valve_command for sample {self.k} for {waited:.0f} s')

    def diagnostic_values(self):
        """Return this clock's own /diagnostics values (none in lockstep)."""
        return {}


class RealtimeDrive:
    """
    plant_sim in realtime: a wall timer steps the plant with the latest command and force.

    Watchdog: no valid valve_command for ``safety.valve_timeout`` -> the valves close
    (0000), fault ``no_valve_command``, until the next valid command.
    """

    def __init__(self, node):
        self.node = node
        self.rt = RealtimeClock(node.clock.dt_ns)
        self.latency = LatencyMeter()
        self.latest_valves = CLOSED_VALVES
        self.f_ext = 0.0
        self._fresh = False
        self._last_cmd = None
        self._k = 0
        self._tick_handle = None

    @property
    def k(self):
        """Return the plant's sample index."""
        return self._k

    def startup_needs(self):
        """Return the endpoints to wait for before sample 0."""
        return [self.node.resolve_topic_name('valve_command')]

    def sample_time(self, k):
        """Return None: the plant measures at its own time."""
        return None

    def start(self):
        """Start the wall timer at sample 0."""
        self._k = 0
        self._tick_handle = self.tick
        self.node.sample_timer(self.node.dt, self.tick)

    def on_valves(self, valves):
        """Take a checked valve command: the next tick applies it."""
        node = self.node
        self.latest_valves = valves
        self._fresh = True
        now = time.monotonic_ns()
        self._last_cmd = now
        node.clear_fault('no_valve_command')
        self.latency.command(node.counters['samples'], now)

    def check_force(self, t_ns):
        """Return why an external_force stamp is refused ('' if taken)."""
        node = self.node
        return node.force_gate.check(t_ns, node.get_clock().now().nanoseconds)

    def on_force(self, t_ns, f):
        """Take an accepted external force (N): the next tick applies it."""
        self.f_ext = f

    def tick(self):
        """Advance the samples the wall clock is due; publish the sensors."""
        node = self.node
        now = time.monotonic_ns()
        rt = self.rt
        if rt.t0 is None:
            rt.first_tick(now)
            self._stamp_and_publish(now)
            return
        steps = rt.due_steps(now, self._k)
        node.counters['late_ticks'] = rt.late_ticks
        node.counters['skipped_ticks'] = rt.skipped_ticks
        if steps <= 0:
            return
        if not self._fresh:
            node.counters['missed_samples'] += 1
        self._fresh = False
        k = k0 = self._k
        dt = node.dt
        block = node.block
        k_close = rt.watchdog_sample(self._last_cmd, block.groups['safety'].valve_timeout)
        tripped = k_close is not None and k_close < k + steps
        valves = self.latest_valves
        if tripped:
            if k_close > k:
                block.apply(k * dt, k_close * dt, valves, self.f_ext)
                k = k_close
            self.latest_valves = valves = CLOSED_VALVES
        node.applied = block.apply(k * dt, (k0 + steps) * dt, valves, self.f_ext)
        if tripped:
            # Raised after the valves are applied: the ERROR status it publishes at
            # once must already report valves 0000.
            self._raise_valve_fault()
        self._k = k0 + steps
        if node.n_total is not None and self._k >= node.n_total:
            node.cancel_sample_timer(self._tick_handle)
            node.on_loop(node.finish)       # after the cycle: no sample waits for it
            return
        self._stamp_and_publish(now)

    def _raise_valve_fault(self):
        """Report the valves closed for want of commands; raise the fault once."""
        node = self.node
        if 'no_valve_command' not in node.faults:
            node.counters['watchdog_trips'] += 1
            timeout = node.block.groups['safety'].valve_timeout
            node.set_fault('no_valve_command', f'no valid valve_command for more than '
                           f'{timeout:.3f} s: valves 0000')

    def _stamp_and_publish(self, wall_ns):
        node = self.node
        self.latency.published(node.counters['samples'], wall_ns)
        node.publish_sensors(self._k, node.get_clock().now().nanoseconds)

    def diagnostic_values(self):
        """Return the latency values (and count the resyncs)."""
        self.node.counters['latency_resyncs'] = self.latency.resyncs
        return self.latency.summary()
