"""
Helpers of the fault-injection tests (test/test_faults_graph.py).

:class:`GraphProbe` is the test process's own rclpy node (own Context, the run's
domain id, spun in a background thread): it records every valve_command and
duty_cycle of the namespaces it watches (receive time, data, source timestamp) and
every /diagnostics status, publishes on any topic (remembering what it sent, so its
own messages can be told apart from the graph's), sets and gets parameters of
other nodes and calls Trigger services.  :func:`node_processes` finds the node
processes of a run's process group from /proc; :func:`signal_node` stops,
continues or kills one.
"""

import os
import threading
import time

NS_PER_S = 1_000_000_000
#: Duty vector of M1 (every valve closed), the controllers' safe state.
M1 = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
SAFE_VALVES = (0, 0, 0, 0)
#: A message the probe published carries a source stamp within this of the call.
PUBLISH_WINDOW_NS = 50_000_000
EXECUTABLES = ('plant_sim', 'position_controller', 'force_controller', 'pwm_scheduler',
               'reference_generator', 'teleop_coordinator', 'operator_sim', 'bag_recorder',
               'valve_driver')


# --- processes -------------------------------------------------------------------
def _read(path):
    try:
        with open(path, 'rb') as f:
            return f.read()
    except OSError:
        return None


def process_state(pid):
    """Return the /proc state letter of pid (R, S, T, Z, ...) or '' if it is gone."""
    raw = _read(f'/proc/{pid}/stat')
    if raw is None:
        return ''
    # pid (comm) state ...: comm may hold spaces and parentheses, the state follows ')'.
    return raw[raw.rindex(b')') + 2:raw.rindex(b')') + 3].decode()


def alive(pid):
    """Tell whether pid exists and is not a zombie."""
    return process_state(pid) not in ('', 'Z', 'X')


def _pgid(pid):
    try:
        return os.getpgid(pid)
    except OSError:
        return None


def node_of_cmdline(argv):
    """Return the node fqn of a node process's argv (python + module/script), or None."""
    if not argv or os.path.basename(argv[0]) in ('bash', 'sh', 'env', 'timeout'):
        return None
    exe = None
    for i, a in enumerate(argv):
        if a == '--ros-args':
            break
        base = os.path.basename(a)
        if base.startswith('pneumatic_pwm_ctrl.nodes.'):
            base = base.rsplit('.', 1)[1]
        if base in EXECUTABLES:
            exe = base
            break
    if exe is None:
        return None
    ns, name = '/', exe
    for a in argv:
        if a.startswith('__ns:='):
            ns = a.split(':=', 1)[1]
        elif a.startswith('__node:=') or a.startswith('__name:='):
            name = a.split(':=', 1)[1]
    return f"{ns.rstrip('/')}/{name}"


def node_processes(pgid):
    """Return {node fqn: pid} of the live node processes in process group pgid."""
    out = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        pid = int(entry)
        if _pgid(pid) != pgid or not alive(pid):
            continue
        raw = _read(f'/proc/{pid}/cmdline')
        if not raw:
            continue
        fqn = node_of_cmdline([a.decode(errors='replace') for a in raw.split(b'\0') if a])
        if fqn is not None:
            out[fqn] = pid
    return out


def wait_for_processes(pgid, fqns, timeout):
    """Wait until every fqn has a live process in pgid; return {fqn: pid}."""
    deadline = time.monotonic() + timeout
    while True:
        procs = node_processes(pgid)
        if set(fqns) <= set(procs) or time.monotonic() > deadline:
            return procs
        time.sleep(0.1)


# --- diagnostics -----------------------------------------------------------------
class DiagRecord:
    """
    One DiagnosticStatus as received: t (monotonic s), name, level, message, values.

    ``stamp_ns``: the array's header stamp, the node's clock when it published (the
    system clock in realtime, the clock DDS source timestamps use).
    """

    __slots__ = ('t', 'name', 'level', 'message', 'values', 'stamp_ns')

    def __init__(self, t, status, stamp_ns=0):
        self.t = t
        self.stamp_ns = stamp_ns
        self.name = status.name
        lvl = status.level
        self.level = lvl[0] if isinstance(lvl, (bytes, bytearray)) else int(lvl)
        self.message = status.message
        self.values = {kv.key: kv.value for kv in status.values}

    @property
    def faults(self):
        """Return the set of active fault names ('faults' key, comma-separated)."""
        return {f.strip() for f in self.values.get('faults', '').split(',') if f.strip()}

    def count(self, key):
        """Return an integer counter value (0 when absent or not a number)."""
        try:
            return int(float(self.values.get(key, 0)))
        except ValueError:
            return 0

    def __repr__(self):
        """Show the record compactly."""
        return (f'DiagRecord(t={self.t:.3f}, {self.name}, level={self.level}, '
                f'{self.message!r}, faults={self.values.get("faults")!r})')


