"""
What each node executable costs on its own: start-up time, memory, heavy imports.

Usage: python bench/bench_footprint.py [--repeats N] [--kinds a,b,...]

For every node kind, a fresh Python process imports the node's module, initialises
rclpy (own ROS_DOMAIN_ID, localhost discovery), builds the node as its executable
would (the scenario of the main job where it matters) and spins it for one second;
then it reports the wall time to get there, its RSS and PSS (/proc/self/smaps_rollup)
and which heavy libraries it loaded (numba, scipy, matplotlib, rosbags).  A bare rclpy
node is measured the same way as the floor.  Medians over the repeats.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from pneumatic_pwm_ctrl.launcher.harness import pick_domain_id  # noqa: E402

HEAVY = ('numba', 'scipy', 'matplotlib', 'rosbags')
PROBE = r"""
import sys, time, os, re
t0 = time.perf_counter()
kind = sys.argv[1]
import rclpy
from rclpy.experimental import EventsExecutor
rclpy.init(args=['x', '--ros-args', '-p', 'clock_mode:=realtime', '-p', 'scenario:=E7',
                 '-p', 'bag_path:=' + sys.argv[2]])
if kind == 'bare':
    node = rclpy.create_node('bare')
else:
    from pneumatic_pwm_ctrl.nodes.node_cli import node_factory
    node = node_factory(kind)(namespace='/master')
ex = EventsExecutor()
ex.add_node(node)
t1 = time.perf_counter()
end = time.monotonic() + 1.0
while time.monotonic() < end:
    ex.spin_once(timeout_sec=0.1)
with open('/proc/self/smaps_rollup') as f:
    text = f.read()
kb = {m.group(1): int(m.group(2)) for m in re.finditer(r'^(\w+):\s+(\d+) kB', text, re.M)}
print('RESULT', t1 - t0, kb['Rss'] / 1024, kb['Pss'] / 1024,
      ','.join(m for m in %r if m in sys.modules))
""" % (HEAVY,)

KINDS = ('bare', 'plant_sim', 'position_controller', 'force_controller', 'pwm_scheduler',
         'reference_generator', 'teleop_coordinator', 'operator_sim', 'bag_recorder',
         'valve_driver', 'sensor_driver')


def one(kind, tmp):
    """Return (start s, rss MB, pss MB, heavy modules) of one fresh process, or None."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(pick_domain_id()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=os.pathsep.join(filter(None, [REPO, os.environ.get('PYTHONPATH')])))
    bag = os.path.join(tmp, f'bag_{kind}_{os.getpid()}_{len(os.listdir(tmp))}')
    proc = subprocess.run([sys.executable, '-c', PROBE, kind, bag], env=env,
                          capture_output=True, text=True, timeout=120)
    m = re.search(r'RESULT (\S+) (\S+) (\S+) ?(\S*)', proc.stdout)
    if not m:
        return None, proc.stderr.strip().splitlines()[-1:] if proc.stderr else ''
    return (float(m.group(1)), float(m.group(2)), float(m.group(3)), m.group(4)), ''


def main():
    """Measure every kind; print a table and one JSON object."""
    import tempfile
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--kinds', default=','.join(KINDS))
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix='bench_footprint_')
    rows = []
    for kind in args.kinds.split(','):
        runs, why = [], ''
        for _ in range(args.repeats):
            r, why = one(kind, tmp)
            if r is not None:
                runs.append(r)
        if not runs:
            rows.append({'kind': kind, 'error': str(why)})
            print(f'{kind:22s} did not start: {why}')
            continue
        row = {'kind': kind, 'start_s': round(statistics.median(r[0] for r in runs), 2),
               'rss_mb': round(statistics.median(r[1] for r in runs), 1),
               'pss_mb': round(statistics.median(r[2] for r in runs), 1),
               'heavy_imports': runs[-1][3] or '-'}
        rows.append(row)
        print(f'{kind:22s} start {row["start_s"]:5.2f} s  RSS {row["rss_mb"]:6.1f} MB  '
              f'PSS {row["pss_mb"]:6.1f} MB  imports {row["heavy_imports"]}', flush=True)
    print(json.dumps({'load_average': os.getloadavg(), 'repeats': args.repeats,
                      'rows': rows}))


if __name__ == '__main__':
    main()
