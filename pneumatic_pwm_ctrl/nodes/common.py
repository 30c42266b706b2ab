"""
Shared pieces of the nodes: QoS, sample time, stamps, counters, the node base.

The process around the nodes lives beside it: nodes/spin.py (run_node, spin_nodes,
the end rule), nodes/node_cli.py (the command line), nodes/process_options.py (the
realtime options).

Time: in lockstep every stamp is a sample time ``t_k = k T_s`` (ns on the wire);
:class:`SampleTime` turns a stamp back into exactly the float ``k * T_s`` the
offline runner uses, so laws see bit-identical times.  In realtime stamps are the
node clock at publication and ``t`` is seconds since the first stamp seen.
"""

import re
import time

from .sample_path import bus as sample_bus
from ..core.safety.validation import check_duty, check_valves, finite  # noqa: F401 (re-export)

NS_PER_S = 1_000_000_000


def lockstep_qos():
    """
    Return RELIABLE, KEEP_LAST 1000, TRANSIENT_LOCAL for the lockstep sample topics.

    Nothing of a lockstep sample may be dropped.  At most one sample per topic is in
    flight (the clock waits for the whole chain), so a deep KEEP_LAST history is
    lossless and bounded; TRANSIENT_LOCAL hands a subscriber whose discovery finished
    late (a loaded machine) the samples it missed, instead of deadlocking at t = 0.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def realtime_qos():
    """Return RELIABLE, KEEP_LAST 50: the latest value matters, old ones may go."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                      reliability=ReliabilityPolicy.RELIABLE)


def data_qos(clock_mode):
    """Return the QoS of the sample topics for a clock mode."""
    return lockstep_qos() if clock_mode == 'lockstep' else realtime_qos()


