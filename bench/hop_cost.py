"""
Where the time of one hop goes: message building, conversion, publish, delivery.

Usage: python bench/hop_cost.py [--count N] [--repeats R] [--json FILE]

One hop of the graph is: a node builds a message (Python object), rclpy converts it to
its C struct and the rmw serialises it (CDR) and hands it to Fast DDS (``publish``),
the subscriber's executor wakes up, the message is deserialised and converted back to a
Python object, and the callback runs.  Measured per message, medians over repeats, on
the graph's real message types and QoS (sensor_msgs/JointState of the sensor sample,
std_msgs/Float64MultiArray of the duty cycle):

* ``build_us``: constructing and filling the Python message (what a node's code does);
* ``serialize_us`` / ``deserialize_us``: rclpy.serialize_message and its inverse (the
  Python <-> C conversion and CDR, without DDS);
* ``publish_*_us``: ``publish()`` with no subscriber, with one subscriber in another
  process, VOLATILE (realtime QoS) and TRANSIENT_LOCAL KEEP_LAST 1000 (lockstep QoS),
  and with a second, raw subscriber as the bag recorder adds;
* ``pingpong_*_us``: half the round trip of a ping answered by a pong, both nodes on
  one EventsExecutor in one process (a composed process), and the two nodes in two
  processes (one process per node): publish + wake-up + conversion + callback.

The graph's hop count per sample comes from core.loop.graph (the topics each node
publishes every sample), so the cost of a sample is the per-hop cost times that.
"""

import argparse
import json
import multiprocessing
import os
import statistics
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

os.environ.setdefault('ROS_DOMAIN_ID', str(60 + os.getpid() % 30))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def _qos(kind):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    if kind == 'lockstep':
        return QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _joint_state(t_ns):
    from sensor_msgs.msg import JointState
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    m.name = ['piston']
    m.position = [0.01]
    m.velocity = [0.0]
    m.effort = [0.0]
    return m


def _timed(fn, count):
    t0 = time.perf_counter()
    for i in range(count):
        fn(i)
    return (time.perf_counter() - t0) / count * 1e6


def _echo(topic_in, topic_out, qos_kind, raw_extra, ready, stop):
    """Peer process: answer every message on topic_in on topic_out (and a raw listener)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('hop_peer')
    qos = _qos(qos_kind)
    pub = node.create_publisher(JointState, topic_out, qos) if topic_out else None
    node.create_subscription(JointState, topic_in,
                             (lambda m: pub.publish(m)) if pub else (lambda m: None), qos)
    if raw_extra:
        node.create_subscription(JointState, topic_in, lambda m: None, qos, raw=True)
    ex = EventsExecutor()
    ex.add_node(node)
    ready.set()
    while not stop.is_set():
        ex.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()


def _wait_matched(node, pub, n, timeout=10.0):
    t_end = time.monotonic() + timeout
    while pub.get_subscription_count() < n and time.monotonic() < t_end:
        time.sleep(0.01)
    if pub.get_subscription_count() < n:
        raise SystemExit(f'{pub.topic_name}: {pub.get_subscription_count()} of {n} matched')
    time.sleep(0.3)        # let the reader's side finish matching too


def measure(count):
    """Return one repeat's figures (us per message)."""
    import rclpy
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    out = {}
    out['build_us'] = _timed(lambda i: _joint_state(i * 2_000_000), count)
    msg = _joint_state(0)
    data = serialize_message(msg)
    out['serialize_us'] = _timed(lambda i: serialize_message(msg), count)
    out['deserialize_us'] = _timed(lambda i: deserialize_message(data, JointState), count)
    out['message_bytes'] = len(data)

    rclpy.init()
    node = rclpy.create_node('hop_bench')
    try:
        pub = node.create_publisher(JointState, 'hop_none', _qos('realtime'))
        out['publish_none_us'] = _timed(lambda i: pub.publish(msg), count)
        ctx = multiprocessing.get_context('spawn')
        for qos_kind, raw_extra, key in (('realtime', False, 'publish_volatile_us'),
                                         ('lockstep', False, 'publish_transient_local_us'),
                                         ('lockstep', True, 'publish_transient_local_2sub_us')):
            ready, stop = ctx.Event(), ctx.Event()
            topic = f'hop_{key}'
            peer = ctx.Process(target=_echo, args=(topic, None, qos_kind, raw_extra, ready,
                                                   stop))
            peer.start()
            try:
                ready.wait(30)
                p = node.create_publisher(JointState, topic, _qos(qos_kind))
                _wait_matched(node, p, 2 if raw_extra else 1)
                # paced like the graph (one message per sample, no burst into the history)
                total = 0.0
                n = min(count, 2000)
                for i in range(n):
                    t0 = time.perf_counter()
                    p.publish(msg)
                    total += time.perf_counter() - t0
                    time.sleep(0.0005)
                out[key] = total / n * 1e6
                node.destroy_publisher(p)
            finally:
                stop.set()
                peer.join(10)
        # ping-pong: both on one executor, then across two processes
        out['pingpong_one_process_us'] = _pingpong_local(node, msg, min(count, 2000))
        out['pingpong_two_processes_us'] = _pingpong_remote(node, msg, min(count, 2000), ctx)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return out


