"""
A one-way communication channel on the run's sample clock: delay, jitter, loss.

The link between the master and slave sites of the pair (core/teleop/link.py) sends one
message per sample each way; :class:`Channel` models what a network does to them,
on the same clock in the offline runner, a lockstep graph and a realtime graph (the
sample index k = t / T_s of the message's stamp):

* a fixed one-way delay of ``delay`` samples: a message sent at sample k arrives
  at k + delay;
* optional jitter: each message waits ``j`` more samples, j uniform in
  {0, ..., jitter}, drawn from a generator seeded by ``seed``;
* loss: each message is dropped with probability ``drop``.

The receiver keeps the order: at sample n it takes, among the messages arrived by
n, the one sent last, and only if it was sent after the one it holds (a message
overtaken by a later one is stale and discarded, as a receiver with sequence numbers
does); when nothing new arrived (a loss, or the gap of a jitter) it holds the last
value.  The link is taken to have been at rest before the run: until the first
arrival the receiver holds the first message sent (as if the sender had been
sending that value all along), so no side starts from a made-up value.

The draws depend only on the seed and the number of messages sent (two per message,
whatever is dropped), so a run is reproducible per seed.  The kernel offers no
network emulation here (tc netem is not available on this machine), and a model on
the run's clock makes lockstep and offline runs see exactly the same network.
"""

import heapq
import math
from typing import Optional

import numpy as np


class Channel:
    """One direction of the link: send(k, value), receive(n) -> the value held at n."""

    def __init__(self, delay=0, jitter=0, drop=0.0, seed=0):
        for name, v in (('delay', delay), ('jitter', jitter)):
            if not (isinstance(v, (int, np.integer)) and v >= 0):
                raise ValueError(f'channel {name} must be an integer >= 0 samples, got {v!r}')
        if not (0.0 <= drop < 1.0):
            raise ValueError(f'channel drop fraction must lie in [0, 1), got {drop!r}')
        self.delay, self.jitter, self.drop = int(delay), int(jitter), float(drop)
        self._rng = np.random.default_rng(seed) if (jitter or drop) else None
        self._pending = []          # heap of (arrival sample, send sample, value)
        self._held = None           # before any arrival: the first message sent
        self._held_k = -1
        self.sent = self.dropped = self.delivered = 0

    def send(self, k: int, value) -> None:
        """Send ``value`` at sample ``k`` (non-decreasing over calls)."""
        if self.sent == 0:
            self._held = value
        self.sent += 1
        wait = 0
        if self._rng is not None:
            u_drop, u_jit = self._rng.random(2)
            if u_drop < self.drop:
                self.dropped += 1
                return
            wait = min(int(u_jit * (self.jitter + 1)), self.jitter)
        heapq.heappush(self._pending, (k + self.delay + wait, k, value))

    def receive(self, n):
        """Return the value the receiver holds at sample ``n`` (None before any send)."""
        pending = self._pending
        best = None
        while pending and pending[0][0] <= n:
            _, k, value = heapq.heappop(pending)
            if k > self._held_k and (best is None or k > best[0]):
                best = (k, value)
        if best is not None:
            self._held_k, self._held = best
            self.delivered += 1
        return self._held

    @property
    def held_since(self) -> Optional[int]:
        """Return the send sample of the value held (-1 before any arrival)."""
        return self._held_k


def samples(seconds: float, period: float) -> int:
    """Return a time (s) as a whole number of sample periods (rounded)."""
    return int(math.floor(seconds / period + 0.5))


def channels(teleop, period: float) -> tuple:
    """
    Return the (master->slave, slave->master) channels of a ``teleop`` group.

    Each direction has the group's one-way delay, jitter and drop fraction, in whole
    samples of ``period``; their generators are seeded (channel_seed, 0) and
    (channel_seed, 1), so the two directions draw independently.
    """
    d, j = samples(teleop.delay, period), samples(teleop.jitter, period)
    return tuple(Channel(d, j, teleop.drop, (teleop.channel_seed, direction))
                 for direction in (0, 1))
