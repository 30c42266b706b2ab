"""
rig_clock: the one sample clock of the composed rig stack (docs/rig.md).

Hosted in one process with sensor_driver (``sample_clock: external``) and
valve_driver (``output_clock: external``) of its namespace (core.loop.wiring.rig_position_loop;
node_container calls :meth:`RigClock.attach` with its sibling nodes).  Each sample k
it releases the valve command the loop computed from sample k - 1 to the lines,
then samples every sensor at t_k (``SensorDriver.sample_once``) and hands the
sample to the valve driver's arming: sensing and valve output on one clock.

* ``clock_mode: realtime`` (a rig): a steady timer at ``sampling.period``; t_k is
  the node clock's now.  Late ticks (more than 1.5 periods apart) are counted.
* ``fake_rig: true`` (any machine): hardware/fake_rig.py's plant writes the ADC codes
  of its measurement into a fake IIO tree at ``sensors.sysfs_root`` (created by this
  node, before sensor_driver opens it) and reads the valve lines
  (``gpio_backend: external``).  In lockstep the node is the clock owner of
  core/loop/lockstep.py (it publishes /clock and steps the plant when the valve command of
  the sample is in, as plant_sim does), so the loop runs sample by sample.

Lockstep needs ``fake_rig`` (a real rig runs on the wall clock).  Like plant_sim it
waits for ``wait_for_nodes`` / ``wait_for_recorder`` before sample 0 and stops after
``duration`` (0: the scenario's in lockstep, run until stopped in realtime).
"""

import time

from rclpy.node import Node

from . import recorder_progress
from .common import data_qos, LockstepSlices, NodeBase, SampleTime, set_stamp, unchecked
from .params import NodeParams
from .spin import run_node
from .startup import StartupGate
from ..core.loop.lockstep import LockstepPlant


