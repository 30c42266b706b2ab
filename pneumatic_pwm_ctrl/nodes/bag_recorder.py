"""
bag_recorder: every topic of the run into a rosbag2 MCAP bag (bag.BagWriter).

Subscribes raw (exact CDR bytes, never deserialised) to every actuator topic of
docs/INTERFACES.md in each namespace of ``namespaces``, plus /clock, /diagnostics
and /parameter_events, from the start, so nothing of sample 0 is missed.
Timestamps: lockstep - every stamp is on the run's clock (simulated time, so the
bag's start and duration are the run's): the message's own header stamp (read
from the CDR bytes), and sample n for the n-th message of an unstamped
per-sample topic (duty_cycle, valve_command, controller_state).  A stamp that is
not on the run's clock gets the latest /clock time the recorder saw (0 before the
first) and is counted as ``restamped``: on /diagnostics and /parameter_events
any stamp ahead of that clock (their stamp is a node's clock at publication, so
a wall-clock stamp from before use_sim_time took effect shows up here), on the
sample topics a stamp more than MAX_LEAD s ahead of it (a wall-clock stamp, e.g.
a hand-published ``header: auto``).  A stamp that cannot be a time (negative
sec, nanosec >= 1e9, too few bytes) also gets that clock and is counted as
``bad_stamps``.  Realtime - receive time.  A message the bag refuses is counted
as ``write_errors``; none of these stops the recorder.

With ``idle_exit`` the recorder closes the bag once no sample topic delivered for
that long (in lockstep: and /clock has no publisher any more, so a chain waiting for
a respawned node is not taken for the end).  On close it logs ``bag closed: N
messages on M topics`` and stores the per-topic counts of what it received as JSON
in custom_data[COUNTS_KEY] (:func:`recorded_counts` reads them back), so the bag
can be checked against what arrived.  The writer thread counts the entries it takes
from the queue: a callback's one ``append`` either queued a message or did not, so a
signal that lands inside a callback cannot leave a count without its message (what
a full queue dropped is ``queue_dropped``).

Ready handshake: with ``wait_for_nodes`` the recorder publishes ``~/ready``
(std_msgs/String, TRANSIENT_LOCAL) once every one of those nodes is in its graph
and every publisher it sees on a recorded topic is matched to its subscription,
held for READY_HOLD s; a plant with ``wait_for_recorder`` starts sample 0 only
then.  Without it, DDS discovery that is seconds late under load (seen: the
recorder matched a scheduler only at sample 1084) loses the first samples.  After
READY_GIVE_UP s it reports ready anyway, naming what is unmatched.

The parameters of every other node in the graph are fetched asynchronously with
the parameter services (list_parameters, get_parameters) as nodes appear, kept up
to date from /parameter_events, and stored with the bag (custom_data and
parameters.yaml) when it closes; those of the nodes in the recorder's own process
are read from them directly.  Nothing here waits on the run.

Two feeds, one writer (nodes/sample_path): in a process that also hosts the loop
(composition ``all``) the nodes' messages reach the recorder by hand-over, as
message objects: it takes a snapshot of each (bag/codecs.py) on the loop
thread; from other processes they come over DDS as raw CDR bytes.  Either way the
entry goes into one bounded queue (``MAX_QUEUED``; past it an entry is dropped and
counted in ``queue_dropped``, the sample is never made to wait) that a writer thread
turns into CDR bytes and writes in batches (bag.BagWriter.write_batch), flushing the
bag every FLUSH_PERIOD s: a SIGKILL of the process loses at most that much of the
record, and the bag reads back (bag/reader.py: ``truncated``).  A message that
another process publishes on a topic the recorder's own process feeds itself is not
the graph's (``outside_inputs: refuse``, sample_path/bus.py): it is recorded on the
hidden topic ``/_outside<topic>`` and counted in custom_data[SET_ASIDE_KEY], so the
report never mixes it into the run (analysis/summary.py names it).
"""

from collections import deque
import importlib
import json
import struct
import sys
import threading
import time

from rclpy.node import Node

from .common import data_qos, NodeBase, SampleTime, set_stamp
from .description import latched_qos
from .params import NodeParams
from .sample_path import bus as sample_bus
from .spin import run_node
from ..bag.reader import OUTSIDE_PREFIX, SET_ASIDE_KEY
from ..bag.writer import BagError, BagWriter
from ..core.loop import graph as graph_spec
from ..core.topics import MESSAGES

