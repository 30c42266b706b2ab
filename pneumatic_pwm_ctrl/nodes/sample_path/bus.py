"""
The in-process hand-over: a publish reaches this process's subscriptions as a call.

rclcpp's intra-process manager, built for rclpy: :class:`SamplePath` is one
process's table of topics (:class:`Route`: the publishers and subscriptions of one
resolved topic name that live in this process).  A publish on an
:class:`IntraPublisher` calls every local subscription's callback with the message
object itself, in the publisher's thread (the loop thread), before ``publish``
returns: no serialization, no DDS, no executor.  DDS carries the message only when a
subscriber outside the process is matched (the publisher's DDS
``get_subscription_count()``, which counts only other processes because the
participant ignores its own endpoints, dds_profile.py); on the realtime path that
publish goes through the outbox (outbox.py), so the loop thread never waits for DDS.

Every endpoint is still a real rclpy endpoint: ``ros2 node info``, ``ros2 topic
info``, ``ros2 topic echo`` and ``ros2 topic hz`` see the same graph as with one process
per node, and a subscription still receives what other processes publish.  Whether
an outside publisher may drive an input that this process feeds itself is the node
parameter ``outside_inputs``: ``refuse`` (the default: only the graph's own node
drives the edge; what arrives from elsewhere is set aside, counted per topic and its
publishers named on /diagnostics, :meth:`SamplePath.outside_report`) or ``accept``
(ROS's usual rule: a valid message from any publisher is taken as well, and the
command topics' source guard then holds the safe state while a foreign publisher
exists, nodes/command_guard.py).  Inputs that no node of the process produces always
come over DDS, as before.

The hand-over contract: a subscriber must take what it needs from the message
during its callback (the publisher refills the same object next sample); keeping it
takes a snapshot (bag/codecs.py).  A callback may publish in turn (the chain of a sample
runs as nested calls, at most ``MAX_DEPTH`` deep) and a node may be re-entered: a plant
receives its valve command while it publishes its sensors; the lockstep protocol runs
its own next sample as a continuation, not as a nested call (core/loop/lockstep.py).
Latched topics (transient local, depth 1: the recorder's ready flag) keep their last
message for a local subscription that comes later, and always go to DDS too, for a
subscriber in another process that DDS matches later.
"""

import copy

from .loop_thread import LoopThread

#: The deepest nesting of hand-overs a sample's chain may reach.
MAX_DEPTH = 32
#: A /clock published in the process sets its nodes' ROS time (their TimeSource)
#: every this many samples: ROS time in a lockstep process runs in steps of up to
#: 10 ms of simulated time (the nodes' sample logic reads the messages' stamps, not
#: the ROS clock; diagnostics stamps and timers on ROS time see the steps).
CLOCK_EVERY = 5

OUTSIDE_POLICIES = ('refuse', 'accept')

_CURRENT = None


def current():
    """Return the process's SamplePath, or None (nodes built outside spin_nodes)."""
    return _CURRENT


def install(path):
    """Make ``path`` the process's SamplePath (None removes it)."""
    global _CURRENT
    _CURRENT = path


class Route:
    """The local publishers and subscriptions of one resolved topic."""

    __slots__ = ('topic', 'publishers', 'subscriptions', 'latched')

    def __init__(self, topic):
        self.topic = topic
        self.publishers = []
        self.subscriptions = []
        self.latched = None