# --- the probe node ----------------------------------------------------------------
class Received:
    """A recorded message: t (monotonic s at the callback), data, source stamp (ns)."""

    __slots__ = ('t', 'data', 'source_ns', 'probe')

    def __init__(self, t, data, source_ns):
        self.t = t
        self.data = data
        self.source_ns = source_ns
        self.probe = False


class GraphProbe:
    """
    A recording and publishing rclpy node in its own Context on ``domain_id``.

    ``namespaces``: actuator namespaces whose valve_command and duty_cycle are
    recorded (``self.valves[ns]``, ``self.duties[ns]``: lists of :class:`Received`).
    ``self.diags``: every /diagnostics status (:class:`DiagRecord`).
    """

    def __init__(self, domain_id, namespaces):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node('_fault_probe', context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.valves = {ns: [] for ns in namespaces}
        self.duties = {ns: [] for ns in namespaces}
        self.diags = []
        self.sent = {}          # topic -> [(t0_ns, t1_ns, data key)]
        self.watched = {}       # topic -> [(t, stamp ns, value)]
        self._watch_subs = {}
        self._pubs = {}
        self._param_clients = {}
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray, UInt8MultiArray
        for ns in namespaces:
            self.node.create_subscription(
                UInt8MultiArray, f'{ns}/valve_command',
                self._recorder(self.valves[ns], f'{ns}/valve_command'), realtime_qos())
            self.node.create_subscription(
                Float64MultiArray, f'{ns}/duty_cycle',
                self._recorder(self.duties[ns], f'{ns}/duty_cycle'), realtime_qos())
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diag,
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name='fault_probe', daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as exc:  # noqa: B902 - context shut down under the executor
                if self._stop.is_set() or not self.ctx.ok():
                    return
                if 'destruction was requested' in str(exc):
                    continue    # release() destroyed a publisher (its events) mid-wait
                raise

    def _recorder(self, store, topic):
        def callback(msg, info):
            rec = Received(time.monotonic(), tuple(msg.data), info.get('source_timestamp', 0))
            if topic in self.sent:
                rec.probe = self._sent_by_probe(topic, rec.data, rec.source_ns)
            store.append(rec)
        return callback

    def _on_diag(self, msg):
        t = time.monotonic()
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        for st in msg.status:
            self.diags.append(DiagRecord(t, st, stamp_ns))

    def _sent_by_probe(self, topic, data, source_ns):
        """Tell whether (data, source stamp) matches a message this probe published."""
        key = data_key(data)
        with self.lock:
            sent = self.sent.get(topic)
            if not sent:
                return False
            for t0, t1, d in reversed(sent[-2000:]):
                if t0 - 1_000_000 <= source_ns <= t1 + 1_000_000 and d == key:
                    return True
        return False

    def watch(self, topic, msg_type, field=None):
        """Record (receive time, header stamp ns, field(msg)) of topic in self.watched[topic]."""
        store = self.watched.setdefault(topic, [])

        def callback(msg):
            stamp = msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec
            store.append((time.monotonic(), stamp, field(msg) if field else None))
        self._watch_subs[topic] = self.node.create_subscription(msg_type, topic, callback,
                                                                realtime_qos())
        return store

    def unwatch(self, topic):
        """Stop recording topic (what was recorded stays in self.watched)."""
        sub = self._watch_subs.pop(topic, None)
        if sub is not None:
            self.node.destroy_subscription(sub)

    # --- publishing ----------------------------------------------------------------
    def publisher(self, topic, msg_type, qos=None):
        """Return (and keep) a publisher of msg_type on topic (realtime QoS by default)."""
        key = (topic, msg_type)
        if key not in self._pubs:
            self._pubs[key] = self.node.create_publisher(msg_type, topic, qos or realtime_qos())
        return self._pubs[key]

    def release(self, topic):
        """Destroy the publishers this probe keeps on topic (it stops being a publisher)."""
        for key in [k for k in self._pubs if k[0] == topic]:
            self.node.destroy_publisher(self._pubs.pop(key))

    def wait_matched(self, topic, msg_type, count=1, timeout=10.0):
        """Wait until the publisher on topic has ``count`` subscribers; return the count."""
        pub = self.publisher(topic, msg_type)
        deadline = time.monotonic() + timeout
        while pub.get_subscription_count() < count and time.monotonic() < deadline:
            time.sleep(0.05)
        return pub.get_subscription_count()

    def publish(self, topic, msg):
        """Publish msg on topic, remembering the send time and data (multi-arrays)."""
        pub = self.publisher(topic, type(msg))
        if hasattr(msg, 'layout'):
            # Noted before publishing: the probe's own subscription may get the message
            # before publish() returns.  The window allows for a slow publish call.
            t0 = time.time_ns()
            with self.lock:
                self.sent.setdefault(topic, []).append(
                    (t0, t0 + PUBLISH_WINDOW_NS, data_key(msg.data)))
        pub.publish(msg)

    def now_ns(self):
        """Return the probe node's clock (system time) in ns."""
        return self.node.get_clock().now().nanoseconds

    # --- queries -------------------------------------------------------------------
    def graph_valves(self, ns, since=None):
        """Return the valve_command records of ns the graph (not the probe) published."""
        return [r for r in list(self.valves[ns])
                if not r.probe and (since is None or r.t >= since)]

    def graph_duties(self, ns, since=None):
        """Return the duty_cycle records of ns the graph (not the probe) published."""
        return [r for r in list(self.duties[ns])
                if not r.probe and (since is None or r.t >= since)]

    def diag(self, name, since=None):
        """Return the diagnostics records of node fqn ``name`` (received since ``since``)."""
        return [d for d in list(self.diags)
                if d.name == name and (since is None or d.t >= since)]

    def last_diag(self, name):
        """Return the newest diagnostics record of node ``name`` or None."""
        recs = self.diag(name)
        return recs[-1] if recs else None

    def wait_for(self, predicate, timeout, poll=0.02):
        """Poll predicate() until it returns a true value or timeout; return that value."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value or time.monotonic() > deadline:
                return value
            time.sleep(poll)

    # --- parameters and services ------------------------------------------------------
    def _wait_future(self, future, timeout):
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if not future.done():
            future.cancel()
            raise TimeoutError(f'no answer within {timeout} s')
        return future.result()

    def _client(self, fqn):
        from rclpy.parameter_client import AsyncParameterClient
        if fqn not in self._param_clients:
            self._param_clients[fqn] = AsyncParameterClient(self.node, fqn)
        client = self._param_clients[fqn]
        if not client.wait_for_services(timeout_sec=20.0):
            raise TimeoutError(f'{fqn}: no parameter services')
        return client

    def get_parameters(self, fqn, names, timeout=10.0):
        """Return {name: python value} of node fqn's parameters."""
        from rclpy.parameter import parameter_value_to_python
        res = self._wait_future(self._client(fqn).get_parameters(list(names)), timeout)
        return {n: parameter_value_to_python(v) for n, v in zip(names, res.values)}

    def set_parameters(self, fqn, values, timeout=10.0):
        """Set {name: value} on node fqn one by one; return [(successful, reason)]."""
        from rclpy.parameter import Parameter
        params = [Parameter(n, value=v) for n, v in values.items()]
        res = self._wait_future(self._client(fqn).set_parameters(params), timeout)
        return [(r.successful, r.reason) for r in res.results]

    def trigger(self, service, timeout=10.0):
        """Call a std_srvs/Trigger service; return (success, message)."""
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, service)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f'{service}: no such service')
            res = self._wait_future(client.call_async(Trigger.Request()), timeout)
            return res.success, res.message
        finally:
            self.node.destroy_client(client)

    def close(self):
        """Stop spinning, destroy the node and shut the context down."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown(context=self.ctx)


def data_key(data):
    """Return a comparable key of multi-array data (NaN equals NaN here)."""
    return repr(tuple(data))


def realtime_qos():
    """Return the realtime sample-topic QoS of the graph (RELIABLE, KEEP_LAST 50)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                      reliability=ReliabilityPolicy.RELIABLE)


def set_stamp(stamp, t_ns):
    """Write integer ns (may be any int) into a builtin_interfaces/Time, clamped to its range."""
    sec, nsec = divmod(int(t_ns), NS_PER_S)
    stamp.sec = max(-2 ** 31, min(2 ** 31 - 1, sec))
    stamp.nanosec = nsec
