"""
Shared pieces of the nodes: QoS, sample time, validation, diagnostics and main().

Time: in lockstep every stamp is a sample time ``t_k = k T_s`` (ns on the wire);
:class:`SampleTime` turns a stamp back into exactly the float ``k * T_s`` the
offline runner uses, so laws see bit-identical times.  In realtime stamps are the
node clock at publication and ``t`` is seconds since the first stamp seen.
"""

import argparse
import os
import re
import sys
import threading
import time

from .sample_path import bus as sample_bus
from ..core.validation import check_duty, check_valves, finite  # noqa: F401 (re-export)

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
    #: process finished its duration): the sample watchdogs stand down (common._end_rule).
    run_ended = False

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
        """Return a header stamp's ns if ``gate`` (core.safety.StampGate) takes it, else None."""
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
    A lockstep port's ``should_yield`` / ``defer`` (core/lockstep.py) for a node.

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


#: Node kind -> 'module:factory' below pneumatic_pwm_ctrl.nodes (imported on use, so a
#: process imports only the nodes it hosts).
NODE_FACTORIES = {
    'plant_sim': 'plant_sim:PlantSim',
    'valve_driver': 'valve_driver:make_node',
    'position_controller': 'position_controller:PositionController',
    'force_controller': 'force_controller:ForceControllerNode',
    'pwm_scheduler': 'pwm_scheduler:PwmSchedulerNode',
    'reference_generator': 'reference_generator:ReferenceGenerator',
    'teleop_coordinator': 'teleop_coordinator:TeleopCoordinator',
    'operator_sim': 'operator_sim:OperatorSim',
    'bag_recorder': 'bag_recorder:BagRecorder',
    'sensor_driver': 'sensor_driver:SensorDriver',
    'rig_clock': 'rig_clock:RigClock',
}


def node_factory(kind):
    """Return the class (or factory) of node kind ``kind``."""
    import importlib
    try:
        module, name = NODE_FACTORIES[kind].split(':')
    except KeyError:
        raise ValueError(f'unknown node kind {kind!r}: one of {", ".join(NODE_FACTORIES)}')
    return getattr(importlib.import_module(f'{__package__}.{module}'), name)


def _docs_dir():
    """Return the installed docs/ directory (share/pneumatic_pwm_ctrl/docs) or a hint."""
    try:
        from ament_index_python.packages import get_package_share_directory
        share = get_package_share_directory('pneumatic_pwm_ctrl')
    except (ImportError, LookupError, ValueError):
        return '<install prefix>/share/pneumatic_pwm_ctrl/docs'
    return os.path.join(share, 'docs')


def help_epilog(kind):
    """Return the --help epilog of node kind ``kind``: its parameter table and the docs."""
    from . import param_table
    from ..core import graph
    docs = _docs_dir()
    text = ''
    if kind in graph.NODES:
        text = param_table.help_text(kind) + '\n\n'
    return (f'{text}topics, QoS and the parameter tables of every node:\n'
            f'  {os.path.join(docs, "GRAPH.md")}\n'
            f'messages, faults and diagnostics:\n  {os.path.join(docs, "INTERFACES.md")}')


def cli_error(prog, reason):
    """Print ``prog: error: reason`` (one line) and exit with status 2, like argparse."""
    print(f'{prog}: error: {reason}', file=sys.stderr, flush=True)
    raise SystemExit(2)