class SamplePath:
    """
    One process's in-process transport and its loop thread.

    ``intra``: the process's DDS participant ignores its own endpoints (dds_profile);
    without it nothing is handed over (every message over DDS, as before).
    ``realtime``: publishes to other processes go through the outbox thread.
    ``priority``: SCHED_FIFO priority of the loop thread (None: normal).
    """

    def __init__(self, intra=True, realtime=False, priority=None, on_error=None):
        self.intra = intra
        self.realtime = realtime
        self.routes = {}
        self.loop = LoopThread(priority=priority, on_error=on_error)
        self.outbox = None
        if realtime:
            self.enable_outbox()
        self.time_sources = []       # rclpy TimeSources fed by a local /clock publish
        self.executor = None         # the process's executor (spin_nodes sets it)
        self.depth = 0
        self.nodes = []
        self.outside = {}            # topic -> count of messages set aside

    def enable_outbox(self):
        """Publish to other processes from the outbox thread (the realtime path)."""
        if self.outbox is None and self.intra:
            from .outbox import Outbox
            self.realtime = True
            self.outbox = Outbox()
            self.loop.after_cycle.append(self.outbox.release)

    def defer(self, fn):
        """Run fn after what else waits: on the loop thread, or as an executor task."""
        if self.loop.active:
            self.loop.post(fn)
        elif self.executor is not None:
            self.executor.create_task(fn)
        else:
            fn()

    def route(self, topic):
        """Return the Route of a resolved topic name."""
        r = self.routes.get(topic)
        if r is None:
            r = self.routes[topic] = Route(topic)
        return r

    def hosts(self, fqn):
        """Tell whether the node ``fqn`` (/ns/name) lives in this process."""
        return any(n.get_fully_qualified_name() == fqn for n in self.nodes)

    def local_producer(self, topic):
        """Tell whether a node of this process publishes ``topic`` (resolved name)."""
        r = self.routes.get(topic)
        return bool(r and r.publishers)

    # --- endpoints ---------------------------------------------------------------
    def publisher(self, node, msg_type, topic, qos, latched=False):
        """Return an IntraPublisher for ``node`` (an rclpy publisher underneath)."""
        if not self.intra:
            return node.create_publisher(msg_type, topic, qos)
        from rclpy.event_handler import PublisherEventCallbacks
        made = []
        events = PublisherEventCallbacks(matched=lambda info: made and made[0]._matched(info))
        pub = node.create_publisher(msg_type, topic, qos, event_callbacks=events)
        made.append(IntraPublisher(self, pub, msg_type, latched, node))
        return made[0]

    def adopt(self, node):
        """Hand over what rclpy itself publishes for a node (its /parameter_events)."""
        if not self.intra:
            return
        from rcl_interfaces.msg import ParameterEvent
        pub = getattr(node, '_parameter_event_publisher', None)
        if pub is not None and not isinstance(pub, IntraPublisher):
            node._parameter_event_publisher = IntraPublisher(self, pub, ParameterEvent,
                                                             node=node)

    def refresh_counts(self):
        """Re-read every publisher's count of subscribers in other processes."""
        for r in list(self.routes.values()):
            for p in list(r.publishers):
                try:
                    p.external = p.pub.get_subscription_count()
                except Exception:  # noqa: B902 - InvalidHandle: its node was just destroyed
                    p.external = 0

    def forget(self, node):
        """Drop a node's endpoints from the routes (it is retired before the end)."""
        for r in self.routes.values():
            r.publishers = [p for p in r.publishers if p.node is not node]
            r.subscriptions = [s for s in r.subscriptions if s.node is not node]

    def subscription(self, node, msg_type, topic, callback, qos, outside='refuse',
                     raw=False, local_callback=None, on_outside=None, **kwargs):
        """Return an IntraSubscription for ``node`` (an rclpy subscription underneath)."""
        if outside not in OUTSIDE_POLICIES:
            raise ValueError(f'outside_inputs {outside!r}: use {" or ".join(OUTSIDE_POLICIES)}')
        if not self.intra:
            return node.create_subscription(msg_type, topic, callback, qos, raw=raw, **kwargs)
        return IntraSubscription(self, node, msg_type, topic, callback, qos, outside, raw,
                                 local_callback, on_outside, kwargs)

    # --- delivery ----------------------------------------------------------------
    def hand_over(self, subscriptions, msg):
        """Call every local subscription with ``msg`` (nested at most MAX_DEPTH)."""
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                raise RuntimeError(f'hand-over nested {MAX_DEPTH} deep: a publish loop '
                                   'between nodes of this process')
            for sub in subscriptions:
                sub.local(msg)
        finally:
            self.depth -= 1

    def set_aside(self, sub):
        """Count a message from another process on an edge this process feeds itself."""
        self.outside[sub.topic_name] = self.outside.get(sub.topic_name, 0) + 1

    def outside_report(self, node):
        """Return {'outside: TOPIC': 'N set aside (publishers)'} for /diagnostics."""
        out = {}
        for topic, n in sorted(self.outside.items()):
            names = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                            for i in node.get_publishers_info_by_topic(topic)}
                           - {n_.get_fully_qualified_name() for n_ in self.nodes})
            out[f'outside: {topic}'] = f'{n} set aside' + (
                f' (from {", ".join(names)})' if names else '')
        return out

    def close(self):
        """
        Stop the loop thread and the outbox (which publishes what it holds first).

        A lockstep recorder in another process keeps up through its progress reports
        (nodes/recorder_progress.py): no plant finishes before it took the last sample.
        """
        self.loop.stop()
        if self.outbox is not None:
            self.outbox.stop()


