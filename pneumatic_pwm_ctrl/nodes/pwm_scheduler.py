"""
pwm_scheduler: duty-cycle vector -> valve states U1..U4 per slot (core.pwm).

One valve_command per duty_cycle received (one per sample); a duty vector that is
not 9 finite values in [0, 1] summing to 1 (1e-9) is rejected and not forwarded.
``mode_per_sample`` gives one-slot periods (the SC laws and the force controller).
"""

from rclpy.node import Node

from .common import check_duty, data_qos, NodeBase, run_node
from .params import NodeParams
from .position_controller import multiarray
from ..core.modes import is_forbidden
from ..core.pwm import make_scheduler

VALVE_LABEL = 'valve:U1,U2,U3,U4'


class PwmSchedulerNode(Node, NodeBase):
    """The pwm_scheduler node."""

    def __init__(self):
        super().__init__('pwm_scheduler')
        self.setup_common()
        from std_msgs.msg import Float64MultiArray, UInt8MultiArray
        self.p = NodeParams(self, 'pwm_scheduler')
        mode = self.p['clock_mode']
        pwm = self.p.groups['pwm']
        self.sched = make_scheduler(pwm, 1 if self.p['mode_per_sample'] else None)
        self.dt = self.p.groups['pwm'].sample_period
        qos = data_qos(mode)
        self.pub = self.create_publisher(UInt8MultiArray, 'valve_command', qos)
        self.msg = multiarray(VALVE_LABEL, 4, UInt8MultiArray)
        self.create_subscription(Float64MultiArray, 'duty_cycle', self._on_duty, qos)
        self.counters['switches'] = 0

    def _on_duty(self, msg):
        duty = msg.data
        reason = check_duty(duty)
        if reason:
            self.reject(reason)
            return
        k = self.counters['samples']
        valves = self.sched.step(k * self.dt, duty)
        if is_forbidden(valves):  # cannot happen with core MODE_VALVES; never forward
            self.reject(f'scheduler produced forbidden valves {valves}')
            return
        self.msg.data = valves
        self.pub.publish(self.msg)
        self.counters['samples'] = k + 1
        self.counters['switches'] = self.sched.switches


def main(argv=None):
    """Run the pwm_scheduler node."""
    return run_node(PwmSchedulerNode, 'pwm_scheduler', __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