_STAMP = struct.Struct('<iI')
META_TOPICS = ('/diagnostics', '/parameter_events')
#: custom_data key of the per-topic counts of the messages received ({topic: n}, JSON).
COUNTS_KEY = 'pneumatic_pwm_ctrl/recorder_counts'
#: The writer thread flushes the bag this often (s): what a SIGKILL can lose at most.
FLUSH_PERIOD = 0.2
#: Entries the writer's queue holds at most (about 20 s of the pair at 500 Hz).
MAX_QUEUED = 200000
#: Lockstep in one process: past HIGH_WATER queued entries the loop waits for the writer
#: until LOW_WATER (simulated time waits; in realtime an entry past MAX_QUEUED is dropped).
HIGH_WATER = 50000
LOW_WATER = 10000
#: Lockstep: the bag closes this long (s) after the clock owner left and data stopped.
LOCKSTEP_QUIET = 0.3
#: Lockstep: the recorder reports its progress at least every this many samples.
PROGRESS_EVERY = 50
NS_PER_S = 1_000_000_000
#: Ready once everything is matched for this long (s): endpoints are discovered one
#: by one, a node's list can be momentarily incomplete.
READY_HOLD = 0.5
#: Report ready anyway after this long (s), naming the unmatched publishers.
READY_GIVE_UP = 60.0
#: Lockstep: a sample-topic stamp this far (simulated s) ahead of the latest /clock
#: the recorder saw is not on the run's clock.  A sample message can lead the
#: recorder's /clock only by delivery order (a reliable repair after a lost
#: datagram: up to Fast DDS's 3 s heartbeat period); wall-clock stamps are ~1.8e9 s.
MAX_LEAD = 10.0


def recorded_counts(custom_data):
    """Return {topic: n} the recorder stored in a bag's custom_data, or None."""
    text = (custom_data or {}).get(COUNTS_KEY)
    if not isinstance(text, str):
        return None
    try:
        counts = json.loads(text)
    except ValueError:
        return None
    return counts if isinstance(counts, dict) else None


def header_stamp_ns(data):
    """
    Return the stamp (ns) in the first 8 bytes after the CDR header, or None.

    None when the bytes are missing or do not form a time: sec < 0 or
    nanosec >= 1e9.
    """
    try:
        sec, nsec = _STAMP.unpack_from(data, 4)
    except struct.error:
        return None
    if sec < 0 or nsec >= NS_PER_S:
        return None
    return sec * NS_PER_S + nsec


def message_class(msgtype):
    """Return the rclpy message class of 'pkg/msg/Name'."""
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


