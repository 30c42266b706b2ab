"""
Who publishes a command topic: a second publisher is a fault, and the safe state holds.

DDS security is not available in these wheels, and rclpy's message info carries no
publisher identity, so a receiver cannot tell one publisher's messages from
another's when they come over DDS.  What the graph API does tell is who publishes:
:class:`CommandSourceGuard` watches the publishers of one command topic (duty_cycle at
the scheduler, valve_command at the plant and the valve driver), on every match event
and once a second, and while any publisher other than the node's own command source
is matched it raises the fault ``foreign_publisher`` (ERROR on /diagnostics, naming
it) and the node acts on no command (the valve side applies M1, the scheduler sends
valves 0000).  The own source is the ``command_source`` parameter (the launcher sets it
from the loop's wiring: the scheduler of the namespace, the controller of the
namespace); empty, the first publisher seen is bound.  A respawned source keeps its
name, so it is bound again; once only the own source publishes, the fault clears.

Two refinements:

* A publisher whose node DDS has not named yet (``_NODE_NAME_UNKNOWN_``: its endpoint
  was discovered before its node's graph information, seen at start-up when every
  node has its own process) is *pending*, not foreign: no fault, but while it is
  pending the node acts on no command either (it could be an outsider), and the
  plant's start-up waits for it (nodes/startup.py).  Still unnamed after
  ``PENDING_GRACE`` s, it counts as foreign.
* When the command comes by hand-over from a node of the same process and the node's
  ``outside_inputs`` is ``refuse`` (nodes/sample_path/bus.py), a publisher elsewhere
  cannot drive the edge: what it sends is set aside.  It is then named on
  /diagnostics (``foreign_publishers``, WARN) and the loop runs on.
"""

import time

#: The node name rmw gives an endpoint whose node is not known yet.
UNKNOWN = '_NODE_NAME_UNKNOWN_'
#: A publisher still unnamed after this long (s) is foreign.
PENDING_GRACE = 3.0


class CommandSourceGuard:
    """Watch the publishers of ``topic`` (relative) of ``node``; ``ok`` while they are ours."""

    FAULT = 'foreign_publisher'

    def __init__(self, node, topic, own=''):
        self.node = node
        self.topic = node.resolve_topic_name(topic)
        self.own = own.strip().rstrip('/')
        self.ok = True
        self.foreign = []
        self.pending = []
        self.pending_since = None
        self.subscription = None     # the node's IntraSubscription (in-process edges)
        node.steady_timer(1.0, self.check)
        if not hasattr(node, 'command_guards'):
            node.command_guards = []
        node.command_guards.append(self)

    def event_callbacks(self):
        """Return the SubscriptionEventCallbacks that re-check on every (un)match."""
        from rclpy.event_handler import SubscriptionEventCallbacks
        return SubscriptionEventCallbacks(matched=lambda info: self.check())

    def publishers(self):
        """Return the fully qualified names of the topic's publishers."""
        return [f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                for i in self.node.get_publishers_info_by_topic(self.topic)]

    def _closed_edge(self):
        """Tell whether only this process's own publisher can drive the topic."""
        sub = self.subscription
        return (sub is not None and getattr(sub, 'outside', 'accept') == 'refuse'
                and bool(getattr(sub, 'route', None) and sub.route.publishers))

    def check(self):
        """Re-read the publishers; raise or clear the fault; return ``ok``."""
        names = self.publishers()
        pending = [n for n in names if UNKNOWN in n]
        known = [n for n in names if UNKNOWN not in n]
        now = time.monotonic()
        if pending:
            self.pending_since = self.pending_since or now
        else:
            self.pending_since = None
        late = pending and now - self.pending_since > PENDING_GRACE
        if not self.own and len(known) == 1 and not pending:
            self.own = known[0]
        foreign = sorted({n for n in known if n != self.own})
        if late:
            foreign.append(f'{len(pending)} publisher(s) DDS has not named after '
                           f'{PENDING_GRACE:.0f} s')
        self.foreign = foreign
        self.pending = [] if late else pending
        was = self.ok
        if foreign and self._closed_edge():
            # Handed over in this process: the outsider is set aside, not obeyed.
            self.node.counters['foreign_publisher_checks'] = \
                self.node.counters.get('foreign_publisher_checks', 0) + 1
            self.ok = True
            if not was:
                self.node.clear_fault(self.FAULT)
            return self.ok
        self.ok = not foreign and not self.pending
        if foreign:
            self.node.counters['foreign_publisher_checks'] = \
                self.node.counters.get('foreign_publisher_checks', 0) + 1
            self.node.set_fault(self.FAULT, f'{self.topic} is also published by '
                                f'{", ".join(foreign)} (own source '
                                f'{self.own or "not bound"}): acting on no command')
        elif not was and self.ok:
            self.node.clear_fault(self.FAULT)
        return self.ok

    def diagnostic_values(self):
        """Return what /diagnostics reports of the topic's publishers."""
        out = {}
        if self.foreign and self._closed_edge():
            out['foreign_publishers'] = f'{self.topic}: {", ".join(self.foreign)} (set aside)'
        if self.pending:
            out['unnamed_publishers'] = f'{self.topic}: {len(self.pending)} (pending)'
        return out
