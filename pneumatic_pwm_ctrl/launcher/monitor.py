"""
The run's progress on a terminal: what the plants report on /diagnostics, once a second.

    python -m pneumatic_pwm_ctrl.launcher.monitor --duration S [--clock lockstep]

pneumatic_graph starts it beside a run when its stderr is a terminal (not with
``--quiet``): a hidden node (``/_pneumatic_monitor``, not in ``ros2 node list``) that
subscribes /diagnostics and draws one line (progress.py): the simulated time of the
slowest plant against the run's length, the real-time factor over the last second,
and the loop's health, summed over the plants: the share of sample periods without a
fresh valve command (realtime: skipped plus missed), the worst sensor-to-valve p99
(realtime) and the safe-state trips.  It ends when stdin closes (the launcher ends)
or on SIGINT / SIGTERM.  Watching /diagnostics at 1 Hz adds no work to the sample path.
"""

import argparse
import select
import sys
import time


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _num(d, key, default=0.0):
    try:
        return float(d.get(key, default))
    except (TypeError, ValueError):
        return default


class RunView:
    """The plants' latest reports and the line made of them (no rclpy: testable)."""

    def __init__(self, duration, realtime):
        self.duration = duration
        self.realtime = realtime
        self.plants = {}
        self.trips = {}
        self._sim = []          # (wall s, slowest sim s) for the real-time factor

    def take(self, name, values, now):
        """Take one node's status (name, {key: value}) received at wall time ``now``."""
        if name.endswith(('/plant_sim', '/rig_clock')):
            self.plants[name] = values
        if 'watchdog_trips' in values:
            self.trips[name] = int(_num(values, 'watchdog_trips'))
        sim = self.sim_time()
        if sim is not None:
            if self._sim and self._sim[-1][0] == now:
                self._sim[-1] = (now, sim)      # the last report of that instant counts
            else:
                self._sim.append((now, sim))
            self._sim = [(t, s) for t, s in self._sim if now - t <= 2.0]

    def sim_time(self):
        """Return the slowest plant's simulated time (s), or None before any report."""
        times = [_num(v, 'sim_time', None) for v in self.plants.values()]
        times = [t for t in times if t is not None]
        return min(times) if times else None

    def rtf(self):
        """Return the real-time factor over the last reports (None until two)."""
        if len(self._sim) < 2:
            return None
        (t0, s0), (t1, s1) = self._sim[0], self._sim[-1]
        return (s1 - s0) / (t1 - t0) if t1 > t0 else None

    def line(self):
        """Return the progress text."""
        sim = self.sim_time()
        parts = [f't {sim:7.2f} / {self.duration:g} s' if sim is not None else 'starting']
        rtf = self.rtf()
        if rtf is not None:
            parts.append(f'{rtf:5.2f}x real time')
        if self.realtime and self.plants:
            samples = sum(_num(v, 'samples') for v in self.plants.values())
            skipped = sum(_num(v, 'skipped_ticks') for v in self.plants.values())
            missed = sum(_num(v, 'missed_samples') for v in self.plants.values())
            share = 100.0 * (skipped + missed) / max(1.0, samples + skipped)
            p99 = max(_num(v, 'latency_p99_us') for v in self.plants.values())
            parts.append(f'unserved {share:5.2f} %  p99 {p99:5.0f} us')
        parts.append(f'trips {sum(self.trips.values())}')
        return '  '.join(parts)


def main(argv=None):
    """Watch /diagnostics and draw the run's progress until stdin closes."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--duration', type=float, default=0.0)
    ap.add_argument('--clock', default='lockstep')
    args = ap.parse_args(argv)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from ..progress import Progress
    view = RunView(args.duration, args.clock == 'realtime')
    rclpy.init()
    node = rclpy.create_node('_pneumatic_monitor')

    def on_diag(msg):
        now = time.monotonic()
        for st in msg.status:
            view.take(st.name, _values(st), now)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    label = f'{args.clock} run'
    try:
        with Progress(label, total=args.duration or None) as bar:
            while rclpy.ok():
                ex.spin_once(timeout_sec=0.2)
                sim = view.sim_time()
                bar.update(done=sim if sim is not None else 0.0, text=view.line())
                ready, _, _ = select.select([sys.stdin], [], [], 0)
                if ready and not sys.stdin.readline():
                    break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
