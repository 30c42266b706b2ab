"""
Estimator cutoffs against closed-loop behaviour (why the estimator defaults are what they are).

Usage: python bench/estimator_scan.py [--source differentiation|force_balance|both]
                                      [--vel 40 60 90 120] [--acc 0 40 60 120]
                                      [--seeds 0 1]

The laws need y' and y'' from the sensors.  For each velocity cutoff (Butterworth on
the position before the first difference) and acceleration cutoff (Butterworth on
y''; 0 = none) this prints, for MBC3 and MBC7 (seed means): E1 RMS error, TNSS and
mean overshoot, the error at rest on E1 (core.experiments.metrics.rest_metrics: worst RMS,
worst peak-to-peak and worst drift over the last 1 s of each step), and the E5 RMS
(20 mm sine at 1.5 Hz).  Filter lag destabilises the w_p = 60 rad/s surface into a
~15 Hz limit cycle (high TNSS, overshoot, rest p-p); too little filtering lets the
LVDT noise through y'' into u (TNSS at rest).  Offline, deterministic; about
0.4 s per cell and seed on one core.
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pneumatic_pwm_ctrl.core.experiments.metrics import rest_metrics  # noqa: E402
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario  # noqa: E402
from pneumatic_pwm_ctrl.core.loop.experiment import run  # noqa: E402


def cell(source, vel, acc, controller, seeds):
    """Return the seed-mean metrics of one estimator setting and law."""
    est = {'velocity_cutoff': float(vel), 'acceleration_cutoff': float(acc),
           'acceleration_source': source}
    rows = []
    for s in seeds:
        r = run(load_scenario('E1').with_overrides({'estimator': est}), controller, s)
        d = r.actuators['actuator'].data
        rest = rest_metrics(r.t, d['y_true'], d['ref'][:, 0], d['valves'])
        e5 = run(load_scenario('E5').with_overrides({'estimator': est}), controller, s)
        rows.append((r.metrics['rms_mm'], r.metrics['tnss_hz'], r.metrics['overshoot_mm'],
                     rest['rest_rms_mm'], rest['rest_ptp_mm'], rest['rest_drift_mm'],
                     rest['rest_tnss_hz'], e5.metrics['rms_mm']))
    return np.mean(rows, axis=0)


def main(argv=None):
    """Print the scan."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    p.add_argument('--source', default='differentiation',
                   choices=('differentiation', 'force_balance', 'both'))
    p.add_argument('--vel', type=float, nargs='+', default=[40, 60, 90, 120])
    p.add_argument('--acc', type=float, nargs='+', default=[0, 40, 60, 120])
    p.add_argument('--seeds', type=int, nargs='+', default=[0, 1])
    args = p.parse_args(argv)
    sources = ('force_balance', 'differentiation') if args.source == 'both' else (args.source,)
    head = 'E1 RMS mm, TNSS Hz, overshoot mm | rest RMS, p-p, drift mm, rest Hz | E5 RMS mm'
    print(f'seeds {args.seeds}; per law: {head}')
    for src in sources:
        for vc in args.vel:
            for ac in args.acc:
                cells = []
                for c in ('MBC3', 'MBC7'):
                    m = cell(src, vc, ac, c, args.seeds)
                    cells.append(f'{c} {m[0]:5.2f} {m[1]:6.1f} {m[2]:5.2f} | {m[3]:4.2f} '
                                 f'{m[4]:5.2f} {m[5]:5.2f} {m[6]:6.1f} | {m[7]:5.3f}')
                print(f'{src:15s} vel {vc:5.0f} acc {ac:5.0f} | ' + ' || '.join(cells),
                      flush=True)


if __name__ == '__main__':
    main()
