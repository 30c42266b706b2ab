"""
Step-size study of the plant integrator: RMS and TNSS against the RK4 step.

Usage: python bench/convergence.py [--scenarios E1 E2] [--controllers MBC7 MBC3 SC7]

For each scenario and controller, runs the steps 2.5e-6 .. 2e-4 s and prints the
change of RMS error and TNSS against the finest step, and the largest position
difference along the run.  Bang-bang switched laws (SC) are sensitive to tiny
perturbations: their switch pattern (not their statistics) changes with any step.
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario  # noqa: E402
from pneumatic_pwm_ctrl.core.loop.experiment import run  # noqa: E402

STEPS = (2.5e-6, 1e-5, 2.5e-5, 5e-5, 1e-4, 2e-4)


def main():
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--scenarios', nargs='+', default=['E1', 'E2'])
    ap.add_argument('--controllers', nargs='+', default=['MBC7', 'MBC3', 'SC7'])
    args = ap.parse_args()
    print(f'{"scen":5s} {"law":5s} {"step":>8s} {"rms mm":>8s} {"d rms %":>8s} '
          f'{"tnss Hz":>8s} {"d tnss %":>8s} {"max dy um":>10s}')
    for name in args.scenarios:
        base = load_scenario(name)
        for c in args.controllers:
            runs = {h: run(base.with_overrides({'plant': {'integration_step': h}}), c, 0)
                    for h in STEPS}
            ref = runs[STEPS[0]]
            yr = ref.actuators['actuator'].data['y_true']
            for h, r in runs.items():
                m, mr = r.metrics, ref.metrics
                dy = np.max(np.abs(r.actuators['actuator'].data['y_true'] - yr)) * 1e6
                print(f'{name:5s} {c:5s} {h:8.1e} {m["rms_mm"]:8.4f} '
                      f'{100 * (m["rms_mm"] / mr["rms_mm"] - 1):8.3f} {m["tnss_hz"]:8.2f} '
                      f'{100 * (m["tnss_hz"] / mr["tnss_hz"] - 1):8.3f} {dy:10.2f}', flush=True)


if __name__ == '__main__':
    main()
