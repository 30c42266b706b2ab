"""
Real-time factor of the offline runner on E1 with MBC7, at a converged RK4 step.

Usage: python bench/bench_offline_speed.py [--repeats N] [--step H]

Prints the median (and min/max) simulated seconds per wall second over N repeats
after a warm-up run (numba compilation), and checks that the step is converged:
halving it must change the RMS error and the TNSS by less than 0.5 %.
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario  # noqa: E402
from pneumatic_pwm_ctrl.core.loop.experiment import run  # noqa: E402


def main():
    """Run the benchmark and print a JSON summary."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--repeats', type=int, default=7)
    ap.add_argument('--step', type=float, default=None, help='RK4 step (default: plant default)')
    args = ap.parse_args()
    base = load_scenario('E1')
    step = args.step or base.build('plant').integration_step
    sc = base.with_overrides({'plant': {'integration_step': step}})
    half = base.with_overrides({'plant': {'integration_step': step / 2}})
    run(sc, 'MBC7', 0)  # warm-up: numba compile / cache load
    rtfs = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        r = run(sc, 'MBC7', 0)
        rtfs.append(r.metrics['simulated_s'] / (time.perf_counter() - t0))
    r_half = run(half, 'MBC7', 0)
    m, mh = r.metrics, r_half.metrics
    d_rms = abs(m['rms_mm'] - mh['rms_mm']) / mh['rms_mm'] * 100
    d_tnss = abs(m['tnss_hz'] - mh['tnss_hz']) / mh['tnss_hz'] * 100
    out = {
        'scenario': 'E1', 'controller': 'MBC7', 'step_s': step,
        'rtf_median': statistics.median(rtfs), 'rtf_min': min(rtfs), 'rtf_max': max(rtfs),
        'repeats': args.repeats, 'rms_mm': m['rms_mm'], 'tnss_hz': m['tnss_hz'],
        'rms_change_at_half_step_percent': d_rms, 'tnss_change_at_half_step_percent': d_tnss,
        'converged': d_rms < 0.5 and d_tnss < 0.5, 'python': platform.python_version(),
        'cpu_count': os.cpu_count(), 'load_avg': os.getloadavg(),
    }
    print(json.dumps(out, indent=2))


if __name__ == '__main__':
    main()