class RigClock(LockstepSlices, NodeBase, Node):
    """The rig_clock node (see the module docstring)."""

    #: Ends by itself after its duration (spin.spin_nodes: the run's end rule).
    finite_run = True

    def __init__(self, **node_kwargs):
        super().__init__('rig_clock', **node_kwargs)
        self.setup_common(hardware_id='rig sample clock')
        self.p = NodeParams(self, 'rig_clock')
        g = self.p.groups
        self.lockstep = self.p.lockstep
        self.runs_sample_clock = not self.lockstep     # the loop thread's clock (realtime)
        self.dt = g['sampling'].period
        self.clock = SampleTime(self.dt, self.lockstep)
        if self.lockstep and not self.p['fake_rig']:
            raise ValueError('rig_clock: lockstep needs fake_rig true (a real rig runs '
                             'clock_mode realtime)')
        scenario = self.p.scenario
        duration = self.p['duration']
        if duration <= 0 and scenario is not None and self.lockstep:
            duration = scenario.duration
        self.n_total = int(round(duration / self.dt)) if duration > 0 else None
        self.fake = None
        if self.p['fake_rig']:
            from ..core.plant.cylinder import warm_up
            from ..hardware.fake_rig import FakeRig
            warm_up()
            self.fake = FakeRig(g, g['sensors'].sysfs_root, self.p['seed'],
                                scenario.disturbance if scenario is not None else None,
                                self.p['fake_adc'])
        self.sensor = self.valves = None
        self.counters.update(late_ticks=0, withheld_samples=0)
        self._k = 0
        self._prev_tick = None
        self._run_started = None
        self.pub_clock = None
        if self.lockstep:
            from rosgraph_msgs.msg import Clock
            self.pub_clock = self.sample_publisher(Clock, '/clock',
                                                   data_qos(self.p['clock_mode']))
            self.m_clock = unchecked(Clock())
            watch = recorder_progress.observers(self, self.p['wait_for_recorder'])
            self.protocol = LockstepPlant(self, owner=True, n_total=self.n_total,
                                          observers=watch, window=recorder_progress.WINDOW)
            if watch:
                self.progress = recorder_progress.RecorderProgress(
                    self, watch[0], self.protocol, self.clock.dt_ns)
                self.steady_timer(1.0, self.progress.check)

    # --- composition -------------------------------------------------------------------
    def attach(self, nodes):
        """Find sensor_driver and valve_driver of this namespace among ``nodes``."""
        ns = self.get_namespace()
        for node in nodes:
            if node is self or node.get_namespace() != ns:
                continue
            if node.get_name() == 'sensor_driver':
                self.sensor = node
            elif node.get_name() == 'valve_driver':
                self.valves = node
        if self.sensor is None or self.valves is None:
            raise ValueError(f'rig_clock: needs sensor_driver and valve_driver in {ns} in '
                             'the same process (node_container)')
        if self.sensor.p['sample_clock'] != 'external' or not self.valves.external_clock:
            raise ValueError('rig_clock: set sensor_driver sample_clock external and '
                             'valve_driver output_clock external')
        if self.fake is not None:
            if self.valves.p['gpio_backend'] != 'external':
                raise ValueError('rig_clock: fake_rig needs valve_driver gpio_backend '
                                 'external')
            self.fake.lines = list(self.valves.logic.lines)
            self.fake.active_low = self.valves.logic.active_low
            self.valves.line_sink = self.fake.set_levels
        if self.lockstep:
            self.valves.on_command = self.protocol.on_valves
        self.sensor.on_sample = self.valves.take_sample
        needs = [self.valves.resolve_topic_name('valve_command')]
        self.startup = StartupGate(self, self.p['wait_for_nodes'],
                                   self.p['wait_for_recorder'], self.p['startup_delay'],
                                   [self.sensor.pub_js], needs, self._start)

    def _start(self):
        self.get_logger().info(f'{self.p["clock_mode"]}: graph up, starting at t = 0')
        self._run_started = time.monotonic()
        if self.lockstep:
            self.protocol.start()
        else:
            self._tick_handle = self.sample_timer(self.dt, self._tick)

    # --- one sample ----------------------------------------------------------------------
    def _sense(self, k, t_ns):
        """Sample every sensor at t_ns; the valve side's arming sees it before the law."""
        if self.fake is not None:
            self.fake.write_sample(k * self.dt)
        if not self.sensor.sample_once(t_ns):
            self.counters['withheld_samples'] += 1
        self.counters['samples'] += 1

    def _tick(self):
        """Realtime: (fake: integrate the last sample), release the command, sample."""
        now = time.monotonic_ns()
        prev = self._prev_tick
        if prev is not None and now - prev > self.clock.dt_ns + self.clock.dt_ns // 2:
            self.counters['late_ticks'] += 1
        self._prev_tick = now
        k = self._k
        if self.fake is not None and k > 0:
            self.fake.advance((k - 1) * self.dt, k * self.dt)
        self.valves.release()
        self._sense(k, self.wall_ns())
        self._k = k + 1
        if self.n_total is not None and self._k >= self.n_total:
            self.finish()

    # --- the lockstep port (core.loop.lockstep.LockstepPlant calls these; fake rig) --------
    def step(self, k, valves, f_ext):
        """Release the command of sample k to the lines and integrate to t_{k+1}."""
        self.valves.logic.release(valves)
        self.fake.advance(k * self.dt, (k + 1) * self.dt, f_ext)
        self._k = k + 1

    def publish_sensors(self, k):
        """Write the fake tree at t_k and sample it (sensor_driver publishes)."""
        self._sense(k, self.clock.stamp_ns(k))

    def publish_clock(self, k):
        """Publish /clock t_k."""
        set_stamp(self.m_clock.clock, self.clock.stamp_ns(k))
        self.pub_clock.publish(self.m_clock)

    def publish_ready(self, k):
        """Not used: the rig clock is always the clock owner."""

    def finish(self, code=0):
        """Close every valve, log the run's length, then stop."""
        if self.valves is not None:
            self.valves.logic.close_all()
        if self._run_started is not None and not self.stop_future.done():
            wall = time.monotonic() - self._run_started
            self.get_logger().info(f'done: {self._k} samples, {self._k * self.dt:.3f} s in '
                                   f'{wall:.3f} s wall')
        super().finish(code)

    def diagnostic_values(self):
        """Counters plus the sample time and, on a fake rig, the valves its lines hold."""
        out = super().diagnostic_values()
        out['sim_time' if self.lockstep else 'samples_run'] = (
            f'{self._k * self.dt:.3f}' if self.lockstep else self._k)
        if self.fake is not None:
            out['fake_valves'] = ''.join(str(v) for v in self.fake.valves)
        return out

    def close(self):
        """Close the fake tree."""
        if self.fake is not None:
            self.fake.close()


def main(argv=None):
    """Run rig_clock alone: it refuses, it needs its siblings in one process."""
    return run_node(RigClock, 'rig_clock', __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