class BagRecorder(NodeBase, Node):
    """The bag_recorder node."""

    #: A process hosting the recorder ends when the recording ends (spin.spin_nodes).
    records_run = True

    def __init__(self, **node_kwargs):
        super().__init__('bag_recorder', **node_kwargs)
        self.setup_common()
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self.p = NodeParams(self, 'bag_recorder')
        path = self.p['bag_path']
        if not path:
            raise ValueError('bag_path is not set')
        mode = self.p['clock_mode']
        self.lockstep = mode == 'lockstep'
        self.clock = SampleTime(self.p.groups['sampling'].period, self.lockstep)
        self.bag = BagWriter(path, {}, flush_period_s=FLUSH_PERIOD)
        self.bag.open()
        self.queue = deque()
        self._writer_stop = threading.Event()
        self._writer = threading.Thread(target=self._write_loop, name='bag_writer',
                                        daemon=True)
        self.set_aside = {}
        self.namespaces = ['/' + ns.strip().strip('/') for ns in
                           self.p['namespaces'].split(',') if ns.strip()]
        qos = data_qos(mode)
        topics = {}
        latched = set()
        for m in MESSAGES.values():     # core/topics.py: what is recorded, and how
            if not m.recorded:
                continue
            for name in ([f'{ns}/{m.name}' for ns in self.namespaces] if m.actuator
                         else [m.name]):
                topics[name] = (m.type, m.stamp == 'none')
                if m.stamp == 'latched':
                    latched.add(name)
        topics['/parameter_events'] = (graph_spec.PEV, False)
        self.counts = {}            # per topic: messages seen by the callbacks (stamping)
        self.queued = {}            # per topic: entries the writer took (COUNTS_KEY)
        self.latest = {}            # lockstep sample topic -> the latest stamp recorded (ns)
        self.subs = {}
        self._run_clock = [0]     # lockstep: the latest /clock time received (ns)
        meta_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for topic, (msgtype, unstamped) in topics.items():
            self.counts[topic] = 0
            raw_cb, local_cb = self._make_callbacks(topic, msgtype, unstamped,
                                                    topic in META_TOPICS, topic in latched)
            meta = topic in META_TOPICS
            self.subs[topic] = self.sample_subscription(
                message_class(msgtype), topic, raw_cb,
                latched_qos() if topic in latched else meta_qos if meta else qos,
                shared=meta, raw=True, local_callback=local_cb,
                on_outside=self._make_outside(topic, msgtype))
        self.sample_subscription(ParameterEvent, '/parameter_events', self._on_param_event,
                                 meta_qos, shared=True)
        self.params = {}
        self._asked = set()
        self._param_clients = {}
        self._last_data = None
        self._clock_seen = False        # lockstep: the clock owner's /clock was matched
        steady = self._steady()
        self.create_timer(1.0, self._discover, clock=steady)
        if self.p['idle_exit'] > 0:
            self.create_timer(0.2, self._idle_check, clock=steady)
        self.wait_nodes = [n.strip() for n in self.p['wait_for_nodes'].split(',')
                           if n.strip()]
        self._ready_timer = None
        self._matched_since = None
        self._ready_started = time.monotonic()
        if self.wait_nodes:
            from rclpy.qos import DurabilityPolicy
            from std_msgs.msg import String
            self._ready_pub = self.sample_publisher(
                String, '~/ready', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                              durability=DurabilityPolicy.TRANSIENT_LOCAL),
                latched=True)
            self._ready_timer = self.create_timer(0.1, self._ready_check, clock=steady)
        self.counters.update(messages=0, bad_stamps=0, restamped=0, write_errors=0,
                             queue_dropped=0, set_aside=0)
        # Lockstep: report how far every sample topic has delivered (recorder_progress).
        self._progress_pub = None
        self._progress_sent = -1
        if self.lockstep:
            from rosgraph_msgs.msg import Clock
            self._progress_pub = self.sample_publisher(
                Clock, '~/progress', QoSProfile(depth=10,
                                                reliability=ReliabilityPolicy.RELIABLE))
            self._progress_msg = Clock()
            self.create_timer(0.05, self._report_progress, clock=steady)
        self._writer.start()

    @staticmethod
    def _steady():
        from rclpy.clock import Clock, ClockType
        return Clock(clock_type=ClockType.STEADY_TIME)

    def _make_callbacks(self, topic, msgtype, unstamped, meta, latched=False):
        """
        Return (raw DDS callback, hand-over callback) of one recorded topic.

        Both stamp the message as the module docstring says and queue it for the
        writer thread: raw bytes as they are, a handed-over message as a snapshot.
        A latched topic (the robot description: no header, published once) gets the
        run's clock when it arrives.
        """
        queue = self.queue
        counts = self.counts
        counters = self.counters
        lockstep = self.lockstep
        dt_ns = self.clock.dt_ns
        clock = self.get_clock()
        run_clock = self._run_clock
        is_clock = topic == '/clock'
        max_lead_ns = int(MAX_LEAD * NS_PER_S)
        c = None
        stamped_snapshot = False
        latest = self.latest
        track = lockstep and not meta and not latched
        every = PROGRESS_EVERY * dt_ns

        def stamp(n, t_ns):
            if not lockstep:
                return clock.now().nanoseconds
            if latched:
                return run_clock[0]
            if unstamped:
                return n * dt_ns
            now = run_clock[0]
            if t_ns is None:
                counters['bad_stamps'] += 1
                self.get_logger().warning(f'{topic}: unusable header stamp, recorded at the '
                                          'run clock', throttle_duration_sec=1.0)
                return now
            if is_clock and t_ns <= now + max_lead_ns:
                run_clock[0] = max(now, t_ns)
            elif t_ns > now + (0 if meta else max_lead_ns):
                counters['restamped'] += 1
                return now
            return t_ns

        def put(entry):
            if len(queue) >= MAX_QUEUED:
                counters['queue_dropped'] += 1
                return
            queue.append(entry)
            counters['messages'] += 1
            if not (meta or latched):
                self._last_data = time.monotonic()

        def raw(data):
            n = counts[topic]
            counts[topic] = n + 1
            t_ns = None if (unstamped or latched or not lockstep) else header_stamp_ns(data)
            t_ns = stamp(n, t_ns)
            put((topic, msgtype, t_ns, None, data))
            if track:
                latest[topic] = t_ns
                if is_clock and t_ns % every == 0:
                    self._report_progress()

        def local(msg):
            nonlocal c, stamped_snapshot
            if c is None:
                from .sample_path.generic import codec, GenericCodec
                c = codec(msgtype)
                stamped_snapshot = not isinstance(c, GenericCodec)
            snap = c.snapshot(msg)
            n = counts[topic]
            counts[topic] = n + 1
            t_ns = None
            if lockstep and not unstamped and not latched:
                if stamped_snapshot:
                    sec, nsec = snap[0], snap[1]
                    t_ns = sec * NS_PER_S + nsec if sec >= 0 and nsec < NS_PER_S else None
                else:
                    t_ns = header_stamp_ns(snap)
            t_ns = stamp(n, t_ns)
            put((topic, msgtype, t_ns, c, snap))
            if track:
                latest[topic] = t_ns
                if len(queue) > HIGH_WATER:
                    self._let_the_writer_catch_up()
        return raw, local

    def _let_the_writer_catch_up(self):
        """Lockstep in one process: hold the loop (simulated time) until the writer caught up."""
        queue = self.queue
        while len(queue) > LOW_WATER and self._writer.is_alive():
            time.sleep(0.001)

    def _report_progress(self):
        """Publish the sample up to which every recorded sample topic delivered."""
        if self._progress_pub is None or not self.latest:
            return
        t_ns = min(self.latest.values())
        if t_ns <= self._progress_sent:
            return
        self._progress_sent = t_ns
        set_stamp(self._progress_msg.clock, t_ns)
        self._progress_pub.publish(self._progress_msg)

    def _make_outside(self, topic, msgtype):
        """Return the callback that records what an outsider sent on an in-process edge."""
        hidden = OUTSIDE_PREFIX + topic

        def outside(data):
            self.counters['set_aside'] += 1
            entry = self.set_aside.setdefault(topic, {'messages': 0, 'publishers': []})
            entry['messages'] += 1
            if entry['messages'] == 1 or entry['messages'] % 1000 == 0:
                path = sample_bus.current()
                mine = {n.get_fully_qualified_name() for n in path.nodes} if path else set()
                names = {f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                         for i in self.get_publishers_info_by_topic(topic)} - mine
                entry['publishers'] = sorted(set(entry['publishers']) | names)
            t_ns = self._run_clock[0] if self.lockstep else self.get_clock().now().nanoseconds
            if len(self.queue) < MAX_QUEUED:
                self.queue.append((hidden, msgtype, t_ns, None, data))
        return outside

    # --- the writer thread --------------------------------------------------------
    def _write_loop(self):
        """Turn queued entries into CDR bytes and write them in batches."""
        queue = self.queue
        queued = self.queued
        bag = self.bag
        conns = {}
        while True:
            stopping = self._writer_stop.wait(0.02)
            batch = []
            while queue:
                topic, msgtype, t_ns, c, data = queue.popleft()
                queued[topic] = queued.get(topic, 0) + 1
                conn = conns.get(topic)
                try:
                    if conn is None:
                        conn = conns[topic] = bag.connection(topic, msgtype)
                    batch.append((conn, t_ns, c.cdr(data) if c is not None else bytes(data)))
                except (BagError, ValueError, TypeError) as exc:
                    self.counters['write_errors'] += 1
                    self._log_write_error(topic, exc)
                if len(batch) >= 2000:
                    self._write_batch(batch)
                    batch = []
            self._write_batch(batch)
            if stopping:
                return

    def _write_batch(self, batch):
        try:
            self.bag.write_batch(batch)
        except BagError as exc:
            self.counters['write_errors'] += len(batch)
            self._log_write_error('(batch)', exc)

    def _log_write_error(self, topic, exc):
        try:
            self.get_logger().error(f'{topic}: not recorded: {exc}',
                                    throttle_duration_sec=1.0)
        except Exception:  # noqa: B902 - the context may be down at the end
            print(f'bag_recorder: {topic}: not recorded: {exc}', file=sys.stderr)

    # --- ready handshake ---------------------------------------------------------
    def unmatched(self):
        """Return what keeps the recorder from being ready ([] when it is)."""
        names = {f"{ns.rstrip('/')}/{n}" for n, ns in self.get_node_names_and_namespaces()}
        missing = [f'node {n}' for n in self.wait_nodes if n not in names]
        if missing:
            return missing
        out = []
        for fqn in self.wait_nodes:
            ns, _, name = fqn.rpartition('/')
            pubs = self.get_publisher_names_and_types_by_node(name, ns or '/')
            if not pubs:
                out.append(f'publishers of {fqn}')
        for topic, sub in self.subs.items():
            if topic in META_TOPICS:
                continue
            seen = self.count_publishers(topic)
            if sub.get_publisher_count() < seen:
                out.append(f'{topic} ({sub.get_publisher_count()} of {seen} publishers)')
        return out

    def _ready_check(self):
        from std_msgs.msg import String
        waiting = self.unmatched()
        now = time.monotonic()
        if waiting:
            self._matched_since = None
            if now - self._ready_started < READY_GIVE_UP:
                self.get_logger().info(f'waiting to match: {", ".join(waiting)}',
                                       throttle_duration_sec=5.0)
                return
            text = f'ready without: {", ".join(waiting)}'
            self.get_logger().warning(text)
        else:
            if self._matched_since is None:
                self._matched_since = now
            path = sample_bus.current()
            local = path is not None and path.intra and all(path.hosts(n)
                                                            for n in self.wait_nodes)
            if now - self._matched_since < READY_HOLD and not local:
                return          # DDS discovery settles; handed-over edges need not
            n = sum(sub.get_publisher_count() for t, sub in self.subs.items()
                    if t not in META_TOPICS)
            text = f'ready: {n} publishers matched'
            self.get_logger().info(text)
        self._ready_timer.cancel()
        self._ready_pub.publish(String(data=text))

    # --- parameters --------------------------------------------------------------
    def _discover(self):
        """Ask every new node in the graph for its parameters (asynchronously)."""
        from rclpy.parameter_client import AsyncParameterClient
        me = self.get_fully_qualified_name()
        path = sample_bus.current()
        for name, ns in self.get_node_names_and_namespaces():
            fqn = f"{ns.rstrip('/')}/{name}"
            if fqn == me or fqn in self._asked or name.startswith('_'):
                continue
            if path is not None and path.intra and path.hosts(fqn):
                continue        # read directly at close (its services are not matched here)
            client = self._param_clients.get(fqn)
            if client is None:
                client = self._param_clients[fqn] = AsyncParameterClient(self, fqn)
            if client.services_are_ready():
                self._asked.add(fqn)
                self._ask(fqn, client)

    def _ask(self, fqn, client):
        from rclpy.parameter import parameter_value_to_python

        def got_values(future, names):
            res = future.result()
            if res is not None:
                self.params[fqn] = {n: parameter_value_to_python(v)
                                    for n, v in zip(names, res.values)}

        def got_names(future):
            res = future.result()
            if res is not None:
                names = sorted(res.result.names)
                client.get_parameters(names).add_done_callback(
                    lambda f: got_values(f, names))

        client.list_parameters().add_done_callback(got_names)

    def _on_param_event(self, event):
        from rclpy.parameter import parameter_value_to_python
        store = self.params.get(event.node)
        if store is None:
            return
        for p in list(event.new_parameters) + list(event.changed_parameters):
            store[p.name] = parameter_value_to_python(p.value)
        for p in event.deleted_parameters:
            store.pop(p.name, None)

    # --- end ---------------------------------------------------------------------
    def _idle_check(self):
        """
        Close the bag after ``idle_exit`` s without sample data (the run is over).

        In lockstep a stalled chain is not the end while the clock owner is still in
        the graph: a controller being respawned (--respawn) may take longer than
        ``idle_exit`` to rejoin; once the owner has left (its /clock publisher, seen
        before, is gone) and LOCKSTEP_QUIET s passed without sample data (latched
        topics arrive before any sample and do not count), the run is over: a lockstep plant
        ends only after the recorder took its last sample (recorder_progress.py).
        """
        if self._last_data is None:
            return
        quiet = time.monotonic() - self._last_data
        if self.lockstep:
            if self.count_publishers('/clock') > 0:
                self._clock_seen = True
                return
            if not self._clock_seen:
                return          # the owner has not come yet (a node started later)
            if quiet > min(LOCKSTEP_QUIET, self.p['idle_exit']):
                self.get_logger().info('the clock owner has left and every sample is in: '
                                       'closing the bag')
                self.finish()
            return
        if quiet > self.p['idle_exit']:
            self.get_logger().info(f'no data for {self.p["idle_exit"]} s: closing the bag')
            self.finish()

    def diagnostic_values(self):
        """Counters plus the number of nodes whose parameters are held."""
        out = super().diagnostic_values()
        out['nodes_with_parameters'] = len(self.params)
        return out

    def diagnostic_level(self):
        """Return (level, message): WARN when stamps were replaced or writes failed."""
        if self.counters['write_errors']:
            return 1, 'messages not recorded'
        if self.counters['bad_stamps']:
            return 1, 'unusable stamps replaced by the run clock'
        return super().diagnostic_level()

    def queued_counts(self):
        """Return {topic: n} the writer took from the queue (recorded; after its join)."""
        return {t: n for t, n in sorted(self.queued.items()) if n}

    def beside_a_loop_thread(self):
        """
        Rewrite metadata.yaml every 2 s only: the process runs a sample clock too.

        Its rewrite holds the interpreter a few milliseconds, which the loop thread
        would wait for; the MCAP data itself is still flushed every FLUSH_PERIOD s.
        """
        self.bag.metadata_period_s = 2.0

    def sources_finished(self):
        """
        Every node with an end of its own in this process finished (spin._end_rule).

        When every node of the run lives in this process (composition ``all``),
        nothing more can come: close the bag now instead of after ``idle_exit``.
        """
        path = sample_bus.current()
        if path is not None and self.wait_nodes and all(path.hosts(n) for n in self.wait_nodes):
            self.get_logger().info('every node of the run is in this process and the run '
                                   'ended: closing the bag')
            self.finish()

    def node_leaving(self, node):
        """Keep the parameters of a node of this process that is retired before the end."""
        fqn = node.get_fully_qualified_name()
        if fqn not in self.params:
            self.params[fqn] = {n: p.value for n, p in node._parameters.items()}

    def _local_parameters(self):
        """Return {fqn: {name: value}} of the other nodes in this process."""
        path = sample_bus.current()
        out = {}
        if path is None or not path.intra:
            return out
        for node in path.nodes:
            if node is self:
                continue
            try:
                fqn = node.get_fully_qualified_name()
                if fqn not in self.params:
                    out[fqn] = {n: p.value for n, p in node._parameters.items()}
            except Exception:  # noqa: B902 - a node already destroyed
                continue
        return out

    def close(self):
        """Write what is queued, store the parameters and counts, close the bag."""
        if self.bag.closed:
            return
        self._writer_stop.set()
        self._writer.join(30.0)
        counts = self.queued_counts()
        mine = dict(self.p.values)
        params = dict(self._local_parameters())
        params.update(self.params)
        params[self.get_fully_qualified_name()] = mine
        try:
            try:
                self.bag.set_parameters(params)
            finally:
                self.bag.set_custom_data(COUNTS_KEY, json.dumps(counts))
                if self.set_aside:
                    self.bag.set_custom_data(SET_ASIDE_KEY, json.dumps(self.set_aside))
        finally:
            self.bag.close()
        total = sum(counts.values())
        text = f'bag closed: {total} messages on {len(counts)} topics'
        keys = ('bad_stamps', 'restamped', 'write_errors', 'queue_dropped', 'set_aside')
        extra = {k: self.counters[k] for k in keys if self.counters[k]}
        if extra:
            text += ' (' + ', '.join(f'{k} {v}' for k, v in extra.items()) + ')'
        if self.context.ok():
            self.get_logger().info(text)
        else:   # stopped by a signal: no /rosout any more, the console only
            print(f'[INFO] [{time.time():.9f}] [{self.get_logger().name}]: {text}',
                  file=sys.stderr, flush=True)


def main(argv=None):
    """Run the bag_recorder node."""
    return run_node(BagRecorder, 'bag_recorder', __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    sys.exit(main())