class SampleTime:
    """Stamp (ns) <-> sample time for a sample period ``dt`` (s)."""

    def __init__(self, dt, lockstep):
        self.dt = dt
        self.dt_ns = int(round(dt * NS_PER_S))
        self.lockstep = lockstep
        self.epoch = None

    def index(self, t_ns):
        """Return the sample index k of a lockstep stamp."""
        return (t_ns + self.dt_ns // 2) // self.dt_ns

    def seconds(self, t_ns):
        """Return t for a stamp: k * dt in lockstep, s since the first stamp in realtime."""
        if self.lockstep:
            return self.index(t_ns) * self.dt
        if self.epoch is None:
            self.epoch = t_ns
        return (t_ns - self.epoch) * 1e-9

    def stamp_ns(self, k):
        """Return the stamp (ns) of sample k."""
        return k * self.dt_ns


def unchecked(msg):
    """
    Return ``msg`` with rclpy's per-assignment field checks off, nested messages too.

    A node refills the same outgoing message every sample; rosidl's setters assert the
    type and range of every assigned value (a microsecond or so each, dozens a sample).
    The values come from the package's own validated computations, and a setter still
    converts sequences to their array type; the checks are what goes.
    """
    if hasattr(msg, '_check_fields'):
        msg._check_fields = False
        for slot in msg.__slots__:
            if slot != '_check_fields':
                value = getattr(msg, slot, None)
                if isinstance(value, list):
                    for v in value:
                        unchecked(v)
                else:
                    unchecked(value)
    return msg


def stamp_to_ns(stamp):
    """Return the integer ns of a builtin_interfaces/Time."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def set_stamp(stamp, t_ns):
    """Write integer ns into a builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = divmod(t_ns, NS_PER_S)


class Counters(dict):
    """Named integer counters reported in /diagnostics."""

    def inc(self, key, n=1):
        """Add n to counter key."""
        self[key] = self.get(key, 0) + n


_NUMBER = re.compile(r'-?\d[\d.]*(e[-+]?\d+)?|nan|inf|\[[^]]*\]|\([^)]*\)', re.I)
#: Repeat a rejection cause in the log at most this often (s); its first one always.
REJECT_LOG_PERIOD = 10.0
#: Every node publishes /diagnostics with this period (s, steady clock) and on faults.
DIAG_PERIOD = 1.0


def rejection_cause(reason):
    """Return the cause of a rejection reason: its text with the numbers taken out."""
    return _NUMBER.sub('#', reason)


#: Event callbacks of a subscription that run node code (the command guard's re-check).
_EVENT_NAMES = ('deadline', 'incompatible_qos', 'liveliness', 'message_lost',
                'incompatible_type', 'matched')


class NodeBase:
    """
    Mixin for the package's nodes (call ``setup_common`` from __init__).

    It comes before rclpy's Node in a node class's bases: when the process hosts its
    nodes on a sample path (nodes/sample_path, every process spin_nodes starts),
    every subscription, timer and service callback a node creates runs on the
    process's loop thread (``create_*`` wrap them), and ``sample_publisher`` /
    ``sample_subscription`` / ``sample_timer`` give the hand-over endpoints and the
    loop thread's sample clock; without one (a node built in a test) they are
    rclpy's own.

    Gives ``self.counters``; ``reject(reason)``: counted in total and per cause (the
    reason without its numbers), logged the first time a cause appears and then at
    most every REJECT_LOG_PERIOD s with the count; ``set_fault(name, reason)`` /
    ``clear_fault(name)`` for active faults (ERROR, published at once); and a
    /diagnostics publisher every DIAG_PERIOD s on the steady clock.  Level: ERROR while a fault is
    active, WARN if messages were rejected since the previous report, else OK.
    """

    # --- the sample path: callbacks on the loop thread, hand-over endpoints ----------
    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        """Create an rclpy subscription whose callbacks run on the loop thread."""
        path = sample_bus.current()
        if path is not None:
            callback = path.loop.wrap(callback, 1)
            events = kwargs.get('event_callbacks')
            if events is not None:
                for name in _EVENT_NAMES:
                    fn = getattr(events, name, None)
                    if fn is not None:
                        setattr(events, name, path.loop.wrap(fn, 1))
        return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        """Create an rclpy timer whose callback runs on the loop thread."""
        path = sample_bus.current()
        if path is not None:
            callback = path.loop.wrap(callback, 0)
        return super().create_timer(timer_period_sec, callback, *args, **kwargs)

    def create_service(self, srv_type, srv_name, callback, **kwargs):
        """Create an rclpy service whose callback runs on the loop thread."""
        path = sample_bus.current()
        if path is not None:
            callback = path.loop.wrap(callback, 2)
        return super().create_service(srv_type, srv_name, callback, **kwargs)

    def sample_publisher(self, msg_type, topic, qos, latched=False):
        """Return a publisher whose local subscribers get the message by hand-over."""
        path = sample_bus.current()
        if path is None:
            return self.create_publisher(msg_type, topic, qos)
        return path.publisher(self, msg_type, topic, qos, latched)

    def sample_subscription(self, msg_type, topic, callback, qos, shared=False, **kwargs):
        """
        Return a subscription fed by hand-over from this process, by DDS from others.

        What other processes publish on a topic this process feeds itself is set aside
        or taken by the node parameter ``outside_inputs`` (nodes/sample_path/bus.py);
        on a ``shared`` topic (many publishers by design: /diagnostics,
        /parameter_events) everyone's message is taken.
        """
        path = sample_bus.current()
        if path is None:
            kwargs.pop('local_callback', None)
            kwargs.pop('on_outside', None)
            return self.create_subscription(msg_type, topic, callback, qos, **kwargs)
        outside = 'accept' if shared else 'refuse'
        if not shared and getattr(self, 'p', None) is not None and \
                'outside_inputs' in self.p.values:
            outside = self.p['outside_inputs']
        return path.subscription(self, msg_type, topic, callback, qos, outside, **kwargs)

    def sample_timer(self, period, tick):
        """
        Call ``tick()`` every ``period`` s: at the loop thread's sample deadlines.

        Without a sample path, an rclpy timer on the steady clock (the executor's
        thread).  Return a handle for :meth:`cancel_sample_timer`.
        """
        path = sample_bus.current()
        if path is None:
            return self.steady_timer(period, tick)
        path.loop.add_tick(period, tick)
        return tick

    def cancel_sample_timer(self, handle):
        """Stop a sample_timer."""
        if hasattr(handle, 'cancel'):
            handle.cancel()
        else:
            sample_bus.current().loop.remove_tick(handle)

    def loop_values(self):
        """Return the loop thread's cycle statistics and what it set aside, or {}."""
        path = sample_bus.current()
        if path is None:
            return {}
        out = path.loop.stats() if path.loop.ticks or path.loop.cycles else {}
        if path.outbox is not None:
            out.update(dds_outbox_sent=path.outbox.sent, dds_outbox_dropped=path.outbox.dropped)
        out.update(path.outside_report(self))
        return out

    #: Set when the run ended as planned in this node's namespace (a plant of the same
    #: process finished its duration): the sample watchdogs stand down (spin._end_rule).
    run_ended = False

    def watch_run_end(self):
        """
        Stand this node's watchdogs down once a plant says its run ended (/run_end).

        A plant that ends as planned publishes /run_end (std_msgs/Empty) once; in its
        own process the end rule (nodes/spin.py) stands the nodes down directly, in
        the others this subscription does, before the silence that follows can look
        like a fault.
        """
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Empty

        def ended(_msg):
            self.run_ended = True
        self.create_subscription(Empty, '/run_end', ended,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))

    def setup_common(self, hardware_id=''):
        """Create the diagnostics publisher and its timer (every DIAG_PERIOD s)."""
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.clock import Clock, ClockType
        from rclpy.task import Future
        self.counters = Counters(samples=0, rejected=0, watchdog_trips=0)
        self.rejections = {}        # cause -> count
        self._reject_logged = {}    # cause -> (monotonic s of last log, count then)
        self._rejected_at_report = 0
        self.faults = {}            # name -> reason
        self.stop_future = Future()
        self.exit_code = 0
        self._diag_pub = self.sample_publisher(DiagnosticArray, '/diagnostics', 10)
        self._hardware_id = hardware_id
        self._diag_timer = self.create_timer(DIAG_PERIOD, self.publish_diagnostics,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._last_reason = ''

    def finish(self, code=0):
        """
        Stop spinning: main() then destroys the node and exits with ``code``.

        A planned end (code 0) of a node with an end of its own first calls
        ``planned_end`` (the process's end rule, _end_rule: its other nodes' watchdogs
        stand down at once, in this thread, before any of them can see the silence).
        """
        self.exit_code = code
        hook = getattr(self, 'planned_end', None)
        if code == 0 and hook is not None:
            hook()
        if not self.stop_future.done():
            self.publish_diagnostics()
            self.stop_future.set_result(code)

    def reject(self, reason):
        """Count a rejected message; log its cause once, then every REJECT_LOG_PERIOD s."""
        self.counters.inc('rejected')
        self._last_reason = reason
        cause = rejection_cause(reason)
        n = self.rejections.get(cause, 0) + 1
        self.rejections[cause] = n
        now = time.monotonic()
        logged = self._reject_logged.get(cause)
        if logged is None:
            self._reject_logged[cause] = (now, n)
            self.get_logger().warning(f'rejected: {reason}')
        elif now - logged[0] >= REJECT_LOG_PERIOD:
            self._reject_logged[cause] = (now, n)
            self.get_logger().warning(
                f'rejected {n - logged[1]} more ({n} in all) like: {reason}')

    def set_fault(self, name, reason):
        """Raise fault ``name`` (ERROR); log and report it at once if it is new."""
        if self.faults.get(name) == reason:
            return
        new = name not in self.faults
        self.faults[name] = reason
        if new:
            self.get_logger().error(f'fault {name}: {reason}')
            self.publish_diagnostics()

    def clear_fault(self, name):
        """Clear fault ``name``; log and report the recovery at once."""
        if self.faults.pop(name, None) is not None:
            self.get_logger().info(f'recovered from {name}')
            self.publish_diagnostics()

    def diagnostic_values(self):
        """Return {key: value} for /diagnostics; nodes extend this."""
        out = dict(self.counters)
        out['faults'] = ','.join(sorted(self.faults))
        for cause, n in self.rejections.items():
            out[f'rejected: {cause}'] = n
        if self._last_reason:
            out['last_rejection'] = self._last_reason
        for guard in getattr(self, 'command_guards', ()):
            out.update(guard.diagnostic_values())
        return out

    def diagnostic_level(self):
        """Return (level, message): ERROR with faults, WARN after rejections, else OK."""
        if self.faults:
            return 2, '; '.join(f'{k}: {v}' for k, v in sorted(self.faults.items()))
        fresh = self.counters.get('rejected', 0) - self._rejected_at_report
        if fresh:
            return 1, f'rejected {fresh} messages since the last report'
        outside = [g.topic for g in getattr(self, 'command_guards', ()) if g.foreign]
        if outside:
            return 1, f'publishers outside the graph on {", ".join(outside)} (set aside)'
        return 0, 'ok'

    def publish_diagnostics(self):
        """Publish one DiagnosticArray with this node's status."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        values = self.diagnostic_values()
        level, message = self.diagnostic_level()
        self._rejected_at_report = self.counters.get('rejected', 0)
        st = DiagnosticStatus(level=bytes([level]), name=self.get_fully_qualified_name(),
                              message=message, hardware_id=self._hardware_id)
        st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        arr.status = [st]
        self._diag_pub.publish(arr)

    def on_loop(self, fn, *args):
        """Run fn(*args) on the loop thread soon (now, without a sample path)."""
        path = sample_bus.current()
        if path is None or path.loop.thread is None or path.loop.on_loop():
            fn(*args)
        else:
            path.loop.post(fn, *args)

    def independent_timer(self, period, callback):
        """
        Create a steady timer whose callback runs on the executor's thread, not the loop's.

        For a watchdog that must act when the loop thread hangs (the valve driver's).
        """
        from rclpy.clock import Clock, ClockType
        from rclpy.node import Node
        return Node.create_timer(self, period, callback,
                                 clock=Clock(clock_type=ClockType.STEADY_TIME))

    def steady_timer(self, period, callback):
        """Create a timer on the steady clock (wall time, also under use_sim_time)."""
        from rclpy.clock import Clock, ClockType
        return self.create_timer(period, callback,
                                 clock=Clock(clock_type=ClockType.STEADY_TIME))

    def checked_stamp(self, gate, stamp):
        """Return a stamp's ns if ``gate`` (core.safety.guard.StampGate) takes it, else None."""
        t_ns = stamp_to_ns(stamp)
        reason = gate.check(t_ns) if gate.lockstep else gate.check(t_ns, self.wall_ns())
        if reason:
            self.reject(reason)
            return None
        gate.accept(t_ns)
        return t_ns

    def wall_ns(self):
        """Return the node clock now (ns): the realtime stamp base."""
        return self.get_clock().now().nanoseconds


class LockstepSlices:
    """
    A lockstep port's ``should_yield`` / ``defer`` (core/loop/lockstep.py) for a node.

    In one process a lockstep run is one chain of calls; every LOCKSTEP_SLICE s of it
    the protocol hands its next sample to SamplePath.defer, so what else waits
    (services, diagnostics, a signal) is answered between two samples.
    """

    LOCKSTEP_SLICE = 0.02
    _slice_start = 0.0

    def should_yield(self):
        """Tell the protocol to hand its next sample over (a slice has passed)."""
        now = time.monotonic()
        if now - self._slice_start < self.LOCKSTEP_SLICE:
            return False
        self._slice_start = now
        return True

    def defer(self, fn):
        """Run fn after what else waits (SamplePath.defer; at once without a path)."""
        path = sample_bus.current()
        if path is None:
            fn()
        else:
            path.defer(fn)
