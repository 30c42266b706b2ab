"""
The realtime path's DDS outbox: the loop thread never waits for DDS.

realtime_tools' RealtimePublisher in Python: a publish on the loop thread to a topic
that has subscribers in other processes (``ros2 topic echo``, a recorder or a peer
host) queues a snapshot of the message (bag/codecs.py, about a microsecond); after the
cycle the loop thread wakes this thread, which turns each snapshot into CDR bytes and
publishes them (``publish`` of serialized bytes), so a DDS write that blocks (a
subscriber joining, a full reliable history) delays only this thread.  The queue is
bounded (``MAX_QUEUED`` messages, 2 s of the pair's traffic at 500 Hz): past it a
message is dropped and counted, never waited for.
"""

from collections import deque
import threading

MAX_QUEUED = 20000


class Outbox:
    """A thread that publishes what the loop thread queued (see the module docstring)."""

    def __init__(self, name='dds_outbox'):
        self.queue = deque()
        self.wake = threading.Event()
        self.stopping = False
        self.sent = 0
        self.dropped = 0
        self.errors = 0
        self.thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.thread.start()

    def put(self, publisher, codec, snap):
        """Queue one message for ``publisher`` (an rclpy Publisher); never blocks."""
        if len(self.queue) >= MAX_QUEUED:
            self.dropped += 1
            return
        self.queue.append((publisher, codec, snap))

    def release(self):
        """Wake the thread (the loop thread calls this once after each cycle)."""
        if self.queue:
            self.wake.set()

    def stop(self, timeout=2.0):
        """Publish what is queued, then end."""
        self.stopping = True
        self.wake.set()
        self.thread.join(timeout)

    def _run(self):
        q = self.queue
        while True:
            self.wake.wait(0.05)
            self.wake.clear()
            while q:
                publisher, codec, snap = q.popleft()
                try:
                    publisher.publish(codec.cdr(snap))
                    self.sent += 1
                except Exception:  # noqa: B902 - a context being shut down, a destroyed pub
                    self.errors += 1
            if self.stopping:
                return
