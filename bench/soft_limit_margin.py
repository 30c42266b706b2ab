"""
Largest piston excursion |y| of the offline scenarios: the source of safety.soft_limit_margin.

Usage: python bench/soft_limit_margin.py

Runs E1-E6 with MBC7 and SC3 and E7 (the pair) with MBC7 and MBC3 through the offline
runner at seed 0 and prints max |y| per run and overall, against the soft window
+-(stroke/2 - safety.soft_limit_margin).  A soft limit that tripped in one of these
runs would be a wrong default.
"""

import numpy as np
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run_position, run_teleop
from pneumatic_pwm_ctrl.core.params import RigParams, SafetyParams


def main():
    """Print max |y| per run and the margin left to the soft window."""
    window = RigParams().stroke / 2 - SafetyParams().soft_limit_margin
    worst = 0.0
    runs = [(f'E{i}', law) for i in range(1, 7) for law in ('MBC7', 'SC3')]
    runs += [('E7', 'MBC7'), ('E7', 'MBC3')]
    for name, law in runs:
        sc = load_scenario(name)
        res = run_teleop(sc, law, 0) if name == 'E7' else run_position(sc, law, 0)
        for actuator, trace in res.actuators.items():
            y = float(np.abs(trace.data['y_true']).max())
            worst = max(worst, y)
            print(f'{name} {law:5s} {actuator:8s} max |y| {y * 1e3:6.2f} mm', flush=True)
    print(f'largest |y| {worst * 1e3:.2f} mm; soft window +-{window * 1e3:.1f} mm '
          f'({(window - worst) * 1e3:.1f} mm to spare)')


if __name__ == '__main__':
    main()
