"""
Start-up handshake of a plant: sample 0 waits until the graph it needs is up.

:class:`StartupGate` checks every 0.1 s (steady clock) that the nodes named in
``wait_for_nodes`` are in the graph, that the named endpoints have a counterpart
(the plant's sensors a subscriber, its inputs a publisher), and (``wait_for_recorder``)
that the bag recorder reported ``<recorder>/ready`` (it matched every publisher of
the run); then it waits ``startup_delay`` more and calls ``on_ready``.  While it waits
it logs what it waits for, by name, every 5 s.  The settle time is for DDS discovery:
when every node waited for lives in the plant's own process (a composed run, where
the messages are handed over, nodes/sample_path), there is nothing to settle and
sample 0 follows at once.  A command topic whose publisher DDS has not yet named
(nodes/command_guard.py, ``pending``) is waited for as well.
"""

import time

from .sample_path import bus as sample_bus


class StartupGate:
    """Call ``on_ready()`` once the graph a plant needs is up and settled."""

    def __init__(self, node, wait_nodes, recorder, settle, publishers, subscriptions,
                 on_ready, guards=()):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String
        self.node = node
        self.wait_nodes = [n.strip() for n in wait_nodes.split(',') if n.strip()]
        self.recorder = recorder.strip().rstrip('/')
        self.recorder_ready = not self.recorder
        self.settle = settle
        self.publishers = publishers          # publisher objects that need a subscriber
        self.subscriptions = subscriptions    # topic names that need a publisher
        self.on_ready = on_ready
        self.guards = list(guards)
        self._up_at = None
        if self.recorder:
            node.sample_subscription(
                String, f'{self.recorder}/ready', self._on_recorder_ready,
                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._timer = node.steady_timer(0.1, self._check)

    def _on_recorder_ready(self, msg):
        if not self.recorder_ready:
            self.recorder_ready = True
            self.node.get_logger().info(f'{self.recorder}: {msg.data}')

    def missing(self):
        """Return what the plant still waits for (node names, topics), by name."""
        node = self.node
        names = {f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()}
        out = [n for n in self.wait_nodes if n not in names]
        if not self.recorder_ready:
            out.append(f'{self.recorder}/ready')
        out += [f'a subscriber of {p.topic_name}' for p in self.publishers
                if p.get_subscription_count() == 0]
        out += [f'a publisher of {t}' for t in self.subscriptions
                if node.count_publishers(t) == 0]
        for g in self.guards:
            g.check()
            if g.pending:
                out.append(f'the node name of a publisher of {g.topic}')
        return out

    def all_local(self):
        """Tell whether every node waited for (and the recorder) is in this process."""
        path = sample_bus.current()
        if path is None or not path.intra:
            return False
        names = self.wait_nodes + ([self.recorder] if self.recorder else [])
        return all(path.hosts(n) for n in names)

    def _check(self):
        missing = self.missing()
        if missing:
            self._up_at = None
            self.node.get_logger().info(f'waiting for {", ".join(missing)}',
                                        throttle_duration_sec=5.0)
            return
        now = time.monotonic()
        if self._up_at is None:
            self._up_at = now
        if now - self._up_at < self.settle and not self.all_local():
            return
        self._timer.cancel()
        self.node.destroy_timer(self._timer)
        path = sample_bus.current()
        if path is not None:
            path.refresh_counts()   # who listens in other processes, exactly, at sample 0
        self.on_ready()