def add_process_options(parser):
    """Add the realtime options every node process takes (see process_setup)."""
    g = parser.add_argument_group('realtime settings of the process')
    g.add_argument('--rt-priority', type=int, metavar='N',
                   help='run the loop thread (sample clock, laws, hand-over) under '
                        'SCHED_FIFO at priority N (1-99; needs CAP_SYS_NICE); the '
                        "executor's and DDS's threads stay at normal priority")
    g.add_argument('--cpu-dma-latency', type=int, metavar='US',
                   help='hold /dev/cpu_dma_latency at US microseconds while the process '
                        'runs (0: keep the CPUs out of deep idle states, as cyclictest '
                        'does; needs root)')
    g.add_argument('--cpus', metavar='LIST',
                   help='pin the process to these CPUs, e.g. 1 or 0,1')
    g.add_argument('--mlock', action='store_true',
                   help='lock the process memory (mlockall), no page faults on the path')
    g.add_argument('--gc', choices=('default', 'freeze', 'off'), default='freeze',
                   help="after set-up: 'freeze' moves every object built so far out of the "
                        "collector's view (gc.freeze), 'off' also disables it; default "
                        'freeze')
    return parser


def parse_cli(prog, description, argv=None, kind=None, positional=None):
    """
    Handle --help, the process options, and check the ROS arguments.

    Return (argv for rclpy.init, options).  ``kind`` (default ``prog``) names the node
    in core.graph.NODES whose parameters --help lists.  A params file that is missing
    or not YAML, or a malformed ``-p``, ends the process here with one line and
    status 2 (rcl would raise with a C-source trailer).
    """
    from rclpy.utilities import remove_ros_args

    from .ros_args import check_ros_args, rcl_error_line
    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(
        prog=prog, description=description, epilog=help_epilog(kind or prog),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    if positional:
        parser.add_argument(*positional[0], **positional[1])
    add_process_options(parser)
    reason = check_ros_args(argv)
    if reason:
        if '-h' in argv[1:] or '--help' in argv[1:]:
            parser.print_help()
            raise SystemExit(0)
        cli_error(prog, reason)
    try:
        rest = remove_ros_args(argv)[1:]
    except RuntimeError as exc:     # RCLInvalidROSArgsError: what check_ros_args missed
        cli_error(prog, rcl_error_line(exc))
    opts, _ = parser.parse_known_args(rest)
    return argv, opts


def warn_unknown_overrides(node, argv, kind):
    """Log one warning per parameter override of argv that matches no declared parameter."""
    from .ros_args import override_sources, unknown_overrides
    from ..core import graph
    overrides = getattr(node, '_parameter_overrides', None)  # rclpy keeps unused ones here
    if not overrides:
        return []
    declared = {n for n in overrides if node.has_parameter(n)}
    explicit, specific = override_sources(argv, node.get_name(), node.get_fully_qualified_name())
    known = set()
    for other in graph.NODES:
        known.update(graph.node_param_names(other))
    names = unknown_overrides(overrides, declared, explicit, specific, known)
    for name in names:
        node.get_logger().warning(
            f'parameter override {name!r} matches no parameter of this node '
            f'({kind}): ignored (a typo? --help lists the parameters)')
    return names


_DMA_LATENCY_FD = []


def main_thread_priority(priority):
    """Run the calling (main, executor) thread at SCHED_FIFO ``priority``; say what was done."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        demote_other_threads()
        return f'SCHED_FIFO priority {priority} (the executor thread: no sample clock here)'
    except (ValueError, OSError) as exc:
        return (f'cannot use SCHED_FIFO priority {priority}: {exc} (needs root or '
                f'CAP_SYS_NICE, and an rtprio limit: ulimit -r)')


def demote_other_threads():
    """
    Put every thread but the calling one back to SCHED_OTHER if it runs SCHED_FIFO.

    A thread inherits its creator's policy: threads that rclpy or Fast DDS start from
    the FIFO executor thread after it was raised would run FIFO too.  spin_nodes calls
    this again every 0.2 s for the first seconds of a run.  Returns how many it demoted.
    """
    me = threading.get_native_id()
    n = 0
    for tid in (int(t) for t in os.listdir('/proc/self/task')):
        if tid == me:
            continue
        try:
            if os.sched_getscheduler(tid) == os.SCHED_FIFO:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
                n += 1
        except OSError:                 # ended meanwhile, or not ours to change
            pass
    return n


def hold_cpu_dma_latency(us):
    """Request a CPU wake-up latency of ``us`` microseconds for the process's lifetime."""
    import struct
    try:
        fd = os.open('/dev/cpu_dma_latency', os.O_WRONLY)
        os.write(fd, struct.pack('i', int(us)))
    except OSError as exc:
        return f'cannot hold /dev/cpu_dma_latency at {us} us: {exc} (needs root)'
    _DMA_LATENCY_FD.append(fd)      # held open until the process exits
    return f'/dev/cpu_dma_latency held at {us} us'


def process_setup(opts):
    """
    Apply the realtime options of a process; return the lines that say what was done.

    Each setting the OS refuses is reported with the reason and the process goes on.
    """
    import ctypes
    import gc
    out = []
    if opts.cpus:
        try:
            cpus = {int(c) for c in opts.cpus.split(',') if c.strip()}
            # Every thread (rclpy's, Fast DDS's, the executor's); threads started later
            # inherit the mask of the thread that starts them.
            for tid in sorted(int(t) for t in os.listdir('/proc/self/task')):
                try:
                    os.sched_setaffinity(tid, cpus)
                except ProcessLookupError:      # a thread that ended meanwhile
                    pass
            out.append(f'pinned to CPUs {sorted(cpus)}')
        except (ValueError, OSError) as exc:
            out.append(f'cannot pin to CPUs {opts.cpus!r}: {exc}')
    # --rt-priority: the loop thread alone runs SCHED_FIFO (sample_path/loop_thread.py),
    # or the executor's thread in a process without a sample clock (spin_nodes).
    if getattr(opts, 'cpu_dma_latency', None) is not None:
        out.append(hold_cpu_dma_latency(opts.cpu_dma_latency))
    if opts.mlock:
        libc = ctypes.CDLL(None, use_errno=True)
        mcl_current, mcl_future = 1, 2
        if libc.mlockall(mcl_current | mcl_future) == 0:
            out.append('memory locked (mlockall)')
        else:
            err = ctypes.get_errno()
            out.append(f'cannot lock memory: {os.strerror(err)} (ulimit -l, CAP_IPC_LOCK)')
    if opts.gc in ('freeze', 'off'):
        gc.collect()
        gc.freeze()
        if opts.gc == 'off':
            gc.disable()
        out.append(f'garbage collector: {opts.gc}')
    return out


def run_node(node_factory_, prog, description, argv=None, kind=None):
    """ros2/demos-shaped main of one node: init, build, EventsExecutor spin, shutdown."""
    argv, opts = parse_cli(prog, description, argv, kind)
    return spin_nodes([(node_factory_, None, kind or prog)], prog, argv, opts)


def share_time_source(nodes):
    """
    Let the nodes of one process follow /clock through the first node's subscription.

    With use_sim_time every rclpy node subscribes /clock itself: in a composed process
    each sample's /clock would be taken and converted once per node.  The other
    nodes' clocks are attached to the first node's TimeSource (rclpy's own mechanism
    for several clocks) and their own /clock subscriptions dropped; their time is the
    same.  Only when every node uses sim time (one clock_mode per process).
    """
    if len(nodes) < 2 or not all(n.get_parameter('use_sim_time').value for n in nodes):
        return
    first = nodes[0]._time_source     # rclpy keeps a node's TimeSource here
    for node in nodes[1:]:
        node._time_source.detach_node()
        first.attach_clock(node.get_clock())


def _end_rule(nodes):
    """
    Return (stop future, retiring list) of a process hosting ``nodes``.

    A run ends when a node fails (non-zero ``exit_code``) or finishes although it has
    no end of its own (a controller); nodes with an end of their own (``finite_run``:
    the plants and the rig clock after their duration) end it once all of them finished.
    A process hosting the recorder (``records_run``) ends when the recording ends (the
    recorder closes the bag after the plants stopped and the last messages came in);
    the nodes that finished normally before it are retired from the graph
    (``retiring``: closed and destroyed, so that a finished plant's /clock publisher
    goes and a lockstep recorder does not wait for it).
    """
    from rclpy.task import Future
    stop = Future()
    retiring = []
    hosted = [n for n in nodes if getattr(n, 'stop_future', None) is not None]
    ending = [n for n in hosted if getattr(n, 'finite_run', False)]
    recorders = [n for n in hosted if getattr(n, 'records_run', False)]

    def _stand_down():
        # A plant that ends its run as planned: the process's nodes stop watching for
        # samples and references (no watchdog may mistake the end for a fault: the
        # other side of a pair sees its reference stop a moment before its own plant
        # ends).  Called from the plant's finish(), in its thread.
        for other in hosted:
            other.run_ended = True

    for n in ending:
        n.planned_end = _stand_down

    def _check(node):
        if stop.done():
            return
        if node in recorders:
            stop.set_result(True)
        elif getattr(node, 'exit_code', 0) or node not in ending:
            stop.set_result(True)
        elif recorders:
            retiring.append(node)
            if all(n.stop_future.done() for n in ending):
                for rec in recorders:
                    finished = getattr(rec, 'sources_finished', None)
                    if finished is not None:
                        finished()
        elif all(n.stop_future.done() for n in ending):
            stop.set_result(True)
    for n in hosted:
        n.stop_future.add_done_callback(lambda _, n=n: _check(n))
    return stop, retiring


def _retire(executor, nodes, node):
    """Take a finished node out of a running process; return its exit code."""
    for other in nodes:
        leaving = getattr(other, 'node_leaving', None)
        if leaving is not None and other is not node:
            leaving(node)
    executor.remove_node(node)
    nodes.remove(node)
    path = sample_bus.current()
    if path is not None:
        path.forget(node)
    closer = getattr(node, 'close', None)
    if closer is not None:
        closer()
    code = getattr(node, 'exit_code', 0)
    node.destroy_node()
    return code


def _wrap_entities(path, node):
    """Run the callbacks rclpy created without create_* (lifecycle services) on the loop."""
    for srv in node.services:
        srv.callback = path.loop.wrap(srv.callback, 2)


def spin_nodes(factories, prog, argv, opts):
    """
    Host nodes in one process on a sample path until the run ends (_end_rule).

    ``factories``: [(factory, namespace or None, kind)].  The process's DDS
    participant ignores its own endpoints (sample_path/dds_profile.py), the nodes
    exchange their messages by hand-over (sample_path/bus.py), and every callback
    runs on the loop thread (sample_path/loop_thread.py); this thread spins the
    EventsExecutor, which only hands DDS deliveries, timers and services over to it.
    A node "finishes" when its ``stop_future`` is done (a plant after its duration,
    the recorder after its idle time); SIGINT / SIGTERM end the process cleanly.  The
    loop thread stops first (no sample runs while nodes are taken down), then every
    node is closed and destroyed; the exit code is the first non-zero ``exit_code``.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    from ..core.params import ParameterError
    from rclpy.exceptions import ParameterException as RclpyParameterException
    from .ros_args import rcl_error_line
    from .sample_path import dds_profile
    previous = os.environ.get(dds_profile.ENV)
    try:
        profile, profile_note = dds_profile.install()
    except (OSError, ValueError) as exc:
        profile, profile_note = None, f'no in-process hand-over: {exc}'
    try:
        rclpy.init(args=argv)
    except RuntimeError as exc:     # RCLError: rcl refused what parse_cli let through
        dds_profile.restore(profile, previous)
        print(f'{prog}: error: {rcl_error_line(exc)}', file=sys.stderr, flush=True)
        return 2
    failed = []
    path = sample_bus.SamplePath(intra=profile is not None, priority=opts.rt_priority,
                                 on_error=failed.append)
    sample_bus.install(path)
    nodes = path.nodes
    code = 0
    executor = None
    try:
        for factory, namespace, kind in factories:
            nodes.append(factory(namespace=namespace) if namespace else factory())
            if profile is not None:     # the participant exists: the profile was read
                dds_profile.restore(profile, previous)
                profile = None
            warn_unknown_overrides(nodes[-1], argv, kind)
        for node in nodes:          # a node that drives its siblings (rig_clock) finds them
            attach = getattr(node, 'attach', None)
            if attach is not None:
                attach(nodes)
            _wrap_entities(path, node)
            path.adopt(node)
        share_time_source(nodes)
        if nodes and nodes[0].get_parameter('use_sim_time').value:
            path.time_sources.append(nodes[0]._time_source)
        if any(getattr(n, 'lockstep', True) is False for n in nodes):
            path.enable_outbox()
        executor = path.executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        stop, retiring = _end_rule(nodes)
        log = nodes[0].get_logger()
        log.info(f'{prog}: {profile_note}')
        for line in process_setup(opts):
            log.info(f'{prog}: {line}')
        sweep_until = 0.0
        if any(getattr(n, 'runs_sample_clock', False) for n in nodes):
            path.loop.start()
            for node in nodes:
                beside = getattr(node, 'beside_a_loop_thread', None)
                if beside is not None:
                    beside()
            for line in path.loop.notes:
                log.info(f'{prog}: {line}')
        elif opts.rt_priority:
            log.info(f'{prog}: {main_thread_priority(opts.rt_priority)}')
            sweep_until = time.monotonic() + 5.0      # threads started from the FIFO one
        # EventsExecutor.spin() (rclpy 7.1 wheels) never returns and holds the GIL;
        # spinning with a timeout behaves: callbacks run, signals and stop_future end it.
        profile_env = os.environ.get('PNEUMATIC_NODE_PROFILE')
        if profile_env:
            import cProfile
            prof = cProfile.Profile()
            prof.enable()
        cpu0 = time.process_time()
        last_refresh = 0.0
        try:
            while rclpy.ok() and not stop.done() and not failed:
                executor.spin_once(timeout_sec=0.05)
                now = time.monotonic()
                if now - last_refresh > 0.2:
                    last_refresh = now
                    path.refresh_counts()
                    if now < sweep_until:
                        demote_other_threads()
                while retiring:
                    code = code or path.loop.call(_retire, executor, nodes, retiring.pop())
            if failed:
                raise failed[0]
        finally:
            if profile_env:
                prof.disable()
                prof.dump_stats(f'{profile_env}.{prog}.{os.getpid()}.prof')
            if profile_env or os.environ.get('PNEUMATIC_NODE_CPU') == '1':
                print(f'{prog}: spin cpu {time.process_time() - cpu0:.3f} s',
                      file=sys.stderr, flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, ValueError, RclpyParameterException) as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        code = 2
    except Exception:  # noqa: B902 - a callback racing a signal's shutdown of the context
        if rclpy.ok():
            raise
    finally:
        # Cleanup (the recorder closing its bag) must not be cut short by a second signal
        # (a Ctrl-C reaches the process group and the launcher stops every node as well).
        import signal
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        dds_profile.restore(profile, previous)
        # No sample runs while the nodes are taken down: the loop thread goes first.
        path.close()
        # The executor goes next, while its nodes and the context exist: freed after
        # rclpy.try_shutdown (when this frame ends) it crashed the process (SIGSEGV) now
        # and then when stopped soon after start-up.
        if executor is not None:
            for node in list(executor.get_nodes()):
                executor.remove_node(node)
            executor.shutdown()
            del executor
        # Every node closes before any is destroyed, the recorder last: what the others
        # publish while closing is in the bag, and it still reads their parameters.
        for node in sorted(nodes, key=lambda n: getattr(n, 'records_run', False)):
            closer = getattr(node, 'close', None)
            if closer is not None:
                closer()
            code = code or getattr(node, 'exit_code', 0)
        for node in nodes:
            node.destroy_node()
        sample_bus.install(None)
        rclpy.try_shutdown()
        if failed and not code:
            code = 1
    return code
