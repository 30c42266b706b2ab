"""
What the position and force controller nodes share: inputs, outputs and safety.

:class:`ControllerNode` owns the checked inputs (nodes/inputs.py), the duty_cycle
and controller_state publishers, and the safety layer around the law's step:

- soft position limits (core.safety.guard.SoftLimit) -> fault ``soft_limit``: duty M1
  latched until ``~/clear_fault`` (std_srvs/srv/Trigger) releases it, or the bounded
  return drive until the piston is back inside (``safety.soft_limit_recovery``;
  ``auto`` returns when ``simulated_plant``, as pneumatic_graph sets it, and holds on
  hardware);
- a law output that is not a valid duty vector -> M1, fault ``law_output_invalid``;
- realtime: no complete sensor sample for ``safety.sensor_timeout`` -> one duty M1
  (checked every min(10 ms, timeout / 5)), fault ``no_sensor_data``.  It is sent
  once, not repeated: the scheduler's and the valves' own watchdogs keep them closed
  while everything is silent, and a silent graph lets the recorder see the run end;
- realtime: a reference older than ``safety.reference_timeout`` (the link or the
  node feeding it went silent) -> the law tracks :meth:`ControllerNode.hold_reference`
  (the position law: the measured position at that sample), fault
  ``reference_hold``; after ``safety.reference_hold`` s -> duty M1, fault
  ``no_reference``; a fresh reference ends both (core.safety.guard.ReferenceWatchdog).
  A run that ended as planned (``run_ended``) never trips it.

After any fault the law restarts from fresh state (filters, integrators) on the
next good sample: a law that missed samples holds stale derivatives.
controller_state carries every sample's safe-state cause in its last field
``fault`` (core.safety.guard.FAULT_CODES: 0 the law ran, 1 soft_limit, 2
law_output_invalid, 3 no_sensor_data, 4 no_reference, 5 reference_hold), also while
a fault holds, so a bag tells
how long the run spent in a safe state (analysis/summary.py).
"""

from collections import deque
import time

from rclpy.node import Node

from .common import data_qos, NodeBase, SampleTime, unchecked
from .inputs import ActuatorInputs
from .params import NodeParams
from ..core.safety.guard import FAULT_CODES, ReferenceWatchdog, SAFE_DUTY, SAFE_OUTPUT
from ..core.safety.validation import Watchdog
from ..core.topics import CONTROLLER_STATE_LABELS, layout_label, MODE_NAMES

#: Samples over which /diagnostics reports the law's compute time.
LAW_WINDOW = 1000
DUTY_LABEL = layout_label('duty_cycle')
STATE_LABEL = layout_label('controller_state')


def multiarray(label, size, cls):
    """Return a 1-D multi-array message of ``cls`` with a labelled layout."""
    from std_msgs.msg import MultiArrayDimension
    msg = cls()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=size)]
    return unchecked(msg)


