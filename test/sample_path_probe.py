"""
Processes for test_sample_path_dds.py: a host of two nodes on a sample path, an outsider.

    python sample_path_probe.py host --policy refuse|accept --duration S --out FILE
    python sample_path_probe.py outsider --duration S --out FILE

The host runs a talker and a listener in one process with nodes/spin.spin_nodes
(the package's own process set-up: Fast DDS ignoring local endpoints, hand-over,
loop thread); the talker publishes JointState on /probe/joint_states every 5 ms, its
position the message's number; the listener records what reaches it and how.  The
outsider, a plain rclpy process, publishes on the same topic (frame_id 'outside')
and counts what it receives from the host.  Each writes a JSON file at its end.
"""

import argparse
import json
import sys
import threading
import time

TOPIC = '/probe/joint_states'


def host(args):
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from pneumatic_pwm_ctrl.nodes.common import NodeBase
    from pneumatic_pwm_ctrl.nodes.spin import spin_nodes
    from pneumatic_pwm_ctrl.nodes.sample_path import bus

    state = {'talker': None}
    result = {}

    class Talker(NodeBase, Node):
        finite_run = True

        def __init__(self):
            super().__init__('talker')
            self.setup_common()
            self.pub = self.sample_publisher(JointState, TOPIC, 10)
            self.msg = JointState(name=['piston'], position=[0.0], velocity=[0.0],
                                  effort=[0.0])
            self.n = 0
            self.start = None
            self.steady_timer(0.005, self.tick)
            state['talker'] = self

        def tick(self):
            self.start = self.start or time.monotonic()
            if time.monotonic() - self.start > args.duration:
                result['talker_sent'] = self.n
                result['dds_published'] = self.pub.dds_published
                result['external_subscribers'] = self.pub.external
                self.finish()
                return
            self.msg.position[0] = float(self.n)
            self.n += 1
            self.pub.publish(self.msg)

    class Listener(NodeBase, Node):
        def __init__(self):
            super().__init__('listener', parameter_overrides=[])
            self.setup_common()
            self.p = type('P', (), {'values': {'outside_inputs': args.policy},
                                    '__getitem__': lambda s, k: args.policy})()
            self.local = []
            self.outside = 0
            self.same_object = 0
            self.threads = set()
            self.sub = self.sample_subscription(JointState, TOPIC, self.on_msg, 10)

        def on_msg(self, msg):
            self.threads.add(threading.current_thread().name)
            if msg.header.frame_id == 'outside':
                self.outside += 1
                return
            if state['talker'] is not None and msg is state['talker'].msg:
                self.same_object += 1
            self.local.append(int(msg.position[0]))

        def close(self):
            path = bus.current()
            result.update(local=len(self.local), distinct=len(set(self.local)),
                          in_order=self.local == sorted(self.local),
                          same_object=self.same_object, outside_taken=self.outside,
                          threads=sorted(self.threads),
                          set_aside=dict(path.outside) if path else None,
                          publisher_count=self.sub.get_publisher_count())

    opts = argparse.Namespace(rt_priority=None, cpus=None, mlock=False, gc='default',
                              cpu_dma_latency=None)
    code = spin_nodes([(Talker, None, 'talker'), (Listener, None, 'listener')],
                      'probe_host', [sys.argv[0]], opts)
    result['exit'] = code
    with open(args.out, 'w') as f:
        json.dump(result, f)
    return code


def outsider(args):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('outsider')
    got = []
    node.create_subscription(JointState, TOPIC,
                             lambda m: got.append(m.header.frame_id != 'outside'), 10)
    pub = node.create_publisher(JointState, TOPIC, 10)
    msg = JointState(name=['piston'], position=[-1.0], velocity=[0.0], effort=[0.0])
    msg.header.frame_id = 'outside'
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    end = time.monotonic() + args.duration
    sent = 0
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
        pub.publish(msg)
        sent += 1
    with open(args.out, 'w') as f:
        json.dump({'sent': sent, 'received_from_host': sum(got)}, f)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('role', choices=('host', 'outsider'))
    ap.add_argument('--policy', default='refuse')
    ap.add_argument('--duration', type=float, default=3.0)
    ap.add_argument('--out', required=True)
    args = ap.parse_args()
    return host(args) if args.role == 'host' else outsider(args)


if __name__ == '__main__':
    sys.exit(main())