def _pingpong(node, other_nodes, msg, n, topic_ping, topic_pong, spin_exec):
    from sensor_msgs.msg import JointState
    qos = _qos('realtime')
    got = []
    ping = node.create_publisher(JointState, topic_ping, qos)
    sub = node.create_subscription(JointState, topic_pong, lambda m: got.append(1), qos)
    _wait_matched(node, ping, 1)
    times = []
    for i in range(n):
        before = len(got)
        t0 = time.perf_counter()
        ping.publish(msg)
        t_end = time.monotonic() + 1.0
        while len(got) == before and time.monotonic() < t_end:
            spin_exec.spin_once(timeout_sec=0.05)
        times.append(time.perf_counter() - t0)
    node.destroy_publisher(ping)
    node.destroy_subscription(sub)
    return statistics.median(times) / 2 * 1e6


def _pingpong_local(node, msg, n):
    import rclpy
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState
    peer = rclpy.create_node('hop_local_peer')
    qos = _qos('realtime')
    pong = peer.create_publisher(JointState, 'hop_pong_l', qos)
    peer.create_subscription(JointState, 'hop_ping_l', lambda m: pong.publish(m), qos)
    ex = EventsExecutor()
    ex.add_node(node)
    ex.add_node(peer)
    try:
        return _pingpong(node, [peer], msg, n, 'hop_ping_l', 'hop_pong_l', ex)
    finally:
        ex.remove_node(node)
        ex.remove_node(peer)
        peer.destroy_node()
        ex.shutdown()


def _pingpong_remote(node, msg, n, ctx):
    from rclpy.experimental import EventsExecutor
    ready, stop = ctx.Event(), ctx.Event()
    proc = ctx.Process(target=_echo, args=('hop_ping_r', 'hop_pong_r', 'realtime', False,
                                           ready, stop))
    proc.start()
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        ready.wait(30)
        return _pingpong(node, [], msg, n, 'hop_ping_r', 'hop_pong_r', ex)
    finally:
        stop.set()
        proc.join(10)
        ex.remove_node(node)
        ex.shutdown()


def hops_per_sample():
    """Return {loop: number of messages published per sample} from core.loop.graph."""
    from pneumatic_pwm_ctrl.core.loop import graph
    from pneumatic_pwm_ctrl.core.loop.wiring import position_loop, teleop_pair
    out = {}
    for name, lp in (('position_loop', position_loop('MBC7')), ('pair', teleop_pair(7))):
        n = 0
        for part in lp.parts:
            for topic in graph.NODES[part.kind]['topics']:
                if topic.direction == 'pub' and 'every sample' in topic.rate:
                    n += 1
        out[name] = n
    return out


def main():
    """Measure, print a table and one JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--count', type=int, default=5000)
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--json')
    args = ap.parse_args()
    runs = [measure(args.count) for _ in range(args.repeats)]
    res = {k: round(statistics.median(r[k] for r in runs), 2) for k in runs[0]}
    res['messages_per_sample'] = hops_per_sample()
    res['load_average'] = os.getloadavg()[0]
    for k, v in res.items():
        print(f'{k:36s} {v}')
    print(json.dumps(res))
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump(res, fh, indent=1)


if __name__ == '__main__':
    main()
