"""
A lockstep plant keeps a bag recorder in another process with it (core/loop/lockstep.py).

In one process the lockstep chain runs at function-call speed, faster than DDS brings
its messages to a recorder in its own process; a reader that falls a whole history
(KEEP_LAST 1000) behind loses the oldest samples, and a process that ends with
messages still in flight takes them along.  So the recorder reports on
``<recorder>/progress`` (rosgraph_msgs/Clock) the sample up to which every recorded
sample topic has delivered, and each lockstep plant of the run treats it as an
*observer* of core.loop.lockstep.LockstepPlant: the clock owner publishes no /clock more
than ``WINDOW`` samples ahead of it, and no plant finishes before it took the last
sample.  A recorder in the plant's own process gets its messages by hand-over into its
queue and needs none of this.  If the recorder reports nothing for ``STALL_AFTER`` s
while a plant waits for it, the plant stops waiting (warning: the bag may miss the
end) rather than hang the run.
"""

import time

from .common import stamp_to_ns
from .sample_path import bus as sample_bus

#: The owner runs at most this many samples ahead of the recorder (< the 1000 of history).
WINDOW = 400
#: A recorder silent this long (s) while a plant waits for it is no longer waited for.
STALL_AFTER = 10.0


def observers(node, recorder):
    """Return the recorder to observe ([recorder] if it lives in another process)."""
    recorder = recorder.strip().rstrip('/')
    if not recorder:
        return []
    path = sample_bus.current()
    if path is not None and path.intra and path.hosts(recorder):
        return []
    return [recorder]


class RecorderProgress:
    """Feed ``<recorder>/progress`` into a LockstepPlant's observer; drop a silent one."""

    def __init__(self, node, recorder, protocol, dt_ns):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        self.node = node
        self.recorder = recorder
        self.protocol = protocol
        self.dt_ns = dt_ns
        self.last = time.monotonic()
        node.sample_subscription(Clock, f'{recorder}/progress', self._on_progress,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

    def _on_progress(self, msg):
        self.last = time.monotonic()
        self.protocol.on_observed(self.recorder, stamp_to_ns(msg.clock) // self.dt_ns)

    def check(self):
        """Stop waiting for a recorder that has been silent for STALL_AFTER s."""
        p = self.protocol
        if self.recorder not in p.waiting_for():
            self.last = time.monotonic()
            return
        if time.monotonic() - self.last > STALL_AFTER:
            self.node.get_logger().warning(
                f'{self.recorder} reported no progress for {STALL_AFTER:.0f} s: not waiting '
                'for it any more (the bag may miss the end of the run)')
            self.node.counters.inc('recorder_stalls')
            p.drop_observer(self.recorder)
