"""
Replay a realtime plant_sim's callbacks in-process and report its RSS growth.

Usage: python bench/plant_memory_probe.py master|slave [SAMPLES]

Builds the E7 master (with an external_force every sample, as operator_sim sends)
or slave plant_sim with clock_mode realtime, then per sample: external_force (master
only), a valve_command cycling three modes, one tick of the plant (sensors
published), diagnostics every 500 samples.  Prints the RSS growth from a quarter of
the run to its end.  Written to tell whether the master plant's +0.13 MB/min in the
soak (docs/soak.md) is in the node's Python code: measured 0.86 MB (master) vs
0.84 MB (slave) over 90000 samples, the plant's 65536-sample latency buffers being
filled in both, so it is not.
"""

import os
import sys
import time


def rss_mb():
    """Return this process's resident set size in MB."""
    with open('/proc/self/statm') as f:
        return int(f.read().split()[1]) * os.sysconf('SC_PAGE_SIZE') / 1e6


def main(argv):
    """Run the probe; print the growth."""
    which = argv[1] if len(argv) > 1 else 'master'
    n = int(argv[2]) if len(argv) > 2 else 120000
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    from rclpy.parameter import Parameter
    from geometry_msgs.msg import WrenchStamped
    from std_msgs.msg import UInt8MultiArray

    from pneumatic_pwm_ctrl.launcher.harness import pick_domain_id
    from pneumatic_pwm_ctrl.nodes.plant_sim import PlantSim
    rclpy.init(domain_id=pick_domain_id())
    master = which == 'master'
    node = PlantSim(parameter_overrides=[
        Parameter('clock_mode', value='realtime'), Parameter('scenario', value='E7'),
        Parameter('plant_group', value='master_plant' if master else 'slave_plant'),
        Parameter('duration', value=1e5)])
    dt_ns = node.clock.dt_ns
    node._t0 = time.monotonic_ns()
    node._prev_tick = node._t0
    node._run_started = time.monotonic()
    valves = [UInt8MultiArray(data=v) for v in ([1, 0, 0, 1], [0, 1, 1, 0], [0, 0, 0, 0])]
    r0 = None
    for i in range(n):
        if master:
            m = WrenchStamped()
            m.wrench.force.x = 1.0
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(
                node.get_clock().now().nanoseconds, 10 ** 9)
            node._on_force(m)
        node._on_valves(valves[i % 3])
        node._t0 = time.monotonic_ns() - (node.k + 1) * dt_ns - dt_ns // 2
        node._tick()
        if i % 500 == 0:
            node.publish_diagnostics()
        if i == n // 4:
            r0 = rss_mb()
    print(f'{which}: RSS growth {rss_mb() - r0:.2f} MB over the last {n - n // 4} samples '
          f'({node.k} samples in all)')
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
