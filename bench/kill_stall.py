"""
Does a node's death stall the rest of the graph?  Plant sample gaps after a SIGKILL.

Usage: python bench/kill_stall.py [--kills N] [--rounds R] [--from-source]

Runs the realtime single loop (scripts/position_loop.sh --clock realtime --respawn,
E5) once per DDS transport setting and SIGKILLs position_controller every
KILL_EVERY s (the script starts it again).  The plant runs on its own wall timer
and never waits for the controller, so its joint_states header stamps (the plant's
clock when it published) should stay 2 ms apart through every kill.  For each kill
this reports the longest gap between consecutive joint_states stamps in the
KILL_WINDOW s after it, against the same statistic over equally long windows
before the first kill (baseline: load and timer jitter alone).

Settings: the default (Fast DDS built-in transports: shared memory + UDPv4),
FASTDDS_BUILTIN_TRANSPORTS=UDPv4 (no shared memory), and shared memory + UDPv4 with
the shared-memory port health check timeout cut from 1000 ms to 20 ms
(config/fastdds_shm_fast_health_check.xml through FASTRTPS_DEFAULT_PROFILES_FILE).
The fault suite saw the whole graph freeze for 1.0-1.24 s after a SIGKILL
(suspected: the shared-memory port health check, whose default timeout is 1 s).
Prints each run's gaps, then per
setting the kills followed by a gap over 100 ms, the median and the largest gap,
against the baseline windows; the machine is shared, so compare the settings with
each other and with the baseline, not the milliseconds with another machine.
"""

import argparse
import json
import os
import signal
import statistics
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from pneumatic_pwm_ctrl.bag import reader  # noqa: E402
from pneumatic_pwm_ctrl.launcher.harness import GraphRun  # noqa: E402

KILL_EVERY = 6.0     # s between kills (respawn 0.5 s + start-up + settling)
KILL_WINDOW = 3.0    # s after a kill searched for the longest plant gap
FIRST_KILL = 10.0    # s after the plant's first sample
PROFILE = os.path.join(REPO, 'config', 'fastdds_shm_fast_health_check.xml')
SETTINGS = {'shm+udp (default)': {},
            'udp only': {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'},
            'shm 20 ms health check': {'FASTRTPS_DEFAULT_PROFILES_FILE': PROFILE}}


def longest_gap(stamps, lo, hi):
    """Return the longest gap (s) between consecutive stamps (ns) inside [lo, hi) (ns)."""
    s = stamps[(stamps >= lo) & (stamps < hi)]
    return float(np.diff(s).max()) * 1e-9 if len(s) > 1 else float('nan')


def one_setting(name, env, kills, from_source):
    """Run the loop with ``env`` added; return per-kill and baseline gaps (s)."""
    tmp = tempfile.mkdtemp(prefix='bench_kill_')
    bag = os.path.join(tmp, 'bag')
    duration = FIRST_KILL + kills * KILL_EVERY + 4.0
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    kill_ns = []
    try:
        args = ['--scenario', 'E5', '--clock', 'realtime', '--respawn',
                '--duration', str(duration), '--bag', bag]
        with GraphRun(REPO, 'position_loop.sh', args, from_source=from_source) as run:
            if run.node_pid('plant_sim', '/actuator', timeout=60.0) is None:
                raise RuntimeError(f'{name}: no plant_sim process')
            # The plant starts after the graph is up and the recorder ready: wait for
            # the bag's first data by time (start-up takes a few seconds).
            time.sleep(8.0 + FIRST_KILL)
            for i in range(kills):
                pid = run.node_pid('position_controller', '/actuator', timeout=10.0)
                if pid is None:
                    raise RuntimeError(f'{name}: no position_controller before kill {i + 1}')
                kill_ns.append(time.time_ns())
                os.kill(pid, signal.SIGKILL)
                print(f'[{name}] kill {i + 1}/{kills} (pid {pid})', flush=True)
                time.sleep(KILL_EVERY)
            code = run.wait(duration + 120.0)
        if code != 0:
            raise RuntimeError(f'{name}: position_loop.sh exit {code}\n{run.stderr[-2000:]}')
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    data = reader.read_bag(bag, topics=['/actuator/joint_states'])
    _, stamps = reader.series(data, '/actuator/joint_states',
                              lambda m: reader.stamp_ns(m.header.stamp), dtype=np.int64)
    stamps = np.sort(stamps)
    w = int(KILL_WINDOW * 1e9)
    after = [longest_gap(stamps, k, k + w) for k in kill_ns]
    base_lo = stamps[0] + int(2e9)
    before = [longest_gap(stamps, t, t + w) for t in range(base_lo, kill_ns[0] - w, w)]
    return after, before


def main():
    """Print, per setting, the longest plant gap after each kill and without kills."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--kills', type=int, default=5, help='kills per run (1-5)')
    ap.add_argument('--rounds', type=int, default=3,
                    help='runs per setting, the settings alternated (default 3)')
    ap.add_argument('--from-source', action='store_true',
                    help="run this checkout's modules instead of the installed ones")
    args = ap.parse_args()
    if not 1 <= args.kills <= 5:
        ap.error('--kills must be 1-5 (the script respawns a node at most 5 times)')
    print(f'load average at start: {os.getloadavg()}', flush=True)
    gaps = {name: ([], []) for name in SETTINGS}
    for r in range(args.rounds):
        for name, env in SETTINGS.items():
            after, before = one_setting(name, env, args.kills, args.from_source)
            gaps[name][0].extend(after)
            gaps[name][1].extend(before)
            print(f'[{name}] round {r + 1}: after kill '
                  f'{[round(g * 1e3, 1) for g in after]} ms, baseline '
                  f'{[round(g * 1e3, 1) for g in before]} ms', flush=True)
    for name, (after, before) in gaps.items():
        row = {'setting': name, 'kills': len(after),
               'kills_with_gap_over_100ms': sum(g > 0.1 for g in after),
               'gap_after_kill_median_ms': round(statistics.median(after) * 1e3, 1),
               'gap_after_kill_max_ms': round(max(after) * 1e3, 1),
               'baseline_windows': len(before),
               'gap_baseline_median_ms': round(statistics.median(before) * 1e3, 1),
               'gap_baseline_max_ms': round(max(before) * 1e3, 1)}
        print(json.dumps(row), flush=True)
    print(f'load average at end: {os.getloadavg()}')


if __name__ == '__main__':
    main()
