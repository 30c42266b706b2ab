"""
Estimator cutoffs against closed-loop behaviour on E1 (why the defaults are what they are).

Usage: python bench/estimator_scan.py

The law needs y' and y'' from the sensors.  Filter lag on either destabilises the
w_p = 60 rad/s surface into a ~15 Hz limit cycle (high TNSS, large overshoot); this
scan prints RMS, TNSS and overshoot of MBC7 and MBC3 over velocity/acceleration
cutoffs and the two acceleration sources.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pneumatic_pwm_ctrl.core.experiment import run  # noqa: E402
from pneumatic_pwm_ctrl.core.scenarios import load_scenario  # noqa: E402


def main():
    """Print the scan."""
    base = load_scenario('E1')
    print('vel_Hz acc_Hz source         | MBC7 rms tnss over | MBC3 rms tnss over')
    for vc in (30, 60, 120, 240):
        for ac in (25, 60, 0):
            for src in ('force_balance', 'differentiation'):
                sc = base.with_overrides({'estimator': {
                    'velocity_cutoff': float(vc), 'acceleration_cutoff': float(ac),
                    'acceleration_source': src}})
                cells = []
                for c in ('MBC7', 'MBC3'):
                    m = run(sc, c, 0).metrics
                    cells.append(f'{m["rms_mm"]:5.2f} {m["tnss_hz"]:6.1f} '
                                 f'{m["overshoot_mm"]:5.2f}')
                print(f'{vc:6d} {ac:6d} {src:14s} | ' + ' | '.join(cells), flush=True)


if __name__ == '__main__':
    main()
