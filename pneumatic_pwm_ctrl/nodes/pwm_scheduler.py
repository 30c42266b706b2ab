"""
pwm_scheduler: duty-cycle vector -> valve states U1..U4 per slot (core.pwm.scheduler).

One valve_command per duty_cycle received (one per sample); a duty vector that is
not 9 finite values in [0, 1] summing to 1 (1e-9) is rejected and not forwarded.
``mode_per_sample`` gives one-slot periods (the SC laws and the force controller).
Realtime watchdog: no valid duty_cycle for ``safety.duty_timeout`` (checked every
min(10 ms, timeout / 5)) -> one valve_command 0000 (every valve closed), fault
``no_duty_cycle``; the plant's or valve driver's watchdog keeps the valves closed
while nothing comes; the next valid duty_cycle restarts the PWM period.
"""

import time

from rclpy.node import Node

from .command_guard import CommandSourceGuard
from .common import check_duty, data_qos, NodeBase
from .controller_base import multiarray
from .params import NodeParams
from .spin import run_node
from ..core.pwm.modes import is_forbidden
from ..core.safety.guard import CLOSED_VALVES
from ..core.safety.validation import Watchdog
from ..core.topics import layout_label, VALVE_NAMES

VALVE_LABEL = layout_label('valve_command')


class PwmSchedulerNode(NodeBase, Node):
    """The pwm_scheduler node."""

    def __init__(self, **node_kwargs):
        super().__init__('pwm_scheduler', **node_kwargs)
        self.setup_common()
        from std_msgs.msg import Float64MultiArray, UInt8MultiArray
        self.p = NodeParams(self, 'pwm_scheduler')
        self.p.on_change = self._on_params
        mode = self.p['clock_mode']
        self.lockstep = mode == 'lockstep'
        self.block = self._make_block()
        self.watch_run_end()
        self.dt = self.p.groups['sampling'].period
        qos = data_qos(mode)
        self.pub = self.sample_publisher(UInt8MultiArray, 'valve_command', qos)
        self.msg = multiarray(VALVE_LABEL, len(VALVE_NAMES), UInt8MultiArray)
        self.m_closed = multiarray(VALVE_LABEL, len(VALVE_NAMES), UInt8MultiArray)
        self.m_closed.data = list(CLOSED_VALVES)
        self.guard = CommandSourceGuard(self, 'duty_cycle', self.p['command_source'])
        self.guard.subscription = self.sample_subscription(
            Float64MultiArray, 'duty_cycle', self._on_duty, qos,
            event_callbacks=self.guard.event_callbacks())
        self.counters.update(switches=0, safe_commands=0)
        safety = self.p.groups['safety']
        self.watchdog = Watchdog(safety.duty_timeout)
        self._restart = False
        self._switches_before = 0
        if not self.lockstep:
            self.steady_timer(min(0.01, safety.duty_timeout / 5), self._watchdog_check)

    def _make_block(self):
        return self.p.block()

    def _on_params(self, changes):
        self.block.set_params(changes)
        if 'safety' in changes:
            self.watchdog.timeout = changes['safety'].duty_timeout

    def _on_duty(self, msg):
        duty = msg.data
        reason = check_duty(duty)
        if reason:
            self.reject(reason)
            return
        if not self.lockstep:
            self.watchdog.feed(time.monotonic())
            if self._restart:
                self._switches_before += self.block.scheduler.switches
                self.block = self._make_block()
                self._restart = False
                self.clear_fault('no_duty_cycle')
        k = self.counters['samples']
        valves = self.block.step(k * self.dt, duty)
        if not self.guard.ok:            # a foreign publisher: act on no command
            valves = CLOSED_VALVES
            self.counters.inc('foreign_commands_ignored')
        if is_forbidden(valves):  # cannot happen with core MODE_VALVES; never forward
            self.reject(f'scheduler produced forbidden valves {valves}')
            return
        self.msg.data = valves
        self.pub.publish(self.msg)
        self.counters['samples'] = k + 1
        self.counters['switches'] = self._switches_before + self.block.scheduler.switches

    def _watchdog_check(self):
        wd = self.watchdog
        if wd.last is None or not wd.expired(time.monotonic()) or self.run_ended:
            return
        if self._restart:
            return
        self._restart = True
        self.counters['watchdog_trips'] += 1
        self.pub.publish(self.m_closed)
        self.counters['safe_commands'] += 1
        self.set_fault('no_duty_cycle', f'no valid duty_cycle for more than '
                       f'{wd.timeout:.3f} s: valves 0000 sent')


def main(argv=None):
    """Run the pwm_scheduler node."""
    return run_node(PwmSchedulerNode, 'pwm_scheduler', __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
