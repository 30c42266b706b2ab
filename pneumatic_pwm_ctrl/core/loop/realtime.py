"""
A plant on the wall clock, without ROS: which samples a tick advances, and latency.

:class:`RealtimeClock` turns timer ticks (monotonic ns, an argument) into samples:
the sample grid starts half a sample before the first tick (so timer jitter below
T_s / 2 never moves a tick into another sample), a tick more than 1.5 samples after
the previous one is *late*, samples a tick must catch up beyond one are *skipped*,
and the valve watchdog expires at the first sample after the last command +
timeout, also inside an interval a late tick advances (the valves it simulates
closed then, whenever the tick runs).

:class:`LatencyMeter` measures sensor-to-valve latency: the wall time each sample's
sensors went out, and for every valve command the time since the sample it
answers (the n-th command after the first answers the n-th sample after the first
one answered; a command matched to a sample older than ``resync`` samples means a
lost message, and the mapping moves to the newest sample).  Fixed-size buffers,
nothing allocated per sample.
"""

from typing import Optional

import numpy as np

LATENCY_BUFFER = 1 << 16
#: A valve_command matched to a sample older than this many samples means a loss.
RESYNC_SAMPLES = 10


class RealtimeClock:
    """Sample bookkeeping of a realtime plant with sample period ``dt_ns``."""

    def __init__(self, dt_ns):
        self.dt_ns = int(dt_ns)
        self.t0 = None            # ns of sample 0 on the monotonic clock
        self.prev_tick = None
        self.late_ticks = 0
        self.skipped_ticks = 0

    def first_tick(self, now_ns: int) -> None:
        """Anchor the grid on the first tick (sample 0 is due at now)."""
        self.t0 = now_ns - self.dt_ns // 2
        self.prev_tick = now_ns

    def due_steps(self, now_ns: int, k: int) -> int:
        """Return how many samples a tick at now_ns advances a plant at sample k."""
        dt = self.dt_ns
        if now_ns - self.prev_tick > dt + dt // 2:
            self.late_ticks += 1
        self.prev_tick = now_ns
        steps = (now_ns - self.t0) // dt - k
        if steps > 1:
            self.skipped_ticks += steps - 1
        return max(0, steps)

    def watchdog_sample(self, last_command_ns: Optional[int], timeout_s: float) -> Optional[int]:
        """Return the sample at which a valve watchdog expires (None: no command yet)."""
        if last_command_ns is None:
            return None
        expire_ns = last_command_ns + int(timeout_s * 1e9) - self.t0
        return max(0, -(-expire_ns // self.dt_ns))


class LatencyMeter:
    """Sensor-to-valve latency of a realtime plant (ring buffers, no allocation)."""

    def __init__(self, size=LATENCY_BUFFER, resync=RESYNC_SAMPLES):
        self.size = size
        self.resync = resync
        self.lat = np.zeros(size)
        self.pub_wall = np.zeros(size, dtype=np.int64)
        self.n_lat = 0
        self.n_cmd = 0
        self.offset = None
        self.resyncs = 0

    def published(self, n: int, wall_ns: int) -> None:
        """Record that sample number n (count of samples published) went out at wall_ns."""
        self.pub_wall[n % self.size] = wall_ns

    def command(self, published: int, wall_ns: int) -> None:
        """Record a valve command received at wall_ns after ``published`` samples went out."""
        if published == 0:
            return
        if self.offset is None:
            # The first command answers the latest sample (sample 0 has no reference at
            # the controller yet); the n-th command after it answers sample n later.
            self.offset = published - 1
        n = self.n_cmd + self.offset
        self.n_cmd += 1
        if published - 1 - n > self.resync:
            self.offset += published - 1 - n
            n = published - 1
            self.resyncs += 1
        if n < published:
            self.lat[self.n_lat % self.size] = (wall_ns - self.pub_wall[n % self.size]) * 1e-9
            self.n_lat += 1

    def summary(self) -> dict:
        """Return {latency_p50_us, latency_p99_us, latency_max_us, latency_n} or {}."""
        if not self.n_lat:
            return {}
        lat = self.lat[:min(self.n_lat, self.size)]
        p50, p99 = np.percentile(lat, [50, 99])
        return {'latency_p50_us': f'{p50 * 1e6:.0f}', 'latency_p99_us': f'{p99 * 1e6:.0f}',
                'latency_max_us': f'{lat.max() * 1e6:.0f}', 'latency_n': self.n_lat}