class IntraPublisher:
    """A publisher whose local subscribers get the message by hand-over."""

    def __init__(self, path, pub, msg_type, latched=False, node=None):
        self.path = path
        self.node = node
        self.external = pub.get_subscription_count()   # subscriptions in other processes
        self.pub = pub
        self.topic_name = pub.topic_name
        self.route = path.route(self.topic_name)
        self.route.publishers.append(self)
        self.msg_type = msg_type
        self._codec = None
        self.latched = latched
        self.loop = path.loop
        self.is_clock = self.topic_name == '/clock'
        self._clock_n = CLOCK_EVERY - 1      # the first /clock sets the time
        self.dds_published = 0

    def publish(self, msg):
        """Hand ``msg`` to the local subscriptions; to DDS if another process listens."""
        route = self.route
        if self.latched:
            route.latched = copy.deepcopy(msg)
        if self.is_clock:
            self._clock_n += 1
            if self._clock_n >= CLOCK_EVERY:
                self._clock_n = 0
                for ts in self.path.time_sources:
                    ts.clock_callback(msg)
        if route.subscriptions:
            self.path.hand_over(route.subscriptions, msg)
        if self.external or self.latched:
            self.dds_published += 1
            outbox = self.path.outbox
            if outbox is not None and self.loop.on_loop():
                c = self.codec
                outbox.put(self.pub, c, c.snapshot(msg))
            else:
                self.pub.publish(msg)

    @property
    def codec(self):
        """Return the codec of the message type (generic.py; imported on first use)."""
        if self._codec is None:
            from .generic import codec
            self._codec = codec(self.msg_type)
        return self._codec

    def _matched(self, info):
        """DDS matched or unmatched a subscriber in another process (executor thread)."""
        self.external = info.current_count

    def get_subscription_count(self):
        """Return the matched subscriptions: this process's and the others'."""
        self.external = self.pub.get_subscription_count()
        return len(self.route.subscriptions) + self.external

    def destroy(self, node):
        """Remove the publisher from the route and destroy the rclpy publisher."""
        if self in self.route.publishers:
            self.route.publishers.remove(self)
        node.destroy_publisher(self.pub)


class IntraSubscription:
    """A subscription fed by hand-over from local publishers and by DDS from others."""

    def __init__(self, path, node, msg_type, topic, callback, qos, outside, raw,
                 local_callback, on_outside, kwargs):
        self.path = path
        self.node = node
        self.callback = callback
        self.on_outside = on_outside
        self.local = local_callback or callback
        self.outside = outside
        self.sub = node.create_subscription(msg_type, topic, self._from_dds, qos, raw=raw,
                                            **kwargs)
        self.topic_name = self.sub.topic_name
        self.route = path.route(self.topic_name)
        self.route.subscriptions.append(self)
        self.set_aside = 0
        if self.route.latched is not None:
            path.loop.post(self.local, self.route.latched)

    def _from_dds(self, msg):
        """Take a message from another process (on the loop thread: NodeBase wraps it)."""
        if self.outside == 'refuse' and self.route.publishers:
            self.set_aside += 1
            self.path.set_aside(self)
            if self.on_outside is not None:
                self.on_outside(msg)
            return
        self.callback(msg)

    def get_publisher_count(self):
        """Return the matched publishers: this process's and the others'."""
        return len(self.route.publishers) + self.sub.get_publisher_count()

    def destroy(self, node):
        """Remove the subscription from the route and destroy the rclpy subscription."""
        if self in self.route.subscriptions:
            self.route.subscriptions.remove(self)
        node.destroy_subscription(self.sub)