class ControllerNode(NodeBase, Node):
    """
    A controller node around the ControllerBlock core.loop.assembly.build makes of it.

    ``node_kwargs`` go to rclpy's Node (e.g. ``parameter_overrides`` in tests).
    """

    def __init__(self, name, reference_type, reference_topic, parse_reference,
                 **node_kwargs):
        super().__init__(name, **node_kwargs)
        self.setup_common()
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger
        self.p = NodeParams(self, name)
        self.p.on_change = self._on_params
        self.p.on_value = self._on_value
        g = self.p.groups
        mode = self.p['clock_mode']
        self.lockstep = mode == 'lockstep'
        self.dt = g['sampling'].period
        self.clock = SampleTime(self.dt, self.lockstep)
        safety = g['safety']
        self.block = self.p.block()
        #: ns of each sample's law step behind its safety layer (the guard), the latest
        #: LAW_WINDOW: /diagnostics law_median_us, law_p99_us (issue 23).
        self.law_ns = deque(maxlen=LAW_WINDOW)
        self.soft_limit = self.block.soft_limit
        self.guard = self.block.guard
        self.watchdog = Watchdog(safety.sensor_timeout)
        self.ref_watchdog = ReferenceWatchdog(safety.reference_timeout,
                                              safety.reference_hold)
        self._ref_state = ''
        self._warn_model_stroke()
        qos = data_qos(mode)
        self.pub_duty = self.sample_publisher(Float64MultiArray, 'duty_cycle', qos)
        self.pub_state = self.sample_publisher(Float64MultiArray, 'controller_state', qos)
        self.m_duty = multiarray(DUTY_LABEL, len(MODE_NAMES), Float64MultiArray)
        self.m_safe = multiarray(DUTY_LABEL, len(MODE_NAMES), Float64MultiArray)
        self.m_safe.data = list(SAFE_DUTY)
        self.m_state = multiarray(STATE_LABEL, len(CONTROLLER_STATE_LABELS),
                                  Float64MultiArray)
        self.publish_state = self.p['publish_state']
        self.counters.update(safe_samples=0, law_resets=0, reference_holds=0)
        self.watch_run_end()
        self.inputs = ActuatorInputs(self, qos, reference_type, reference_topic,
                                     parse_reference, self._on_sample, self.lockstep,
                                     safety, g['rig'].stroke, self.dt)
        self.create_service(Trigger, '~/clear_fault', self._on_clear_fault)
        if not self.lockstep:
            self.steady_timer(min(0.01, safety.sensor_timeout / 5), self._watchdog_check)

    @property
    def law(self):
        """Return the running law object (the guard swaps in a fresh one after faults)."""
        return self.block.law

    # --- subclass hooks --------------------------------------------------------------
    def law_name(self):
        """Return the law's name (MBC7, FORCE3, ...), as core.loop.assembly.build chose it."""
        return self.block.law_name

    def hold_reference(self, meas):
        """Return what the law tracks while the reference is silent (meas: Measurement)."""
        raise NotImplementedError

    def _warn_model_stroke(self):
        """Say in one line when the model's stroke departs from the rig's (the soft limits)."""
        model = self.p.groups['model']
        rig = self.p.groups['rig']
        if model.stroke >= 0 and model.stroke != rig.stroke:
            self.get_logger().warning(
                f'model.stroke {model.stroke} m differs from rig.stroke {rig.stroke} m: the '
                f'soft limits follow the rig (+-{self.soft_limit.high:.4f} m), the law '
                f'the model')
        self.get_logger().info(f'soft-limit trips: {self.block.recovery} '
                               f'(safety.soft_limit_recovery '
                               f'{self.p.groups["safety"].soft_limit_recovery}, '
                               f'simulated_plant {self.p["simulated_plant"]})')

    def _on_params(self, changes):
        self.block.set_params(changes)
        if 'safety' in changes:
            safety = changes['safety']
            self.watchdog.timeout = safety.sensor_timeout
            self.ref_watchdog.set_params(safety.reference_timeout, safety.reference_hold)

    def _on_value(self, name, value):
        if name == 'publish_state':
            self.publish_state = value

    # --- the sample step -------------------------------------------------------------
    def publish_safe(self):
        """Publish duty M1 (every valve closed) in place of the law's output."""
        self.pub_duty.publish(self.m_safe)
        self.counters['safe_samples'] += 1

    def _publish_state(self, out, fault):
        if self.publish_state:
            # core/topics.py: the law's outputs after duty (LAW_STATE_FIELDS), then fault
            self.m_state.data = [*map(float, out[1:]), float(FAULT_CODES[fault])]
            self.pub_state.publish(self.m_state)

    def _reference(self, t, meas):
        """Return (reference, state) after the reference watchdog (realtime only)."""
        ref = self.inputs.ref
        if self.lockstep or self.run_ended:
            return ref, ''
        wd = self.ref_watchdog
        ref, state = wd.step(t, self.clock.seconds(self.inputs.ref_stamp), ref,
                             self.hold_reference, meas)
        if state != self._ref_state:          # faults change on transitions only
            self._ref_state = state
            if state != 'reference_hold':
                self.clear_fault('reference_hold')
            if state != 'no_reference':
                self.clear_fault('no_reference')   # the law restarts: _on_sample invalidated it
            if state == 'reference_hold':
                self.counters['reference_holds'] = wd.holds
                self.set_fault('reference_hold', f'no reference for more than '
                               f'{wd.timeout:.3f} s: holding the measured state for '
                               f'{wd.hold:g} s')
            elif state == 'no_reference':
                self.set_fault('no_reference', f'no reference for more than '
                               f'{wd.timeout + wd.hold:.3f} s: duty M1')
        return ref, state

    def _on_sample(self, t_ns):
        t = self.clock.seconds(t_ns)
        if not self.lockstep:
            self.watchdog.feed(time.monotonic())
            self.clear_fault('no_sensor_data')
        meas = self.inputs.measurement(t)
        ref, ref_state = self._reference(t, meas)
        if ref_state == 'no_reference':
            self.counters['samples'] += 1
            self.guard.invalidate()
            self.publish_safe()
            self._publish_state(SAFE_OUTPUT, 'no_reference')
            return
        t0 = time.perf_counter_ns()
        out, fault, reason = self.guard.step(t, meas, ref)
        self.law_ns.append(time.perf_counter_ns() - t0)
        self.counters['samples'] += 1
        self.counters['law_resets'] = self.guard.resets
        if not fault and ref_state:
            self.m_duty.data = out.duty
            self.pub_duty.publish(self.m_duty)
            self._publish_state(out, ref_state)
            return
        if fault:
            self.set_fault(fault, reason)
            self.counters['safe_samples'] += 1
        elif self.faults:
            self.clear_fault('soft_limit')
            self.clear_fault('law_output_invalid')
        self.m_duty.data = out.duty       # M1, or the return drive in a soft-limit trip
        self.pub_duty.publish(self.m_duty)
        self._publish_state(out, fault)

    def diagnostic_values(self):
        """Counters plus the law's compute per sample (median and p99 of the last 1000, us)."""
        out = super().diagnostic_values()
        if self.law_ns:
            ns = sorted(self.law_ns)
            out['law_median_us'] = f'{ns[len(ns) // 2] / 1e3:.1f}'
            out['law_p99_us'] = f'{ns[int(0.99 * (len(ns) - 1))] / 1e3:.1f}'
        return out

    def _watchdog_check(self):
        now = time.monotonic()
        wd = self.watchdog
        if wd.last is None or not wd.expired(now) or self.run_ended:
            return
        if 'no_sensor_data' in self.faults:
            return
        self.counters['watchdog_trips'] += 1
        self.guard.invalidate()
        self.publish_safe()
        self._publish_state(SAFE_OUTPUT, 'no_sensor_data')
        self.set_fault('no_sensor_data', f'no complete sensor sample for more than '
                       f'{wd.timeout:.3f} s: duty M1 sent')

    def _on_clear_fault(self, request, response):
        """Release a latched soft limit (std_srvs/Trigger)."""
        response.message = self.soft_limit.clear(self.inputs.y)
        response.success = not self.soft_limit.tripped
        if response.success:
            self.clear_fault('soft_limit')
        self.get_logger().info(f'clear_fault: {response.message}')
        return response
